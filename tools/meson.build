tools_common = static_library('speechface-tools', 'media.cpp', dependencies : [speechface_dep, gst_dep, gstapp_dep, gstpbutils_dep])
tools_dep = declare_dependency(link_with : tools_common, dependencies : [speechface_dep, gst_dep, gstapp_dep, gstpbutils_dep])
train_deps = [tools_dep, footage_dep]
speechface_train = executable('speechface-train', 'speechface-train.cpp', 'report.cpp', dependencies : train_deps,
  install : true)
# speechface-batch reads its manifests and writes its records with json-glib,
# GLib's own JSON library (the manifest is JSON Lines).
json_glib_dep = dependency('json-glib-1.0', version : '>= 1.6', required : get_option('tools'))
speechface_batch = executable('speechface-batch', 'speechface-batch.cpp', 'batch.cpp',
  dependencies : [tools_dep, json_glib_dep], install : true)
speechface_info = executable('speechface-info', 'speechface-info.cpp', dependencies : [tools_dep], install : true)
speechface_render = executable('speechface-render', 'speechface-render.cpp', dependencies : [tools_dep], install : true)
if espeak_dep.found()
  speechface_corpus = executable('speechface-corpus', 'speechface-corpus.cpp',
    dependencies : [corpus_dep], install : true)
endif
if dlib_dep.found()
  speechface_resync = executable('speechface-resync', 'speechface-resync.cpp', dependencies : train_deps + [detect_dep],
    install : true)
  speechface_eval = executable('speechface-eval', 'speechface-eval.cpp', 'eval_report.cpp',
    dependencies : [tools_dep, detect_dep, json_glib_dep],
    install : true)
endif

corpus_lib = static_library('speechface-corpus',
  files('corpus.cpp', 'render.cpp', 'corpus_io.cpp', 'corpus_train.cpp'),
  include_directories : speechface_inc,
  dependencies : [speechface_dep, espeak_dep, flite_dep],
  cpp_args : ['-fPIC'])
corpus_dep = declare_dependency(link_with : corpus_lib, dependencies : [speechface_dep, espeak_dep, flite_dep])

gstvideo_dep = dependency('gstreamer-video-1.0', version : '>= 1.20')
gstaudio_dep = dependency('gstreamer-audio-1.0', version : '>= 1.20')
plugins_install_dir = get_option('libdir') / 'gstreamer-1.0'
gstbase_dep = dependency('gstreamer-base-1.0', version : '>= 1.20')
# The elements' shared core (synth_core.h: model loading, frame timing, the
# audio timeline, negotiation, pools, QoS, latency; the synthesis properties),
# built once for both plugins.
gst_core = static_library('gstspeechface-core',
  'model_cache.cpp', 'option_enum.cpp', 'synth_props.cpp', 'synth_core.cpp',
  dependencies : [speechface_dep, gst_dep, gstvideo_dep, gstaudio_dep, gstbase_dep],
  pic : true)
gst_core_dep = declare_dependency(link_with : gst_core,
  dependencies : [speechface_dep, gst_dep, gstvideo_dep, gstaudio_dep, gstbase_dep])
gstspeechface = shared_library('gstspeechface',
  'plugin.cpp', 'gstspeechface.cpp', 'gstspeechfacemeta.cpp', 'gstspeechfacepair.cpp',
  'channel.cpp', 'frame_meta.cpp',
  dependencies : [gst_core_dep],
  cpp_args : ['-DSPEECHFACE_DOC_URL="' + doc_url + '"'],
  install : true,
  install_dir : plugins_install_dir)
if dlib_dep.found()
  # speechfaceresync tracks the face in the footage with dlib: a plugin of its
  # own, so that speechface itself does not load dlib and what dlib and
  # OpenCV's video I/O pull in (and stays runnable under valgrind, which
  # cannot run the CPU probes of libhwy that libjxl brings).
  gstspeechfaceresync = shared_library('gstspeechfaceresync',
    'plugin_resync.cpp', 'gstspeechfaceresync.cpp',
    dependencies : [gst_core_dep, detect_dep],
    cpp_args : ['-DSPEECHFACE_DOC_URL="' + doc_url + '"'],
    install : true,
    install_dir : plugins_install_dir)
else
  gstspeechfaceresync = []
endif
install_headers('gstspeechfacemeta.h', subdir : 'gstreamer-1.0/gst/speechface')
install_data('gstspeechfacemeta.cpp', install_dir : get_option('datadir') / 'speechface' / 'src')

gstvideo_dep = dependency('gstreamer-video-1.0', version : '>= 1.20')
gstaudio_dep = dependency('gstreamer-audio-1.0', version : '>= 1.20')
plugins_install_dir = get_option('libdir') / 'gstreamer-1.0'
gstspeechface = shared_library('gstspeechface',
  'plugin.cpp', 'gstspeechface.cpp', 'gstspeechfacemeta.cpp',
  dependencies : [speechface_dep, gst_dep, gstvideo_dep, gstaudio_dep],
  install : true,
  install_dir : plugins_install_dir)
install_headers('gstspeechfacemeta.h', subdir : 'gstreamer-1.0/gst/speechface')
install_data('gstspeechfacemeta.cpp', install_dir : get_option('datadir') / 'speechface' / 'src')

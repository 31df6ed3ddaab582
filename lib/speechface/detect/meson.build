detect_lib = static_library('speechface-detect', files('face_tracker.cpp', '../resync/resync.cpp'),
  include_directories : speechface_inc,
  dependencies : [speechface_dep, dlib_dep],
  cpp_args : ['-fPIC'])
detect_dep = declare_dependency(link_with : detect_lib, dependencies : [speechface_dep, dlib_dep],
  compile_args : ['-DSPEECHFACE_HAVE_LANDMARKS=1'])

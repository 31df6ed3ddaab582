speechface_sources = files(
  'speechface/audio/mfcc.cpp',
  'speechface/audio/resampler.cpp',
  'speechface/geometry/landmarks.cpp',
  'speechface/geometry/landmark_io.cpp',
  'speechface/geometry/procrustes.cpp',
  'speechface/geometry/warp.cpp',
  'speechface/stats/pca.cpp',
  'speechface/stats/cluster.cpp',
  'speechface/model/model.cpp',
  'speechface/model/model_io.cpp',
  'speechface/model/speech.cpp',
  'speechface/synth/synthesizer.cpp',
  'speechface/train/trainer.cpp',
  'speechface/eval/lipsync.cpp',
)

opencv_core_dep = opencv_dep  # imgproc is used; OpenCV's pkg-config lists all modules
speechface_inc = include_directories('.')
speechface_lib = static_library('speechface', speechface_sources,
  include_directories : speechface_inc,
  dependencies : [eigen_dep, opencv_dep, fftw_dep, thread_dep],
  cpp_args : ['-fPIC', '-DSPEECHFACE_DATADIR="' + pkgdatadir + '"',
              '-DSPEECHFACE_BUILD_MODEL="' + meson.project_build_root() / 'models' / 'default.sfm' + '"'],
  install : false)
speechface_dep = declare_dependency(link_with : speechface_lib,
  include_directories : speechface_inc,
  dependencies : [eigen_dep, opencv_dep, fftw_dep, thread_dep])
if espeak_dep.found()
  subdir('speechface/corpus')
endif
if dlib_dep.found()
  subdir('speechface/detect')
endif

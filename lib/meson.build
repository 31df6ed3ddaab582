speechface_sources = files(
  'speechface/audio/mfcc.cpp',
  'speechface/numerics.cpp',
  'speechface/audio/resampler.cpp',
  'speechface/audio/vad.cpp',
  'speechface/audio/pitch.cpp',
  'speechface/geometry/landmarks.cpp',
  'speechface/geometry/landmark_io.cpp',
  'speechface/geometry/procrustes.cpp',
  'speechface/geometry/warp.cpp',
  'speechface/stats/pca.cpp',
  'speechface/stats/cluster.cpp',
  'speechface/model/model.cpp',
  'speechface/model/model_io.cpp',
  'speechface/model/speech.cpp',
  'speechface/synth/estimator.cpp',
  'speechface/synth/eyes.cpp',
  'speechface/synth/node_texture.cpp',
  'speechface/synth/renderer.cpp',
  'speechface/synth/shaping.cpp',
  'speechface/synth/synthesizer.cpp',
  'speechface/synth/synth_options.cpp',
  'speechface/synth/motion.cpp',
  'speechface/resync/compositor.cpp',
  'speechface/train/trainer.cpp',
  'speechface/train/speech_offset.cpp',
  'speechface/eval/lipsync.cpp',
  'speechface/simd/simd.cpp',
  'speechface/options.cpp',
  'speechface/video/fps.cpp',
  'speechface/eval/clip_eval.cpp',
)

# The AVX2 kernels (simd/simd.h) are built in a library of their own, the only
# code compiled with -mavx2 -mfma -mf16c; the rest stays baseline x86-64 and
# chooses them at run time, so one build runs on any x86-64 CPU.
simd_args = []
simd_libs = []
avx2_flags = ['-mavx2', '-mfma', '-mf16c']
if host_machine.cpu_family() == 'x86_64' and cxx.has_multi_arguments(avx2_flags)
  simd_libs += static_library('speechface-avx2', 'speechface/simd/kernels_avx2.cpp',
    include_directories : include_directories('.'),
    cpp_args : avx2_flags + ['-fPIC'],
    install : false)
  simd_args += '-DSPEECHFACE_HAVE_AVX2_KERNELS'
endif

speechface_inc = include_directories('.')
speechface_lib = static_library('speechface', speechface_sources,
  include_directories : speechface_inc,
  dependencies : [eigen_dep, opencv_dep, fftw_dep, webrtc_dep, thread_dep],
  link_whole : simd_libs,
  cpp_args : simd_args + ['-fPIC', '-DSPEECHFACE_DATADIR="' + pkgdatadir + '"',
              '-DSPEECHFACE_BUILD_MODEL="' + meson.project_build_root() / 'models' / 'default.sfm' + '"'],
  install : false)
speechface_dep = declare_dependency(link_with : speechface_lib,
  include_directories : speechface_inc,
  dependencies : [eigen_dep, opencv_dep, fftw_dep, webrtc_dep, thread_dep])
if espeak_dep.found()
  subdir('speechface/corpus')
endif
if dlib_dep.found()
  subdir('speechface/detect')
endif
# Real training footage (train/footage.h): the face tracker when dlib is there.
footage_deps = [speechface_dep]
if dlib_dep.found()
  footage_deps += detect_dep
endif
footage_lib = static_library('speechface-footage', 'speechface/train/footage.cpp',
  include_directories : speechface_inc,
  dependencies : footage_deps,
  cpp_args : ['-fPIC'])
footage_dep = declare_dependency(link_with : footage_lib, dependencies : footage_deps)

# libspeechface for other C++ programs (docs/library.md): the objects of the
# static library the tools and plugins link, as a shared library with a
# soname, its public headers under $includedir/speechface/, and a pkg-config
# file. What needs dlib or espeak-ng (the face tracker, the re-sync, the
# virtual speaker) stays out of it; so does video/, the tools' file reading.
libspeechface = shared_library('speechface',
  objects : speechface_lib.extract_all_objects(recursive : true),
  dependencies : [eigen_dep, opencv_dep, fftw_dep, webrtc_dep, thread_dep],
  version : meson.project_version(),
  soversion : '0',
  install : true)
install_headers(
  'speechface/alongside.h', 'speechface/error.h', 'speechface/numerics.h', 'speechface/options.h',
  'speechface/audio/mfcc.h', 'speechface/audio/pitch.h', 'speechface/audio/resampler.h', 'speechface/audio/vad.h',
  'speechface/eval/clip_eval.h', 'speechface/eval/lipsync.h',
  'speechface/video/fps.h',
  'speechface/geometry/landmark_io.h', 'speechface/geometry/landmarks.h', 'speechface/geometry/procrustes.h',
  'speechface/geometry/warp.h',
  'speechface/model/model.h', 'speechface/model/speech.h',
  'speechface/resync/compositor.h',
  'speechface/simd/simd.h',
  'speechface/stats/cluster.h', 'speechface/stats/pca.h',
  'speechface/synth/estimator.h', 'speechface/synth/eyes.h', 'speechface/synth/motion.h',
  'speechface/synth/node_texture.h', 'speechface/synth/renderer.h', 'speechface/synth/shaping.h',
  'speechface/synth/synth_options.h', 'speechface/synth/synthesizer.h',
  'speechface/train/speech_offset.h', 'speechface/train/trainer.h',
  preserve_path : true)
pkgconfig = import('pkgconfig')
pkgconfig.generate(libspeechface,
  name : 'speechface',
  description : 'Speech-driven facial animation (Cosker et al.): load a speaker model, push speech, render frames',
  url : 'file://' + docdir + '/library.md',
  requires : ['eigen3'])

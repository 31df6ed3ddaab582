project('speechface', 'cpp',
  version : '0.1.0',
  license : 'LGPL-2.1-or-later',
  meson_version : '>= 0.63',
  default_options : ['cpp_std=c++17', 'buildtype=release', 'warning_level=2', 'b_ndebug=if-release'])

cxx = meson.get_compiler('cpp')
fs = import('fs')
add_project_arguments('-DEIGEN_NO_DEBUG', '-DEIGEN_DONT_PARALLELIZE', language : 'cpp')
# The version, written once (here): the plugins' and the models' generator field use it.
add_project_arguments('-DSPEECHFACE_VERSION="' + meson.project_version() + '"', language : 'cpp')
# -Dsanitize=true: ASan + UBSan over the library, tools, plugins and tests. Any
# UBSan finding aborts (no recovery), so a report fails its test.
sanitize = get_option('sanitize')
if sanitize
  san = ['-fsanitize=address,undefined', '-fno-sanitize-recover=all', '-fno-omit-frame-pointer']
  add_project_arguments(san, language : 'cpp')
  add_project_link_arguments(san, language : 'cpp')
endif

glib_dep   = dependency('glib-2.0', version : '>= 2.66')
eigen_dep  = dependency('eigen3', version : '>= 3.3', include_type : 'system')
opencv_dep = dependency('opencv4', version : '>= 4.5')
fftw_dep   = dependency('fftw3f')
thread_dep = dependency('threads')
# WebRTC's voice activity detector (the AudioProcessing module; Debian:
# libwebrtc-audio-processing-dev): the field's standard VAD, a second silence
# gate that tells breaths and clicks in pauses from speech (lib/speechface/audio/vad.h).
webrtc_dep = dependency('webrtc-audio-processing', version : '>= 0.3', include_type : 'system')
espeak_dep = dependency('espeak-ng', required : get_option('corpus'))
# flite (Debian: flite1-dev): voices made from recordings of real people
# (the virtual speaker's training speech, corpus/corpus.h). No pkg-config file.
flite_dep = []
if espeak_dep.found()
  foreach l : ['flite_cmu_us_slt', 'flite_cmu_us_rms', 'flite_cmu_us_awb', 'flite_cmu_us_kal16',
               'flite_usenglish', 'flite_cmulex', 'flite']
    flite_dep += cxx.find_library(l, required : get_option('corpus'))
  endforeach
  # festival (Debian: festival, festvox-kdlpc16k): the recording of a real man
  # that is one of the default model's training voices (models/default.recipe),
  # run as a program by the virtual speaker (corpus/corpus.h).
  find_program('festival', required : get_option('corpus'))
  if get_option('corpus').enabled() and not fs.is_dir('/usr/share/festival/voices/english/ked_diphone')
    error('festival\'s voice ked_diphone is not installed (Debian: festvox-kdlpc16k); the default model is trained with it')
  endif
endif
gst_dep    = dependency('gstreamer-1.0', version : '>= 1.20', required : get_option('tools'))
gstapp_dep = dependency('gstreamer-app-1.0', version : '>= 1.20', required : get_option('tools'))
gstpbutils_dep = dependency('gstreamer-pbutils-1.0', version : '>= 1.20', required : get_option('tools'))
# dlib: the field's standard face detector and 68-point shape predictor, for
# automatic landmarks (Debian: libdlib-dev, and libdlib-data for the model).
dlib_dep   = dependency('dlib-1', version : '>= 19.20', required : get_option('landmarks'))

pkgdatadir = get_option('prefix') / get_option('datadir') / 'speechface'
# The user documentation, installed: the plugins' origin and each element's
# documentation address (gst-inspect-1.0's "Origin URL" and "Documentation").
docdir = get_option('prefix') / get_option('datadir') / 'doc' / 'speechface'
install_data('README.md', 'docs/element.md', 'docs/training.md', 'docs/batch.md', 'docs/model-format.md', 'docs/library.md',
  'docs/how-it-works.md', 'docs/quality.md', install_dir : docdir)
install_data('docs/examples/speak.cpp', install_dir : docdir / 'examples')
install_subdir('docs/experiments', install_dir : docdir)
doc_url = 'file://' + docdir + '/'

subdir('lib')
if gst_dep.found()
  subdir('tools')
  subdir('gst')
endif
subdir('models')
subdir('tests')

# `meson devenv -C build`: the build tree's element, tools and default model.
devenv = environment()
if gst_dep.found()
  devenv.prepend('GST_PLUGIN_PATH', meson.project_build_root() / 'gst')
  devenv.prepend('PATH', meson.project_build_root() / 'tools')
endif
meson.add_devenv(devenv)

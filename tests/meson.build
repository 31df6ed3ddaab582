if espeak_dep.found()
  speechface_quality = executable('speechface-quality', 'quality.cpp',
    dependencies : [corpus_dep],
    cpp_args : ['-DSPEECHFACE_DATADIR="' + pkgdatadir + '"'])
endif

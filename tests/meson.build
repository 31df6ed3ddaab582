if espeak_dep.found()
  speechface_quality = executable('speechface-quality', 'quality.cpp',
    dependencies : [corpus_dep],
    cpp_args : ['-DSPEECHFACE_DATADIR="' + pkgdatadir + '"'])
endif

unit_tests = {
  'stats' : 'test_stats.cpp',
  'geometry' : 'test_geometry.cpp',
  'mfcc' : 'test_mfcc.cpp',
}
foreach name, src : unit_tests
  test(name, executable('test-' + name, src, dependencies : [speechface_dep],
    cpp_args : ['-DTEST_DATA_DIR="' + meson.current_source_dir() / 'data' + '"']), suite : 'unit')
endforeach

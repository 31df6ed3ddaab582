# -Dsanitize=true: every test runs under ASan and UBSan. Leak checking stays
# with the valgrind tests of the ordinary build: LeakSanitizer would report
# GLib's and GStreamer's deliberate one-time allocations. Plugins are scanned
# in-process, so that no uninstrumented helper loads them.
san_preload = ''
if sanitize
  san_rt = []
  foreach lib : ['libasan.so', 'libubsan.so']
    san_rt += run_command(meson.get_compiler('cpp').cmd_array() + ['-print-file-name=' + lib], check : true).stdout().strip()
  endforeach
  san_preload = ':'.join(san_rt)
  add_test_setup('sanitize', is_default : true, env : {
    'ASAN_OPTIONS' : 'detect_leaks=0:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1',
    'UBSAN_OPTIONS' : 'print_stacktrace=1:halt_on_error=1',
    'GST_REGISTRY_FORK' : 'no'})
endif

# The synthesis options' table, and docs/element.md held to it.
test('option-table', executable('test-option-table', 'test_option_table.cpp', dependencies : [speechface_dep]),
  args : [meson.project_source_root() / 'docs' / 'element.md'], suite : 'unit', timeout : 60)

# Every mutant of tests/mutate.py still applies to the code: a mutant whose
# text the code no longer has tests nothing, and the mutation run (not part
# of the suite: half an hour) would only count it among the failures.
test('mutants-apply', find_program('python3'), args : [files('mutate.py'), '--check'], suite : 'unit', timeout : 60)

# libspeechface installed into a scratch DESTDIR, and docs/examples/speak.cpp
# built against the installed files alone and run.
if espeak_dep.found()  # the default model, which the example renders with, is built
  test('library-install', find_program('bash'),
    args : [files('library_install.sh'), meson.project_build_root(), meson.project_source_root()],
    depends : [libspeechface, default_model], suite : 'install', timeout : 600)
endif

if espeak_dep.found()
  foreach name : ['model_io', 'synth', 'synth_parts', 'motion']
    test(name, executable('test-' + name, 'test_' + name + '.cpp', dependencies : [corpus_dep]),
      suite : 'unit', timeout : 120)
  endforeach
  speechface_bench = executable('speechface-bench', 'bench.cpp', dependencies : [corpus_dep])
  benchmark('synthesis', speechface_bench, args : ['--model', default_model.full_path(), '--repeats', '3'],
    depends : [default_model], timeout : 600)
  speechface_quality = executable('speechface-quality', 'quality.cpp',
    dependencies : [corpus_dep])
  # The model loader under a structure-aware mutator that keeps the checksum
  # right, from a small seed model (docs/reliability.md has the long runs).
  fuzz_seed = custom_target('fuzz-seed-model', input : 'fuzz_seed.recipe', output : 'fuzz-seed.sfm',
    command : [make_model, '@INPUT@', '-o', '@OUTPUT@'])
  # The text parsers (landmark CSV, .pts, recipes) under a token-aware mutator.
  test('fuzz-text-smoke', executable('fuzz-text', 'fuzz_text.cpp', dependencies : [corpus_dep]),
    args : ['3000'], suite : 'unit', timeout : 300)
  test('fuzz-model-smoke', executable('fuzz-model', 'fuzz_model.cpp', dependencies : [speechface_dep]),
    args : [fuzz_seed, '1000'], depends : [fuzz_seed], suite : 'unit', timeout : 300)
endif

if espeak_dep.found() and dlib_dep.found()
  resync_env = environment()
  resync_env.set('SPEECHFACE_MODEL', default_model.full_path())
  test('resync', executable('test-resync', 'test_resync.cpp', dependencies : [corpus_dep, detect_dep]),
    env : resync_env, depends : [default_model], suite : 'unit', timeout : 300)
endif

unit_tests = {
  'stats' : 'test_stats.cpp',
  'geometry' : 'test_geometry.cpp',
  'mfcc' : 'test_mfcc.cpp',
  'landmark_io' : 'test_landmark_io.cpp',
  'lipsync' : 'test_lipsync.cpp',
  'speech' : 'test_speech.cpp',
}
foreach name, src : unit_tests
  test(name, executable('test-' + name, src, dependencies : [speechface_dep],
    cpp_args : ['-DTEST_DATA_DIR="' + meson.current_source_dir() / 'data' + '"']), suite : 'unit')
endforeach

if espeak_dep.found() and gst_dep.found()
  tool_targets = [speechface_render, speechface_train, speechface_corpus, speechface_info, default_model]
  if dlib_dep.found()
    tool_targets += [speechface_eval, speechface_resync]
  endif
  test('tools', find_program('bash'), args : [files('tools.sh'), meson.project_build_root()],
    depends : tool_targets,
    suite : 'tools', timeout : 600)
  # speechface-batch on this machine and on a one-node Slurm cluster the
  # test starts and stops itself (tests/slurm_cluster.sh).
  batch_targets = [speechface_batch, speechface_render, speechface_corpus, default_model]
  if dlib_dep.found()
    batch_targets += [speechface_resync]
  endif
  test('batch', find_program('bash'), args : [files('batch.sh'), meson.project_build_root()],
    depends : batch_targets, suite : 'tools', timeout : 900)
  benchmark('batch', find_program('bash'), args : [files('bench_batch.sh'), meson.project_build_root()],
    depends : batch_targets, timeout : 1200)
  test('quality', speechface_quality, args : ['--model', default_model.full_path(), '--check'],
    depends : [default_model], suite : 'quality', timeout : 600)
  # The README's and docs/quality.md's virtual-speaker figures are this build's
  # (docs/readme-figures.sh writes them; here it only checks).
  test('readme-figures', find_program('bash'),
    args : [meson.project_source_root() / 'docs' / 'readme-figures.sh', meson.project_build_root(), '--check'],
    depends : [default_model, speechface_quality], suite : 'quality', timeout : 300)
  # The default model again, under what differs between machines: OpenCV's
  # dispatched SIMD variants all off, the generic drawing kernels, one CPU
  # (and with it other thread splits). It must be the build's, byte for byte
  # (speechface/numerics.h; issue 29 item 10).
  test('deterministic-model', find_program('bash'),
    args : ['-c', 'OPENCV_CPU_DISABLE=AVX512_SKX,AVX512_COMMON,AVX512_ICL,AVX512_CLX,AVX512_CNL,AVX2,FMA3,AVX,F16C,SSE4_2,SSE4_1,POPCNT,SSSE3 ' +
            'SPEECHFACE_SIMD=generic taskset -c 0 "$1" "$2" -o "$3" >/dev/null && cmp "$3" "$4" && echo "1 passed, 0 failed"; r=$?; rm -f "$3"; exit $r',
            'sh', make_model.full_path(), files('../models/default.recipe'),
            meson.current_build_dir() / 'default-again.sfm', default_model.full_path()],
    depends : [make_model, default_model], suite : 'quality', timeout : 300)
  # ... and the same bytes on every machine: models/default.sfm.md5 records
  # them (80c1d524: two fresh Debian 12 machines built it since d4e206d). A
  # change to the training, the recipe or the corpus that changes the default
  # model on purpose updates that file in the same commit, with the figures.
  test('default-model-bytes', find_program('bash'),
    args : ['-c', 'want=$(cat "$2"); got=$(md5sum < "$1" | cut -d" " -f1); if [ "$got" = "$want" ]; then ' +
            'echo "default model md5 $got, as recorded; 1 passed, 0 failed"; else echo "the default model has md5 ' +
            '$got, not the $want recorded in models/default.sfm.md5: training gives other bytes here (or the ' +
            'model was changed on purpose: then record the new md5)"; exit 1; fi',
            'sh', default_model.full_path(), files('../models/default.sfm.md5')],
    depends : [default_model], suite : 'quality', timeout : 60)
endif

if espeak_dep.found()
  # Robustness: the same floors, PSNR included, with a noise floor and with
  # quiet speech (PSNR over 60 frames adds about 3 s a run). PSNR's floor of
  # 26 dB is the quality bar of the virtual speaker's face, not a measured
  # value less a margin: the lowest voice (en-us+f3) measures 26.88 dB clean
  # and quiet and 26.92-26.93 dB over seven noise seeds (the others 26.97-27.41),
  # on this machine and the one before (26.88), so the 0.88 dB margin is about
  # ninety times the spread over seeds and machines. But the training voice's
  # r_open under -50 dBFS white noise: 0.755 with the noise seed used here,
  # and 0.745-0.757 over eleven seeds (median 0.750; docs/quality.md), so the
  # clean floor of 0.75 sat inside the noise's own spread. The noisy floor is
  # that range's bottom less 0.01: 0.735. The clean run keeps 0.75 (0.768).
  test('quality-noisy', speechface_quality,
    args : ['--model', default_model.full_path(), '--noise-db', '-50', '--own-floor', '0.735', '--check'],
    depends : [default_model], suite : 'quality', timeout : 600)
  test('quality-quiet', speechface_quality,
    args : ['--model', default_model.full_path(), '--gain-db', '-20', '--check'],
    depends : [default_model], suite : 'quality', timeout : 600)
endif

if gst_dep.found()
  gstcheck_dep = dependency('gstreamer-check-1.0', version : '>= 1.20')
  test_element = executable('test-element', 'test_element.cpp', '../gst/gstspeechfacemeta.cpp',
    dependencies : [gst_dep, gstcheck_dep, gstvideo_dep, gstaudio_dep])
  element_env = environment()
  element_env.set('GST_PLUGIN_PATH', meson.project_build_root() / 'gst')
  element_env.set('GST_REGISTRY_1_0', meson.current_build_dir() / 'test-registry.bin')
  element_env.set('SPEECHFACE_MODEL', default_model.full_path())
  test('element', test_element, env : element_env, depends : [gstspeechface, default_model],
    suite : 'element', timeout : 300)
  test('audio-timeline', executable('test-audio-timeline', 'test_audio_timeline.cpp',
      dependencies : [speechface_dep, gst_dep, gstvideo_dep]),
    suite : 'element', timeout : 60)
  # A thousand NULL -> PLAYING -> NULL cycles of each element, heap measured.
  cycles_env = element_env
  cycles_env.set('G_SLICE', 'always-malloc')
  test('cycles', executable('test-cycles', 'test_cycles.cpp', dependencies : [gst_dep]), env : cycles_env,
    depends : [gstspeechface, default_model], suite : 'element', timeout : 900)
  # Hostile streams into the sink pad (tests/fuzz_stream.cpp); the long run of
  # 10 000 streams is in docs/reliability.md.
  fuzz_stream = executable('fuzz-stream', 'fuzz_stream.cpp', dependencies : [gst_dep, gstcheck_dep, gstvideo_dep])
  test('fuzz-stream-smoke', fuzz_stream, args : ['100'], env : element_env, depends : [gstspeechface, default_model],
    suite : 'element', timeout : 600)
  # The same streams into speechfacesink, with speechfacesrc on its channel.
  pair_fuzz_env = element_env
  pair_fuzz_env.set('FUZZ_ELEMENT', 'pair')
  test('fuzz-pair-smoke', fuzz_stream, args : ['100'], env : pair_fuzz_env, depends : [gstspeechface, default_model],
    suite : 'element', timeout : 600)
  if espeak_dep.found()
    test_pipelines = executable('test-pipelines', 'test_pipelines.cpp', '../gst/gstspeechfacemeta.cpp',
      dependencies : [corpus_dep, gst_dep, gstvideo_dep])
    test('pipelines', test_pipelines, env : element_env, depends : [gstspeechface, default_model],
      suite : 'element', timeout : 300, is_parallel : false)
    gstapp_test_dep = dependency('gstreamer-app-1.0', version : '>= 1.20')
    test_pair = executable('test-pair', 'test_pair.cpp', '../gst/gstspeechfacemeta.cpp',
        dependencies : [corpus_dep, gst_dep, gstvideo_dep, gstapp_test_dep, gstcheck_dep],
        cpp_args : dlib_dep.found() ? ['-DSPEECHFACE_HAVE_RESYNC=1'] : [])
    test('pair', test_pair, env : element_env, depends : [gstspeechface, gstspeechfaceresync, default_model], suite : 'element',
      timeout : 300, is_parallel : false)
    if dlib_dep.found()
      test('resync-element', executable('test-resync-element', 'test_resync_element.cpp',
          dependencies : [corpus_dep, detect_dep, gst_dep, gstcheck_dep]),
        env : element_env, depends : [gstspeechfaceresync, default_model], suite : 'element', timeout : 300)
      # Hostile audio into speechfaceresync's audio pad (about 2 s a stream:
      # each loads the face tracker).
      resync_fuzz_env = element_env
      resync_fuzz_env.set('FUZZ_ELEMENT', 'resync')
      test('fuzz-resync-smoke', fuzz_stream, args : ['12'], env : resync_fuzz_env,
        depends : [gstspeechfaceresync, default_model], suite : 'element', timeout : 600)
    endif
  endif
  # Leaks and memory errors in the element: the tests that create and destroy
  # state (state changes, errors, flushes, threads) under valgrind memcheck.
  # Not in a -Dsanitize=true build: valgrind cannot run ASan's binaries.
  valgrind = find_program('valgrind', required : false)
  if valgrind.found() and not sanitize
    memcheck_env = element_env
    memcheck_env.set('G_SLICE', 'always-malloc')
    memcheck_env.set('CHECK_ONLY', ','.join(['state_changes_null_playing_loop',
      'bad_models_post_an_error_naming_the_file', 'flush_and_new_segment_restart_the_stream',
      'two_instances_in_parallel_share_the_model', 'properties_round_trip_and_report_the_model',
      'meta_carries_landmarks_and_clusters', 'downstream_buffer_pool_is_used', 'downstream_renegotiation_mid_stream']))
    # GLib's own suppressions, plus ours for the one-time allocations of GLib
    # and GStreamer that depend on what else is installed (tests/valgrind.supp).
    supp_files = [meson.current_source_dir() / 'valgrind.supp']
    glib_supp = '/usr/share/glib-2.0/valgrind/glib.supp'
    if import('fs').exists(glib_supp)
      supp_files += [glib_supp]
    endif
    supp_args = []
    foreach f : supp_files
      supp_args += ['--suppressions=' + f]
    endforeach
    test('element-memcheck', valgrind,
      args : ['--leak-check=full', '--errors-for-leak-kinds=definite', '--error-exitcode=1', '--num-callers=30']
             + supp_args + [test_element],
      env : memcheck_env, depends : [gstspeechface, default_model], suite : 'element', timeout : 900)
    # The pair: its state changes, errors and a live run under memcheck too
    # (not the real-time checks: valgrind cannot keep up with the clock).
    pair_memcheck_env = memcheck_env
    pair_memcheck_env.set('CHECK_ONLY', 'errors_name_the_problem,latency_is_reported_and_within_100_ms,state_cycles')
    pair_memcheck_env.set('PAIR_CYCLES', '5')
    if espeak_dep.found()
      test('pair-memcheck', valgrind,
        args : ['--leak-check=full', '--errors-for-leak-kinds=definite', '--error-exitcode=1', '--num-callers=30']
               + supp_args + [test_pair],
        env : pair_memcheck_env, depends : [gstspeechface, default_model], suite : 'element', timeout : 900,
        is_parallel : false)
    endif
    # ... and the proof that they hide no leak of ours: a planted leak is caught.
    leak_canary = executable('leak-canary', 'leak_canary.cpp', dependencies : [gst_dep, gstcheck_dep])
    test('memcheck-catches-planted-leak', find_program('bash'),
      args : [files('memcheck_canary.sh'), valgrind.full_path(), leak_canary] + supp_files,
      env : memcheck_env, depends : [gstspeechface, default_model], suite : 'element', timeout : 600)
  endif
  speechface_bench_element = executable('speechface-bench-element', 'bench_element.cpp',
    dependencies : [corpus_dep, gst_dep])
  benchmark('element', speechface_bench_element, args : ['--model', default_model.full_path()],
    env : element_env, depends : [gstspeechface, default_model], timeout : 1200)
  readme_env = element_env
  if sanitize  # gst-launch-1.0 is not instrumented: it needs the sanitizer runtimes first to load the plugins
    readme_env.set('LD_PRELOAD', san_preload)
  endif
  test('readme-pipelines', find_program('bash'),
    args : [files('readme_pipelines.sh'), files('../README.md'), default_model.full_path(), meson.project_build_root()],
    env : readme_env, depends : [gstspeechface, gstspeechfaceresync, default_model], suite : 'element', timeout : 300,
    is_parallel : false)
endif

if espeak_dep.found() and dlib_dep.found()
  test('landmarks', executable('test-landmarks', 'test_landmarks.cpp', dependencies : [corpus_dep, detect_dep]),
    suite : 'unit', timeout : 300)
endif

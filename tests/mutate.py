#!/usr/bin/env python3
"""Mutation check (issue 31): does the suite catch small, realistic breakages?

Applies each mutant below to the source tree, one at a time, rebuilds the
build directory incrementally, runs the tests that should catch it, and
prints a table: killed (a test failed) or SURVIVED (all passed). The source
file is restored after each mutant, whatever happens (also on Ctrl-C), and
the build is brought back at the end. Not part of the default suite: it
rebuilds and reruns, 15-25 minutes for the whole list on 2 cores.

    tests/mutate.py BUILD_DIR [NAME ...]     (names: a subset; --list lists them)
    tests/mutate.py --check                  (each mutant's text is in its file once: the
                                              suite's mutants-apply test, a second's work)

docs/reliability.md keeps the latest table.
"""
import os
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# name, file, exact text (must occur once), its replacement, the tests that should kill it, what it breaks.
MUTANTS = [
    ("voice-pitch-ignored", "lib/speechface/synth/motion.cpp",
     "  if (!pitch_) return spectrum;",
     "  if (pitch_ || !pitch_) return spectrum;",
     ["motion"], "whose voice told by the spectrum alone: the pitch heard and never used"),
    ("share-ramp-off", "lib/speechface/synth/motion.cpp",
     "  own_ = std::clamp(own_share(), own_ - step_, own_ + step_);",
     "  own_ = own_share();",
     ["motion"], "the voice match's share jumps within a frame: the mouth leaps from one mapping's to the other's"),
    ("pitch-interpolation-sign", "lib/speechface/audio/pitch.cpp",
     "    const double off = den > 0 ? 0.5 * (a - c) / den : 0.0;",
     "    const double off = den > 0 ? 0.5 * (c - a) / den : 0.0;",
     ["mfcc"], "YIN's parabolic step taken the wrong way: the F0 off by up to half a lag"),
    ("speech-offset-sign", "lib/speechface/train/trainer.cpp",
     "        shift = so.offset() * frame_s;",
     "        shift = -so.offset() * frame_s;",
     ["model_io"], "a late speech track moved later still, not back into step"),
    ("speech-offset-natural-ignored", "lib/speechface/train/speech_offset.h",
     "  int offset() const { return lag - natural; }",
     "  int offset() const { return lag; }",
     ["speech"], "the offset counted from lag 0, not from where speech in step peaks"),
    ("quiet-rest-no-hold", "lib/speechface/synth/shaping.cpp",
     "    keep_ = float(std::min(1.0, held / quiet_rest_));",
     "    keep_ = float(std::min(1.0, level_ / quiet_rest_));",
     ["synth"], "quiet_rest eases every dip between syllables (its hold ignored)"),
    ("frame-correction-sign", "lib/speechface/synth/node_texture.cpp",
     "  sc.dc.noalias() = d.motion_D * delta;",
     "  sc.dc.noalias() = d.motion_D * (-delta);",
     ["synth_parts"], "frame-correction moves the texture away from the wanted opening"),
    ("frame-correction-unlimited", "lib/speechface/synth/node_texture.cpp",
     "    delta(k) = std::clamp(delta(k), -r, r);",
     "    (void)r;",
     ["synth_parts"], "frame-correction's limit ignored (another voice's wide openings turn black)"),
    ("channel-drops-writes", "gst/channel.cpp",
     "void AudioChannel::write(GstClockTime t, const float *x, size_t n) {\n",
     "void AudioChannel::write(GstClockTime t, const float *x, size_t n) {\n  static int mutant_k = 0;\n  if (mutant_k++ % 2) return;\n",
     ["pair"], "the pair's channel drops every other write"),
    ("feather-off", "lib/speechface/geometry/warp.cpp",
     "alpha[i] = feather_px > 0 ? std::min(1.0f, d / (feather_px + 1.0f)) : 1.0f;",
     "alpha[i] = 1.0f;",
     ["resync"], "the feather's alpha forced to 1: a hard seam"),
    ("held-key-half", "lib/speechface/synth/synthesizer.cpp",
     "const size_t key_bytes = key_.size() * sizeof(float);",
     "const size_t key_bytes = key_.size() / 2 * sizeof(float);",
     ["synth"], "the held-frame key compared over half its floats"),
    ("rest-pose-never", "lib/speechface/synth/shaping.cpp",
     "  if (rests(node))  // the rest pose",
     "  if (false && rests(node))  // the rest pose",
     ["synth"], "the rest pose never shown"),
    ("fuzz-crc-wrong", "tests/fuzz_model.cpp",
     "uint32_t crc32(const uint8_t *d, size_t n) { return speechface::crc32(d, n); }",
     "uint32_t crc32(const uint8_t *d, size_t n) { return speechface::crc32(d, n) ^ 1u; }",
     ["fuzz-model-smoke"], "the fuzzer's checksum unlike the loader's"),
    ("batch-no-checksum", "tools/batch.cpp",
     "  if (deep) {\n    std::string sum;",
     "  if (false && deep) {\n    std::string sum;",
     ["batch"], "speechface-batch trusts a done output's size and time, never its checksum"),
    ("batch-keeps-partials", "tools/speechface-batch.cpp",
     "      batch::remove_dead_partials(j);\n",
     "",
     ["batch"], "speechface-batch leaves a killed writer's partial file"),
    ("batch-record-first", "tools/speechface-batch.cpp",
     "    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;",
     "    const bool ok = true;",
     ["batch"], "speechface-batch records a job done whatever its tool's exit"),
    ("mp4-wall-clock", "tools/media.cpp",
     "  clear_mp4_times(m.path);\n}",
     "}",
     ["batch"], "the MP4 keeps the muxer's wall-clock times (outputs differ run to run)"),
    ("sink-resample-times", "gst/gstspeechfacepair.cpp",
     "(*self->channel)->write(r.run.base() + gst_util_uint64_scale(r.emitted, GST_SECOND, kChannelRate), r.out.data(),",
     "(*self->channel)->write(r.run.base() + gst_util_uint64_scale(r.emitted, GST_SECOND, guint64(r.rate)), r.out.data(),",
     ["pair"], "speechfacesink stamps resampled speech at the input rate"),
    ("src-smoothing-frozen", "gst/gstspeechfacepair.cpp",
     "  if (want_smoothing != st->smoothing_applied) {  // as speechface",
     "  if (false && want_smoothing != st->smoothing_applied) {  // as speechface",
     ["pair"], "speechfacesrc ignores smoothing set while playing"),
    ("opencv-dispatch-on", "lib/speechface/numerics.cpp",
     "  cv::setUseOptimized(false);\n",
     "",
     ["deterministic-model"], "training leaves OpenCV's CPU dispatch on (models differ between machines)"),
    ("fftw-simd", "lib/speechface/audio/mfcc.cpp",
     "FFTW_ESTIMATE | FFTW_NO_SIMD",
     "FFTW_ESTIMATE",
     ["synth_parts"], "the MFCC's FFT with SIMD codelets (held sounds give changing features on some CPUs)"),
    ("paper-switch-ignored", "gst/synth_props.cpp",
     "  if (paper) apply_paper(o);",
     "  if (false) apply_paper(o);",
     ["pair"], "the elements' paper=true changes nothing"),
    ("paper-over-what-was-set", "gst/synth_props.cpp",
     "table()[i].get(user));\n  return o;",
     "table()[i].get(user));\n  if (paper) apply_paper(o);\n  return o;",
     ["pair"], "paper=true undoes the options set before it"),
    ("option-range-unchecked", "lib/speechface/synth/synth_options.cpp",
     "      default: ok = (v >= s.lo && v <= s.hi) || (s.word && v == s.word_value); break;",
     "      default: ok = true; break;",
     ["option-table"], "validate() lets any number through"),
    ("timeline-overlap-kept", "gst/gstspeechface.cpp",
     "  if (drop) *drop = p.kind == AudioTimeline::Kind::Overlap ? p.samples : 0;",
     "  if (drop) *drop = 0;",
     ["element"], "speechface keeps the samples an overlapping discontinuity covers again"),
    ("timeline-no-tolerance", "gst/synth_core.h",
     "    if (t > e + tolerance) {",
     "    if (t > e) {",
     ["audio-timeline", "element"], "timestamp rounding taken for a hole in the audio"),
    ("mouth-pose-ignored", "lib/speechface/resync/compositor.cpp",
     "  if (opt.mouth_pose == MouthPose::Local) {",
     "  if (false) {",
     ["resync"], "the re-synced mouth left at the whole face's pose when the head nods"),
    ("frames-variance-matched", "lib/speechface/resync/compositor.cpp",
     "    const bool variance = !frames_;",
     "    const bool variance = true;",
     ["synth_parts"], "a filmed frame's contrast scaled to the variance of the skin under its border"),
    ("frame-shading-sign", "lib/speechface/synth/node_texture.cpp",
     "      gp[3 * i + size_t(k)] += w[0] * img[3 * size_t(r[0]) + size_t(k)]",
     "      gp[3 * i + size_t(k)] -= w[0] * img[3 * size_t(r[0]) + size_t(k)]",
     ["synth_parts"], "frame-shading pushes the frame's shading away from the PCA's"),
    ("frame-shading-unnormalised", "lib/speechface/synth/node_texture.cpp",
     "      read_w_[4 * size_t(i) + size_t(j)] = den > 1e-6 ? float(w4[j] / den) : 0.0f;",
     "      read_w_[4 * size_t(i) + size_t(j)] = den > 1e-6 ? float(w4[j] / std::max(den, cell * cell)) : 0.0f;",
     ["synth_parts"], "frame-shading's blur not normalised by the mesh (the border takes part of the PCA's shading)"),
    ("sizes-late", "lib/speechface/train/footage.cpp",
     "  for (size_t i = 0; i < videos.size() && videos.size() > 1; ++i) {",
     "  for (size_t i = 0; i < videos.size() && videos.size() > 1 && false; ++i) {",
     ["tools"], "footage of two sizes found only after landmarking"),
    ("half-ties-away", "lib/speechface/model/model_io.cpp",
     "  return uint16_t(sign | (r + (rem > 0x1000u || (rem == 0x1000u && (r & 1u)))));",
     "  return uint16_t(sign | (r + (rem >= 0x1000u)));",
     ["model_io"], "the texture bases rounded half away from zero, not to even"),
    ("version-1-read-as-half", "lib/speechface/model/model_io.cpp",
     "      nd.texture = s.pca(\"texture PCA\", version >= 2);",
     "      nd.texture = s.pca(\"texture PCA\", true);",
     ["model_io"], "a model written before 2026-12-25 read as if its texture basis were half precision"),
]


def run(cmd, log, timeout):
    with open(log, "a") as f:
        f.write("\n$ " + " ".join(cmd) + "\n")
        f.flush()
        try:
            return subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, timeout=timeout).returncode
        except subprocess.TimeoutExpired:
            return 124


def unapplied(mutants):
    """The mutants that cannot be applied, each with why: a mutant whose text
    the code no longer has tests nothing, and a run would not say so."""
    bad = []
    for name, rel, old, new, _tests, _what in mutants:
        path = os.path.join(ROOT, rel)
        if not os.path.isfile(path):
            bad.append((name, rel + " does not exist"))
            continue
        n = open(path).read().count(old)
        if n != 1:
            bad.append((name, "its text occurs %d times in %s, not once" % (n, rel)))
        elif old == new:
            bad.append((name, "its replacement is its text"))
    return bad


def main():
    args = sys.argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return 2 if not args else 0
    if args[0] == "--list":
        for m in MUTANTS:
            print("%-22s %-38s %s" % (m[0], m[1], m[5]))
        return 0
    names = [m[0] for m in MUTANTS]
    if len(set(names)) != len(names):
        print("two mutants share a name", file=sys.stderr)
        return 1
    if args[0] == "--check":
        bad = unapplied(MUTANTS)
        for name, why in bad:
            print("mutant %s cannot be applied: %s (update it to the code)" % (name, why))
        print("%d mutants, %d cannot be applied" % (len(MUTANTS), len(bad)))
        return 1 if bad else 0
    build = os.path.abspath(args[0])
    wanted = set(args[1:])
    unknown = wanted - {m[0] for m in MUTANTS}
    if unknown:
        print("unknown mutant(s): " + ", ".join(sorted(unknown)) + " (--list lists them)", file=sys.stderr)
        return 2
    log = os.path.join(build, "meson-logs", "mutate.log")
    open(log, "w").close()
    rows, current = [], [None]

    def restore(*_):
        if current[0]:
            path, backup = current[0]
            shutil.copyfile(backup, path)
            os.unlink(backup)
            current[0] = None

    def on_signal(sig, _frame):
        restore()
        sys.exit(128 + sig)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    for name, rel, old, new, tests, what in MUTANTS:
        if wanted and name not in wanted:
            continue
        path = os.path.join(ROOT, rel)
        text = open(path).read()
        if text.count(old) != 1:
            rows.append((name, what, "-", "NOT APPLIED (the text is not there once: update the mutant)", 0))
            continue
        backup = path + ".mutate-backup"
        shutil.copyfile(path, backup)
        current[0] = (path, backup)
        t0 = time.time()
        try:
            # Keep the file's time moving forward so that ninja rebuilds it.
            with open(path, "w") as f:
                f.write(text.replace(old, new))
            if run(["meson", "compile", "-C", build, "-j", "2"], log, 1800) != 0:
                outcome = "killed (does not build)"
            else:
                failed, why = [], ""
                for t in tests:
                    if run(["meson", "test", "-C", build, "--no-rebuild", t], log, 1800) == 0:
                        continue
                    failed.append(t)
                    # The checks that failed, from the test's own output: the kill's reason.
                    testlog = os.path.join(build, "meson-logs", "testlog.txt")
                    lines = [l.strip() for l in open(testlog, errors="replace") if l.startswith(("FAIL", "  ../tests/"))]
                    with open(log, "a") as f:
                        f.write("".join(l + "\n" for l in lines))
                    if lines and not why:
                        why = lines[0][:110].replace("|", "/")
                outcome = ("killed by " + ", ".join(failed) + (": " + why if why else "")) if failed \
                    else "SURVIVED " + ", ".join(tests)
        finally:
            restore()
        rows.append((name, what, ", ".join(tests), outcome, time.time() - t0))
        print("%-22s %s (%.0f s)" % (name, outcome, rows[-1][4]), flush=True)
    run(["meson", "compile", "-C", build, "-j", "2"], log, 1800)  # the build as the sources are
    print()
    print("| mutant | what it breaks | tests run | outcome |")
    print("| --- | --- | --- | --- |")
    for name, what, tests, outcome, _ in rows:
        print("| `%s` | %s | %s | %s |" % (name, what, tests, outcome))
    survived = sum(1 for r in rows if r[3].startswith("SURVIVED"))
    unapplied_n = sum(1 for r in rows if r[3].startswith("NOT APPLIED"))
    print("\n%d mutants: %d killed, %d survived, %d not applied (log: %s)" %
          (len(rows), len(rows) - survived - unapplied_n, survived, unapplied_n, log))
    return 1 if survived or unapplied_n else 0


if __name__ == "__main__":
    sys.exit(main())

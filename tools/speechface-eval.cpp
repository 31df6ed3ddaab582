// speechface-eval: how well a model's mouth follows real human speech.
//
// For each clip (a video of a real person talking, with their own audio) it
// finds the true mouth with the library's face tracker, synthesises the
// model's face from the clip's audio alone, finds the synthesised mouth again
// with the same tracker on the rendered frames (what a viewer sees), and
// compares the two openness series. docs/quality.md ("Real speech") defines
// every figure and how noisy it is.
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "cli.h"
#include "eval_report.h"
#include "media.h"
#include "progress.h"
#include "speechface/detect/face_tracker.h"
#include "speechface/error.h"
#include "speechface/eval/clip_eval.h"
#include "speechface/eval/lipsync.h"
#include "speechface/video/fps.h"
#include "synth_args.h"

using namespace speechface;
namespace ls = speechface::lipsync;
namespace ev = speechface::eval;
using eval_report::ClipResult;

static std::string usage() {
  return std::string(
             "usage: speechface-eval [--model M.sfm] (--clip VIDEO[@SPEAKER] ... | --clips LIST) [options]\n"
             "\n"
             "Measures how well the model's mouth follows real speech. For each clip\n"
             "(a video of someone talking, with their own audio) the true mouth is found\n"
             "with the face tracker; the model's face is synthesised from the clip's audio\n"
             "and its mouth is found again on the rendered frames.\n"
             "\n"
             "  --model M.sfm      the model (default: the installed default model)\n"
             "  --clip V[@S]       a clip, optionally naming its speaker S (repeatable)\n"
             "  --clips LIST       a file of clips, one 'VIDEO [SPEAKER]' a line (# comments)\n"
             "  --json OUT.json    every figure, per clip and averaged ('-' = stdout)\n"
             "  --report DIR       DIR/index.html: per-clip plots of true and synthesised openness\n"
             "  --cache DIR        keep the true mouths found in DIR, keyed by file, size and time\n"
             "  --size WxH         render the synthesised face at this size (default: the model's frame size)\n"
             "  --no-pixels        measure the model's own landmarks only (faster; not what a viewer sees)\n"
             "  --reads N          read the rendered mouth N times, each read but the first on the frame\n"
             "                     with a seeded dither of +-2 grey levels, and average the openness:\n"
             "                     the tracker's own noise averaged out (default 4, 1-16; see docs/quality.md)\n"
             "  --fits N           shape fits a frame the tracker averages, for the true and the rendered\n"
             "                     mouth alike (default 5, 1-5; 1 is the tracker's own default, the faster)\n"
             "  --closed X         openness below X counts as a closed mouth (default 0.03)\n"
             "  --against B.sfm    also evaluate model B (same synthesis options) and print B minus the\n"
             "                     model per figure, paired by clip, with its bootstrap s.e. over speakers\n") +
         synth_usage() + "  --quiet            no progress bar\n" +
         "\n"
         "The table: one line a clip, then the means over clips and over speakers.\n"
         "  frames, pause      the clip's frames, and those in a pause of its speech (no voice within\n"
         "                     0.15 s, from the audio's levels)\n"
         "  rendered pixels    the mouth read by the tracker on the synthesised frames (what a viewer\n"
         "                     sees); model landmarks: the model's own synthesised mouth points\n"
         "  r0                 Pearson r of that mouth's openness (inner lip gap over the eye-corner\n"
         "                     distance) with the true mouth's, frame by frame, at no time shift\n"
         "  r0_hp              the same after removing each series' 9-frame moving average: how well the\n"
         "                     syllable-rate opening and closing follows, whatever the slow drift\n"
         "  lag                the shift within +-3 frames that gives the best r (+: the synthesised\n"
         "                     mouth moves that many frames before the true one)\n"
         "  closed             the share of pause frames whose synthesised mouth is closed (--closed)\n"
         "  sd                 the synthesised openness' s.d. over the true one's: 1 moves as much, below\n"
         "                     1 too little\n"
         "  energy r0 r0_hp    the same r for the speech's 300-3000 Hz loudness: the naive peer to beat\n"
         "  true closed        the share of pause frames whose true mouth is closed (the ceiling for\n"
         "                     closed)\n";
}

// The true mouth of a clip: openness per frame on the clip's nominal frame
// grid, NaN where no face was accepted.
static std::vector<double> true_mouth_of_file(const std::string &path, const std::string &cache_dir,
                                              const TrackerOptions &to, double *fps, Progress &bar) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw Error(path + ": no such file");
  std::string cache;
  if (!cache_dir.empty()) {
    ::mkdir(cache_dir.c_str(), 0755);
    // The key names the tracker's version and its fits: a truth found another way is not reused.
    cache = cache_dir + "/" + ev::base_name(path) + "." + std::to_string(st.st_size) + "." +
            std::to_string(long(st.st_mtime)) + ".t2f" + std::to_string(to.fits) + ".truth";
    std::vector<double> v;
    if (ev::read_truth_cache(cache, fps, &v)) return v;
  }
  const VideoLandmarks vl = landmark_video(path, to, [&](double f) { bar("true mouth", f); });
  *fps = vl.fps > 0 ? vl.fps : 25;
  std::vector<double> v;
  for (size_t i = 0; i < vl.track.shapes.size(); ++i) {
    const long n = std::lround(vl.track.times[i] * *fps);
    if (n < 0) continue;
    if (size_t(n) >= v.size()) v.resize(size_t(n) + 1, NAN);
    if (vl.track.shapes[i].size() > 0) v[size_t(n)] = ls::openness(vl.track.shapes[i].data());
  }
  if (!cache.empty()) ev::write_truth_cache(cache, *fps, v);
  return v;
}

static std::vector<double> true_mouth(const std::string &path, const std::string &cache_dir,
                                      const TrackerOptions &to, double *fps, Progress &bar) {
  static std::map<std::string, std::pair<double, std::vector<double>>> seen;  // this run's, for --against
  if (seen.count(path)) { *fps = seen[path].first; return seen[path].second; }
  std::vector<double> v = true_mouth_of_file(path, cache_dir, to, fps, bar);
  seen[path] = {*fps, v};
  return v;
}

static ClipResult evaluate(const ev::Clip &clip, const std::shared_ptr<const Model> &model, const SynthOptions &so,
                           bool pixels, double closed_below, const std::string &cache, const TrackerOptions &to,
                           Progress &bar, const std::vector<std::unique_ptr<FaceTracker>> &trackers) {
  ClipResult r;
  r.clip = clip;
  ev::Series &s = r.s;
  // The speech first: a clip without it fails before its mouth is tracked.
  const std::vector<float> audio =
      media::decode_audio(clip.path, media::kAnalysisRate, &r.timing, "a clip must carry its speaker's own speech");
  s.truth = true_mouth(clip.path, cache, to, &s.fps, bar);
  // The clip's frame grid, as the footage's in training (video/fps.h).
  int fps_n = 25, fps_d = 1;
  fps_fraction(s.fps, fps_n, fps_d);
  Synthesizer syn(model, so, media::kAnalysisRate, fps_n, fps_d);
  const int W = syn.width(), H = syn.height();
  std::vector<uint8_t> rgb(size_t(W) * H * 3);
  const ImageView view{rgb.data(), W, H, size_t(W) * 3, 3, false};
  std::vector<uint8_t> dithered(pixels && trackers.size() > 1 ? rgb.size() : 0);
  FrameInfo info;
  // One track per read: read 0 sees the frame as rendered, read k > 0 the
  // frame with a dither of -2..2 grey levels seeded by (k, frame), so that
  // runs repeat. Each read keeps its own tracker state, as one pass over the
  // video would.
  std::vector<LandmarkTrack> px(trackers.size());
  for (auto &t : px) t.n_points = 68;
  for (auto &t : trackers) t->reset();
  double shared_sum = 0;
  long shared_frames = 0;
  auto drain = [&]() {
    while (syn.frames_ready() > 0) {
      if (pixels) {
        syn.render(view, &info);
        for (size_t k = 0; k < trackers.size(); ++k) {
          const uint8_t *img = rgb.data();
          if (k > 0) {
            uint64_t st = 0x9E3779B97F4A7C15ull * (k + 1) ^ (uint64_t(info.index) + 1) * 0xBF58476D1CE4E5B9ull;
            for (size_t i = 0; i < rgb.size(); ++i) {
              st ^= st << 13, st ^= st >> 7, st ^= st << 17;  // xorshift64
              dithered[i] = uint8_t(std::clamp(int(rgb[i]) + int(st % 5) - 2, 0, 255));
            }
            img = dithered.data();
          }
          const FitResult fit = trackers[k]->track(img, W, H, size_t(W) * 3);
          px[k].times.push_back(double(info.index) * fps_d / fps_n);
          px[k].shapes.push_back(fit.status == FitStatus::Ok ? fit.shape : Eigen::VectorXd());
        }
      } else {
        syn.skip(&info);
      }
      s.lm.push_back(info.openness);
      shared_sum += info.shared;
      ++shared_frames;
    }
  };
  const size_t chunk = 1600;
  for (size_t i = 0; i < audio.size(); i += chunk) {
    syn.push(audio.data() + i, std::min(chunk, audio.size() - i));
    drain();
    bar("synthesising", double(i) / audio.size());
  }
  syn.finish();
  drain();
  if (pixels) {
    // The same smoothing the true mouth had (landmark_video's defaults), per
    // read; then the mean openness over the reads that found the face.
    for (auto &t : px) smooth_track(t, to.mouth_window, to.rigid_window);
    if (px.size() > 1)
      for (auto &t : px) {
        s.px_reads.emplace_back();
        for (auto &sh : t.shapes) s.px_reads.back().push_back(sh.size() ? ls::openness(sh.data()) : NAN);
      }
    for (size_t n = 0; n < px[0].shapes.size(); ++n) {
      double sum = 0;
      int found = 0;
      for (auto &t : px)
        if (t.shapes[n].size()) { sum += ls::openness(t.shapes[n].data()); ++found; }
      s.px.push_back(found ? sum / found : NAN);
    }
  }
  const size_t n = std::min(s.truth.size(), s.lm.size());
  s.truth.resize(n);
  s.lm.resize(n);
  if (pixels) s.px.resize(n);
  for (auto &v : s.px_reads) v.resize(n, NAN);
  const double fps = double(fps_n) / fps_d;
  s.energy = ls::energy_envelope(audio, media::kAnalysisRate, fps, n);
  s.pause = ls::pause_frames(audio, media::kAnalysisRate, fps, n);
  r.frames = int(n);
  if (!model->shared.empty() && shared_frames > 0) r.shared = shared_sum / double(shared_frames);
  for (size_t k = 0; k < n; ++k) {
    r.pauses += s.pause[k];
    r.truth_found += !std::isnan(s.truth[k]);
    if (pixels) r.px_found += !std::isnan(s.px[k]);
  }
  if (pixels) {
    r.px = ev::figures(s.px, s.truth, s.pause, closed_below);
    r.px_vs_lm = ls::best_lag(s.px, s.lm);
  }
  r.lm = ev::figures(s.lm, s.truth, s.pause, closed_below);
  r.energy = ev::figures(s.energy, s.truth, s.pause, closed_below);
  r.energy.closed = NAN;  // not a mouth
  r.energy.sd_ratio = NAN;
  r.truth_self = ev::figures(s.truth, s.truth, s.pause, closed_below);
  return r;
}

int main(int argc, char **argv) {
  static const std::string u = usage();
  std::set<std::string> opts = {"--model", "--clip", "--clips", "--json", "--report", "--cache", "--closed",
                                "--against", "--size", "--reads", "--fits"};
  opts.insert(kSynthOptions.begin(), kSynthOptions.end());
  std::set<std::string> flags = {"--quiet", "--no-pixels"};
  flags.insert(kSynthFlags.begin(), kSynthFlags.end());
  cli::Args args(argc, argv, opts, flags, u.c_str());
  SynthOptions so = synth_options(args);
  size_option(args, so);
  const bool pixels = !args.flag("--no-pixels");
  const double closed_below = args.get_double("--closed", 0.03, 0.0, 1.0);
  const int reads = args.get_int("--reads", 4, 1, 16);
  TrackerOptions topt;
  topt.fits = args.get_int("--fits", kSteadyFits, 1, 5);
  try {
    std::vector<ev::Clip> clips;
    for (const std::string &c : args.get_all("--clip")) clips.push_back(ev::parse_clip(c));
    if (args.has("--clips")) {
      const auto more = ev::read_clip_list(args.get("--clips"));
      clips.insert(clips.end(), more.begin(), more.end());
    }
    if (clips.empty()) args.fail("no clips: give --clip VIDEO or --clips LIST");
    eval_report::Run run;
    run.model_path = args.get("--model", default_model_path());
    run.options = so.to_string();
    run.pixels = pixels;
    run.reads = reads;
    run.fits = topt.fits;
    run.closed_below = closed_below;
    auto model = load_model(run.model_path);
    if (model->scheme().name != "ibug68")
      throw Error(run.model_path + ": speechface-eval measures ibug68 models (this one is " + model->scheme().name +
                  ")");
    media::init();
    std::vector<std::unique_ptr<FaceTracker>> trackers;
    if (pixels) {
      const auto shared = FaceTracker::preload(topt);  // one shape predictor for all reads
      for (int k = 0; k < reads; ++k) trackers.push_back(std::make_unique<FaceTracker>(topt));
    }
    Progress bar(args.flag("--quiet"));
    for (const ev::Clip &c : clips) {
      run.clips.push_back(evaluate(c, model, so, pixels, closed_below, args.get("--cache"), topt, bar, trackers));
      bar("synthesising", 1.0);
    }
    // Chance: one clip's synthesised mouth against every other clip's true mouth.
    std::vector<const std::vector<double> *> syn, truth;
    for (const ClipResult &r : run.clips) {
      syn.push_back(pixels ? &r.s.px : &r.s.lm);
      truth.push_back(&r.s.truth);
    }
    run.chance = ev::chance(syn, truth);

    eval_report::print_clips(run);
    if (std::none_of(run.clips.begin(), run.clips.end(), [](const ClipResult &r) { return r.lm.correlated(); })) {
      std::fprintf(stderr, "error: no clip can be measured: the face tracker did not find the true face in enough "
                           "frames of any of them (at least 10, with the mouth moving)\n");
      return 1;
    }
    const std::vector<eval_report::MeanRow> means = eval_report::speaker_means(run);
    eval_report::print_means(run, means);
    if (args.has("--against")) {
      const std::string other_path = args.get("--against");
      auto other = load_model(other_path);
      if (other->scheme().name != "ibug68") throw Error(other_path + ": not an ibug68 model");
      std::vector<ClipResult> b;
      for (const ev::Clip &c : clips) {
        b.push_back(evaluate(c, other, so, pixels, closed_below, args.get("--cache"), topt, bar, trackers));
        bar("synthesising", 1.0);
      }
      eval_report::print_against(run, b, other_path);
    }
    if (args.has("--json")) eval_report::write_json(run, means, args.get("--json"));
    if (args.has("--report")) eval_report::write_html(run, args.get("--report"));
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

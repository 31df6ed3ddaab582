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
#include "media.h"
#include "progress.h"
#include "speechface/detect/face_tracker.h"
#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "synth_args.h"

using namespace speechface;
namespace ls = speechface::lipsync;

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

struct Clip {
  std::string path, speaker;
};

struct Series {
  double fps = 25;
  std::vector<double> truth, px, lm, energy;  // per frame; NaN where no face was found
  std::vector<std::vector<double>> px_reads;   // --reads > 1: each read's openness (px is their mean)
  std::vector<bool> pause;
};

struct Figures {
  double r0 = NAN, r0_hp = NAN, lag_r = NAN, closed = NAN, sd_ratio = NAN;
  int lag = 0;
  // Whether the r figures (and the lag) are defined: see correlatable.
  bool correlated() const { return !std::isnan(r0); }
};

struct ClipResult {
  Clip clip;
  Series s;
  Figures px, lm, energy, truth_self;
  ls::Lag px_vs_lm;  // the rendered mouth against the model's own: the gap between what is meant and shown
  int frames = 0, pauses = 0, truth_found = 0, px_found = 0;
  media::AudioTiming timing;  // where the container starts the speech against the first frame, its gaps (media::decode_audio)
};

static std::string base_name(const std::string &p) {
  const size_t k = p.find_last_of('/');
  return k == std::string::npos ? p : p.substr(k + 1);
}

static std::vector<Clip> read_clip_list(const std::string &file) {
  std::ifstream in(file);
  if (!in) throw Error(file + ": cannot open clip list");
  std::vector<Clip> out;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    const size_t h = line.find('#');
    if (h != std::string::npos) line.resize(h);
    std::istringstream ss(line);
    Clip c;
    if (!(ss >> c.path)) continue;
    if (!(ss >> c.speaker)) c.speaker = base_name(c.path);
    std::string extra;
    if (ss >> extra) throw Error(file + ":" + std::to_string(no) + ": expected 'VIDEO [SPEAKER]', got more");
    out.push_back(c);
  }
  if (out.empty()) throw Error(file + ": no clips listed");
  return out;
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
    cache = cache_dir + "/" + base_name(path) + "." + std::to_string(st.st_size) + "." +
            std::to_string(long(st.st_mtime)) + ".t2f" + std::to_string(to.fits) + ".truth";
    std::ifstream in(cache);
    std::vector<double> v;
    if (in >> *fps) {
      std::string tok;
      while (in >> tok) v.push_back(tok == "nan" ? NAN : std::strtod(tok.c_str(), nullptr));
      if (!v.empty()) return v;
    }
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
  if (!cache.empty()) {
    std::ofstream out(cache);
    out.precision(9);
    out << *fps << "\n";
    for (double x : v) out << (std::isnan(x) ? std::string("nan") : std::to_string(x)) << "\n";
  }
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

// Whether a correlation of a and b means anything: at least 10 frames where
// both are known (the tracker found the face), over which both vary. A clip
// whose face was never found has none; its r is undefined, not 0, and it is
// left out of the means.
static bool correlatable(const std::vector<double> &a, const std::vector<double> &b) {
  long n = 0;
  double alo = INFINITY, ahi = -INFINITY, blo = INFINITY, bhi = -INFINITY;
  for (size_t k = 0; k < a.size() && k < b.size(); ++k) {
    if (std::isnan(a[k]) || std::isnan(b[k])) continue;
    ++n;
    alo = std::min(alo, a[k]); ahi = std::max(ahi, a[k]);
    blo = std::min(blo, b[k]); bhi = std::max(bhi, b[k]);
  }
  return n >= 10 && ahi - alo > 1e-9 && bhi - blo > 1e-9;
}

static Figures figures(const std::vector<double> &syn, const std::vector<double> &truth,
                       const std::vector<bool> &pause, double closed_below) {
  Figures f;
  if (correlatable(syn, truth)) {
    f.r0 = ls::pearson(syn, truth);
    f.r0_hp = ls::pearson(ls::highpass(syn), ls::highpass(truth));
    const ls::Lag l = ls::best_lag(syn, truth);
    f.lag = l.lag;
    f.lag_r = l.r;
  }
  int p = 0, c = 0;
  for (size_t n = 0; n < syn.size() && n < pause.size(); ++n)
    if (pause[n] && !std::isnan(syn[n])) { ++p; c += syn[n] < closed_below; }
  f.closed = p ? double(c) / p : NAN;
  const double st = ls::stddev(truth);
  f.sd_ratio = st > 0 ? ls::stddev(syn) / st : NAN;
  return f;
}

static ClipResult evaluate(const Clip &clip, const std::shared_ptr<const Model> &model, const SynthOptions &so,
                           bool pixels, double closed_below, const std::string &cache, const TrackerOptions &to,
                           Progress &bar, const std::vector<std::unique_ptr<FaceTracker>> &trackers) {
  ClipResult r;
  r.clip = clip;
  Series &s = r.s;
  // The speech first: a clip without it fails before its mouth is tracked.
  const std::vector<float> audio =
      media::decode_audio(clip.path, media::kAnalysisRate, &r.timing, "a clip must carry its speaker's own speech");
  s.truth = true_mouth(clip.path, cache, to, &s.fps, bar);
  // The clip's frame grid: 25, 30, or a rational NTSC rate.
  int fps_n = int(std::lround(s.fps)), fps_d = 1;
  if (std::abs(s.fps - fps_n) > 0.01) { fps_n = int(std::lround(s.fps * 1001)); fps_d = 1001; }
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
  for (size_t k = 0; k < n; ++k) {
    r.pauses += s.pause[k];
    r.truth_found += !std::isnan(s.truth[k]);
    if (pixels) r.px_found += !std::isnan(s.px[k]);
  }
  if (pixels) {
    r.px = figures(s.px, s.truth, s.pause, closed_below);
    r.px_vs_lm = ls::best_lag(s.px, s.lm);
  }
  r.lm = figures(s.lm, s.truth, s.pause, closed_below);
  r.energy = figures(s.energy, s.truth, s.pause, closed_below);
  r.energy.closed = NAN;  // not a mouth
  r.energy.sd_ratio = NAN;
  r.truth_self = figures(s.truth, s.truth, s.pause, closed_below);
  return r;
}

// Mean of a figure over speakers (each speaker's clips averaged first), with
// the bootstrap standard error over speakers.
struct Mean { double mean = NAN, se = NAN; int n = 0; };
template <class Get>
static Mean speaker_mean(const std::vector<ClipResult> &rs, Get get) {
  std::map<std::string, std::pair<double, int>> by;
  for (auto &r : rs) {
    const double v = get(r);
    if (std::isnan(v)) continue;
    by[r.clip.speaker].first += v;
    by[r.clip.speaker].second += 1;
  }
  std::vector<double> v;
  for (auto &[k, p] : by) v.push_back(p.first / p.second);
  Mean m;
  m.n = int(v.size());
  if (v.empty()) return m;
  double s = 0;
  for (double x : v) s += x;
  m.mean = s / double(v.size());
  m.se = ls::bootstrap_se(v);
  return m;
}

static std::string num(double v, int prec = 3) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

static std::string json_num(double v) { return std::isnan(v) ? "null" : num(v, 4); }

static std::string json_fig(const Figures &f) {
  return "{\"r0\": " + json_num(f.r0) + ", \"r0_hp\": " + json_num(f.r0_hp) + ", \"best_lag\": " +
         (f.correlated() ? std::to_string(f.lag) : std::string("null")) + ", \"best_lag_r\": " + json_num(f.lag_r) + ", \"closed_in_silence\": " +
         json_num(f.closed) + ", \"sd_ratio\": " + json_num(f.sd_ratio) + "}";
}

static std::string json_series(const std::vector<double> &v) {
  std::string o = "[";
  for (size_t i = 0; i < v.size(); ++i) o += (i ? "," : "") + json_num(v[i]);
  return o + "]";
}

// Each read's openness series, when there was more than one.
static std::string reads_json(const std::vector<std::vector<double>> &reads) {
  if (reads.empty()) return "";
  std::string o = ", \"pixel_reads\": [";
  for (size_t k = 0; k < reads.size(); ++k) o += (k ? ", " : "") + json_series(reads[k]);
  return o + "]";
}

static std::string svg_plot(const ClipResult &r, bool pixels) {
  const Series &s = r.s;
  const int W = 900, H = 220, pad = 30;
  double hi = 0.05;
  for (auto *v : {&s.truth, &s.px, &s.lm})
    for (double x : *v) if (!std::isnan(x)) hi = std::max(hi, x);
  const size_t n = s.truth.size();
  auto path = [&](const std::vector<double> &v, double scale) {
    std::string d;
    bool pen = false;
    for (size_t i = 0; i < v.size(); ++i) {
      if (std::isnan(v[i])) { pen = false; continue; }
      const double x = pad + double(i) / std::max<size_t>(1, n - 1) * (W - 2 * pad);
      const double y = H - pad - v[i] * scale / hi * (H - 2 * pad);
      d += (pen ? "L" : "M") + num(x, 1) + "," + num(y, 1) + " ";
      pen = true;
    }
    return d;
  };
  std::string o = "<svg width='" + std::to_string(W) + "' height='" + std::to_string(H) +
                  "' style='background:#fff;border:1px solid #ccc'>";
  for (size_t i = 0; i < n; ++i)
    if (s.pause[i]) {
      const double x = pad + double(i) / std::max<size_t>(1, n - 1) * (W - 2 * pad);
      o += "<rect x='" + num(x, 1) + "' y='" + std::to_string(pad) + "' width='" +
           num(double(W - 2 * pad) / std::max<size_t>(1, n - 1), 1) + "' height='" + std::to_string(H - 2 * pad) +
           "' fill='#eee'/>";
    }
  double emax = 1e-9;
  for (double x : s.energy) emax = std::max(emax, x);
  o += "<path d='" + path(s.energy, hi / emax) + "' stroke='#bbb' fill='none'/>";
  o += "<path d='" + path(s.truth, 1) + "' stroke='#000' stroke-width='2' fill='none'/>";
  if (pixels) o += "<path d='" + path(s.px, 1) + "' stroke='#d33' stroke-width='1.5' fill='none'/>";
  o += "<path d='" + path(s.lm, 1) + "' stroke='#36c' stroke-dasharray='4,2' fill='none'/>";
  o += "<text x='" + std::to_string(pad) + "' y='18' font-size='12'>openness 0.." + num(hi, 2) + ", " +
       std::to_string(n) + " frames; grey bands: pauses</text></svg>";
  return o;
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
    std::vector<Clip> clips;
    for (const std::string &c : args.get_all("--clip")) {
      const size_t at = c.rfind('@');
      clips.push_back(at == std::string::npos ? Clip{c, base_name(c)} : Clip{c.substr(0, at), c.substr(at + 1)});
    }
    if (args.has("--clips")) {
      const auto more = read_clip_list(args.get("--clips"));
      clips.insert(clips.end(), more.begin(), more.end());
    }
    if (clips.empty()) args.fail("no clips: give --clip VIDEO or --clips LIST");
    const std::string model_path = args.get("--model", default_model_path());
    auto model = load_model(model_path);
    if (model->scheme().name != "ibug68")
      throw Error(model_path + ": speechface-eval measures ibug68 models (this one is " + model->scheme().name + ")");
    media::init();
    std::vector<std::unique_ptr<FaceTracker>> trackers;
    if (pixels) {
      const auto shared = FaceTracker::preload(topt);  // one shape predictor for all reads
      for (int k = 0; k < reads; ++k) trackers.push_back(std::make_unique<FaceTracker>(topt));
    }
    Progress bar(args.flag("--quiet"));
    std::vector<ClipResult> rs;
    for (const Clip &c : clips) {
      rs.push_back(evaluate(c, model, so, pixels, closed_below, args.get("--cache"), topt, bar, trackers));
      bar("synthesising", 1.0);
    }
    // Chance: one clip's synthesised mouth against every other clip's true mouth.
    std::vector<double> chance_r0, chance_hp;
    for (size_t i = 0; i < rs.size(); ++i) {
      double a = 0, b = 0;
      int k = 0;
      for (size_t j = 0; j < rs.size(); ++j) {
        if (i == j) continue;
        const auto &syn = pixels ? rs[j].s.px : rs[j].s.lm;
        if (!correlatable(syn, rs[i].s.truth)) continue;
        a += ls::pearson(syn, rs[i].s.truth);
        b += ls::pearson(ls::highpass(syn), ls::highpass(rs[i].s.truth));
        ++k;
      }
      chance_r0.push_back(k ? a / k : NAN);
      chance_hp.push_back(k ? b / k : NAN);
    }

    std::printf("model %s, %zu clips\n", model_path.c_str(), rs.size());
    std::printf("%-34s %-12s %5s %4s | %-27s | %-27s | %-13s | %s\n", "clip", "speaker", "frames", "pause",
                pixels ? "rendered pixels: r0 r0_hp lag closed sd" : "(no pixels)",
                "model landmarks: r0 r0_hp lag closed sd", "energy r0 r0_hp", "true closed");
    for (size_t i = 0; i < rs.size(); ++i) {
      const ClipResult &r = rs[i];
      auto f5 = [&](const Figures &f) {
        char b[128];
        char lag[8] = " -";
        if (f.correlated()) std::snprintf(lag, sizeof lag, "%+d", f.lag);
        std::snprintf(b, sizeof b, "%6s %6s %2s %5s %5s", num(f.r0, 2).c_str(), num(f.r0_hp, 2).c_str(), lag,
                      num(f.closed, 2).c_str(), num(f.sd_ratio, 2).c_str());
        return std::string(b);
      };
      std::printf("%-34s %-12s %5d %4d | %-27s | %-27s | %6s %6s | %5s\n", base_name(r.clip.path).substr(0, 34).c_str(),
                  r.clip.speaker.substr(0, 12).c_str(), r.frames, r.pauses, pixels ? f5(r.px).c_str() : "",
                  f5(r.lm).c_str(), num(r.energy.r0, 2).c_str(), num(r.energy.r0_hp, 2).c_str(),
                  num(r.truth_self.closed, 2).c_str());
      if (pixels) std::printf("  rendered against intended mouth: r %.2f at lag %+d\n", r.px_vs_lm.r, r.px_vs_lm.lag);
      for (const std::string &note : media::audio_timing_notes(r.timing)) std::printf("  note: %s\n", note.c_str());
      if (r.truth_found < r.frames * 9 / 10)
        std::printf("  warning: the true face was found in only %d of %d frames%s\n", r.truth_found, r.frames,
                    !r.lm.correlated() ? ": too few to correlate, the clip is left out of the r means" : "");
      if (pixels && r.px_found < r.frames * 9 / 10)
        std::printf("  warning: the tracker found the synthesised face in only %d of %d frames\n", r.px_found,
                    r.frames);
    }
    if (std::none_of(rs.begin(), rs.end(), [](const ClipResult &r) { return r.lm.correlated(); })) {
      std::fprintf(stderr, "error: no clip can be measured: the face tracker did not find the true face in enough "
                           "frames of any of them (at least 10, with the mouth moving)\n");
      return 1;
    }
    struct Row { const char *name; std::function<double(const ClipResult &)> get; };
    const std::vector<Row> rows = {
        {"pixels r0", [](const ClipResult &r) { return r.px.r0; }},
        {"pixels r0_hp", [](const ClipResult &r) { return r.px.r0_hp; }},
        {"pixels closed-in-silence", [](const ClipResult &r) { return r.px.closed; }},
        {"pixels sd ratio", [](const ClipResult &r) { return r.px.sd_ratio; }},
        {"landmarks r0", [](const ClipResult &r) { return r.lm.r0; }},
        {"landmarks r0_hp", [](const ClipResult &r) { return r.lm.r0_hp; }},
        {"landmarks closed-in-silence", [](const ClipResult &r) { return r.lm.closed; }},
        {"landmarks sd ratio", [](const ClipResult &r) { return r.lm.sd_ratio; }},
        {"energy peer r0", [](const ClipResult &r) { return r.energy.r0; }},
        {"energy peer r0_hp", [](const ClipResult &r) { return r.energy.r0_hp; }},
        {"true mouth closed-in-silence", [](const ClipResult &r) { return r.truth_self.closed; }},
    };
    std::map<std::string, double> chance_of;
    for (size_t i = 0; i < rs.size(); ++i) { chance_of[rs[i].clip.path + "r0"] = chance_r0[i]; chance_of[rs[i].clip.path + "hp"] = chance_hp[i]; }
    std::vector<Row> all = rows;
    all.push_back({"chance r0 (other clips' mouths)", [&](const ClipResult &r) { return chance_of[r.clip.path + "r0"]; }});
    all.push_back({"chance r0_hp", [&](const ClipResult &r) { return chance_of[r.clip.path + "hp"]; }});
    auto syn_of = [pixels](const ClipResult &r) -> const Figures & { return pixels ? r.px : r.lm; };
    all.push_back({pixels ? "pixels r0 - energy r0" : "landmarks r0 - energy r0",
                   [&](const ClipResult &r) { return syn_of(r).r0 - r.energy.r0; }});
    all.push_back({pixels ? "pixels r0_hp - energy r0_hp" : "landmarks r0_hp - energy r0_hp",
                   [&](const ClipResult &r) { return syn_of(r).r0_hp - r.energy.r0_hp; }});
    std::map<std::string, int> speakers;
    for (auto &r : rs) speakers[r.clip.speaker]++;
    std::printf("\nmeans over %zu speakers (each speaker's clips averaged first), +- bootstrap s.e. over speakers:\n",
                speakers.size());
    std::string json_means;
    for (auto &row : all) {
      if (!pixels && std::string(row.name).rfind("pixels", 0) == 0) continue;
      const Mean m = speaker_mean(rs, row.get);
      std::printf("  %-34s %7s +- %s\n", row.name, num(m.mean).c_str(), num(m.se).c_str());
      json_means += std::string(json_means.empty() ? "" : ",\n") + "    \"" + row.name + "\": {\"mean\": " +
                    json_num(m.mean) + ", \"se\": " + json_num(m.se) + ", \"speakers\": " + std::to_string(m.n) + "}";
    }

    if (args.has("--against")) {
      const std::string other_path = args.get("--against");
      auto other = load_model(other_path);
      if (other->scheme().name != "ibug68") throw Error(other_path + ": not an ibug68 model");
      std::map<std::string, ClipResult> by_path;
      for (const Clip &c : clips) {
        by_path[c.path] = evaluate(c, other, so, pixels, closed_below, args.get("--cache"), topt, bar, trackers);
        bar("synthesising", 1.0);
      }
      std::printf("\n%s minus %s, paired by clip, means over speakers +- bootstrap s.e.\n"
                  "(a difference within about two s.e. of zero is noise):\n",
                  other_path.c_str(), model_path.c_str());
      struct Diff { const char *name; double Figures::*f; bool px; };
      const std::vector<Diff> diffs = {{"pixels r0", &Figures::r0, true}, {"pixels r0_hp", &Figures::r0_hp, true},
                                       {"pixels closed-in-silence", &Figures::closed, true},
                                       {"pixels sd ratio", &Figures::sd_ratio, true},
                                       {"landmarks r0", &Figures::r0, false}, {"landmarks r0_hp", &Figures::r0_hp, false},
                                       {"landmarks closed-in-silence", &Figures::closed, false},
                                       {"landmarks sd ratio", &Figures::sd_ratio, false}};
      for (const Diff &d : diffs) {
        if (d.px && !pixels) continue;
        const Mean m = speaker_mean(rs, [&](const ClipResult &r) {
          const ClipResult &o = by_path.at(r.clip.path);
          return d.px ? o.px.*d.f - r.px.*d.f : o.lm.*d.f - r.lm.*d.f;
        });
        const Mean b = speaker_mean(rs, [&](const ClipResult &r) {
          const ClipResult &o = by_path.at(r.clip.path);
          return d.px ? o.px.*d.f : o.lm.*d.f;
        });
        std::printf("  %-30s B %6s  B - model %+7.3f +- %s\n", d.name, num(b.mean).c_str(), m.mean, num(m.se).c_str());
      }
    }
    if (args.has("--json")) {
      std::string j = "{\n  \"model\": \"" + model_path + "\",\n  \"options\": \"" + so.to_string() +
                      "\",\n  \"reads\": " + std::to_string(pixels ? reads : 0) + ",\n  \"fits\": " + std::to_string(topt.fits) + ",\n  \"closed_below\": " + json_num(closed_below) + ",\n  \"clips\": [\n";
      for (size_t i = 0; i < rs.size(); ++i) {
        const ClipResult &r = rs[i];
        j += "    {\"clip\": \"" + r.clip.path + "\", \"speaker\": \"" + r.clip.speaker + "\", \"frames\": " +
             std::to_string(r.frames) + ", \"pause_frames\": " + std::to_string(r.pauses) +
             ", \"speech_start_s\": " + json_num(r.timing.start_s) + ", \"audio_gaps\": " +
             std::to_string(r.timing.gaps) + ", \"audio_gap_s\": " + json_num(r.timing.gap_s) +
             ", \"audio_gaps_filled\": " + (r.timing.gaps_filled ? "true" : "false") +
             ", \"pixels\": " + (pixels ? json_fig(r.px) : "null") + ", \"landmarks\": " + json_fig(r.lm) +
             ", \"energy\": " + json_fig(r.energy) + ", \"true_closed_in_silence\": " +
             json_num(r.truth_self.closed) + ", \"chance_r0\": " + json_num(chance_r0[i]) +
             ", \"chance_r0_hp\": " + json_num(chance_hp[i]) + ",\n     \"series\": {\"fps\": " +
             json_num(r.s.fps) + ", \"truth\": " + json_series(r.s.truth) +
             (pixels ? ", \"pixels\": " + json_series(r.s.px) : std::string()) + reads_json(r.s.px_reads) +
             ", \"landmarks\": " + json_series(r.s.lm) + ", \"energy\": " + json_series(r.s.energy) +
             ", \"pause\": " + json_series(std::vector<double>(r.s.pause.begin(), r.s.pause.end())) + "}}" +
             (i + 1 < rs.size() ? ",\n" : "\n");
      }
      j += "  ],\n  \"speaker_means\": {\n" + json_means + "\n  }\n}\n";
      const std::string out = args.get("--json");
      if (out == "-") std::fputs(j.c_str(), stdout);
      else {
        std::ofstream f(out);
        if (!(f << j)) throw Error(out + ": cannot write");
      }
    }
    if (args.has("--report")) {
      const std::string dir = args.get("--report");
      ::mkdir(dir.c_str(), 0755);
      std::string h = "<!doctype html><meta charset='utf-8'><title>speechface-eval</title>"
                      "<style>body{font-family:sans-serif;margin:2em}td,th{padding:2px 8px;text-align:right}"
                      "</style><h1>speechface-eval</h1><p>model <code>" + model_path + "</code>, options <code>" +
                      so.to_string() + "</code></p><p><b>black</b>: the true mouth; <b style='color:#d33'>red"
                      "</b>: the synthesised mouth found on the rendered frames; <b style='color:#36c'>blue, "
                      "dashed</b>: the model's own landmarks; grey: the band-passed audio energy (the naive "
                      "peer), scaled; grey bands: pauses from the audio.</p>";
      for (const ClipResult &r : rs) {
        h += "<h3>" + base_name(r.clip.path) + " (" + r.clip.speaker + ")</h3><p>pixels r0 " + num(r.px.r0, 2) +
             ", r0_hp " + num(r.px.r0_hp, 2) + "; landmarks r0 " + num(r.lm.r0, 2) + ", r0_hp " +
             num(r.lm.r0_hp, 2) + "; energy r0 " + num(r.energy.r0, 2) + ", r0_hp " + num(r.energy.r0_hp, 2) +
             "</p>" + svg_plot(r, pixels);
      }
      std::ofstream f(dir + "/index.html");
      if (!(f << h)) throw Error(dir + "/index.html: cannot write");
      std::printf("report: %s/index.html\n", dir.c_str());
    }
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

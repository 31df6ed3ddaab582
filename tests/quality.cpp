// speechface-quality: end-to-end quality of a model on the virtual speaker's
// held-out sentences against exact ground truth.
//
//   speechface-quality --model M.sfm [--voice V ...] [--paper | synthesis options] [--check] [--psnr-frames N]
//                      [--strip OUT.png]   (truth over synthesis, six frames of the first voice)
//
// Metrics per voice (docs/quality.md explains each):
//   r_open    Pearson r of synthesised vs true mouth openness
//             (mean inner-lip gap / eye-corner distance)
//   r_energy  the same for the naive peer: openness from the audio's energy envelope
//   mouth_err mean mouth-landmark error / eye-corner distance, after aligning
//             the synthesised face to the true one on the eyes and nose
//   psnr      PSNR (dB) of the synthesised face region against the true frames
//   closed    fraction of silent frames (>= 120 ms from speech) whose
//             synthesised openness is below 0.03 (mouth closed)
//   lag       the lag (frames) that maximises the openness correlation
//   jitter    mean |second difference| of the synthesised mouth landmarks over
//             the truth's
// With --check, exits 1 when a floor of issue 2 is missed (floors printed).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../tools/cli.h"
#include "../tools/synth_args.h"
#include "metrics.h"
#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/stats/cluster.h"

using namespace speechface;

namespace {

using metrics::pearson;
double openness(const Eigen::VectorXd &s, const LandmarkScheme &sch) { return metrics::openness(s, sch); }

struct Result {
  std::string voice;
  double r_open = 0, r_energy = 0, mouth_err = 0, psnr = 0, closed = 0, jitter = 0;
  int lag = 0, frames = 0, silent = 0;
};

bool g_validation = false;
std::string cli_num(double x) {  // 0.75, not 0.750000
  char b[32];
  std::snprintf(b, sizeof b, "%g", x);
  return b;
}
double g_noise_db = 0, g_gain_db = 0;
uint64_t g_noise_seed = 17;  // --noise-seed: the added noise's seed (its spread is in docs/quality.md)  // evaluation audio: added white noise (dBFS RMS; 0 = none) and gain

Result evaluate(std::shared_ptr<const Model> model, const SynthOptions &so, const std::string &voice, int psnr_frames,
                const std::string &strip = "") {
  const LandmarkScheme &sch = model->scheme();
  corpus::CorpusOptions co;
  co.voice = voice;
  co.sentences = g_validation ? corpus::validation_sentences() : corpus::heldout_sentences();
  co.width = model->frame_width;
  co.height = model->frame_height;
  co.eye_px = 88.0 * std::min(co.width, co.height) / 320.0;
  co.fps_n = model->fps_n;
  co.fps_d = model->fps_d;
  co.seed = 11;  // different pauses, blinks and head motion from training
  corpus::Corpus c = corpus::make_corpus(co);
  if (g_noise_db != 0 || g_gain_db != 0) {
    Rng rng(g_noise_seed);
    const double g = std::pow(10.0, g_gain_db / 20), a = g_noise_db != 0 ? std::pow(10.0, g_noise_db / 20) : 0;
    for (float &x : c.audio) x = float(g * x + a * std::sqrt(3.0) * (2 * rng.uniform() - 1));
  }
  Synthesizer syn(model, so, c.sample_rate);
  const int W = syn.width(), H = syn.height();
  std::vector<uint8_t> rgb(size_t(W) * H * 3), truth;
  ImageView view{rgb.data(), W, H, size_t(W) * 3, 3, false};
  corpus::FaceRenderer renderer(co.width, co.height, co.eye_px, co.seed);
  std::vector<Eigen::VectorXd> syn_shapes;
  double se_sum = 0;
  long se_n = 0;
  FrameInfo info;
  const int stride = psnr_frames > 0 ? std::max(1, c.frames() / psnr_frames) : 0;
  // Optional picture: truth (top) over synthesis (bottom) for six frames.
  const std::vector<long> strip_frames = {95, 112, 160, 233, 300, 345};
  cv::Mat strip_img;
  if (!strip.empty()) strip_img = cv::Mat(2 * H, W * int(strip_frames.size()), CV_8UC3, cv::Scalar(0, 0, 0));
  auto drain = [&]() {
    while (syn.frames_ready() > 0) {
      const long n = syn.next_frame();
      const auto sit = std::find(strip_frames.begin(), strip_frames.end(), n);
      const bool in_strip = !strip.empty() && sit != strip_frames.end() && n < c.frames();
      const bool pix = (stride > 0 && n % stride == 0 && n < c.frames()) || in_strip;
      if (pix) syn.render(view, &info);
      else syn.skip(&info);
      if (in_strip) {
        std::vector<uint8_t> t;
        renderer.render(c.states[size_t(n)], c.shapes[size_t(n)], t);
        const int col = int(sit - strip_frames.begin()) * W;
        cv::Mat(H, W, CV_8UC3, t.data()).copyTo(strip_img(cv::Rect(col, 0, W, H)));
        cv::Mat(H, W, CV_8UC3, rgb.data()).copyTo(strip_img(cv::Rect(col, H, W, H)));
      }
      Eigen::VectorXd s(long(info.landmarks.size()));
      for (size_t k = 0; k < info.landmarks.size(); ++k) s(long(k)) = info.landmarks[k];
      syn_shapes.push_back(s);
      if (pix) {
        renderer.render(c.states[size_t(n)], c.shapes[size_t(n)], truth);
        // Face region: the convex hull of the true landmarks.
        std::vector<cv::Point> pts, hull;
        for (int k = 0; k < sch.n_points; ++k)
          pts.emplace_back(int(std::lround(c.shapes[size_t(n)](2 * k))), int(std::lround(c.shapes[size_t(n)](2 * k + 1))));
        cv::convexHull(pts, hull);
        cv::Mat mask(H, W, CV_8U, cv::Scalar(0));
        cv::fillConvexPoly(mask, hull, cv::Scalar(255));
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            if (!mask.at<uint8_t>(y, x)) continue;
            for (int k = 0; k < 3; ++k) {
              const double d = double(rgb[(size_t(y) * W + x) * 3 + k]) - truth[(size_t(y) * W + x) * 3 + k];
              se_sum += d * d;
              ++se_n;
            }
          }
      }
    }
  };
  for (size_t i = 0; i < c.audio.size(); i += 512) {
    syn.push(c.audio.data() + i, std::min<size_t>(512, c.audio.size() - i));
    drain();
  }
  syn.finish();
  drain();
  if (!strip.empty()) {
    cv::Mat bgr;
    cv::cvtColor(strip_img, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(strip, bgr)) throw Error(strip + ": cannot write");
  }
  Result r;
  r.voice = voice;
  const int n = std::min(int(syn_shapes.size()), c.frames());
  r.frames = n;
  const size_t nn = static_cast<size_t>(n);
  std::vector<double> os(nn), ot(nn), oe(nn);
  for (int i = 0; i < n; ++i) {
    os[size_t(i)] = openness(syn_shapes[size_t(i)], sch);
    ot[size_t(i)] = openness(c.shapes[size_t(i)], sch);
  }
  // Naive peer: RMS energy over a 40 ms window centred on each frame.
  for (int i = 0; i < n; ++i) {
    const long centre = long(std::lround(double(i) * co.fps_d / co.fps_n * c.sample_rate));
    const long half = c.sample_rate / 50;
    double e = 0;
    long k = 0;
    for (long j = centre - half; j < centre + half; ++j, ++k)
      if (j >= 0 && j < long(c.audio.size())) e += double(c.audio[size_t(j)]) * c.audio[size_t(j)];
    oe[size_t(i)] = std::sqrt(e / std::max(1L, k));
  }
  r.r_open = pearson(os, ot);
  r.r_energy = pearson(oe, ot);
  double best = -2;
  for (int lag = -6; lag <= 6; ++lag) {
    const double v = pearson(ot, os, lag);  // synthesised lagging the truth by `lag` frames
    if (v > best) { best = v; r.lag = lag; }
  }
  // Mouth landmark error after a similarity fit on eyes and nose.
  std::vector<int> rigid = {36, 39, 42, 45, 27, 28, 29, 30, 31, 35};
  double err = 0, jit_s = 0, jit_t = 0;
  int errn = 0, jn = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd &s = syn_shapes[size_t(i)], &t = c.shapes[size_t(i)];
    Eigen::VectorXd sr(2 * rigid.size()), tr(2 * rigid.size());
    for (size_t k = 0; k < rigid.size(); ++k) {
      sr(long(2 * k)) = s(2 * rigid[k]); sr(long(2 * k + 1)) = s(2 * rigid[k] + 1);
      tr(long(2 * k)) = t(2 * rigid[k]); tr(long(2 * k + 1)) = t(2 * rigid[k] + 1);
    }
    const Similarity a = align_similarity(sr, tr);
    const Eigen::VectorXd sa = a.apply(s);
    const double eye = std::hypot(t(2 * 36) - t(2 * 45), t(2 * 36 + 1) - t(2 * 45 + 1));
    for (int p : sch.mouth_points) { err += std::hypot(sa(2 * p) - t(2 * p), sa(2 * p + 1) - t(2 * p + 1)) / eye; ++errn; }
    if (i >= 2) {
      for (int p : sch.mouth_points)
        for (int d = 0; d < 2; ++d) {
          jit_s += std::abs(s(2 * p + d) - 2 * syn_shapes[size_t(i - 1)](2 * p + d) + syn_shapes[size_t(i - 2)](2 * p + d));
          jit_t += std::abs(t(2 * p + d) - 2 * c.shapes[size_t(i - 1)](2 * p + d) + c.shapes[size_t(i - 2)](2 * p + d));
        }
      ++jn;
    }
  }
  r.mouth_err = err / std::max(1, errn);
  r.jitter = jit_t > 0 ? jit_s / jit_t : 0;
  int closed = 0;
  for (int i = 0; i < n; ++i)
    if (c.silent(i)) { ++r.silent; if (os[size_t(i)] < 0.03) ++closed; }
  r.closed = r.silent ? double(closed) / r.silent : 1.0;
  r.psnr = se_n ? 10 * std::log10(255.0 * 255.0 / (se_sum / se_n)) : 0;
  return r;
}

}  // namespace

int main(int argc, char **argv) {
  static const std::string usage =
      std::string("usage: speechface-quality --model M.sfm [--voice V]... [--psnr-frames N] [--check] [options]\n") +
      synth_usage();
  std::set<std::string> opts = {"--model", "--voice", "--psnr-frames", "--strip", "--noise-db", "--gain-db", "--noise-seed",
                                "--own-floor"};
  opts.insert(kSynthOptions.begin(), kSynthOptions.end());
  std::set<std::string> flags = {"--check", "--validation"};
  flags.insert(kSynthFlags.begin(), kSynthFlags.end());
  cli::Args args(argc, argv, opts, flags, usage.c_str());
  try {
    auto model = load_model(args.require("--model"));
    const SynthOptions so = synth_options(args);
    g_validation = args.flag("--validation");
    g_noise_db = args.get_double("--noise-db", 0, -120, -10);
    g_noise_seed = uint64_t(args.get_int("--noise-seed", 17, 0, 1 << 30));
    // The training voice's r_open floor (0.75; quality-noisy's is lower, and
    // says why in tests/meson.build).
    const double own_floor = args.get_double("--own-floor", 0.75, 0.0, 1.0);
    g_gain_db = args.get_double("--gain-db", 0, -40, 20);
    std::vector<std::string> vs = args.get_all("--voice");
    if (vs.empty())
      for (const auto &v : g_validation ? corpus::validation_voices() : corpus::voices()) vs.push_back(v.name);
    const int pf = args.get_int("--psnr-frames", 60, 0, 100000);
    std::printf("synthesis: %s\n", so.to_string().c_str());
    std::printf("%-10s %6s %6s %8s %9s %7s %6s %4s %7s %s\n", "voice", "frames", "r_open", "r_energy", "mouth_err",
                "psnr", "closed", "lag", "jitter", "");
    bool ok = true;
    const std::string train_voice = corpus::voices()[0].name;
    for (const std::string &v : vs) {
      const Result r = evaluate(model, so, v, pf, v == vs[0] ? args.get("--strip") : "");
      const bool same = v == train_voice;
      std::vector<std::string> miss;
      if (r.r_open < (same ? own_floor : 0.6))
        miss.push_back(same ? "r_open<" + cli_num(own_floor) : "r_open<0.6");
      if (same && r.mouth_err > 0.06) miss.push_back("mouth_err>0.06");
      if (r.r_open <= r.r_energy) miss.push_back("not better than the energy peer");
      if (pf > 0 && r.psnr < 26) miss.push_back("psnr<26");
      if (r.closed < 0.95) miss.push_back("closed<0.95");
      if (std::abs(r.lag) > 1) miss.push_back("|lag|>1");
      if (r.jitter > 1.5) miss.push_back("jitter>1.5");
      std::printf("%-10s %6d %6.3f %8.3f %9.4f %7.2f %6.3f %4d %7.2f %s\n", v.c_str(), r.frames, r.r_open, r.r_energy,
                  r.mouth_err, r.psnr, r.closed, r.lag, r.jitter, miss.empty() ? "ok" : "MISS");
      for (const auto &m : miss) std::printf("           floor missed: %s\n", m.c_str());
      if (!miss.empty()) ok = false;
    }
    std::printf("floors: r_open >= %s (training voice) / 0.6 (others), mouth_err <= 0.06 (training voice), "
                "r_open > r_energy, psnr >= 26 dB, closed >= 0.95, |lag| <= 1, jitter <= 1.5\n",
                cli_num(own_floor).c_str());
    if (args.flag("--check") && !ok) return 1;
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

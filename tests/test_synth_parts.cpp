// The synthesiser's parts, each on its own (lib/speechface/synth): the
// estimator's selection and clamp (eqs. 8-11), the shaping stage (rest pose,
// energy drive, quiet rest) and the eyes (seeded blinks, lids that stay put
// under the paper's setting).
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "check.h"
#include "metrics.h"
#include "speechface/corpus/corpus.h"
#include "speechface/resync/compositor.h"
#include "speechface/synth/estimator.h"
#include "speechface/synth/eyes.h"
#include "speechface/synth/shaping.h"
#include "speechface/synth/synthesizer.h"
#include "tiny_model.h"

using namespace speechface;

// The frames mouth's Laplacian variance over the lips, over the truth's, on
// the virtual speaker's held-out speech with the tiny model: 0.54 measured
// (2026-12-21; the PCA's 0.41). The test is deterministic, so the margin is
// for other machines' floating point only. It is lower than on real footage
// (0.88) because here the synthesised mouth opens less than the truth's and
// the face around it is the PCA's; docs/quality.md.
constexpr double kFramesSharpFloor = 0.5;

namespace {

// Speech parameters at cluster i's mean plus `away` times its spread.
std::vector<float> near_cluster(const Model &m, size_t node, size_t i, float away) {
  const auto &cm = m.derived[node].maps[i];
  std::vector<float> s(size_t(cm.sbar.size()));
  for (Eigen::Index k = 0; k < cm.sbar.size(); ++k)
    s[size_t(k)] = cm.sbar(k) + away * std::sqrt(m.speech.pca.lambda(k));
  return s;
}

// The nearest cluster under eq. (8), by hand.
int nearest(const Model &m, size_t node, const std::vector<float> &s) {
  int best = -1;
  double bd = 1e300;
  const auto &maps = m.derived[node].maps;
  for (size_t i = 0; i < maps.size(); ++i) {
    double d = 0;
    for (Eigen::Index k = 0; k < maps[i].sbar.size(); ++k)
      d += std::pow(double(s[size_t(k)]) - maps[i].sbar(k), 2) / m.speech.pca.lambda(k);
    if (d < bd) { bd = d; best = int(i); }
  }
  return best;
}

}  // namespace

TEST(the_estimator_picks_the_nearest_cluster_and_clamps_to_it) {
  const Model &m = *tiny_model();
  SynthOptions hard;
  hard.selection = Selection::Hard;
  hard.mapping = Mapping::Paper;
  for (size_t node = 0; node < m.nodes.size(); ++node) {
    NodeEstimator e(m, node, hard);
    std::vector<float> c(size_t(e.n_c()));
    int agree = 0, inside = 0, n = 0;
    for (size_t i = 0; i < m.derived[node].maps.size(); ++i)
      for (float away : {0.0f, 0.3f, -2.0f, 8.0f}) {
        const std::vector<float> s = near_cluster(m, node, i, away);
        const int got = e.estimate(s.data(), c.data());
        agree += got == nearest(m, node, s);
        // c within +-3 s.d. of the chosen cluster (section 4.4).
        const auto &cl = m.nodes[node].clusters[size_t(got)];
        const auto &cm = m.derived[node].maps[size_t(got)];
        bool in = true;
        for (int k = 0; k < e.n_c(); ++k)
          in = in && std::abs(c[size_t(k)] - cm.o(k)) <= 3.0f * cl.c_sd(k) * 1.0001f + 1e-6f;
        inside += in;
        ++n;
      }
    std::printf("    node %zu: nearest cluster %d of %d, within the clamp %d of %d\n", node, agree, n, inside, n);
    CHECK(agree == n);
    CHECK(inside == n);
  }
  // At a cluster's own mean speech, eq. (9) gives the cluster's mean c.
  NodeEstimator e(m, 1, hard);
  std::vector<float> c(size_t(e.n_c()));
  double worst = 0;
  for (size_t i = 0; i < m.derived[1].maps.size(); ++i) {
    const std::vector<float> s = near_cluster(m, 1, i, 0.0f);
    if (e.estimate(s.data(), c.data()) != int(i)) continue;
    for (int k = 0; k < e.n_c(); ++k) worst = std::max(worst, double(std::abs(c[size_t(k)] - m.derived[1].maps[i].o(k))));
  }
  std::printf("    at each cluster's mean speech, c off its mean by at most %.2g\n", worst);
  CHECK(worst < 1e-4);
}

TEST(soft_selection_blends_toward_the_nearest_cluster_as_it_cools) {
  const Model &m = *tiny_model();
  SynthOptions hard, cold;
  hard.selection = Selection::Hard;
  cold.distance_weight = 1;
  cold.soft_temperature = 0.01;
  NodeEstimator eh(m, 1, hard), ec(m, 1, cold);
  std::vector<float> ch(size_t(eh.n_c())), cc(ch.size());
  const std::vector<float> s = near_cluster(m, 1, 2, 0.5f);
  CHECK(eh.estimate(s.data(), ch.data()) == ec.estimate(s.data(), cc.data()));
  double d = 0;
  for (size_t k = 0; k < ch.size(); ++k) d = std::max(d, double(std::abs(ch[k] - cc[k])));
  std::printf("    cold soft selection against hard: largest difference %.2g\n", d);
  CHECK(d < 1e-4);
}

TEST(shaping_shows_the_rest_pose_in_silence_and_drives_speech_open) {
  const Model &m = *tiny_model();
  const size_t mouth = 1;
  const VecF &rest = m.nodes[mouth].rest_c;
  const VecF &open = m.derived[mouth].open_dir;
  CHECK(rest.size() == m.nodes[mouth].n_c() && open.size() == m.nodes[mouth].n_c());
  SynthOptions o;
  o.quiet_rest = 0;
  o.energy_drive = 0.1;
  Shaping sh(m, o, 25.0);
  VecF raw = VecF::Constant(m.nodes[mouth].n_c(), 0.25f), c = raw;
  sh.record(0.5, 0.2);  // frame 0: loud enough, the drive band's first level is its own peak: 1
  sh.begin(0, true);
  sh.apply(mouth, c.data());
  sh.end();
  CHECK((c - rest).cwiseAbs().maxCoeff() == 0.0f);  // silent: the rest pose, exactly
  sh.record(0.5, 0.1);  // frame 1: half the peak
  c = raw;
  sh.begin(1, false);
  sh.apply(mouth, c.data());
  sh.end();
  // The peak decays by level_decay_db_s over one frame before frame 1 is read.
  const double peak = std::max(0.1, 0.2 * std::pow(10.0, -m.speech.features.level_decay_db_s / 20.0 / 25.0));
  const VecF want = raw + float(0.1 * (0.1 / peak)) * open;
  std::printf("    speech frame: drive %.4f of the peak, c off by %.2g\n", 0.1 / peak, (c - want).cwiseAbs().maxCoeff());
  CHECK((c - want).cwiseAbs().maxCoeff() < 1e-6f);
  // Without the rest pose, silence keeps the estimate.
  SynthOptions paper;
  paper.rest_pose = false;
  paper.energy_drive = paper.quiet_rest = 0;
  Shaping off(m, paper, 25.0);
  c = raw;
  off.record(0.5, 0.2);
  off.begin(0, true);
  off.apply(mouth, c.data());
  CHECK((c - raw).cwiseAbs().maxCoeff() == 0.0f);
}

TEST(quiet_rest_eases_a_quiet_frame_toward_the_rest_pose) {
  const Model &m = *tiny_model();
  SynthOptions o;
  o.energy_drive = 0;
  o.quiet_rest = 0.25;
  Shaping sh(m, o, 25.0);
  const VecF &rest = m.nodes[1].rest_c;
  const VecF raw = rest + VecF::Constant(rest.size(), 1.0f);
  // A loud frame, then quiet ones: the hold keeps the first quiet frames
  // (kQuietRestHoldS) whole, then they keep level / quiet_rest of their departure.
  std::vector<float> keep;
  for (long n = 0; n < 8; ++n) {
    sh.record(n == 0 ? 1.0 : 0.05, 0.0);
    VecF c = raw;
    sh.begin(n, false);
    sh.apply(1, c.data());
    sh.end();
    keep.push_back((c - rest).mean());
  }
  std::printf("    kept:");
  for (float k : keep) std::printf(" %.3f", k);
  std::printf("\n");
  const int hold = int(std::lround(Shaping::kQuietRestHoldS * 25.0));
  for (int n = 0; n <= hold; ++n) CHECK_NEAR(keep[size_t(n)], 1.0, 1e-6);
  CHECK(keep.back() < 0.25f && keep.back() > 0.0f);
}

TEST(eyes_blink_by_their_seed_and_stay_put_under_the_paper) {
  const Model &m = *tiny_model();
  const LandmarkScheme &sch = m.scheme();
  std::vector<int> local(size_t(sch.n_points), -1);
  for (size_t k = 0; k < m.nodes[0].points.size(); ++k) local[size_t(m.nodes[0].points[k])] = int(k);
  std::vector<float> shape(size_t(2 * sch.n_points));
  for (size_t k = 0; k < m.nodes[0].points.size(); ++k) {
    shape[2 * size_t(m.nodes[0].points[k])] = m.nodes[0].shape.mean(Eigen::Index(2 * k));
    shape[2 * size_t(m.nodes[0].points[k]) + 1] = m.nodes[0].shape.mean(Eigen::Index(2 * k + 1));
  }
  auto blinks = [&](Eyes eyes, uint64_t seed) {
    SynthOptions o;
    o.eyes = eyes;
    o.blink_seed = seed;
    EyeAnimator e(m, o, local, 25, 1);
    std::vector<float> b;
    std::vector<float> s = shape;
    for (long n = 0; n < 25 * 60; ++n) b.push_back(e.place(n, s.data()));
    return b;
  };
  const std::vector<float> a = blinks(Eyes::Blink, 1), a2 = blinks(Eyes::Blink, 1), b = blinks(Eyes::Blink, 7);
  CHECK(a == a2);
  CHECK(a != b);
  int starts = 0;
  for (size_t n = 1; n < a.size(); ++n) starts += a[n] > 0 && a[n - 1] == 0;
  std::printf("    a minute at 25 fps: %d blinks\n", starts);
  CHECK(starts >= 8 && starts <= 30);  // 17 a minute while talking, give or take
  for (float v : a) CHECK(v >= 0.0f && v <= 1.0f);
  // Eyes::Speech: the stage does nothing.
  SynthOptions paper;
  paper.eyes = Eyes::Speech;
  EyeAnimator e(m, paper, local, 25, 1);
  std::vector<float> s = shape;
  for (long n = 0; n < 100; ++n) CHECK(e.place(n, s.data()) == 0.0f);
  CHECK(s == shape);
}

namespace {

// The lips' box (48-67), grown by `grow` of its width on every side.
cv::Rect lips_box(const float *lm, int w, int h, float grow = 0.25f) {
  float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
  for (int p = 48; p < 68; ++p) {
    x0 = std::min(x0, lm[2 * p]); x1 = std::max(x1, lm[2 * p]);
    y0 = std::min(y0, lm[2 * p + 1]); y1 = std::max(y1, lm[2 * p + 1]);
  }
  const float m = grow * (x1 - x0);
  return cv::Rect(cv::Point(int(x0 - m), int(y0 - m)), cv::Point(int(x1 + m) + 1, int(y1 + m) + 1)) &
         cv::Rect(0, 0, w, h);
}

double laplacian_variance(const std::vector<uint8_t> &rgb, int w, int h, const cv::Rect &box) {
  cv::Mat img(h, w, CV_8UC3, const_cast<uint8_t *>(rgb.data())), grey, lap;
  cv::cvtColor(img(box), grey, cv::COLOR_RGB2GRAY);
  cv::Laplacian(grey, lap, CV_64F);
  cv::Scalar mu, sd;
  cv::meanStdDev(lap, mu, sd);
  return sd[0] * sd[0];
}

struct Rendered {
  std::vector<std::vector<uint8_t>> frames;
  std::vector<std::vector<float>> landmarks;
  std::vector<FrameChoice> choices;
};

Rendered render_all(std::shared_ptr<const Model> m, const SynthOptions &o, const std::vector<float> &audio, int rate) {
  Synthesizer s(m, o, rate);
  Rendered r;
  s.push(audio.data(), audio.size());
  s.finish();
  while (s.frames_ready() > 0) {
    std::vector<uint8_t> img(size_t(s.width()) * s.height() * 3);
    FrameInfo info;
    s.render(ImageView{img.data(), s.width(), s.height(), size_t(s.width()) * 3, 3, false}, &info);
    r.frames.push_back(std::move(img));
    r.landmarks.push_back(info.landmarks);
    r.choices.push_back(s.uses_frames(1) ? s.frame_choice(1) : FrameChoice{});
  }
  return r;
}

const corpus::Corpus &heldout() {
  static const corpus::Corpus c = [] {
    corpus::CorpusOptions o;
    o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]};
    o.width = o.height = 160;
    o.eye_px = 44;
    return corpus::make_corpus(o);
  }();
  return c;
}

// The true frames of heldout(), rendered once.
const std::vector<std::vector<uint8_t>> &heldout_truth() {
  static const std::vector<std::vector<uint8_t>> t = [] {
    const corpus::Corpus &c = heldout();
    corpus::FaceRenderer r(c.options.width, c.options.height, c.options.eye_px, c.options.seed);
    std::vector<std::vector<uint8_t>> out;
    for (int n = 0; n < c.frames(); ++n) {
      std::vector<uint8_t> rgb;
      r.render(c.states[size_t(n)], c.shapes[size_t(n)], rgb);
      out.push_back(std::move(rgb));
    }
    return out;
  }();
  return t;
}

}  // namespace

// texture=frames keeps the detail of the speaker's own frames where the
// texture PCA's average of many frames loses it: the Laplacian variance over
// the lips against the true frames of the same held-out speech.
TEST(the_frames_mouth_is_as_sharp_as_the_truth) {
  const corpus::Corpus &c = heldout();
  double truth = 0;
  for (int n = 0; n < c.frames(); ++n) {
    std::vector<float> lm(c.shapes[size_t(n)].data(), c.shapes[size_t(n)].data() + 136);
    truth += laplacian_variance(heldout_truth()[size_t(n)], c.options.width, c.options.height,
                                lips_box(lm.data(), c.options.width, c.options.height));
  }
  truth /= c.frames();
  SynthOptions frames, pca;
  pca.texture = MouthTexture::Pca;
  double sharp[2] = {0, 0};
  int k = 0;
  for (const SynthOptions &o : {frames, pca}) {
    const Rendered r = render_all(tiny_model_with_frames(), o, c.audio, c.sample_rate);
    for (size_t n = 0; n < r.frames.size(); ++n)
      sharp[k] += laplacian_variance(r.frames[n], 160, 160, lips_box(r.landmarks[n].data(), 160, 160));
    sharp[k] /= double(r.frames.size());
    ++k;
  }
  std::printf("    Laplacian variance over the lips: truth %.1f, frames %.1f (%.2f), pca %.1f (%.2f)\n", truth, sharp[0],
              sharp[0] / truth, sharp[1], sharp[1] / truth);
  CHECK(sharp[0] / truth >= kFramesSharpFloor);
  CHECK(sharp[0] > 1.2 * sharp[1]);
}

// frames_pca_correction: nothing to add when the synthesised mouth is the
// chosen frame's own; for an opening the frame lacks, a change along the
// opening that grows with the limit until the wanted opening is reached, and
// never past the range the frames span.
TEST(the_frame_correction_adds_only_the_opening_the_frame_lacks) {
  const auto m = tiny_model_with_frames();
  const NodeModel &node = m->nodes[1];
  const Model::Derived &d = m->derived[1];
  CHECK(!d.frames_pca_idx.empty() && d.motion_D.size() > 0);
  const int nc = node.n_c();
  const FrameChoice ch{3, 3, 1.0f};
  const VecF own = Eigen::Map<const VecF>(&node.frames.c[size_t(3) * size_t(nc)], nc);
  VecF plain, g;
  frames_texture(node, ch, plain);
  FramesScratch sc;
  g = plain;
  frames_pca_correction(node, d, ch, own, 0.2f, sc, g);
  CHECK(g == plain);  // the frame's own c: the frame as filmed
  // Wanted: the frame opened by the whole range of the frames' openings.
  const float range = d.frames_f_hi(0) - d.frames_f_lo(0);
  Eigen::Matrix<float, SharedMotion::kFeatures, 1> df;
  df << range, 0.0f;
  const VecF wide = own + d.motion_D * df;
  double norm[4];
  const float limits[4] = {0.05f, 0.1f, 0.2f, 1.0f};
  for (int k = 0; k < 4; ++k) {
    g = plain;
    frames_pca_correction(node, d, ch, wide, limits[k], sc, g);
    norm[k] = (g - plain).norm();
  }
  g = plain;
  frames_pca_correction(node, d, ch, wide, 0.0f, sc, g);
  std::printf("    |change| at limits 0.05 / 0.1 / 0.2 / 1 of the range: %.3f / %.3f / %.3f / %.3f (range %.4f)\n",
              norm[0], norm[1], norm[2], norm[3], range);
  CHECK(g == plain);  // limit 0: off
  CHECK(norm[0] > 0);
  CHECK(std::abs(norm[1] / norm[0] - 2.0) < 0.01 && std::abs(norm[2] / norm[0] - 4.0) < 0.02);  // linear to the limit
  // At limit 1 the wanted opening is held to the frames' widest: the change is
  // at most what the range allows, and no more than from this frame to it.
  const float own_f = (d.motion_G * own)(0);
  CHECK(norm[3] <= norm[0] / 0.05 * (d.frames_f_hi(0) - own_f) / range * 1.001 + 1e-6);
}

// On the virtual speaker's held-out speech the frames' mouth, as filmed,
// darkens in steps as the chooser moves from frame to frame; with the
// correction the darkness inside the lips follows the true opening more
// closely, while the mouth keeps its detail and stays as near the true frames.
TEST(the_frame_correction_darkens_the_mouth_with_the_true_opening) {
  const corpus::Corpus &c = heldout();
  const std::vector<std::vector<uint8_t>> &truth = heldout_truth();
  std::vector<double> open;
  for (int n = 0; n < c.frames(); ++n) open.push_back(metrics::openness(c.shapes[size_t(n)]));
  double psnr[2], sharp[2], r_dark[2];
  for (int k = 0; k < 2; ++k) {
    SynthOptions o;
    o.frame_correction = k ? 0.2 : 0.0;
    const Rendered r = render_all(tiny_model_with_frames(), o, c.audio, c.sample_rate);
    double se = 0, cnt = 0;
    sharp[k] = 0;
    std::vector<double> dark;
    for (size_t n = 0; n < r.frames.size() && n < truth.size(); ++n) {
      const std::vector<float> lm(c.shapes[n].data(), c.shapes[n].data() + 136);
      const cv::Rect b = lips_box(lm.data(), 160, 160);
      for (int y = b.y; y < b.y + b.height; ++y)
        for (int x = b.x; x < b.x + b.width; ++x)
          for (int ch = 0; ch < 3; ++ch) {
            const size_t i = (size_t(y) * 160 + size_t(x)) * 3 + size_t(ch);
            const double e = double(r.frames[n][i]) - truth[n][i];
            se += e * e;
            ++cnt;
          }
      sharp[k] += laplacian_variance(r.frames[n], 160, 160, lips_box(r.landmarks[n].data(), 160, 160));
      // Darkness: 255 less the mean grey between the inner lips' corners (60, 64) and lids (62, 66).
      const float *p = r.landmarks[n].data();
      const int x0 = int(p[2 * 60]), x1 = int(p[2 * 64]), y0 = int(std::min(p[2 * 62 + 1], p[2 * 66 + 1])) - 1,
                y1 = int(std::max(p[2 * 62 + 1], p[2 * 66 + 1])) + 1;
      double grey = 0, m = 0;
      for (int y = std::max(0, y0); y <= std::min(159, y1); ++y)
        for (int x = std::max(0, x0); x <= std::min(159, x1); ++x, ++m)
          for (int ch = 0; ch < 3; ++ch) grey += r.frames[n][(size_t(y) * 160 + size_t(x)) * 3 + size_t(ch)] / 3.0;
      dark.push_back(m > 0 ? 255.0 - grey / m : 0.0);
    }
    psnr[k] = 10 * std::log10(255.0 * 255.0 / (se / cnt));
    sharp[k] /= double(r.frames.size());
    r_dark[k] = metrics::pearson(open, dark);
  }
  std::printf("    as filmed / with the correction: darkness inside the lips vs the true opening r %.3f / %.3f; "
              "PSNR over the lips %.2f / %.2f dB; Laplacian variance %.1f / %.1f\n",
              r_dark[0], r_dark[1], psnr[0], psnr[1], sharp[0], sharp[1]);
  CHECK(r_dark[1] > r_dark[0]);
  CHECK(psnr[1] > psnr[0] - 0.25);
  CHECK(sharp[1] > 0.9 * sharp[0]);
}

// FrameShading is g += B(p - g) / B(1): the frame's texture keeps what
// is finer than the blur and takes the rest from the PCA. So a change of the
// frame's shading (an offset, a ramp across the mouth) is taken out, and a
// change of its fine detail (a one-pixel checker) is kept; 0 leaves the frame
// as filmed.
TEST(the_frame_shading_takes_the_pcas_shading_and_keeps_the_frames_detail) {
  const auto m = tiny_model_with_frames();
  const NodeModel &node = m->nodes[1];
  const Model::Derived &d = m->derived[1];
  const TextureFrame &tf = node.frames.frame;
  CHECK(!d.frames_pca_idx.empty() && d.frames_mouth_px > 10);
  const int nc = node.n_c(), S = tf.samples();
  const FrameChoice ch{3, 3, 1.0f};
  const VecF c = Eigen::Map<const VecF>(&node.frames.c[size_t(5) * size_t(nc)], nc);  // another frame's c
  VecF plain;
  frames_texture(node, ch, plain);
  auto shaded = [&](const VecF &in, float sigma) {
    FrameShading sh;
    sh.prepare(node, d, sigma);
    CHECK(sh.on() == (sigma > 0));
    VecF g = in;
    sh.apply(c, g);
    return g;
  };
  CHECK(shaded(plain, 0.0f) == plain);
  const VecF base = shaded(plain, 0.05f);
  CHECK((base - plain).norm() > 0);
  // What the shading does to a change of the frame: (I - B / B(1)) applied to it.
  const char *names[3] = {"an offset", "a ramp", "a checker"};
  double kept[3];
  for (int kind = 0; kind < 3; ++kind) {
    VecF delta(3 * S);
    for (int i = 0; i < S; ++i) {
      const int x = tf.pixels[size_t(i)] % tf.width, y = tf.pixels[size_t(i)] / tf.width;
      const float v = kind == 0 ? 0.5f : kind == 1 ? float(y) / float(tf.height) - 0.5f : ((x + y) % 2 ? 0.5f : -0.5f);
      for (int k = 0; k < 3; ++k) delta(3 * i + k) = v;
    }
    kept[kind] = (shaded(plain + delta, 0.05f) - base).norm() / delta.norm();
    std::printf("    %s added to the frame: %.3f of it kept\n", names[kind], kept[kind]);
  }
  CHECK(kept[0] < 0.01);  // exactly, to rounding: a normalised blur of a constant is the constant
  CHECK(kept[1] < 0.2);   // exactly inside; the mesh's border bends a ramp's blur a little
  CHECK(kept[2] > 0.9);
  // A blur finer than a pixel (cells of one pixel) and one wider than the
  // mouth (a few cells in all) take an offset out just the same.
  for (float sigma : {0.01f, 0.5f}) {
    VecF offset = VecF::Constant(3 * S, 0.5f);
    const double k = (shaded(plain + offset, sigma) - shaded(plain, sigma)).norm() / offset.norm();
    std::printf("    sigma %.2f: %.4f of an offset kept\n", double(sigma), k);
    CHECK(k < 0.01);
  }
}

// Re-synced into the virtual speaker's held-out footage with its own speech
// (the footage is the truth): the frames' mouth with its shading from the PCA
// stays as near the true frames and keeps its detail. The synthesised face
// keeps the frame as filmed, bit for bit.
TEST(the_frame_shading_keeps_the_resynced_mouth_near_the_truth_and_sharp) {
  const corpus::Corpus &c = heldout();
  const std::vector<std::vector<uint8_t>> &truth = heldout_truth();
  const auto m = tiny_model_with_frames();
  double psnr[2], sharp[2], sharp_true = 0;
  for (int k = 0; k < 2; ++k) {
    SynthOptions o;
    o.frame_shading = k ? 0.05 : 0.0;
    Synthesizer s(m, o, c.sample_rate);
    MouthCompositor comp(*m, o);
    s.push(c.audio.data(), c.audio.size());
    s.finish();
    double se = 0, cnt = 0;
    sharp[k] = 0;
    size_t frames = 0;
    for (size_t f = 0; f < truth.size() && s.frames_ready() > 0; ++f, ++frames) {
      const std::vector<float> lm(c.shapes[f].data(), c.shapes[f].data() + 136);
      std::vector<uint8_t> out = truth[f];
      FrameInfo info;
      s.skip(&info);
      comp.draw(s, ImageView{out.data(), 160, 160, 160 * 3, 3, false}, lm.data(), &info);
      const cv::Rect b = lips_box(lm.data(), 160, 160);
      for (int y = b.y; y < b.y + b.height; ++y)
        for (int x = b.x; x < b.x + b.width; ++x)
          for (int ch = 0; ch < 3; ++ch) {
            const size_t i = (size_t(y) * 160 + size_t(x)) * 3 + size_t(ch);
            const double e = double(out[i]) - truth[f][i];
            se += e * e;
            ++cnt;
          }
      sharp[k] += laplacian_variance(out, 160, 160, b);
      if (k == 0) sharp_true += laplacian_variance(truth[f], 160, 160, b);
    }
    CHECK(frames > 100);
    psnr[k] = 10 * std::log10(255.0 * 255.0 / (se / cnt));
    if (k == 0) sharp_true /= double(frames);
    sharp[k] /= double(frames);
  }
  std::printf("    re-synced, as filmed / shading from the PCA: PSNR over the lips %.2f / %.2f dB; Laplacian variance "
              "%.1f / %.1f (the footage's %.1f)\n", psnr[0], psnr[1], sharp[0], sharp[1], sharp_true);
  CHECK(psnr[1] > psnr[0] - 0.25);
  CHECK(sharp[1] > 0.9 * sharp[0]);
  // The synthesised face: the option is the re-sync's.
  std::vector<float> a(c.audio.begin(), c.audio.begin() + 2 * c.sample_rate);
  SynthOptions off, on;
  off.frame_shading = 0;
  on.frame_shading = 0.2;
  CHECK(render_all(m, off, a, c.sample_rate).frames == render_all(m, on, a, c.sample_rate).frames);
}

// A held sound holds one frame: the chooser does not wander between the
// speaker's frames while the speech stands still, so the mouth cannot shimmer.
TEST(a_held_sound_holds_one_frame) {
  const corpus::Corpus &c = heldout();
  // The loudest frame period of the speech, repeated for 1.8 s: every analysis
  // frame sees the same samples at the same phase, so the features stand
  // still. (Past the noise floor's 2 s window the floor catches up with a
  // sound that never changes, calls it silence, and the rest pose comes.)
  const size_t period = size_t(c.sample_rate / 25);
  size_t best = 0;
  double loud = -1;
  for (size_t i = 0; i + period < c.audio.size(); i += period) {
    double e = 0;
    for (size_t k = 0; k < period; ++k) e += double(c.audio[i + k]) * c.audio[i + k];
    if (e > loud) { loud = e; best = i; }
  }
  std::vector<float> held;
  for (int r = 0; r < 45; ++r) held.insert(held.end(), c.audio.begin() + long(best), c.audio.begin() + long(best + period));
  SynthOptions o;
  o.reuse_frames = false;
  const Rendered r = render_all(tiny_model_with_frames(), o, held, c.sample_rate);
  CHECK(r.frames.size() == 45);
  // After the first half second (the smoothing and the level's running peak settle).
  int jumps = 0, changed = 0;
  for (size_t n = 13; n + 1 < r.frames.size(); ++n) {
    jumps += r.choices[n].to != r.choices[n + 1].to || r.choices[n].alpha != r.choices[n + 1].alpha;
    changed += r.frames[n] != r.frames[n + 1];
  }
  std::printf("    held sound: %d changes of frame, %d pictures unlike the one before, of %zu\n", jumps, changed,
              r.frames.size() - 14);
  CHECK(jumps == 0);
  CHECK(changed == 0);
}

// Lip re-sync with the speaker's own frames (resync/compositor): the mouth
// keeps the contrast and colour of the frame it shows, whatever the light
// does to the skin around it. The virtual speaker's held-out footage is
// re-synced with its own speech at its own landmarks twice: as filmed, and
// with a shadow over the chin (the picture below the middle of the lower lip
// and the chin darkened by kShadow), which falls across the patch's feathered
// border but not on the lips. Matching the patch's variance to the border's
// (the PCA's section-5 matching) scales the lips' contrast with the
// shadow's edge; a filmed frame is matched in mean only. Measured per
// channel over the lips (48-67): the output's s.d. with the shadow over that
// without it.
TEST(a_resynced_frame_keeps_its_own_contrast_when_a_shadow_crosses_its_border) {
  const corpus::Corpus &c = heldout();
  const std::vector<std::vector<uint8_t>> &truth = heldout_truth();
  const auto m = tiny_model_with_frames();
  constexpr double kShadow = 0.4;
  auto run = [&](bool shadow, std::vector<std::array<double, 3>> &sd) {
    SynthOptions o;
    Synthesizer s(m, o, c.sample_rate);
    MouthCompositor comp(*m, o);
    s.push(c.audio.data(), c.audio.size());
    s.finish();
    for (size_t f = 0; f < truth.size() && s.frames_ready() > 0; ++f) {
      const Eigen::VectorXd &t = c.shapes[f];
      std::vector<uint8_t> out = truth[f];
      if (shadow) {
        const double edge = 0.5 * (t(2 * 57 + 1) + t(2 * 8 + 1));
        for (int y = int(std::ceil(edge)); y < 160; ++y)
          for (size_t i = size_t(y) * 160 * 3; i < size_t(y + 1) * 160 * 3; ++i)
            out[i] = uint8_t(std::lround(out[i] * (1 - kShadow)));
      }
      const std::vector<float> lm(t.data(), t.data() + 136);
      FrameInfo info;
      s.skip(&info);
      comp.draw(s, ImageView{out.data(), 160, 160, 160 * 3, 3, false}, lm.data(), &info);
      const cv::Rect lips = lips_box(lm.data(), 160, 160, 0.0f);
      cv::Scalar mu, dev;
      cv::meanStdDev(cv::Mat(160, 160, CV_8UC3, out.data())(lips), mu, dev);
      sd.push_back({dev[0], dev[1], dev[2]});
    }
  };
  std::vector<std::array<double, 3>> plain, shaded;
  run(false, plain);
  run(true, shaded);
  CHECK(plain.size() == shaded.size() && plain.size() > 100);
  double ratio[3] = {0, 0, 0};
  for (size_t f = 0; f < plain.size(); ++f)
    for (int ch = 0; ch < 3; ++ch) ratio[ch] += shaded[f][size_t(ch)] / plain[f][size_t(ch)] / double(plain.size());
  std::printf("    %zu frames: the lips' s.d. with a shadow over the chin over that without, R %.3f G %.3f B %.3f\n",
              plain.size(), ratio[0], ratio[1], ratio[2]);
  for (int ch = 0; ch < 3; ++ch) CHECK(std::abs(ratio[ch] - 1) < 0.1);
}

// A model without frames (every model before them, and the default model)
// draws texture=frames as the PCA; texture=pca on a model with frames is the
// paper's texture, bit for bit the same as the model without them.
TEST(texture_pca_and_models_without_frames_draw_the_paper) {
  const corpus::Corpus &c = heldout();
  std::vector<float> a(c.audio.begin(), c.audio.begin() + 3 * c.sample_rate);
  SynthOptions frames, pca;
  pca.texture = MouthTexture::Pca;
  const Rendered plain = render_all(tiny_model(), pca, a, c.sample_rate);
  CHECK(render_all(tiny_model(), frames, a, c.sample_rate).frames == plain.frames);
  CHECK(render_all(tiny_model_with_frames(), pca, a, c.sample_rate).frames == plain.frames);
  CHECK(render_all(tiny_model_with_frames(), frames, a, c.sample_rate).frames != plain.frames);
  CHECK(tiny_model()->nodes[1].frames.count == 0);
  CHECK(tiny_model_with_frames()->nodes[1].frames.count == int(tiny_model_with_frames()->nodes[1].frames.seq.size()));
}

// The frames go through the model file (as JPEGs) and come back: the same
// frames, their textures within the JPEG's loss; a broken texture is refused
// with an error naming it.
TEST(a_model_keeps_its_frames_through_the_file) {
  const Model &m = *tiny_model_with_frames();
  const std::vector<uint8_t> bytes = serialize_model(m);
  const std::vector<uint8_t> plain = serialize_model(*tiny_model());
  const auto back = load_model_from_memory(bytes, "frames.sfm");
  const NodeModel::Frames &a = m.nodes[1].frames, &b = back->nodes[1].frames;
  CHECK(b.count == a.count && b.c == a.c && b.stats == a.stats && b.seq == a.seq && b.index == a.index);
  CHECK(b.frame.samples() == a.frame.samples() && b.tex.size() == a.tex.size());
  double err = 0;
  for (size_t k = 0; k < a.tex.size() && k < b.tex.size(); ++k) err += std::abs(int(a.tex[k]) - int(b.tex[k]));
  err /= double(std::max<size_t>(1, a.tex.size()));
  std::printf("    %d frames: %zu bytes against %zu without them (%.1f KB a frame); mean JPEG error %.2f levels\n",
              a.count, bytes.size(), plain.size(), double(bytes.size() - plain.size()) / a.count / 1024.0, err);
  CHECK(err < 2.0);
  // The first frame's JPEG marker broken, the checksum mended: the loader says which frame.
  std::vector<uint8_t> bad = bytes;
  size_t at = 0;
  for (size_t k = bytes.size() - 4; k-- > 0;)
    if (bad[k] == 'F' && bad[k + 1] == 'R' && bad[k + 2] == 'M' && bad[k + 3] == 'S') { at = k; break; }
  CHECK(at > 0);
  for (size_t k = at; k + 1 < bad.size(); ++k)
    if (bad[k] == 0xFF && bad[k + 1] == 0xD8) { bad[k + 1] = 0x00; break; }
  const uint32_t crc = crc32(bad.data(), bad.size() - 4);
  for (int i = 0; i < 4; ++i) bad[bad.size() - 4 + size_t(i)] = uint8_t(crc >> (8 * i));
  CHECK_THROWS_WITH(load_model_from_memory(bad, "broken.sfm"), "frame 0's texture is not a JPEG");
}

TEST_MAIN

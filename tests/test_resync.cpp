// Lip re-sync (lib/speechface/resync): the virtual speaker's footage with its
// head moving, re-synced by the default model (the same virtual person), has
// exact truth: its own landmarks. Checked: the mouth follows the speech and
// the head, only the mouth changes, faceless frames pass through, a gap in
// the speech closes the mouth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <opencv2/imgproc.hpp>

#include "check.h"
#include "speechface/corpus/corpus.h"
#include "speechface/eval/lipsync.h"
#include "speechface/resync/resync.h"

using namespace speechface;

namespace {

std::shared_ptr<const Model> model() {
  static std::shared_ptr<const Model> m = load_model(std::getenv("SPEECHFACE_MODEL") ? std::getenv("SPEECHFACE_MODEL")
                                                                                      : default_model_path());
  return m;
}

// Footage of the virtual speaker (the default model's face, frame size and
// eye distance) with a head that moves well beyond its usual sway: +-14 px
// across, +-7 px up and down, +-0.08 rad, a few seconds a cycle.
struct Footage {
  corpus::Corpus c;
  std::vector<std::vector<uint8_t>> frames;
};

// Moves row y of the frame and its landmarks down by dy w(y): w = 0 at the
// eye corners' height, 1 from the nose's base (33) down, smooth between.
void nod_frame(std::vector<uint8_t> &rgb, int w, int h, Eigen::VectorXd &shape, double dy) {
  const double y0 = 0.5 * (shape(2 * 36 + 1) + shape(2 * 45 + 1)), y1 = shape(2 * 33 + 1);
  auto ramp = [&](double y) {
    const double t = std::clamp((y - y0) / (y1 - y0), 0.0, 1.0);
    return t * t * (3 - 2 * t);
  };
  cv::Mat src(h, w, CV_8UC3, rgb.data()), dst;
  cv::Mat mx(h, w, CV_32F), my(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      mx.at<float>(y, x) = float(x);
      my.at<float>(y, x) = float(y - dy * ramp(y - dy * ramp(y)));  // the inverse of y + dy w(y), to first order
    }
  cv::remap(src, dst, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  dst.copyTo(src);
  for (int p = 0; p < 68; ++p) shape(2 * p + 1) += dy * ramp(shape(2 * p + 1));
}

// nod: the picture below the eyes is moved up and down by up to this many
// pixels, the whole of it from the nose's base down and less of it nearer the
// eyes (a smooth ramp), landmarks and pixels alike: the face as a nodding
// head shows it, a change of pose the whole face's similarity cannot follow.
Footage footage(const std::string &voice, std::vector<std::string> sentences, uint64_t seed, double nod = 0) {
  corpus::CorpusOptions o;
  o.voice = voice;
  o.sentences = std::move(sentences);
  o.seed = seed;
  Footage f{corpus::make_corpus(o), {}};
  corpus::FaceRenderer r(o.width, o.height, o.eye_px, o.seed);
  for (int n = 0; n < f.c.frames(); ++n) {
    corpus::FaceState &s = f.c.states[size_t(n)];
    s.tx += 14 * std::sin(2 * M_PI * n / 50.0);
    s.ty += 7 * std::sin(2 * M_PI * n / 37.0);
    s.rot += 0.08 * std::sin(2 * M_PI * n / 61.0);
    f.c.shapes[size_t(n)] = corpus::face_landmarks(s, o.width, o.height, o.eye_px);
    std::vector<uint8_t> rgb;
    r.render(s, f.c.shapes[size_t(n)], rgb);
    if (nod != 0) nod_frame(rgb, o.width, o.height, f.c.shapes[size_t(n)], nod * std::sin(2 * M_PI * n / 43.0));
    f.frames.push_back(std::move(rgb));
  }
  return f;
}

const Footage &own() {
  static const Footage f = footage("en-us", {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]}, 11);
  return f;
}

SynthOptions product() {
  SynthOptions o;
  return o;
}

struct Out {
  std::vector<ResyncResult> r;
  std::vector<std::vector<float>> lm;   // output landmarks (empty without a face)
  std::vector<std::vector<uint8_t>> frames;
  float median_fit = 0;
  bool misfit = false;
};

// Re-syncs `video` to `audio` frame by frame, the speech pushed in `chunk`s.
Out resync(const std::vector<std::vector<uint8_t>> &video, int w, int h, const std::vector<float> &audio, int rate,
           size_t chunk = 700, const SynthOptions &so = product()) {
  Resyncer rs(model(), so, TrackerOptions{}, rate, 25, 1);
  Out o;
  size_t pushed = 0;
  const std::vector<float> quiet(chunk, 0.0f);
  for (const auto &in : video) {
    while (rs.synth().frames_ready() <= 0) {
      if (pushed < audio.size()) {
        const size_t k = std::min(chunk, audio.size() - pushed);
        rs.synth().push(audio.data() + pushed, k);
        pushed += k;
      } else {
        rs.synth().push(quiet.data(), quiet.size());
      }
    }
    std::vector<uint8_t> f = in;
    FrameInfo info;
    ImageView v{f.data(), w, h, size_t(w) * 3, 3, false};
    o.r.push_back(rs.process(v, &info));
    o.lm.push_back(o.r.back().face ? info.landmarks : std::vector<float>());
    o.frames.push_back(std::move(f));
  }
  o.median_fit = rs.median_fit_error();
  o.misfit = rs.misfit();
  return o;
}

double eye_distance(const Eigen::VectorXd &s) { return std::hypot(s(72) - s(90), s(73) - s(91)); }

}  // namespace

TEST(own_speech_the_mouth_follows_speech_and_head_and_nothing_else_changes) {
  const Footage &f = own();
  const int W = f.c.options.width, H = f.c.options.height;
  const Out o = resync(f.frames, W, H, f.c.audio, f.c.sample_rate);
  CHECK(o.r.size() == f.frames.size());  // one output frame per input frame
  int faces = 0;
  std::vector<double> truth, synth;
  std::vector<double> centre;
  double head_range = 0, cx0 = 1e9, cx1 = -1e9;
  long outside = 0;
  double worst_out = 1e9;
  for (size_t n = 0; n < o.r.size(); ++n) {
    const Eigen::VectorXd &t = f.c.shapes[n];
    cx0 = std::min(cx0, t(60));  // the nose tip (30) moves with the head
    cx1 = std::max(cx1, t(60));
    if (!o.r[n].face) continue;
    ++faces;
    truth.push_back(lipsync::openness(t.data()));
    synth.push_back(lipsync::openness(o.lm[n].data()));
    // The mouth follows the head: the re-synced mouth's centre (48-67) against the true one.
    double sx = 0, sy = 0, tx = 0, ty = 0;
    for (int p = 48; p < 68; ++p) {
      sx += o.lm[n][2 * size_t(p)]; sy += o.lm[n][2 * size_t(p) + 1];
      tx += t(2 * p); ty += t(2 * p + 1);
    }
    centre.push_back(std::hypot(sx - tx, sy - ty) / 20 / eye_distance(t));
    // Only the mouth: every changed pixel's centre lies within the drawn mouth
    // patch, the mesh of the mouth node's points as drawn (their convex hull),
    // to a hundredth of a pixel (the landmarks' float rounding; 0.002 px
    // measured), not the hull plus 2 px it was before.
    const std::vector<int> &mp = model()->nodes[1].points;
    std::vector<cv::Point2f> pts, hull;
    for (int p : mp) pts.emplace_back(o.lm[n][2 * size_t(p)], o.lm[n][2 * size_t(p) + 1]);
    cv::convexHull(pts, hull);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const size_t i = (size_t(y) * W + x) * 3;
        if (f.frames[n][i] == o.frames[n][i] && f.frames[n][i + 1] == o.frames[n][i + 1] &&
            f.frames[n][i + 2] == o.frames[n][i + 2])
          continue;
        const double d = cv::pointPolygonTest(hull, cv::Point2f(float(x), float(y)), true);
        worst_out = std::min(worst_out, d);
        if (d < -0.01) ++outside;
      }
  }
  head_range = (cx1 - cx0) / eye_distance(f.c.shapes[0]);
  std::sort(centre.begin(), centre.end());
  const double med_centre = centre.empty() ? 1 : centre[centre.size() / 2];
  const double p95_centre = centre.empty() ? 1 : centre[size_t(0.95 * double(centre.size() - 1))];
  const double r = lipsync::pearson(truth, synth);
  const double r_hp = lipsync::pearson(lipsync::highpass(truth), lipsync::highpass(synth));
  std::printf("    %d of %zu frames re-synced; openness r %.3f (r_hp %.3f) against the true mouth; mouth centre off by "
              "%.3f eye distances (median; 95th percentile %.3f; the head moved across %.3f); %ld pixels changed outside the patch; fit error %.4f\n",
              faces, o.r.size(), r, r_hp, med_centre, p95_centre, head_range, outside, o.median_fit);
  CHECK(faces >= int(0.95 * double(o.r.size())));
  CHECK(r >= 0.6);                 // the target for own held-out speech (r0 >= 0.6)
  CHECK(head_range > 0.25);        // the head really moved ...
  CHECK(med_centre < 0.03);        // ... and the mouth went with it (the 3 %)
  CHECK(p95_centre < 0.06);
  std::printf("    the changed pixel furthest outside the drawn patch: %.3f px\n", -worst_out);
  CHECK(outside == 0);
  // The fit error is large here, 0.096 of the eye distance measured: the
  // default model learned the virtual face from its exact landmarks, and dlib
  // reads that face's eyes and jaw a few pixels off, so to the model the
  // tracked face looks like another person's (models trained on tracked
  // footage measure 0.005-0.010 on their own speaker, docs/quality.md). The
  // bound guards the fit itself: a broken one (shape modes lost, the pose
  // unsolved) leaves errors of 0.3 and more, or none at all.
  CHECK(o.median_fit > 0 && o.median_fit < 0.15);
}

// How much of the nod the output mouth did not follow: the least-squares
// slope of its centre's (48-67) vertical offset from the true centre against
// the nod's offset (0 = followed, 1 = left where the eyes say).
double nod_left(const Footage &f, const Out &o, double nod) {
  double sxy = 0, sxx = 0;
  for (size_t n = 0; n < o.r.size(); ++n) {
    if (!o.r[n].face) continue;
    const Eigen::VectorXd &t = f.c.shapes[n];
    double sy = 0, ty = 0;
    for (int p = 48; p < 68; ++p) { sy += o.lm[n][2 * size_t(p) + 1]; ty += t(2 * p + 1); }
    const double dy = nod * std::sin(2 * M_PI * double(n) / 43.0);
    sxy += -(sy - ty) / 20 * dy;
    sxx += dy * dy;
  }
  return sxx > 0 ? sxy / sxx : 1;
}

TEST(a_nodding_head_keeps_its_mouth_where_the_footage_has_it) {
  // The picture below the eyes moves 8 px up and down (a nod, which the
  // whole face's similarity at the eyes, nose bridge and upper jaw cannot
  // follow). mouth-pose=local refits the mouth at the nose's base and the
  // jaw beside it; mouth-pose=face (the paper's placement by the parent's
  // pose) leaves it where the eyes say.
  const Footage f = footage("en-us", {corpus::heldout_sentences()[0]}, 11, 8.0);
  const int W = f.c.options.width, H = f.c.options.height;
  SynthOptions local = product(), face = product();
  face.mouth_pose = MouthPose::Face;
  CHECK(local.mouth_pose == MouthPose::Local);  // the default
  const Out ol = resync(f.frames, W, H, f.c.audio, f.c.sample_rate, 700, local);
  const Out of = resync(f.frames, W, H, f.c.audio, f.c.sample_rate, 700, face);
  const double l_local = nod_left(f, ol, 8.0), l_face = nod_left(f, of, 8.0);
  std::printf("    the lower face nodding by 8 px (%.3f eye distances): the mouth left %.2f of the nod behind with "
              "mouth-pose=local, %.2f with mouth-pose=face\n",
              8.0 / eye_distance(f.c.shapes[0]), l_local, l_face);
  // dlib reads the nose's base and the jaw beside the mouth 0.76-0.84 of the
  // way the picture moved them (the lips all the way): what local leaves is
  // the tracker's. 0.18 and 0.52 measured.
  CHECK(std::fabs(l_local) < 0.3);
  CHECK(l_local < 0.5 * l_face);
  CHECK(l_face > 0.4);
}

TEST(other_speech_drives_the_mouth) {
  // Another voice and sentence: its own virtual-speaker rendition is the truth
  // of how the mouth should move; the footage is own()'s.
  const Footage &f = own();
  corpus::CorpusOptions co;
  co.voice = "en-us+f4";
  co.sentences = {corpus::heldout_sentences()[2]};
  co.seed = 5;
  const corpus::Corpus other = corpus::make_corpus(co);
  const size_t n = std::min(size_t(other.frames()), f.frames.size());
  const std::vector<std::vector<uint8_t>> video(f.frames.begin(), f.frames.begin() + long(n));
  const Out o = resync(video, f.c.options.width, f.c.options.height, other.audio, other.sample_rate, 1013);
  std::vector<double> truth, synth;
  for (size_t k = 0; k < n; ++k) {
    truth.push_back(lipsync::openness(other.shapes[k].data()));
    synth.push_back(o.r[k].face ? lipsync::openness(o.lm[k].data()) : NAN);
  }
  const double r = lipsync::pearson(truth, synth);
  std::printf("    %zu frames: openness r %.3f against the other voice's true mouth\n", n, r);
  CHECK(r >= 0.5);
}

TEST(frames_without_a_face_pass_through_unchanged) {
  std::vector<std::vector<uint8_t>> grey(20, std::vector<uint8_t>(size_t(320) * 240 * 3));
  for (size_t k = 0; k < grey.size(); ++k) std::fill(grey[k].begin(), grey[k].end(), uint8_t(40 + 5 * k));
  const Out o = resync(grey, 320, 240, own().c.audio, own().c.sample_rate);
  int faces = 0;
  for (size_t k = 0; k < grey.size(); ++k) {
    faces += o.r[k].face;
    CHECK(o.frames[k] == grey[k]);
  }
  CHECK(faces == 0);
}

TEST(a_gap_in_the_speech_closes_the_mouth) {
  const Footage &f = own();
  // Silence over 1.2 s in the middle of the first sentence.
  std::vector<float> audio = f.c.audio;
  const int rate = f.c.sample_rate;
  const size_t a = size_t(1.0 * rate), b = size_t(2.2 * rate);
  std::fill(audio.begin() + long(a), audio.begin() + long(b), 0.0f);
  const Out o = resync(f.frames, f.c.options.width, f.c.options.height, audio, rate);
  int frames = 0, closed = 0;
  double worst = 0;
  for (int n = 30; n < 52; ++n) {  // 1.2-2.08 s: inside the gap, clear of smoothing
    if (!o.r[size_t(n)].face) continue;
    ++frames;
    const double op = lipsync::openness(o.lm[size_t(n)].data());
    worst = std::max(worst, op);
    closed += op < 0.03;
  }
  std::printf("    %d of %d frames in the gap closed (widest %.3f)\n", closed, frames, worst);
  CHECK(frames >= 20);
  CHECK(closed == frames);
}

// feather=false (the paper's direct substitution) reaches the re-sync: the
// compositor drew the feathered seam whatever the option said.
TEST(feather_off_pastes_the_mouth_with_a_hard_edge) {
  const Footage &f = own();
  std::vector<std::vector<uint8_t>> video(f.frames.begin(), f.frames.begin() + 25);
  SynthOptions hard = product();
  hard.feather = false;
  const Out soft = resync(video, f.c.options.width, f.c.options.height, f.c.audio, f.c.sample_rate);
  const Out edge = resync(video, f.c.options.width, f.c.options.height, f.c.audio, f.c.sample_rate, 700, hard);
  // Pixels the seam changes: in soft only part of the way, in edge wholly.
  long differ = 0, partial = 0;
  for (size_t n = 0; n < video.size(); ++n)
    for (size_t i = 0; i < video[n].size(); ++i) {
      const int in = video[n][i], s = soft.frames[n][i], e = edge.frames[n][i];
      if (s != e) ++differ;
      if (s != in && e != in && std::abs(s - in) < std::abs(e - in)) ++partial;
    }
  std::printf("    feather on against off: %ld values differ, %ld moved less of the way with the feather\n", differ, partial);
  CHECK(differ > 1000);
  CHECK(partial > differ / 4);
}

TEST_MAIN

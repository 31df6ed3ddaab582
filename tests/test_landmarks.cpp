// Automatic landmarks (dlib) on the virtual speaker, whose true landmarks are
// known: detection rate, accuracy, rejection of implausible fits, smoothing
// without lag, and clear errors.
#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "check.h"
#include "metrics.h"
#include "speechface/corpus/corpus.h"
#include "speechface/detect/face_tracker.h"
#include "speechface/error.h"

using namespace speechface;

namespace {

const corpus::Corpus &clip() {
  static const corpus::Corpus c = [] {
    corpus::CorpusOptions o;
    o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]};
    return corpus::make_corpus(o);
  }();
  return c;
}

double eye(const Eigen::VectorXd &s) { return std::hypot(s(72) - s(90), s(73) - s(91)); }

// Mean distance of points [a, b) over the eye-corner distance.
double error(const Eigen::VectorXd &s, const Eigen::VectorXd &t, int a, int b) {
  double e = 0;
  for (int i = a; i < b; ++i) e += std::hypot(s(2 * i) - t(2 * i), s(2 * i + 1) - t(2 * i + 1));
  return e / (b - a) / eye(t);
}

using metrics::openness;
using metrics::pearson;

}  // namespace

TEST(finds_the_virtual_face_in_every_frame_accurately) {
  double r_one = 0, e_one = 0;  // one fit's figures, against which five fits are checked
  for (int fits : {1, 5}) {
    const corpus::Corpus &c = clip();
    const int W = c.options.width, H = c.options.height;
    corpus::FaceRenderer r(W, H, c.options.eye_px, c.options.seed);
    TrackerOptions to;
    to.fits = fits;
    FaceTracker tracker(to);
    std::vector<uint8_t> rgb;
    LandmarkTrack track;
    track.n_points = 68;
    int found = 0;
    for (int n = 0; n < c.frames(); ++n) {
      r.render(c.states[size_t(n)], c.shapes[size_t(n)], rgb);
      const FitResult f = tracker.track(rgb.data(), W, H, size_t(W) * 3);
      found += f.status == FitStatus::Ok;
      track.shapes.push_back(f.status == FitStatus::Ok ? f.shape : Eigen::VectorXd());
      track.times.push_back(n / 25.0);
    }
    const LandmarkTrack raw = track;
    smooth_track(track);
    double e_all = 0, e_mouth = 0, e_raw_mouth = 0;
    std::vector<double> o_true, o_det, o_raw;
    int m = 0;
    for (int n = 0; n < c.frames(); ++n) {
      if (track.shapes[size_t(n)].size() == 0) continue;
      e_all += error(track.shapes[size_t(n)], c.shapes[size_t(n)], 0, 68);
      e_mouth += error(track.shapes[size_t(n)], c.shapes[size_t(n)], 48, 68);
      e_raw_mouth += error(raw.shapes[size_t(n)], c.shapes[size_t(n)], 48, 68);
      o_true.push_back(openness(c.shapes[size_t(n)]));
      o_det.push_back(openness(track.shapes[size_t(n)]));
      o_raw.push_back(openness(raw.shapes[size_t(n)]));
      ++m;
    }
    std::printf("  %d fit%s: %s\n", fits, fits > 1 ? "s" : "", tracker.stats().to_string().c_str());
    std::printf("  mean error / eye distance: all points %.3f, mouth %.3f (unsmoothed %.3f)\n", e_all / m,
                e_mouth / m, e_raw_mouth / m);
    std::printf("  mouth openness vs truth: r = %.3f smoothed, %.3f unsmoothed\n", pearson(o_true, o_det),
                pearson(o_true, o_raw));
    CHECK(found >= int(0.98 * c.frames()));
    CHECK(tracker.stats().detections < c.frames() / 4);  // tracking, not detecting every frame
    CHECK(e_mouth / m < 0.08);
    CHECK(pearson(o_true, o_det) > 0.8);
    if (fits == 1) {
      r_one = pearson(o_true, o_raw);
      e_one = e_raw_mouth / m;
    } else {  // averaged fits: no worse than one, before any smoothing
      CHECK(pearson(o_true, o_raw) >= r_one - 0.005);
      CHECK(e_raw_mouth / m <= e_one + 0.002);
    }
  }
}

TEST(rejects_frames_with_no_face_or_a_tiny_one) {
  FaceTracker tracker;
  std::vector<uint8_t> grey(320 * 240 * 3, 128);
  const FitResult r = tracker.track(grey.data(), 320, 240, 320 * 3);
  CHECK(r.status == FitStatus::NoFace && r.shape.size() == 0);
  // A face the detector finds but smaller than the caller's minimum.
  corpus::FaceState st;
  const Eigen::VectorXd shape = corpus::face_landmarks(st, 320, 320, 88.0);
  corpus::FaceRenderer renderer(320, 320, 88.0, 7);
  std::vector<uint8_t> rgb;
  renderer.render(st, shape, rgb);
  TrackerOptions to;
  to.min_eye_px = 150;
  FaceTracker t2(to);
  const FitResult s = t2.track(rgb.data(), 320, 320, 320 * 3);
  std::printf("  88 px face with a 150 px minimum: %s\n", to_string(s.status));
  CHECK(s.status == FitStatus::TooSmall);
  CHECK(t2.stats().ok == 0 && t2.stats().too_small == 1);
}

TEST(a_still_face_gives_still_landmarks) {
  // The same picture 40 times, at a few head positions: the landmarks must
  // not move. (When the detector's search region followed each frame's
  // landmarks, the box it gave the shape predictor fed back into the next
  // region, and a still closed mouth read 0.012-0.032 open in a three-frame
  // cycle, around the 0.03 that counts as closed.)
  for (int fits : {1, 5})
    for (double tx : {0.0, -13.0, 21.0}) {
      corpus::FaceRenderer renderer(320, 320, 88.0, 7);
      corpus::FaceState st;
      st.tx = tx;
      std::vector<uint8_t> rgb;
      renderer.render(st, corpus::face_landmarks(st, 320, 320, 88.0), rgb);
      TrackerOptions o;
      o.fits = fits;
      FaceTracker t(o);
      Eigen::VectorXd first;
      double worst = 0, lo = 1e9, hi = -1e9;
      int ok = 0;
      for (int n = 0; n < 40; ++n) {
        const FitResult f = t.track(rgb.data(), 320, 320, 320 * 3);
        if (f.status != FitStatus::Ok) continue;
        ++ok;
        if (first.size() == 0) first = f.shape;
        worst = std::max(worst, (f.shape - first).reshaped(2, 68).colwise().norm().maxCoeff());
        lo = std::min(lo, openness(f.shape));
        hi = std::max(hi, openness(f.shape));
      }
      std::printf("  %d fit%s, head at %+.0f px: %d of 40 frames, largest landmark motion %.2f px, openness %.4f-%.4f\n",
                  fits, fits > 1 ? "s" : "", tx, ok, worst, lo, hi);
      CHECK(ok == 40);
      CHECK(worst <= 0.5);
      CHECK(hi - lo < 0.003);
    }
}

TEST(a_sudden_jump_is_rejected_once_then_followed) {
  // The head moves 60 px (0.7 eye distances) between two frames, as at a cut:
  // that frame is left out, the next one at the new place is accepted.
  corpus::FaceRenderer renderer(320, 320, 88.0, 7);
  FaceTracker t;
  std::vector<uint8_t> rgb;
  std::vector<FitStatus> got;
  for (int n = 0; n < 4; ++n) {
    corpus::FaceState st;
    st.tx = n < 2 ? -30.0 : 30.0;
    renderer.render(st, corpus::face_landmarks(st, 320, 320, 88.0), rgb);
    got.push_back(t.track(rgb.data(), 320, 320, 320 * 3).status);
  }
  std::printf("  statuses: %s, %s, %s, %s\n", to_string(got[0]), to_string(got[1]), to_string(got[2]),
              to_string(got[3]));
  CHECK(got[0] == FitStatus::Ok && got[1] == FitStatus::Ok);
  CHECK(got[2] == FitStatus::Jump);
  CHECK(got[3] == FitStatus::Ok);
}

TEST(smoothing_has_no_lag_and_keeps_mouth_peaks) {
  // A mouth opening and closing in 6 frames (a fast syllable), plus jitter.
  LandmarkTrack t;
  t.n_points = 68;
  const Eigen::VectorXd base = corpus::face_landmarks(corpus::FaceState{}, 320, 320, 88.0);
  for (int n = 0; n < 40; ++n) {
    Eigen::VectorXd s = base;
    const double open = n >= 17 && n <= 23 ? 20.0 * std::sin(M_PI * (n - 17) / 6.0) : 0.0;
    for (int p = 56; p <= 59; ++p) s(2 * p + 1) += open;  // lower outer lip
    for (int p = 65; p <= 67; ++p) s(2 * p + 1) += open;  // lower inner lip
    s(2 * 57) += (n % 2 ? 0.6 : -0.6);                   // jitter
    t.shapes.push_back(s);
    t.times.push_back(n / 25.0);
  }
  const LandmarkTrack raw = t;
  smooth_track(t);
  // Peak at frame 20 in both; the peak height kept to within 10 %.
  int peak = 0;
  for (int n = 1; n < 40; ++n)
    if (t.shapes[size_t(n)](2 * 66 + 1) > t.shapes[size_t(peak)](2 * 66 + 1)) peak = n;
  const double kept = (t.shapes[20](2 * 66 + 1) - base(2 * 66 + 1)) / (raw.shapes[20](2 * 66 + 1) - base(2 * 66 + 1));
  const double jitter = std::abs(t.shapes[5](2 * 57) - t.shapes[6](2 * 57));
  std::printf("  peak at frame %d (true 20), height kept %.2f, jitter 1.2 -> %.2f px\n", peak, kept, jitter);
  CHECK(peak == 20);
  CHECK(kept > 0.9);
  CHECK(jitter < 0.6);
  CHECK_THROWS_WITH(smooth_track(t, 4, 9), "odd");
}

// landmark_video tracks a long video's two halves on two threads: the same
// landmarks and counts as one pass, and a frozen picture across the split is
// still one run, left out.
TEST(two_halves_on_two_threads_give_the_landmarks_of_one_pass) {
  corpus::CorpusOptions o;
  o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1], corpus::heldout_sentences()[2]};
  o.width = o.height = 240;
  o.eye_px = 60;
  const corpus::Corpus c = corpus::make_corpus(o);
  const std::string path = "test-landmarks-halves.avi";
  corpus::FaceRenderer r(o.width, o.height, o.eye_px, o.seed);
  const int frames = c.frames(), split = (frames / 2 / 10) * 10;  // where landmark_video splits
  {
    cv::VideoWriter vw(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25, cv::Size(o.width, o.height));
    CHECK(vw.isOpened());
    std::vector<uint8_t> rgb;
    cv::Mat bgr;
    for (int n = 0; n < frames; ++n) {
      // Frames split-10 .. split+9 repeat frame split-10's picture: frozen across the split.
      const int m = n >= split - 10 && n < split + 10 ? split - 10 : n;
      r.render(c.states[size_t(m)], c.shapes[size_t(m)], rgb);
      cv::cvtColor(cv::Mat(o.height, o.width, CV_8UC3, rgb.data()), bgr, cv::COLOR_RGB2BGR);
      vw.write(bgr);
    }
  }
  TrackerOptions one, two;
  one.threads = 1;
  const VideoLandmarks a = landmark_video(path, one), b = landmark_video(path, two);
  std::remove(path.c_str());
  bool same = a.track.shapes.size() == b.track.shapes.size() && a.track.times == b.track.times;
  for (size_t k = 0; same && k < a.track.shapes.size(); ++k) same = a.track.shapes[k] == b.track.shapes[k];
  std::printf("  %d frames, split at %d: one pass %s; two halves %s; landmarks %s\n", frames, split,
              a.stats.to_string().c_str(), b.stats.to_string().c_str(), same ? "identical" : "DIFFER");
  CHECK(frames >= 200);
  CHECK(same);
  CHECK(a.stats.ok == b.stats.ok && a.stats.frozen == b.stats.frozen && a.stats.detections == b.stats.detections &&
        a.stats.frames == b.stats.frames && b.stats.frames == frames);
  CHECK(b.stats.frozen == 19);  // the run's frames after its first
}

TEST(a_bad_number_of_fits_is_a_clear_error) {
  for (int fits : {0, 6, -1}) {
    TrackerOptions o;
    o.fits = fits;
    const std::string want = "fits must be 1-5, got " + std::to_string(fits);
    CHECK_THROWS_WITH(FaceTracker{o}, want.c_str());
  }
}

TEST(a_missing_model_file_is_a_clear_error) {
  TrackerOptions o;
  o.predictor = "/nonexistent/shape_predictor.dat";
  CHECK_THROWS_WITH(FaceTracker{o}, "/nonexistent/shape_predictor.dat");
  CHECK_THROWS_WITH(landmark_video("/nonexistent.mp4"), "no such file");
}

TEST_MAIN

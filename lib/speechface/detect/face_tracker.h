// speechface: automatic 68-point iBUG landmarks for video, with dlib.
//
// FaceTracker finds the face of one speaker in consecutive frames: dlib's HOG
// frontal face detector (on a downscaled grey image) locates it, dlib's
// 68-point shape predictor (an ensemble of regression trees, Kazemi and
// Sullivan 2014; the model file Debian's libdlib-data ships) fits the
// landmarks. Between full detections the detector looks only in the region
// around the previous face, scaled down to the face's size (a few ms, and a
// confirmation that a face is still there: the shape predictor alone fits a
// face into any box); the region stays put while the face stays well inside
// it, so that a still face gets still landmarks. The whole frame is searched
// every `redetect_interval` frames, when a fit looks wrong, or when the face
// was lost. With `fits` > 1 the predictor fits the face from that many boxes
// a little apart and the shapes are averaged: less dependence on where the
// detector put its box, and sub-pixel landmarks. Each fit is checked: a shape
// whose proportions are not a face's ("collapsed") or that jumps further from
// the previous frame than a head moves in one frame ("jump") is rejected.
//
// smooth_track() then removes the predictor's frame-to-frame jitter offline,
// with a zero-lag filter (centred Savitzky-Golay, quadratic), short on the
// mouth so fast lip motion keeps its peaks, longer on the rigid points.
//
// Streaming use (tracking a target face for lip re-synching) calls track()
// per frame; training calls landmark_video() which also smooths.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "speechface/geometry/landmark_io.h"

namespace speechface {

struct TrackerOptions {
  // dlib's 68-point model; empty = $SPEECHFACE_SHAPE_PREDICTOR, else Debian's
  // /usr/share/dlib/shape_predictor_68_face_landmarks.dat.
  std::string predictor;
  int redetect_interval = 10;    // full detection at least every N frames
  int detect_max_side = 400;     // the detector sees the frame scaled to at most this (pixels)
  double min_eye_px = 20.0;      // faces with a smaller eye-corner distance are "too small"
  double max_jump = 0.35;        // mean landmark motion per frame / eye-corner distance
  int mouth_window = 5;          // smooth_track windows used by landmark_video (odd; 1 = off)
  int rigid_window = 9;
  int threads = 2;               // landmark_video: a video of 200 frames or more in this many parts (1 or 2)
  // Shape fits a frame, 1-5, averaged: from the detector's box, then shifted
  // by 3 % of its width right, left, down, up. 5 costs about 2.4 times the
  // tracking time of 1 (docs/quality.md, "A still face reads still").
  int fits = 1;
};

// The fits where accuracy matters more than time: training from footage and
// measuring a mouth (speechface-eval, speechface-resync --stats).
constexpr int kSteadyFits = 5;

enum class FitStatus { Ok, NoFace, TooSmall, Collapsed, Jump };
const char *to_string(FitStatus s);

struct FitResult {
  FitStatus status = FitStatus::NoFace;
  Eigen::VectorXd shape;         // 136 values (x0, y0, ...) in frame pixels when status == Ok
  bool detected = false;         // the detector ran for this frame
};

struct TrackerStats {
  int frames = 0, ok = 0, no_face = 0, too_small = 0, collapsed = 0, jump = 0, detections = 0;
  // Set by landmark_video, not by the tracker: frames with a face that were
  // left out because the picture froze (video/frozen.h).
  int frozen = 0;
  std::string to_string() const;
};

class FaceTracker {
public:
  // Throws Error when the shape predictor cannot be loaded (naming the file).
  explicit FaceTracker(const TrackerOptions &opt = {});
  ~FaceTracker();
  FaceTracker(const FaceTracker &) = delete;
  FaceTracker &operator=(const FaceTracker &) = delete;

  // One frame, RGB8 with the given row stride. Frames are taken to follow
  // each other; reset() before an unrelated frame.
  FitResult track(const uint8_t *rgb, int width, int height, size_t stride);
  // The same for a grey frame (8 bits a pixel), which the tracker works on.
  FitResult track_grey(const uint8_t *grey, int width, int height, size_t stride);
  // Loads the shape predictor ahead of time (1-2 s): trackers made while the
  // handle is held share it and start at once. Throws Error like the constructor.
  static std::shared_ptr<const void> preload(const TrackerOptions &opt = {});
  void reset();
  const TrackerStats &stats() const { return stats_; }

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TrackerStats stats_;
};

// Zero-lag smoothing of a landmark track, per run of consecutive frames with
// a face: window `mouth_window` (odd) on the mouth points (48-67),
// `rigid_window` on the others. Runs shorter than a window are left as they are.
void smooth_track(LandmarkTrack &track, int mouth_window = 5, int rigid_window = 9);

// Landmarks of a whole video (any format OpenCV decodes): tracks, smooths,
// and returns one shape per frame (empty where no face was accepted).
// progress(fraction) is called now and then. Throws Error for a video that
// cannot be opened.
//
// A picture repeated exactly for frozen_run_frames(fps) frames or more is
// left out after its first frame (counted in stats.frozen): the video froze
// there, or its frame size changed mid-stream (video/frozen.h).
struct VideoLandmarks {
  LandmarkTrack track;
  TrackerStats stats;
  int width = 0, height = 0;
  double fps = 0;
};
VideoLandmarks landmark_video(const std::string &path, const TrackerOptions &opt = {},
                              const std::function<void(double)> &progress = nullptr);

}  // namespace speechface

// Frozen video: a camera never gives two identical frames, so a picture
// repeated exactly for half a second or more means the video froze there (a
// dropped video call), or its frame size changed mid-stream, which OpenCV's
// reader cannot follow: it keeps returning the last frame of the first size.
// One watch for the three readers of footage: landmarking
// (detect/face_tracker), training with given landmarks (train/footage) and
// speechface-resync.
#pragma once

#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>

namespace speechface {

// How many repeats make a frozen run: half a second, and at least 3 frames.
inline int frozen_run_frames(double fps) { return fps > 6 ? int(std::ceil(0.5 * fps)) : 3; }

class RepeatWatch {
 public:
  explicit RepeatWatch(double fps) : run_(frozen_run_frames(fps)) {}

  // The next frame, in order; returns how many frames in a row before it
  // showed the same picture (0: it differs from the previous one).
  int see(const cv::Mat &frame) {
    const bool same = !prev_.empty() && frame.size() == prev_.size() && frame.type() == prev_.type() &&
                      frame.isContinuous() && prev_.isContinuous() &&
                      std::memcmp(frame.data, prev_.data, frame.total() * frame.elemSize()) == 0;
    repeats_ = same ? repeats_ + 1 : 0;
    frame.copyTo(prev_);
    return repeats_;
  }
  // The frame just seen ends a run long enough to be frozen video.
  bool frozen() const { return repeats_ >= run_; }
  // The frame just seen makes the run frozen (true once per run).
  bool became_frozen() const { return repeats_ == run_; }
  int repeats() const { return repeats_; }
  int run() const { return run_; }
  // The next frame does not follow the last one seen (a seek).
  void forget() {
    prev_.release();
    repeats_ = 0;
  }

 private:
  cv::Mat prev_;
  int repeats_ = 0;
  int run_;
};

}  // namespace speechface

// speechface: where the speech sits against the picture in training footage.
//
// The paper pairs each video frame with the speech of its own time (section
// 4.4). Footage whose audio track is offset from its picture (a webcam's
// or a screen recorder's delay, an edit that slid the track) teaches the
// model a mouth that follows the wrong moment of speech: each frame's
// features then describe a neighbouring frame's mouth, the mapping learns
// less, and every synthesised mouth carries the offset.
//
// The offset is found the way lip-sync checkers (SyncNet, Chung and Zisserman
// 2016) find it: the lag at which the speech best predicts the mouth. Here
// the predictor is a ridge regression from one frame's MFCCs to the tracked
// openness (neighbouring frames as well would blur the lags into each other),
// fitted on one half of the footage and scored on the other (both ways), at
// each lag of up to ±kMaxLagS. A real
// mouth moves a little before its sound: in footage whose speech is in step,
// the speech predicts the mouth best about kNaturalLagS on (one frame at 25
// fps, on the development set's two long footages), not at 0. The offset is
// the peak's distance from that lag, and only a peak that beats the natural
// lag's r by a clear margin, two or more frames away, counts as one.
#pragma once

#include <vector>

#include <Eigen/Dense>

#include "speechface/audio/mfcc.h"

namespace speechface {

struct SpeechOffset {
  static constexpr double kMaxLagS = 0.32;   // lags searched, either way
  static constexpr int kMinFrames = 300;     // fewer frames with a face: not measured ...
  static constexpr double kMinSeconds = 12;  // ... nor fewer than this long (neighbouring frames of a
                                             // high frame rate tell little apart)
  static constexpr double kMargin = 0.1;     // the peak's r over lag 0's for an offset
  static constexpr double kMinR = 0.25;      // ... and the peak's own r
  static constexpr int kMinLag = 2;          // ... at least this many frames from the natural lag
  static constexpr double kNaturalLagS = 0.04;  // how far the speech follows its mouth in step

  bool measured = false;   // enough frames with a face and speech
  int lag = 0;             // frames: the speech at t + lag predicts the mouth at t best
  int natural = 0;         // frames: the lag of speech in step (kNaturalLagS at the footage's rate)
  double r_best = 0;       // the cross-validated r at lag
  double r_natural = 0;    // ... and at the natural lag
  std::vector<double> r;   // per lag, -max_lag .. max_lag
  int max_lag = 0;
  // Frames the speech is late by (negative: early): lag - natural.
  int offset() const { return lag - natural; }
  // The peak is an offset: it beats the natural lag by kMargin and lies kMinLag frames or more from it.
  bool clear() const;
};

// in: per video frame, the speech features (any fixed dimension; frames
// beyond the footage's, and frames with a non-finite openness, are not used)
// and the mouth's openness (NaN: no face); max_lag, natural and min_frames in frames.
SpeechOffset measure_speech_offset(const std::vector<Eigen::VectorXf> &features, const std::vector<double> &openness,
                                   int max_lag, int natural, int min_frames = SpeechOffset::kMinFrames);

// The same from a sequence's speech (mono, at `rate`) and its frames' openness:
// the features are the MFCCs `opt` makes at the footage's frame rate fps_n/fps_d,
// the lags are kMaxLagS and natural_s (seconds) in its frames, and it needs
// kMinFrames frames with a face and kMinSeconds of them.
SpeechOffset measure_speech_offset(const std::vector<float> &audio, int rate, const MfccOptions &opt, int fps_n,
                                   int fps_d, const std::vector<double> &openness,
                                   double natural_s = SpeechOffset::kNaturalLagS);

// The frames with a face the measure needs at fps_n/fps_d: kMinFrames, and kMinSeconds of them.
int speech_offset_min_frames(int fps_n, int fps_d);

// The speech moved earlier by `samples` (a positive count drops the first
// samples: speech that came late; a negative one puts silence before it).
// The length changes by the same count.
std::vector<float> shift_speech(const std::vector<float> &audio, long samples);

}  // namespace speechface

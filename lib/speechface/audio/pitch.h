// speechface: the voice's pitch, one estimate per video frame, for telling
// whose voice it is (synth/motion.h, VoiceMatch).
//
// YIN (de Cheveigné and Kawahara, "YIN, a fundamental frequency estimator for
// speech and music", JASA 2002), its steps 2-5: the difference function
// d(τ) = Σ_j (x_j - x_{j+τ})² over a window of W samples (eq. (6)), its
// cumulative mean normalised form d'(τ) = d(τ) / ((1/τ) Σ_{k<=τ} d(k))
// (eq. (8)), the first τ whose d' falls under an absolute threshold, followed
// down to its local minimum, and parabolic interpolation there. A frame with
// no d' under the threshold has no clear period and gives 0: unvoiced
// sounds, noise, silence. Only the frames a period is clear in count, so
// the voice's pitch is a statistic of its voiced speech, not of every frame.
//
// The pitch is a speaker's most telling long-term trait that a microphone
// and a room do not change: a spectrum's mean (VoiceMatch's cepstral
// distance) moves with the channel, the pitch does not.
//
// Thread safety: one object per stream; estimate() uses its own scratch.
#pragma once

#include <vector>

namespace speechface {

class Pitch {
public:
  static constexpr double kMinHz = 60, kMaxHz = 400;  // the speaking voices of men, women and children
  static constexpr double kWindowS = 0.02;            // W: two periods at 100 Hz
  // The absolute threshold on d'. YIN's paper uses 0.1-0.15 for clean
  // recordings; at 0.25 the development set's anchor has 1.4 times as many
  // frames with a period as at 0.15 (580 against 420 of 1188), and the same
  // mean pitch within 1 % (docs/experiments/2026-12-25-voice-pitch.md).
  static constexpr double kThreshold = 0.25;

  // rate: the samples' rate in Hz (at least 8000).
  explicit Pitch(int rate);
  // Samples estimate() reads: the window and the longest period past it.
  int span() const { return w_ + tmax_ + 1; }
  // The F0 in Hz of span() samples, or 0 when no period is clear.
  double estimate(const float *x);

private:
  int rate_, w_, tmin_, tmax_;
  std::vector<double> d_;  // d(τ), then d'(τ), τ = 0 .. tmax + 1
};

}  // namespace speechface

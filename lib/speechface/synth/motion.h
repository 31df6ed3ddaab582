// speechface: motion from any voice, at the speaker's own range (issue 27,
// docs/how-it-works.md, "Motion from any voice").
//
// The paper couples one voice with one face: a footage model learns from 30 s
// of one person's speech how that person's mouth moves, and cannot learn from
// it how any other voice moves a mouth. The default model learnt that from
// many voices. A footage model trained with a stage (TrainOptions::
// motion_stage) carries the default model's speech -> shape mapping without
// its textures (SharedMotion), and per mouth feature (openness, width) the
// quantiles of that stage's output over the speaker's training speech and of
// the speaker's own tracked mouth over the same frames. At synthesis:
//   1. the stage runs alongside on the same speech (its own features, gate,
//      clusters, rest pose and smoothing) and gives its mouth's features;
//   2. each is mapped through the quantiles onto the speaker's own range:
//      the stage's q-th quantile becomes the speaker's q-th (variance and
//      pauses preserved: the stage's closed mouth becomes the speaker's);
//   3. each node's c moves, by the share w (SynthOptions::shared_motion), the
//      most probable way that gives its mouth those features:
//      c += w Dm (f* - f(c)), f(c) = f0 + G c (Model::Derived). Everything the
//      features do not say (the face around the mouth, the teeth with an
//      opening) stays the speaker's own model's.
#pragma once

#include <memory>

#include "speechface/model/model.h"

namespace speechface {

class Synthesizer;
struct SynthOptions;
struct FrameInfo;

// The mouth's features of a 2N shape (any pixels or units): the mean
// inner-lip gap and the mouth corners' distance, each over the eye-corner
// distance. NaN where the scheme lacks the points or the eyes coincide.
void motion_features(const float *shape, const LandmarkScheme &sch, float f[SharedMotion::kFeatures]);
void motion_features(const double *shape, const LandmarkScheme &sch, float f[SharedMotion::kFeatures]);

// The stage made from a full model (the default): the same speech model,
// clusters, shapes and rest poses, with texture frames of a few pixels and
// zero textures, a 64-pixel frame and no kept frames. It shapes exactly as the
// full model does; its pixels mean nothing.
Model motion_stage(const Model &full);

// The stage's mouth features (kFeatures per frame) for `frames` video frames
// of one sequence's speech (mono, full scale), as the synthesiser runs it.
std::vector<float> stage_features(std::shared_ptr<const Model> stage, const std::vector<float> &audio, int rate,
                                  int fps_n, int fps_d, long frames);
// kQuantiles quantiles (0, 1/64, ..., 1) of the finite values.
std::vector<float> quantiles(std::vector<float> values);
// x through the quantile map: the value with x's rank among `from` in `to`
// (piecewise linear; ties in `from` take the mean of their span in `to`; the
// ends clamp).
float map_quantile(const float *from, const float *to, float x);

// Whose voice is it: the running mean of the voiced MFCC frames (energy within
// 30 dB of the running peak; the first kWindow frames averaged, then an
// exponential average over kWindow), against the speaker's training voice,
// d = mean over the cepstral coefficients (not c0) of ((m - μ) / σ)²: a
// long-term spectral distance, the simplest of speaker verification's
// measures. It tells voices apart, and a voice recorded elsewhere from the
// speaker's own, only roughly (docs/quality.md).
// own_share() is 1 up to kOwnBelow times the training speech's own 95th
// percentile after as many frames of voice (ref; held out: each half of the
// training voice against the other's statistics), 0 from kOtherAbove times
// it, linear between: a voice is taken for the speaker's own until it is
// heard not to be, and the first second of anyone's voice is too short to
// tell.
// The voice's pitch (audio/pitch.h, where the model knows the training
// voice's) tells it too, and sooner: the running geometric mean of the F0
// over the counted frames with a clear period, averaged as the cepstra are,
// against the training voice's, in semitones. The channel does not move it,
// and voices an octave apart (most men's and women's) are 8-12 semitones
// apart where their spectra can look alike. pitch_own_share() is 1 up to
// kPitchOwnBelow semitones, 0 from kPitchOtherAbove, linear between, once
// kPitchFrames such frames are heard; the share of the own mapping is the
// smaller of the two tests': either may say the voice is another's.
// Nothing is allocated after construction.
class VoiceMatch {
public:
  static constexpr int kWindow = SharedMotion::kVoiceWindow;
  static constexpr double kGateDb = 30;  // frames this far below the running peak do not count
  // In units of the training speech's own spread (its held-out 95th
  // percentile): at or below kOwnBelow the voice is the speaker's, at or
  // above kOtherAbove another's (chosen on the development set's tuning part,
  // docs/experiments/2026-12-21-shared-motion.md).
  static constexpr double kOwnBelow = 1.0, kOtherAbove = 2.0;
  // The pitch's (semitones; chosen on the development set's tuning part:
  // docs/experiments/2026-12-25-voice-pitch.md). Half a second of voice
  // holds about 12 frames with a clear period.
  static constexpr int kPitchFrames = 12;
  static constexpr double kPitchOwnBelow = 3.0, kPitchOtherAbove = 5.0;
  VoiceMatch(int dims, double fps);
  // One MFCC frame and its F0 (0: no clear period); true when it counted
  // (voiced, within the gate).
  bool add(const float *mfcc, bool voiced, double f0_hz = 0);
  // Needs the speaker's statistics.
  double distance(const VecF &mean, const VecF &sd) const;
  static double own_share(double d, double ref);
  // |12 log2(m / own_hz)|, m the running geometric mean F0; NaN before
  // kPitchFrames frames with a clear period.
  double pitch_semitones(double own_hz) const;
  static double pitch_own_share(double semitones);
  long frames() const { return n_; }
  long pitch_frames() const { return np_; }
  void reset();

private:
  std::vector<double> m_;
  long n_ = 0;
  double lp_ = 0;  // the running mean of log2 F0
  long np_ = 0;
  double peak_ = -1e30, decay_ = 0;
};

// The stage at synthesis: push the same audio as the synthesiser; next()
// gives each frame's target features in order.
class MotionStage {
public:
  // Throws Error when the model has no stage.
  MotionStage(const Model &m, const SynthOptions &opt, int rate, int fps_n, int fps_d);
  ~MotionStage();
  void push(const float *samples, size_t n);
  void finish();
  void reset();
  // Frames up to (not including) this one can be given.
  long frames_available();
  long long latency_samples() const;
  // The next frame's features mapped onto the speaker's range.
  void next(float target[SharedMotion::kFeatures]);
  // One MFCC frame of the speech and its F0 (0: none), in order: whose voice it is.
  void hear(const float *mfcc, bool voiced, double f0_hz) { voice_.add(mfcc, voiced, f0_hz); }
  // Whether the stage listens to the pitch: the model knows its speaker's
  // and the share is chosen by whose voice it is.
  bool hears_pitch() const { return pitch_; }
  // How much of the motion is the speaker's own mapping's (1 - the stage's):
  // 1 for the speaker's own voice, 0 for another's, as heard so far.
  double own_share() const;
  // The same for the next frame, moving at most a kShareRampS-th of the way
  // a second: a verdict that changes at once (the pitch's, once it has heard
  // enough) would otherwise jump the mouth from one mapping's to the other's
  // within a frame. Call once per frame, in order.
  static constexpr double kShareRampS = 0.25;
  double next_own_share();

private:
  const Model &m_;
  bool voice_range_, pitch_;
  VoiceMatch voice_;
  double own_ = 1.0, step_;  // next_own_share()'s last value, its largest step a frame
  std::unique_ptr<Synthesizer> syn_;
  std::unique_ptr<FrameInfo> info_;
};

}  // namespace speechface

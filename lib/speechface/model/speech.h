// speechface: from MFCC frames to speech parameters s (paper eqs. (4)-(5)).
//
// SpeechPipeline is the one place where MFCC frames become the vectors the
// model sees, so training and synthesis cannot drift apart:
//   MFCC f_n -> level normalisation and silence gate -> normalisation (none |
//   running CMVN) -> context stacking
//   a_n = [f_{n-k}; ...; f_{n+k}] (edges replicate the first/last frame)
//   -> s_n = P_a^T (a_n - ā)   (eq. (5))
// It is streaming: push one normalised frame, pull the frames whose context is
// complete; it delays by `context` frames. Allocation-free after construction.
#pragma once

#include <vector>

#include "speechface/model/model.h"

namespace speechface {

class SpeechPipeline {
public:
  // features/stats: the model's feature options and training statistics;
  // pca: may be null while training (then only stacked vectors a are produced).
  SpeechPipeline(const FeatureOptions &features, const VecF &feat_mean, const VecF &feat_sd, float speech_level,
                 double fps, const PcaF *pca);

  int frame_dim() const { return fd_; }
  int input_dim() const { return fd_ * (2 * k_ + 1); }
  int delay() const { return k_; }

  // in: one MFCC frame (frame_dim values).
  // voiced: the voice activity detector's decision for this frame
  // (FrameFeatures::voiced); an unvoiced frame is silence when the gate is on.
  void push(const float *mfcc, bool voiced = true);
  // No more frames: the last `delay()` frames become available.
  void finish();
  int ready() const;
  // out: a (input_dim values) and, with a PCA, s (n_s values; may be null).
  // Returns true when the silence gate made the (centre) frame silent.
  bool pull(float *a, float *s);
  void reset();

private:
  FeatureOptions opt_;
  int fd_, k_;
  VecF mean0_, var0_;
  VecF mean_, var_;
  float alpha_;
  float level0_, level_, decay_, gate_, silence_c0_, noise_margin_, speech_margin_;
  long hold_frames_;        // speech_hold_s in frames; 0 = no hold rule
  long since_speech_ = 0;   // frames since the last one speech_margin_db over the floor
  std::vector<float> recent_c0_;  // the last floor_window frames' smoothed c0 (a ring): the noise floor is their minimum
  std::vector<float> raw_c0_;     // the last few frames' c0 (a ring), averaged into recent_c0_
  long n_c0_ = 0;
  std::vector<float> g_;  // the gated, level-normalised frame
  const PcaF *pca_;
  std::vector<float> ring_;  // (2k+1) frames, circular by absolute index
  std::vector<char> gated_;  // per ring slot: the gate made that frame silent
  long pushed_ = 0, pulled_ = 0;
  bool finished_ = false;
  VecF a_;
};

}  // namespace speechface

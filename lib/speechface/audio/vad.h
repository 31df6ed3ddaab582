// speechface: voice activity, WebRTC's detector (a Gaussian mixture over six
// sub-band energies, one decision per 10 ms), as a second silence gate.
//
// The level gate (model/speech.cpp) passes any sound a few dB over the noise
// floor; in real recordings that includes breaths, clicks and rustle in the
// pauses, which opened the mouth. The detector tells them from speech by
// their spectra (docs/quality.md, "A voice activity detector"). Blocks of
// 10 ms at the analysis rate (8, 16, 32 or 48 kHz) are classified as the
// samples arrive; a video frame is voiced when any block overlapping
// [t - 20 ms, t + 10 ms] is, t being its time.
//
// Thread safety: one object per stream, used by one thread at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace speechface {

class VoiceActivity {
public:
  // level 1-4: WebRTC's likelihood very low, low, moderate, high (a higher
  // level calls more sound voice). Throws Error for another level or a rate
  // the detector does not take.
  VoiceActivity(int level, int rate);
  ~VoiceActivity();
  VoiceActivity(const VoiceActivity &) = delete;
  VoiceActivity &operator=(const VoiceActivity &) = delete;

  // Appends samples at the analysis rate, in [-1, 1].
  void push(const float *samples, size_t n);
  // Whether any block overlapping samples [from, to) and ending by sample
  // `complete` was voiced. Only such blocks are asked about, so the answer
  // does not depend on how the input was split; with none of them
  // classified (the input ended), the answer is voiced: the level gate alone
  // decides there.
  bool voiced(long long from, long long to, long long complete) const;
  // Decisions before sample `from` are no longer needed.
  void forget_before(long long from);
  void reset();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace speechface

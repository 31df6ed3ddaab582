#include "speechface/audio/vad.h"

#include <algorithm>
#include <string>

#include <webrtc/modules/audio_processing/include/audio_processing.h>

#include "speechface/error.h"

namespace speechface {

struct VoiceActivity::Impl {
  int level, rate, block;
  std::unique_ptr<webrtc::AudioProcessing> apm;
  std::vector<float> pending, out;  // the block being filled; ProcessStream's output (unused)
  std::vector<char> decisions;      // one per block, from block first_
  long long first = 0;              // block index of decisions[0]

  void start() {
    apm.reset(webrtc::AudioProcessing::Create());
    if (!apm) throw Error("voice activity detector: cannot be created");
    webrtc::VoiceDetection *vd = apm->voice_detection();
    if (vd->Enable(true) != 0 || vd->set_frame_size_ms(10) != 0 ||
        vd->set_likelihood(webrtc::VoiceDetection::Likelihood(level - 1)) != 0)
      throw Error("voice activity detector: cannot be configured");
    pending.clear();
    decisions.clear();
    first = 0;
  }
};

VoiceActivity::VoiceActivity(int level, int rate) : impl_(new Impl) {
  if (level < 1 || level > 4) throw Error("voice activity level must be 1-4, not " + std::to_string(level));
  if (rate != 8000 && rate != 16000 && rate != 32000 && rate != 48000)
    throw Error("voice activity detection needs an analysis rate of 8, 16, 32 or 48 kHz, not " + std::to_string(rate));
  impl_->level = level;
  impl_->rate = rate;
  impl_->block = rate / 100;
  impl_->pending.reserve(size_t(impl_->block));
  impl_->out.resize(size_t(impl_->block));
  impl_->decisions.reserve(256);
  impl_->start();
}

VoiceActivity::~VoiceActivity() = default;

void VoiceActivity::push(const float *samples, size_t n) {
  Impl &s = *impl_;
  const webrtc::StreamConfig cfg(s.rate, 1);
  for (size_t i = 0; i < n;) {
    const size_t m = std::min(n - i, size_t(s.block) - s.pending.size());
    s.pending.insert(s.pending.end(), samples + i, samples + i + m);
    i += m;
    if (s.pending.size() == size_t(s.block)) {
      const float *src[1] = {s.pending.data()};
      float *dst[1] = {s.out.data()};
      const bool ok = s.apm->ProcessStream(src, cfg, cfg, dst) == 0;
      // A block the detector cannot process is voiced: the level gate decides.
      s.decisions.push_back(char(!ok || s.apm->voice_detection()->stream_has_voice()));
      s.pending.clear();
    }
  }
}

bool VoiceActivity::voiced(long long from, long long to, long long complete) const {
  const Impl &s = *impl_;
  const long long b0 = std::max(0LL, from) / s.block;
  const long long b1 = std::min((std::max(from + 1, to) - 1) / s.block, complete / s.block - 1);
  bool any = false;
  for (long long b = b0; b <= b1; ++b) {
    const long long k = b - s.first;
    if (k < 0 || k >= (long long)s.decisions.size()) continue;  // forgotten, or past the input's end
    any = true;
    if (s.decisions[size_t(k)]) return true;
  }
  return !any;
}

void VoiceActivity::forget_before(long long from) {
  Impl &s = *impl_;
  const long long drop = std::min<long long>(from / s.block - s.first, (long long)s.decisions.size());
  if (drop <= 0) return;
  s.decisions.erase(s.decisions.begin(), s.decisions.begin() + long(drop));
  s.first += drop;
}

void VoiceActivity::reset() { impl_->start(); }

}  // namespace speechface

#include "channel.h"

#include <algorithm>
#include <map>

namespace speechface {

void AudioChannel::write(GstClockTime t, const float *x, size_t n) {
  if (n == 0 || !GST_CLOCK_TIME_IS_VALID(t)) return;
  std::lock_guard<std::mutex> lock(m_);
  // Contiguous with the last block (within half a sample): extend it.
  if (!blocks_.empty()) {
    const GstClockTime e = blocks_.back().end();
    const GstClockTime half = GST_SECOND / kChannelRate / 2;
    if (t + half >= e && t <= e + half) {
      blocks_.back().x.insert(blocks_.back().x.end(), x, x + n);
      held_ += n;
    } else {
      blocks_.push_back(Block{t, std::vector<float>(x, x + n)});
      held_ += n;
    }
  } else {
    blocks_.push_back(Block{t, std::vector<float>(x, x + n)});
    held_ += n;
  }
  while (held_ > capacity_ && !blocks_.empty()) {  // bounded: the oldest goes first
    Block &b = blocks_.front();
    const size_t over = std::min(held_ - capacity_, b.x.size());
    if (over == b.x.size()) {
      held_ -= over;
      dropped_ += over;
      blocks_.pop_front();
    } else {
      b.x.erase(b.x.begin(), b.x.begin() + long(over));
      b.t += gst_util_uint64_scale(over, GST_SECOND, kChannelRate);
      held_ -= over;
      dropped_ += over;
    }
  }
}

size_t AudioChannel::read(GstClockTime t, float *out, size_t n) {
  std::fill(out, out + n, 0.0f);
  std::lock_guard<std::mutex> lock(m_);
  const GstClockTime end = t + gst_util_uint64_scale(n, GST_SECOND, kChannelRate);
  size_t got = 0;
  for (const Block &b : blocks_) {
    if (b.end() <= t || b.t >= end) continue;
    // Overlap of [b.t, b.end()) with [t, end), in samples of each.
    const GstClockTime a = std::max(b.t, t), z = std::min(b.end(), end);
    const size_t src = size_t(gst_util_uint64_scale_round(a - b.t, kChannelRate, GST_SECOND));
    const size_t dst = size_t(gst_util_uint64_scale_round(a - t, kChannelRate, GST_SECOND));
    size_t k = size_t(gst_util_uint64_scale_round(z - a, kChannelRate, GST_SECOND));
    k = std::min({k, b.x.size() - std::min(src, b.x.size()), n - std::min(dst, n)});
    std::copy_n(b.x.begin() + long(src), k, out + dst);
    got += k;
  }
  return got;
}

void AudioChannel::set_capacity(GstClockTime d) {
  std::lock_guard<std::mutex> lock(m_);
  capacity_ = std::max<size_t>(kChannelRate / 10, size_t(gst_util_uint64_scale(d, kChannelRate, GST_SECOND)));
}

GstClockTime AudioChannel::newest() const {
  std::lock_guard<std::mutex> lock(m_);
  return blocks_.empty() ? GST_CLOCK_TIME_NONE : blocks_.back().end();
}

guint64 AudioChannel::dropped_samples() const {
  std::lock_guard<std::mutex> lock(m_);
  return dropped_;
}

bool AudioChannel::attach_writer() {
  std::lock_guard<std::mutex> lock(m_);
  if (writers_ > 0) return false;
  ++writers_;
  return true;
}

void AudioChannel::detach_writer() {
  std::lock_guard<std::mutex> lock(m_);
  writers_ = std::max(0, writers_ - 1);
  blocks_.clear();
  held_ = 0;
}

std::shared_ptr<AudioChannel> audio_channel(const std::string &name) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<AudioChannel>> channels;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto c = channels[name].lock()) return c;
  auto c = std::make_shared<AudioChannel>();
  channels[name] = c;
  return c;
}

}  // namespace speechface

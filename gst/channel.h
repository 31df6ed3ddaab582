/* speechface elements: the audio channel joining speechfacesink to
 * speechfacesrc, like GStreamer's inter elements (intervideosink/src).
 *
 * A channel holds the newest speech, mono float at kChannelRate, as blocks
 * stamped with absolute clock time (running time + base time): the sink
 * writes, sources read the span each frame needs. Pipelines that share a
 * clock (one pipeline, or several in one process on the default system
 * clock) line up; what arrives after a source has passed its time is dropped,
 * what is missing reads as silence, and nothing older than the channel's
 * capacity is kept, so a source never waits for audio and memory is bounded. */
#pragma once

#include <gst/gst.h>

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace speechface {

constexpr int kChannelRate = 16000;  // the synthesiser's analysis rate; audioresample converts to it

class AudioChannel {
public:
  // Appends samples whose first one plays at absolute clock time t.
  void write(GstClockTime t, const float *x, size_t n);
  // Copies the speech over [t, t + n / kChannelRate) into out (silence where
  // there is none). Returns how many of the n samples were speech. Reading
  // takes nothing away: several sources on one channel all get the speech.
  size_t read(GstClockTime t, float *out, size_t n);
  // Keep at most this much audio (older blocks are dropped first).
  void set_capacity(GstClockTime d);
  // The end time of the newest audio written, or GST_CLOCK_TIME_NONE.
  GstClockTime newest() const;
  guint64 dropped_samples() const;
  // Counts sinks writing: one sink feeds one channel.
  bool attach_writer();
  void detach_writer();

private:
  struct Block {
    GstClockTime t;
    std::vector<float> x;
    GstClockTime end() const { return t + gst_util_uint64_scale(x.size(), GST_SECOND, kChannelRate); }
  };
  mutable std::mutex m_;
  std::deque<Block> blocks_;
  size_t held_ = 0;
  size_t capacity_ = 2 * kChannelRate;
  guint64 dropped_ = 0;
  int writers_ = 0;
};

// The channel of this name in this process (made on first use).
std::shared_ptr<AudioChannel> audio_channel(const std::string &name);

}  // namespace speechface

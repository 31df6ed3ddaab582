/* speechface elements: the core that speechface, speechfacesrc and
 * speechfaceresync share (docs/element.md, "How the elements are built").
 *
 * Each element keeps its own settings (properties, under the object lock,
 * copied out when a stream starts) apart from its streaming state (made when
 * the stream starts, reset on flush). What they have in common lives here,
 * once:
 *  - loading the model, with the error message that names the file;
 *  - frame timing: frame n starts at base + n / fps, scaled from n, never
 *    accumulated;
 *  - output negotiation: the model's size and frame rate unless downstream
 *    wants others, and the synthesiser options for the caps chosen;
 *  - the output buffer pool, from downstream's allocation answer;
 *  - rendering one frame into a buffer, stamped, with its meta (in
 *    frame_meta.h: speechfaceresync draws into the footage's own frames,
 *    with no meta, so its plugin leaves that part out);
 *  - QoS: late frames (from downstream's QoS events) and the QoS messages
 *    that tell the application what was dropped;
 *  - the latency, published by the streaming thread for the property and
 *    the latency query on any other.
 */
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <atomic>
#include <memory>

#include "speechface/model/model.h"
#include "speechface/synth/synthesizer.h"

namespace speechface {

// The caps the elements take and make, spelled once. The frame sides are
// the library's (synth/synth_options.h).
static_assert(kMinFrameSide == 16 && kMaxFrameSide == 8192, "the caps below spell 16 and 8192");
#define SPEECHFACE_AUDIO_CAPS \
  "audio/x-raw, format = (string) F32LE, rate = (int) [ 8000, 384000 ], channels = (int) 1, " \
  "layout = (string) interleaved"
#define SPEECHFACE_VIDEO_FORMATS "{ RGB, BGR, RGBx, BGRx, RGBA, BGRA }"
// Raw video in `formats` at any size and rate the synthesiser draws.
#define SPEECHFACE_VIDEO_CAPS(formats) \
  "video/x-raw, format = (string) " formats ", width = (int) [ 16, 8192 ], height = (int) [ 16, 8192 ], " \
  "framerate = (fraction) [ 1/1, 120/1 ]"

// The model at `path` (null or empty: $SPEECHFACE_MODEL or the installed
// default), shared with every other element that uses it; null after posting
// an error message that names the file and the reason.
std::shared_ptr<const Model> load_model_or_post_error(GstElement *element, const gchar *path);

// Frame timing at fn/fd frames a second from `base`: frame n starts at
// base + n * fd / fn seconds, computed from n each time (never accumulated),
// so an hour at 30000/1001 fps lands on the exact nanosecond.
struct FrameTiming {
  GstClockTime base = 0;
  int fn = 25, fd = 1;

  void set_rate(const GstVideoInfo &vi) { fn = GST_VIDEO_INFO_FPS_N(&vi); fd = GST_VIDEO_INFO_FPS_D(&vi); }
  // Time of frame n from base.
  GstClockTime offset(guint64 n) const { return gst_util_uint64_scale(n, GST_SECOND * guint64(fd), guint64(fn)); }
  GstClockTime pts(guint64 n) const { return base + offset(n); }
  GstClockTime duration(guint64 n) const { return offset(n + 1) - offset(n); }
  // The frame nearest to time base + t.
  guint64 nearest_frame(GstClockTime t) const {
    return gst_util_uint64_scale_round(t, guint64(fn), guint64(fd) * GST_SECOND);
  }
  // Audio samples at `rate` before frame n starts (rounded up).
  guint64 samples_before(guint64 n, int rate) const {
    return gst_util_uint64_scale_ceil(n, guint64(rate) * guint64(fd), guint64(fn));
  }
};

// The audio timeline of one stream, the same in the three elements: the
// samples received so far, placed from `base` (the time of the first one)
// at `rate`, so that the frame count stays tied to the stream's time
// whatever the buffers' timestamps do. Audio that starts within kTolerance
// of where the audio so far ends follows it (timestamp rounding is not a
// hole); further on, the hole is filled with silence (the mouth closes)
// up to kMaxFill; further than that is a jump, and the stream starts again
// there instead of rendering the hole at full speed; before the end, the
// samples already covered are dropped.
class AudioTimeline {
public:
  static constexpr GstClockTime kTolerance = 20 * GST_MSECOND;
  static constexpr GstClockTime kMaxFill = 10 * GST_SECOND;

  enum class Kind { Follows, Hole, Overlap, Jump };
  struct Place {
    Kind kind = Kind::Follows;
    guint64 samples = 0;  // Hole: the silence that fills it; Overlap: the samples to drop
  };

  // The first sample is at time `base`; none received yet.
  void start(GstClockTime base, int rate) { base_ = base; rate_ = rate; samples_ = 0; }
  // Not started: the next audio's time will be the base.
  void clear() { base_ = GST_CLOCK_TIME_NONE; samples_ = 0; }
  bool started() const { return GST_CLOCK_TIME_IS_VALID(base_); }
  GstClockTime base() const { return base_; }
  int rate() const { return rate_; }
  guint64 samples() const { return samples_; }
  void advance(guint64 n) { samples_ += n; }
  // The time the audio so far reaches.
  GstClockTime end() const { return base_ + gst_util_uint64_scale(samples_, GST_SECOND, guint64(rate_)); }
  // Where audio starting at time t goes (started() only). A GAP event's end
  // is exact: it is placed with tolerance 0.
  Place place(GstClockTime t, GstClockTime tolerance = kTolerance) const {
    const GstClockTime e = end();
    Place p;
    if (t > e + tolerance) {
      p.kind = t - e > kMaxFill ? Kind::Jump : Kind::Hole;
      p.samples = gst_util_uint64_scale(t - e, guint64(rate_), GST_SECOND);
    } else if (t + tolerance < e) {
      p.kind = Kind::Overlap;
      p.samples = gst_util_uint64_scale(e - t, guint64(rate_), GST_SECOND);
    }
    return p;
  }
  // Frames at fn/fd in kMaxFill: a jump of the video by more is one too.
  static guint64 max_fill_frames(int fn, int fd) {
    return gst_util_uint64_scale(kMaxFill, guint64(fn), guint64(fd > 0 ? fd : 1) * GST_SECOND);
  }

private:
  GstClockTime base_ = GST_CLOCK_TIME_NONE;
  int rate_ = 1;
  guint64 samples_ = 0;
};

// Output negotiation. Fixates `caps` (writable, truncated to one structure
// by the caller or here) to the model's frame size and rate and to RGB,
// wherever downstream leaves the choice; `model` may be null (320x320 at 25).
GstCaps *fixate_output_caps(GstCaps *caps, const Model *model);
// The synthesiser options for output `vi`: its size, channel count and order.
SynthOptions options_for_output(SynthOptions o, const GstVideoInfo &vi);

// The output pool for `caps` from an answered allocation query: downstream's
// first pool when its configuration takes our caps, else a GstVideoBufferPool
// of our own; with GstVideoMeta (and so downstream's strides) when downstream
// reads it. Returns the configured, not yet active pool with its parameters,
// or null.
GstBufferPool *configure_output_pool(GstObject *element, GstQuery *allocation, GstCaps *caps,
                                     const GstVideoInfo &vi, guint *size, guint *min, guint *max);

// QoS: downstream's QoS events say from when frames are worth making; frames
// that would end before that are dropped (their speech still goes through
// the synthesiser). Every drop or skip is counted and reported to the
// application as a QoS message, as GStreamer's video elements do. The
// earliest time is written by the event thread and read by the streaming
// thread; the counts are the streaming thread's.
class Qos {
 public:
  // From a QoS event: frames ending before timestamp + 2 * jitter are late.
  void on_event(GstEvent *qos);
  // True when a frame ending at running time `end` is already late.
  bool late(GstClockTime end) const;
  void reset() { earliest_.store(GST_CLOCK_TIME_NONE, std::memory_order_relaxed); }

  void processed(guint64 n = 1) { processed_ += n; }
  // Counts `n` dropped frames starting at `pts` (running time `rt`, stream
  // time `st`, duration `dur` in all) and posts a QoS message for them.
  void dropped(GstElement *element, bool live, GstClockTime rt, GstClockTime st, GstClockTime pts,
               GstClockTime dur, guint64 n = 1);
  guint64 processed_count() const { return processed_; }
  guint64 dropped_count() const { return dropped_; }

 private:
  std::atomic<GstClockTime> earliest_{GST_CLOCK_TIME_NONE};
  guint64 processed_ = 0, dropped_ = 0;
};

// The element's latency, written by the streaming thread when it makes or
// changes the synthesiser and read from any thread (the latency property, the
// latency query), so that no other thread ever touches the synthesiser.
class PublishedLatency {
 public:
  // Returns true when the value changed (the element then posts a latency message).
  bool publish(GstClockTime l) { return value_.exchange(l, std::memory_order_relaxed) != l; }
  GstClockTime get() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<GstClockTime> value_{0};
};

// Publishes `l` and, when it changed, posts a latency message so that the
// pipeline asks again.
void publish_latency(GstElement *element, PublishedLatency &latency, GstClockTime l);

}  // namespace speechface

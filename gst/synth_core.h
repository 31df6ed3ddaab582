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

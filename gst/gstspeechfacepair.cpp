/* speechface: speechfacesink and speechfacesrc (docs/element.md).
 *
 * The sink writes the speech into a named channel (gst/channel.h), stamped
 * with absolute clock time (running time + base time). The source is a live
 * GstPushSrc: frame n belongs to running time n / fps; it waits on the clock
 * until the speech for that frame is due (its time plus the synthesis
 * latency plus half the jitter buffer), reads that span from the channel
 * (silence where there is none: the rest face, the mouth closed), renders,
 * and reports latency = synthesis latency + buffer-time. So the video keeps
 * its rate whatever the audio does: late audio is dropped, missing audio is
 * silence, bursts within buffer-time are absorbed.
 */
#include "gstspeechfacepair.h"

#include <gst/audio/audio.h>
#include <gst/video/video.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "channel.h"
#include "frame_meta.h"
#include "speechface/audio/resampler.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"
#include "synth_core.h"
#include "synth_props.h"

GST_DEBUG_CATEGORY_STATIC(gst_speechface_pair_debug);
#define GST_CAT_DEFAULT gst_speechface_pair_debug

using namespace speechface;

#define DEFAULT_CHANNEL "default"
#define DEFAULT_BUFFER_TIME (40 * GST_MSECOND)
#define DEFAULT_CAPACITY (2 * GST_SECOND)

/* ---------------------------------------------------------------- sink */

enum { SINK_PROP_0, SINK_PROP_CHANNEL, SINK_PROP_CAPACITY };

static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(SPEECHFACE_AUDIO_CAPS));

// Speech at another rate than the channel's is resampled on the way in (the
// library's band-limited resampler, as speechface does), so that the sink
// takes what speechface takes. Output sample m of a run sits at its first
// input sample's time plus m / kChannelRate, exactly; a run restarts at a
// discontinuity, a flush and new caps. Its look-ahead (32 input samples, 4
// ms at 8 kHz) lies well inside the source's buffer-time.
// A buffer this close to where the resampler's run ends continues the run.
constexpr GstClockTime kRunTolerance = GST_MSECOND;

struct SinkResample {
  int rate = kChannelRate;
  std::unique_ptr<Resampler> rs;   // null at kChannelRate
  std::vector<float> out;
  AudioTimeline run;     // the run's input samples, from the absolute time of its first
  guint64 emitted = 0;   // output samples written in this run
  void restart() {
    if (rs) rs->reset();
    run.clear();
    emitted = 0;
  }
};

struct _GstSpeechfaceSink {
  GstBaseSink parent;
  gchar *channel_name;
  GstClockTime capacity;
  std::shared_ptr<AudioChannel> *channel;
  GstClockTime next;  // absolute time after the last sample written
  SinkResample *resample;
};

G_DEFINE_TYPE_WITH_CODE(GstSpeechfaceSink, gst_speechface_sink, GST_TYPE_BASE_SINK,
                        GST_DEBUG_CATEGORY_INIT(gst_speechface_pair_debug, "speechfacepair", 0,
                                                "speechface sink/source pair"));
GST_ELEMENT_REGISTER_DEFINE(speechfacesink, "speechfacesink", GST_RANK_NONE, GST_TYPE_SPEECHFACE_SINK);

static gboolean sink_start(GstBaseSink *bs) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(bs);
  GST_OBJECT_LOCK(self);
  const std::string name = self->channel_name ? self->channel_name : DEFAULT_CHANNEL;
  const GstClockTime cap = self->capacity;
  GST_OBJECT_UNLOCK(self);
  auto ch = audio_channel(name);
  if (!ch->attach_writer()) {
    GST_ELEMENT_ERROR(self, RESOURCE, BUSY, ("Channel \"%s\" already has a speechfacesink.", name.c_str()),
                      ("one sink feeds one channel; give each sink its own channel name"));
    return FALSE;
  }
  ch->set_capacity(cap);
  *self->channel = ch;
  self->next = GST_CLOCK_TIME_NONE;
  self->resample->restart();
  return TRUE;
}

static gboolean sink_set_caps(GstBaseSink *bs, GstCaps *caps) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(bs);
  GstAudioInfo info;
  if (!gst_audio_info_from_caps(&info, caps)) return FALSE;
  SinkResample &r = *self->resample;
  r.rate = GST_AUDIO_INFO_RATE(&info);
  r.rs = r.rate == kChannelRate ? nullptr : std::make_unique<Resampler>(r.rate, kChannelRate);
  r.restart();
  return TRUE;
}

// The resampler's output so far into the channel, at its run's times.
static void sink_write_resampled(GstSpeechfaceSink *self) {
  SinkResample &r = *self->resample;
  if (r.out.empty()) return;
  (*self->channel)->write(r.run.base() + gst_util_uint64_scale(r.emitted, GST_SECOND, kChannelRate), r.out.data(),
                          r.out.size());
  r.emitted += r.out.size();
  r.out.clear();
}

static gboolean sink_stop(GstBaseSink *bs) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(bs);
  if (*self->channel) (*self->channel)->detach_writer();
  self->channel->reset();
  return TRUE;
}

static GstFlowReturn sink_render(GstBaseSink *bs, GstBuffer *buf) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(bs);
  GstClockTime t = GST_CLOCK_TIME_NONE;
  if (GST_BUFFER_PTS_IS_VALID(buf)) {
    const GstClockTime rt = gst_segment_to_running_time(&bs->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(buf));
    if (GST_CLOCK_TIME_IS_VALID(rt)) t = rt + gst_element_get_base_time(GST_ELEMENT(self));
  }
  if (!GST_CLOCK_TIME_IS_VALID(t)) t = self->next;  // no timestamp: right after the last buffer
  if (!GST_CLOCK_TIME_IS_VALID(t)) return GST_FLOW_OK;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) {
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map an audio buffer."), (nullptr));
    return GST_FLOW_ERROR;
  }
  const size_t n = map.size / sizeof(float);
  // NaN and infinities never reach the channel (the synthesiser sanitises too).
  const float *x = reinterpret_cast<const float *>(map.data);
  SinkResample &r = *self->resample;
  if (!r.rs) {
    (*self->channel)->write(t, x, n);
  } else {
    // A new run where this buffer does not follow the last one (within
    // kRunTolerance: the resampler's phase carries over only within a run).
    // Holes and overlaps themselves are the channel's: it stamps every block
    // by clock time, reads silence where there is none, drops what is late.
    if (!r.run.started() || r.run.place(t, kRunTolerance).kind != AudioTimeline::Kind::Follows) {
      r.restart();
      r.run.start(t, r.rate);
    }
    r.rs->push(x, n, r.out);
    r.run.advance(n);
    sink_write_resampled(self);
  }
  gst_buffer_unmap(buf, &map);
  self->next = t + gst_util_uint64_scale(n, GST_SECOND, guint64(r.rate));
  return GST_FLOW_OK;
}

// A segment of negative rate is refused before GstBaseSink takes it: speech
// has no meaning backwards (as for speechface), and the base class's running
// time of a reverse segment without a stop raises GStreamer criticals.
static gboolean sink_event(GstBaseSink *bs, GstEvent *e) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(bs);
  if (GST_EVENT_TYPE(e) == GST_EVENT_EOS && self->resample->rs && self->resample->run.started() &&
      *self->channel) {
    self->resample->rs->finish(self->resample->out);  // the run's last samples
    sink_write_resampled(self);
    self->resample->restart();
  }
  if (GST_EVENT_TYPE(e) == GST_EVENT_FLUSH_STOP) self->resample->restart();
  if (GST_EVENT_TYPE(e) == GST_EVENT_SEGMENT) {
    const GstSegment *seg;
    gst_event_parse_segment(e, &seg);
    if (seg->rate < 0) {
      GST_ELEMENT_ERROR(bs, STREAM, NOT_IMPLEMENTED, ("Reverse playback is not supported."),
                        ("segment rate %g", seg->rate));
      gst_event_unref(e);
      return FALSE;
    }
  }
  return GST_BASE_SINK_CLASS(gst_speechface_sink_parent_class)->event(bs, e);
}

static void sink_set_property(GObject *o, guint id, const GValue *v, GParamSpec *p) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(o);
  GST_OBJECT_LOCK(self);
  if (id == SINK_PROP_CHANNEL) { g_free(self->channel_name); self->channel_name = g_value_dup_string(v); }
  else if (id == SINK_PROP_CAPACITY) self->capacity = g_value_get_uint64(v);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  GST_OBJECT_UNLOCK(self);
}

static void sink_get_property(GObject *o, guint id, GValue *v, GParamSpec *p) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(o);
  GST_OBJECT_LOCK(self);
  if (id == SINK_PROP_CHANNEL) g_value_set_string(v, self->channel_name);
  else if (id == SINK_PROP_CAPACITY) g_value_set_uint64(v, self->capacity);
  else G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p);
  GST_OBJECT_UNLOCK(self);
}

static void sink_finalize(GObject *o) {
  GstSpeechfaceSink *self = GST_SPEECHFACE_SINK(o);
  g_free(self->channel_name);
  delete self->channel;
  delete self->resample;
  G_OBJECT_CLASS(gst_speechface_sink_parent_class)->finalize(o);
}

static void gst_speechface_sink_class_init(GstSpeechfaceSinkClass *klass) {
  GObjectClass *gc = G_OBJECT_CLASS(klass);
  GstElementClass *ec = GST_ELEMENT_CLASS(klass);
  GstBaseSinkClass *bc = GST_BASE_SINK_CLASS(klass);
  gc->set_property = sink_set_property;
  gc->get_property = sink_get_property;
  gc->finalize = sink_finalize;
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gc, SINK_PROP_CHANNEL,
      g_param_spec_string("channel", "Channel", "Name of the channel the speech goes into (one sink per channel)",
                          DEFAULT_CHANNEL, rw));
  g_object_class_install_property(
      gc, SINK_PROP_CAPACITY,
      g_param_spec_uint64("capacity", "Capacity",
                          "The most audio the channel keeps, ns: older speech is dropped first (memory stays bounded)",
                          GST_SECOND / 10, 60 * GST_SECOND, DEFAULT_CAPACITY, rw));
  /* SECTION:element-speechfacesink
   * The audio half of the broadcast pair: sends speech into a named channel,
   * from which speechfacesrc makes live video at its own frame rate.
   *
   *   gst-launch-1.0 pulsesrc ! audioconvert ! audio/x-raw,format=F32LE,channels=1 \
   *       ! speechfacesink channel=desk speechfacesrc channel=desk ! videoconvert ! autovideosink
   */
  gst_element_class_set_static_metadata(ec, "Speech-driven face: speech sink", "Sink/Audio",
                                        "Sends speech into a named channel, for the speechfacesrc elements of that "
                                        "channel to animate a face with; any rate from 8 to 384 kHz. Example: "
                                        "pulsesrc ! audioconvert ! audio/x-raw,format=F32LE,channels=1 ! "
                                        "speechfacesink channel=desk  speechfacesrc channel=desk ! videoconvert ! "
                                        "autovideosink",
                                        "speechface developers");
  gst_element_class_add_static_metadata(ec, GST_ELEMENT_METADATA_DOC_URI,
                                        SPEECHFACE_DOC_URL "element.md#speechfacesink-and-speechfacesrc-the-pair-for-broadcast-chains");
  gst_element_class_add_static_pad_template(ec, &sink_template);
  bc->start = GST_DEBUG_FUNCPTR(sink_start);
  bc->stop = GST_DEBUG_FUNCPTR(sink_stop);
  bc->render = GST_DEBUG_FUNCPTR(sink_render);
  bc->event = GST_DEBUG_FUNCPTR(sink_event);
  bc->set_caps = GST_DEBUG_FUNCPTR(sink_set_caps);
}

static void gst_speechface_sink_init(GstSpeechfaceSink *self) {
  self->channel_name = g_strdup(DEFAULT_CHANNEL);
  self->capacity = DEFAULT_CAPACITY;
  self->channel = new std::shared_ptr<AudioChannel>();
  self->resample = new SinkResample();
  self->next = GST_CLOCK_TIME_NONE;
  gst_base_sink_set_sync(GST_BASE_SINK(self), TRUE);  // a file source is paced in real time
}

/* ---------------------------------------------------------------- source */

enum {
  SRC_PROP_0,
  SRC_PROP_CHANNEL,
  SRC_PROP_MODEL,
  SRC_PROP_BUFFER_TIME,
  SRC_PROP_IS_LIVE,
  SRC_PROP_LATENCY,
};

static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS(SPEECHFACE_VIDEO_CAPS(SPEECHFACE_VIDEO_FORMATS)
                                            ", pixel-aspect-ratio = (fraction) 1/1"));

namespace {
// Streaming state: made in start, the synthesiser when caps are set.
struct SrcState {
  std::shared_ptr<const Model> model;
  std::shared_ptr<AudioChannel> channel;
  std::unique_ptr<Synthesizer> syn;
  GstVideoInfo vinfo;
  FrameTiming timing;        // base 0: frame n at running time n / fps
  guint64 n = 0;             // next frame
  guint64 pushed = 0;        // samples given to the synthesiser (sample 0 = running time 0)
  std::vector<float> chunk;  // scratch
  int smoothing_applied = -1;  // the synthesiser's smoothing property value (0: the model's)
  FrameInfo info;
  Qos qos;                   // frames skipped because they were late (clock or QoS events)
};
}  // namespace

struct _GstSpeechfaceSrc {
  GstPushSrc parent;
  /* settings (object lock) */
  gchar *channel_name, *model;
  SynthSettings *synth;  // the synthesis properties; copied when caps are set, smoothing also while playing
  GstClockTime buffer_time;
  PublishedLatency *latency;  // published by the streaming thread
  GstClockID wait;            // the clock wait in progress (unscheduled on unlock)
  gboolean flushing;
  SrcState *st;
};

G_DEFINE_TYPE(GstSpeechfaceSrc, gst_speechface_src, GST_TYPE_PUSH_SRC);
GST_ELEMENT_REGISTER_DEFINE(speechfacesrc, "speechfacesrc", GST_RANK_NONE, GST_TYPE_SPEECHFACE_SRC);

static gboolean src_start(GstBaseSrc *bs) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  GST_OBJECT_LOCK(self);
  gchar *path = g_strdup(self->model);
  const std::string name = self->channel_name ? self->channel_name : DEFAULT_CHANNEL;
  self->flushing = FALSE;
  GST_OBJECT_UNLOCK(self);
  auto model = load_model_or_post_error(GST_ELEMENT(self), path);
  g_free(path);
  if (!model) return FALSE;
  auto *st = new SrcState;
  st->model = std::move(model);
  st->channel = audio_channel(name);
  self->st = st;
  return TRUE;
}

static gboolean src_stop(GstBaseSrc *bs) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  if (self->st && self->st->qos.dropped_count())
    GST_INFO_OBJECT(self, "%" G_GUINT64_FORMAT " frames skipped because the source was late for them",
                    self->st->qos.dropped_count());
  delete self->st;
  self->st = nullptr;
  self->latency->publish(0);
  return TRUE;
}

static GstCaps *src_fixate(GstBaseSrc *bs, GstCaps *caps) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  caps = fixate_output_caps(caps, self->st ? self->st->model.get() : nullptr);
  return GST_BASE_SRC_CLASS(gst_speechface_src_parent_class)->fixate(bs, caps);
}

static gboolean src_set_caps(GstBaseSrc *bs, GstCaps *caps) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  SrcState *st = self->st;
  if (!st) return FALSE;
  GstVideoInfo vi;
  if (!gst_video_info_from_caps(&vi, caps) || GST_VIDEO_INFO_FPS_N(&vi) <= 0) return FALSE;
  GST_OBJECT_LOCK(self);
  const SynthOptions o = options_for_output(self->synth->effective(), vi);
  const GstClockTime buffer_time = self->buffer_time;
  GST_OBJECT_UNLOCK(self);
  try {  // the settings first: an error of theirs is not one of the caps
    o.validate();
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Invalid synthesis settings."), ("%s", e.what()));
    return FALSE;
  }
  try {
    st->syn = std::make_unique<Synthesizer>(st->model, o, kChannelRate, GST_VIDEO_INFO_FPS_N(&vi),
                                            GST_VIDEO_INFO_FPS_D(&vi));
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Cannot synthesise for these caps."), ("%s", e.what()));
    return FALSE;
  }
  st->vinfo = vi;
  st->timing.set_rate(vi);
  st->n = st->pushed = 0;
  st->smoothing_applied = o.smoothing;
  gst_base_src_set_blocksize(bs, guint(GST_VIDEO_INFO_SIZE(&vi)));
  publish_latency(GST_ELEMENT(self), *self->latency,
                  gst_util_uint64_scale(guint64(st->syn->latency_samples()), GST_SECOND, kChannelRate) + buffer_time);
  return TRUE;
}

/* The output pool, chosen as speechface chooses its own (synth_core):
 * downstream's when it takes our caps, else a video pool; video meta when
 * downstream reads it. GstBaseSrc activates it and fill() draws into it. */
static gboolean src_decide_allocation(GstBaseSrc *bs, GstQuery *q) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  GstCaps *caps = nullptr;
  gst_query_parse_allocation(q, &caps, nullptr);
  GstVideoInfo vi;
  if (!caps || !gst_video_info_from_caps(&vi, caps)) return FALSE;
  guint size, min, max;
  GstBufferPool *pool = configure_output_pool(GST_OBJECT(self), q, caps, vi, &size, &min, &max);
  if (!pool) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Cannot set up an output buffer pool."), (nullptr));
    return FALSE;
  }
  if (gst_query_get_n_allocation_pools(q) > 0) gst_query_set_nth_allocation_pool(q, 0, pool, size, min, max);
  else gst_query_add_allocation_pool(q, pool, size, min, max);
  gst_object_unref(pool);
  return TRUE;
}

/* QoS events from downstream: frames it would get too late are skipped. */
static gboolean src_event(GstBaseSrc *bs, GstEvent *e) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  if (GST_EVENT_TYPE(e) == GST_EVENT_QOS && self->st) self->st->qos.on_event(e);
  return GST_BASE_SRC_CLASS(gst_speechface_src_parent_class)->event(bs, e);
}

static gboolean src_query(GstBaseSrc *bs, GstQuery *q) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  if (GST_QUERY_TYPE(q) == GST_QUERY_LATENCY) {
    const GstClockTime l = self->latency->get();
    // Frames are made on demand: downstream may buffer as much as it likes.
    gst_query_set_latency(q, gst_base_src_is_live(bs), l, GST_CLOCK_TIME_NONE);
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(gst_speechface_src_parent_class)->query(bs, q);
}

static gboolean src_unlock(GstBaseSrc *bs) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  GST_OBJECT_LOCK(self);
  self->flushing = TRUE;
  if (self->wait) gst_clock_id_unschedule(self->wait);
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static gboolean src_unlock_stop(GstBaseSrc *bs) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(bs);
  GST_OBJECT_LOCK(self);
  self->flushing = FALSE;
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

/* Live: waits on the clock until absolute time t. FALSE when unlocked (flushing). */
static gboolean wait_until(GstSpeechfaceSrc *self, GstClockTime t) {
  GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
  if (!clock) return TRUE;
  GST_OBJECT_LOCK(self);
  if (self->flushing) {
    GST_OBJECT_UNLOCK(self);
    gst_object_unref(clock);
    return FALSE;
  }
  self->wait = gst_clock_new_single_shot_id(clock, t);
  GST_OBJECT_UNLOCK(self);
  const GstClockReturn r = gst_clock_id_wait(self->wait, nullptr);
  GST_OBJECT_LOCK(self);
  gst_clock_id_unref(self->wait);
  self->wait = nullptr;
  GST_OBJECT_UNLOCK(self);
  gst_object_unref(clock);
  return r != GST_CLOCK_UNSCHEDULED;
}

/* Gives the synthesiser the channel's speech up to what frame st->n needs
 * (silence where there is none). */
static void feed(GstSpeechfaceSrc *self, SrcState *st, GstClockTime base) {
  Synthesizer &syn = *st->syn;
  const guint64 need = st->timing.samples_before(st->n, kChannelRate) + guint64(syn.latency_samples()) + 1;
  while (syn.frames_ready() <= 0) {
    const size_t k = size_t(std::max<guint64>(1, std::min<guint64>(need > st->pushed ? need - st->pushed : 1, 4096)));
    if (st->chunk.size() < k) st->chunk.resize(k);
    const GstClockTime t = base + gst_util_uint64_scale(st->pushed, GST_SECOND, kChannelRate);
    const size_t got = st->channel->read(t, st->chunk.data(), k);
    GST_LOG_OBJECT(self, "frame %" G_GUINT64_FORMAT ": %zu samples at %" GST_TIME_FORMAT ", %zu of them speech",
                   st->n, k, GST_TIME_ARGS(t), got);
    syn.push(st->chunk.data(), k);
    st->pushed += k;
  }
}

static GstFlowReturn src_fill(GstPushSrc *ps, GstBuffer *buf) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(ps);
  GstBaseSrc *bs = GST_BASE_SRC(ps);
  SrcState *st = self->st;
  if (!st || !st->syn) return GST_FLOW_NOT_NEGOTIATED;
  Synthesizer &syn = *st->syn;
  const GstClockTime base = gst_element_get_base_time(GST_ELEMENT(self));
  GST_OBJECT_LOCK(self);
  const GstClockTime buffer_time = self->buffer_time;
  const gint want_smoothing = self->synth->smoothing();
  GST_OBJECT_UNLOCK(self);
  if (want_smoothing != st->smoothing_applied) {  // as speechface: from the next frame, the new latency announced
    syn.set_smoothing(want_smoothing);
    st->smoothing_applied = want_smoothing;
    publish_latency(GST_ELEMENT(self), *self->latency,
                    gst_util_uint64_scale(guint64(syn.latency_samples()), GST_SECOND, kChannelRate) + buffer_time);
  }
  const GstClockTime lead =
      gst_util_uint64_scale(guint64(syn.latency_samples()), GST_SECOND, kChannelRate) + buffer_time / 2;
  // Late by a whole frame or more (the streaming thread was held up,
  // downstream blocked, or its QoS events say so): the frames already past
  // are skipped, not sent in a burst, and reported in a QoS message. Their
  // speech still goes through the synthesiser, so its state stays
  // continuous; after more than AudioTimeline::kMaxFill it starts again instead.
  const FrameTiming &tm = st->timing;
  const GstClockTime period = tm.duration(st->n);
  guint64 behind = 0;
  if (gst_base_src_is_live(bs)) {
    GstClock *clock = gst_element_get_clock(GST_ELEMENT(self));
    const GstClockTime now = clock ? gst_clock_get_time(clock) : GST_CLOCK_TIME_NONE;
    if (clock) gst_object_unref(clock);
    const GstClockTime due = base + tm.pts(st->n) + lead;
    if (GST_CLOCK_TIME_IS_VALID(now) && period > 0 && now > due + period) behind = (now - due) / period;
  }
  const guint64 limit = AudioTimeline::kMaxFill / std::max<GstClockTime>(period, 1);
  while (behind <= limit && st->qos.late(tm.pts(st->n + behind + 1))) ++behind;
  if (behind > 0) {
    GST_DEBUG_OBJECT(self, "%" G_GUINT64_FORMAT " frames late: skipped", behind);
    const GstClockTime from = tm.pts(st->n);
    if (behind > limit) {
      st->n += behind;
      st->syn->reset();
      st->pushed = gst_util_uint64_scale(tm.pts(st->n), kChannelRate, GST_SECOND);
    } else {
      for (guint64 k = 0; k < behind; ++k, ++st->n) {
        feed(self, st, base);
        syn.skip(nullptr);
      }
    }
    st->qos.dropped(GST_ELEMENT(self), gst_base_src_is_live(bs), from, from, from, tm.pts(st->n) - from, behind);
  }
  if (gst_base_src_is_live(bs)) {
    // The speech for this frame is due at pts + synthesis latency; half the
    // jitter buffer is waited for stragglers, the other half is for rendering.
    if (!wait_until(self, base + tm.pts(st->n) + lead)) return GST_FLOW_FLUSHING;
  }
  feed(self, st, base);
  const GstFlowReturn r = render_frame(GST_ELEMENT(self), syn, st->vinfo, buf, tm, st->n, behind > 0, &st->info);
  if (r != GST_FLOW_OK) return r;
  st->qos.processed();
  ++st->n;
  return GST_FLOW_OK;
}

static void src_set_property(GObject *o, guint id, const GValue *v, GParamSpec *p) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(o);
  if (id == SRC_PROP_IS_LIVE) {
    gst_base_src_set_live(GST_BASE_SRC(self), g_value_get_boolean(v));
    return;
  }
  GST_OBJECT_LOCK(self);
  if (set_synth_prop(*self->synth, id, v)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (id) {
    case SRC_PROP_CHANNEL: g_free(self->channel_name); self->channel_name = g_value_dup_string(v); break;
    case SRC_PROP_MODEL: g_free(self->model); self->model = g_value_dup_string(v); break;
    case SRC_PROP_BUFFER_TIME: self->buffer_time = g_value_get_uint64(v); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void src_get_property(GObject *o, guint id, GValue *v, GParamSpec *p) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(o);
  if (id == SRC_PROP_IS_LIVE) {
    g_value_set_boolean(v, gst_base_src_is_live(GST_BASE_SRC(self)));
    return;
  }
  GST_OBJECT_LOCK(self);
  if (get_synth_prop(*self->synth, id, v)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (id) {
    case SRC_PROP_CHANNEL: g_value_set_string(v, self->channel_name); break;
    case SRC_PROP_MODEL: g_value_set_string(v, self->model); break;
    case SRC_PROP_BUFFER_TIME: g_value_set_uint64(v, self->buffer_time); break;
    case SRC_PROP_LATENCY: g_value_set_uint64(v, self->latency->get()); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(o, id, p); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void src_finalize(GObject *o) {
  GstSpeechfaceSrc *self = GST_SPEECHFACE_SRC(o);
  g_free(self->channel_name);
  g_free(self->model);
  delete self->synth;
  delete self->latency;
  delete self->st;
  G_OBJECT_CLASS(gst_speechface_src_parent_class)->finalize(o);
}

static void gst_speechface_src_class_init(GstSpeechfaceSrcClass *klass) {
  GObjectClass *gc = G_OBJECT_CLASS(klass);
  GstElementClass *ec = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass *bc = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass *pc = GST_PUSH_SRC_CLASS(klass);
  gc->set_property = src_set_property;
  gc->get_property = src_get_property;
  gc->finalize = src_finalize;
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      gc, SRC_PROP_CHANNEL,
      g_param_spec_string("channel", "Channel",
                          "Name of the channel the speech comes from (several sources may read one channel)",
                          DEFAULT_CHANNEL, rw));
  g_object_class_install_property(
      gc, SRC_PROP_MODEL,
      g_param_spec_string("model", "Model",
                          "Path of the speaker model (*.sfm); unset = $SPEECHFACE_MODEL or the installed default model",
                          nullptr, rw));
  // The synthesis properties of speechface, all of them.
  install_synth_props(gc, true, true);  // smoothing changes while playing, as on speechface
  g_object_class_install_property(
      gc, SRC_PROP_BUFFER_TIME,
      g_param_spec_uint64("buffer-time", "Buffer time",
                          "Jitter buffer, ns: speech up to half of it late is still used, the other half is "
                          "rendering time; part of the reported latency",
                          0, 2 * GST_SECOND, DEFAULT_BUFFER_TIME, rw));
  g_object_class_install_property(
      gc, SRC_PROP_IS_LIVE,
      g_param_spec_boolean("is-live", "Is live",
                           "Produce frames on the clock at the frame rate (false: as fast as downstream takes them)",
                           TRUE, GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gc, SRC_PROP_LATENCY,
      g_param_spec_uint64("latency", "Latency", "Speech-to-picture latency reported, ns (known once caps are set)", 0,
                          G_MAXUINT64, 0, GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  /* SECTION:element-speechfacesrc
   * The video half of the broadcast pair: live video of a trained speaker's
   * face, driven by the speech a speechfacesink sends into its channel. It
   * keeps its frame rate when the speech stops (the face rests and blinks).
   *
   *   gst-launch-1.0 pulsesrc ! audioconvert ! audio/x-raw,format=F32LE,channels=1 \
   *       ! speechfacesink channel=desk speechfacesrc channel=desk ! videoconvert ! autovideosink
   */
  gst_element_class_set_static_metadata(ec, "Speech-driven face: video source", "Source/Video",
                                        "Live video of a trained speaker's face, driven by the speech of its "
                                        "channel (from a speechfacesink); keeps its frame rate when the speech "
                                        "stops. Example: pulsesrc ! audioconvert ! "
                                        "audio/x-raw,format=F32LE,channels=1 ! speechfacesink "
                                        "channel=desk  speechfacesrc channel=desk ! videoconvert ! autovideosink",
                                        "speechface developers");
  gst_element_class_add_static_metadata(ec, GST_ELEMENT_METADATA_DOC_URI,
                                        SPEECHFACE_DOC_URL "element.md#speechfacesink-and-speechfacesrc-the-pair-for-broadcast-chains");
  gst_element_class_add_static_pad_template(ec, &src_template);
  bc->start = GST_DEBUG_FUNCPTR(src_start);
  bc->stop = GST_DEBUG_FUNCPTR(src_stop);
  bc->fixate = GST_DEBUG_FUNCPTR(src_fixate);
  bc->set_caps = GST_DEBUG_FUNCPTR(src_set_caps);
  bc->query = GST_DEBUG_FUNCPTR(src_query);
  bc->event = GST_DEBUG_FUNCPTR(src_event);
  bc->decide_allocation = GST_DEBUG_FUNCPTR(src_decide_allocation);
  bc->unlock = GST_DEBUG_FUNCPTR(src_unlock);
  bc->unlock_stop = GST_DEBUG_FUNCPTR(src_unlock_stop);
  pc->fill = GST_DEBUG_FUNCPTR(src_fill);
}

static void gst_speechface_src_init(GstSpeechfaceSrc *self) {
  self->channel_name = g_strdup(DEFAULT_CHANNEL);
  self->model = nullptr;
  self->synth = new SynthSettings();  // the library's defaults
  self->buffer_time = DEFAULT_BUFFER_TIME;
  self->latency = new PublishedLatency();
  self->wait = nullptr;
  self->flushing = FALSE;
  self->st = nullptr;
  gst_base_src_set_live(GST_BASE_SRC(self), TRUE);
  gst_base_src_set_format(GST_BASE_SRC(self), GST_FORMAT_TIME);
}

/**
 * SECTION:element-speechface
 * @title: speechface
 *
 * Turns speech into video of the trained speaker's face (Cosker et al.,
 * hierarchical speech-appearance model). Audio in, raw video out; the
 * element owns its frame timing: frame n has PTS = first input timestamp +
 * n / framerate (scaled, never accumulated) and consumes exactly the audio up
 * to its time plus the element's latency. Docs: docs/element.md.
 *
 * ## Example launch line
 * |[
 * gst-launch-1.0 filesrc location=speech.wav ! wavparse ! audioconvert ! audioresample ! \
 *     speechface ! videoconvert ! autovideosink
 * ]|
 */
#include "gstspeechface.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <gst/audio/audio.h>
#include <gst/video/video.h>
#include <gst/video/gstvideopool.h>

#include "frame_meta.h"
#include "gstspeechfacemeta.h"
#include "synth_core.h"
#include "synth_props.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"

GST_DEBUG_CATEGORY_STATIC(gst_speechface_debug);
#define GST_CAT_DEFAULT gst_speechface_debug

using namespace speechface;

enum {
  PROP_0,
  PROP_MODEL,
  PROP_NORMALISATION,
  PROP_LATENCY,
};

#define DEFAULT_MODEL nullptr

// Mono F32 in, packed RGB out: what the synthesiser reads and writes. The
// conversions around it (sample formats, downmixing, YUV) are audioconvert's
// and videoconvert's job, done better there (dithering, matrices, SIMD);
// docs/element.md says why.
static GstStaticPadTemplate sink_template =
    GST_STATIC_PAD_TEMPLATE("sink", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(SPEECHFACE_AUDIO_CAPS));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS,
                            GST_STATIC_CAPS(SPEECHFACE_VIDEO_CAPS(SPEECHFACE_VIDEO_FORMATS)
                                            ", pixel-aspect-ratio = (fraction) 1/1"));

namespace {
// Streaming state: made when the element goes to READY (the model is loaded
// then), the stream's timeline reset on every new segment and flush, the
// synthesiser and pool made when caps are set. Only the streaming thread
// touches it, and the state changes when streaming is stopped.
struct State {
  std::shared_ptr<const Model> model;
  std::unique_ptr<Synthesizer> syn;
  GstAudioInfo ainfo;
  GstVideoInfo vinfo;
  GstSegment segment;
  FrameTiming timing;          // timing.base: PTS of frame 0, none until the first buffer
  AudioTimeline audio;         // the samples received, from timing.base
  gint smoothing_applied = -1;
  GstBufferPool *pool = nullptr;
  FrameInfo info;
  Qos qos;
  State() { timing.base = GST_CLOCK_TIME_NONE; }
  // Frame 0 and the audio's first sample at time t.
  void start_at(GstClockTime t) {
    timing.base = t;
    audio.start(t, GST_AUDIO_INFO_RATE(&ainfo));
  }
  void drop_pool() {
    if (!pool) return;
    gst_buffer_pool_set_active(pool, FALSE);
    gst_object_unref(pool);
    pool = nullptr;
  }
  ~State() { drop_pool(); }
};
}  // namespace

struct _GstSpeechface {
  GstElement parent;
  /* < private > */
  GstPad *sinkpad, *srcpad;
  /* settings (object lock), copied out when a stream starts */
  gchar *model;
  SynthSettings *synth;  // the synthesis properties; smoothing also applies while playing
  /* published by the streaming thread, read from any other */
  PublishedLatency *latency;
  const char *normalisation;  // the loaded model's (a static string; object lock), null before READY
  /* streaming state */
  State *state;
};

G_DEFINE_TYPE_WITH_CODE(GstSpeechface, gst_speechface, GST_TYPE_ELEMENT,
                        GST_DEBUG_CATEGORY_INIT(gst_speechface_debug, "speechface", 0, "speech-driven face"));
GST_ELEMENT_REGISTER_DEFINE(speechface, "speechface", GST_RANK_NONE, GST_TYPE_SPEECHFACE);


static GstFlowReturn gst_speechface_chain(GstPad *pad, GstObject *parent, GstBuffer *buf);
static gboolean gst_speechface_sink_event(GstPad *pad, GstObject *parent, GstEvent *event);
static gboolean gst_speechface_src_event(GstPad *pad, GstObject *parent, GstEvent *event);
static gboolean gst_speechface_src_query(GstPad *pad, GstObject *parent, GstQuery *query);

/* Streaming thread: after the synthesiser was made or its smoothing changed. */
static void update_latency(GstSpeechface *self) {
  const State *st = self->state;
  publish_latency(GST_ELEMENT(self), *self->latency,
                  st && st->syn ? gst_util_uint64_scale(guint64(st->syn->latency_samples()), GST_SECOND,
                                                        guint64(GST_AUDIO_INFO_RATE(&st->ainfo)))
                                : 0);
}

/* A new stream on the same caps: a new segment, a flush, a restart. */
static void reset_stream(GstSpeechface *self) {
  State *st = self->state;
  if (!st) return;
  if (st->syn) st->syn->reset();
  st->timing.base = GST_CLOCK_TIME_NONE;
  st->audio.clear();
  st->qos.reset();
}

static gboolean start(GstSpeechface *self) {
  GST_OBJECT_LOCK(self);
  gchar *path = g_strdup(self->model);
  GST_OBJECT_UNLOCK(self);
  auto model = load_model_or_post_error(GST_ELEMENT(self), path);
  g_free(path);
  if (!model) return FALSE;
  auto *st = new State;
  st->model = std::move(model);
  gst_segment_init(&st->segment, GST_FORMAT_TIME);
  self->state = st;
  GST_OBJECT_LOCK(self);
  self->normalisation = to_string(st->model->speech.features.norm);
  GST_OBJECT_UNLOCK(self);
  return TRUE;
}

static void stop(GstSpeechface *self) {
  GST_OBJECT_LOCK(self);
  self->normalisation = nullptr;
  GST_OBJECT_UNLOCK(self);
  delete self->state;
  self->state = nullptr;
}

static GstStateChangeReturn gst_speechface_change_state(GstElement *element, GstStateChange transition) {
  GstSpeechface *self = GST_SPEECHFACE(element);
  if (transition == GST_STATE_CHANGE_NULL_TO_READY && !start(self)) return GST_STATE_CHANGE_FAILURE;
  if (transition == GST_STATE_CHANGE_READY_TO_PAUSED) reset_stream(self);
  GstStateChangeReturn ret = GST_ELEMENT_CLASS(gst_speechface_parent_class)->change_state(element, transition);
  if (ret == GST_STATE_CHANGE_FAILURE) return ret;
  if (transition == GST_STATE_CHANGE_PAUSED_TO_READY && self->state) {
    self->latency->publish(0);
    self->state->syn.reset();
    self->state->drop_pool();
  }
  if (transition == GST_STATE_CHANGE_READY_TO_NULL) stop(self);
  return ret;
}

static void gst_speechface_set_property(GObject *object, guint id, const GValue *value, GParamSpec *pspec) {
  GstSpeechface *self = GST_SPEECHFACE(object);
  GST_OBJECT_LOCK(self);
  if (set_synth_prop(*self->synth, id, value)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (id) {
    case PROP_MODEL: g_free(self->model); self->model = g_value_dup_string(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_speechface_get_property(GObject *object, guint id, GValue *value, GParamSpec *pspec) {
  GstSpeechface *self = GST_SPEECHFACE(object);
  GST_OBJECT_LOCK(self);
  if (get_synth_prop(*self->synth, id, value)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (id) {
    case PROP_MODEL: g_value_set_string(value, self->model); break;
    case PROP_NORMALISATION: g_value_set_string(value, self->normalisation); break;
    case PROP_LATENCY: g_value_set_uint64(value, self->latency->get()); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_speechface_finalize(GObject *object) {
  GstSpeechface *self = GST_SPEECHFACE(object);
  delete self->state;
  delete self->synth;
  delete self->latency;
  g_free(self->model);
  G_OBJECT_CLASS(gst_speechface_parent_class)->finalize(object);
}

static void gst_speechface_class_init(GstSpeechfaceClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  gobject_class->set_property = gst_speechface_set_property;
  gobject_class->get_property = gst_speechface_get_property;
  gobject_class->finalize = gst_speechface_finalize;
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject_class, PROP_MODEL,
      g_param_spec_string("model", "Model",
                          "Path of the speaker model (*.sfm); unset = $SPEECHFACE_MODEL or the installed default model",
                          DEFAULT_MODEL, GParamFlags(rw | GST_PARAM_MUTABLE_READY)));
  install_synth_props(gobject_class, true, true);
  g_object_class_install_property(
      gobject_class, PROP_NORMALISATION,
      g_param_spec_string("normalisation", "Feature normalisation",
                          "Speech feature normalisation the model was trained with (\"none\" = the paper, "
                          "\"cmvn\", \"speech-cmvn\"); fixed by the model, chosen at training (known from READY)",
                          nullptr, GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  g_object_class_install_property(
      gobject_class, PROP_LATENCY,
      g_param_spec_uint64("latency", "Latency", "Algorithmic latency in nanoseconds (known once caps are set)", 0,
                          G_MAXUINT64, 0, GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS)));
  /* SECTION:element-speechface
   * Synthesises video of a trained speaker's face from speech, any speaker's
   * in any language: raw audio in, raw video out, one frame per video frame
   * timed from the audio. The model property names the speaker (default: the
   * installed default model).
   *
   *   gst-launch-1.0 filesrc location=speech.wav ! wavparse ! audioconvert ! audioresample \
   *       ! speechface ! videoconvert ! autovideosink
   */
  gst_element_class_set_static_metadata(element_class, "Speech-driven face", "Filter/Converter/Audio/Video",
                                        "Synthesises video of a trained speaker's face from speech (any voice, any "
                                        "language): raw audio in, raw video out, one frame per video frame. "
                                        "Example: filesrc location=speech.wav ! wavparse ! audioconvert ! "
                                        "audioresample ! speechface ! videoconvert ! autovideosink",
                                        "speechface developers");
  gst_element_class_add_static_metadata(element_class, GST_ELEMENT_METADATA_DOC_URI,
                                        SPEECHFACE_DOC_URL "element.md#the-speechface-elements");
  gst_element_class_add_static_pad_template(element_class, &sink_template);
  gst_element_class_add_static_pad_template(element_class, &src_template);
  element_class->change_state = gst_speechface_change_state;
  mark_synth_prop_types();
}

static void gst_speechface_init(GstSpeechface *self) {
  self->sinkpad = gst_pad_new_from_static_template(&sink_template, "sink");
  gst_pad_set_chain_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_speechface_chain));
  gst_pad_set_event_function(self->sinkpad, GST_DEBUG_FUNCPTR(gst_speechface_sink_event));
  gst_element_add_pad(GST_ELEMENT(self), self->sinkpad);
  self->srcpad = gst_pad_new_from_static_template(&src_template, "src");
  gst_pad_set_event_function(self->srcpad, GST_DEBUG_FUNCPTR(gst_speechface_src_event));
  gst_pad_set_query_function(self->srcpad, GST_DEBUG_FUNCPTR(gst_speechface_src_query));
  gst_pad_use_fixed_caps(self->srcpad);
  gst_element_add_pad(GST_ELEMENT(self), self->srcpad);
  self->model = nullptr;
  self->synth = new SynthSettings();  // the library's defaults
  self->latency = new PublishedLatency();
  self->normalisation = nullptr;
  self->state = nullptr;
}

/* The output buffer pool, from downstream's answer to the allocation query
 * (synth_core: downstream's pool when it takes our caps, else ours). */
static gboolean setup_pool(GstSpeechface *self, GstCaps *caps) {
  State *st = self->state;
  st->drop_pool();
  GstQuery *q = gst_query_new_allocation(caps, TRUE);
  if (!gst_pad_peer_query(self->srcpad, q)) GST_DEBUG_OBJECT(self, "downstream did not answer the allocation query");
  guint size, min, max;
  GstBufferPool *pool = configure_output_pool(GST_OBJECT(self), q, caps, st->vinfo, &size, &min, &max);
  gst_query_unref(q);
  if (pool && gst_buffer_pool_set_active(pool, TRUE)) {
    st->pool = pool;
    return TRUE;
  }
  if (pool) gst_object_unref(pool);
  GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("Cannot set up an output buffer pool."), (nullptr));
  return FALSE;
}

/* Negotiates the output for the current audio caps: the model's size and
 * frame rate unless downstream wants others; builds the synthesiser and the
 * output pool. */
static gboolean negotiate_output(GstSpeechface *self) {
  State *st = self->state;
  GstCaps *tmpl = gst_pad_get_pad_template_caps(self->srcpad);
  GstCaps *peer = gst_pad_peer_query_caps(self->srcpad, tmpl);
  gst_caps_unref(tmpl);
  if (gst_caps_is_empty(peer)) {
    gst_caps_unref(peer);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Downstream accepts no raw video speechface can produce."), (nullptr));
    return FALSE;
  }
  peer = fixate_output_caps(peer, st->model.get());
  GstVideoInfo vi;
  if (!gst_video_info_from_caps(&vi, peer)) {
    gst_caps_unref(peer);
    return FALSE;
  }
  GST_OBJECT_LOCK(self);
  SynthOptions o = options_for_output(self->synth->effective(), vi);
  GST_OBJECT_UNLOCK(self);
  try {  // the settings first: an error of theirs is not one of the caps
    o.validate();
  } catch (const std::exception &e) {
    gst_caps_unref(peer);
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Invalid synthesis settings."), ("%s", e.what()));
    return FALSE;
  }
  try {
    st->syn = std::make_unique<Synthesizer>(st->model, o, GST_AUDIO_INFO_RATE(&st->ainfo), GST_VIDEO_INFO_FPS_N(&vi),
                                            GST_VIDEO_INFO_FPS_D(&vi));
  } catch (const std::exception &e) {
    gst_caps_unref(peer);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Cannot synthesise for these caps."), ("%s", e.what()));
    return FALSE;
  }
  st->smoothing_applied = o.smoothing;
  st->vinfo = vi;
  st->timing.set_rate(vi);
  update_latency(self);
  GST_INFO_OBJECT(self, "output %" GST_PTR_FORMAT ", latency %.1f ms", peer, 1e3 * st->syn->latency_seconds());
  gboolean ok = gst_pad_push_event(self->srcpad, gst_event_new_caps(peer));
  ok = ok && setup_pool(self, peer);
  gst_caps_unref(peer);
  return ok;
}

static GstFlowReturn push_ready(GstSpeechface *self);

static gboolean set_audio_caps(GstSpeechface *self, GstCaps *caps) {
  State *st = self->state;
  if (!st) return FALSE;
  GstAudioInfo ai;
  if (!gst_audio_info_from_caps(&ai, caps)) return FALSE;
  if (st->syn && gst_audio_info_is_equal(&ai, &st->ainfo)) return TRUE;  // the same caps again
  // New audio caps mid-stream (another rate or channel count): the frames of
  // the audio so far go out, and a new synthesiser starts where that audio
  // ends, so the video's timestamps go on instead of starting over.
  GstClockTime t = GST_CLOCK_TIME_NONE;
  if (st->syn && st->audio.started()) {
    t = st->audio.end();
    st->syn->finish();
    push_ready(self);
  }
  st->ainfo = ai;
  if (!negotiate_output(self)) return FALSE;
  if (GST_CLOCK_TIME_IS_VALID(t)) st->start_at(t);
  return TRUE;
}

/* Downstream asked to renegotiate (RECONFIGURE): keep the output if it still
 * accepts it (only the pool is redone), else negotiate anew and start a new
 * stream at the current time, so timestamps stay continuous. */
static gboolean renegotiate(GstSpeechface *self) {
  State *st = self->state;
  GstCaps *cur = gst_pad_get_current_caps(self->srcpad);
  if (cur && gst_pad_peer_query_accept_caps(self->srcpad, cur)) {
    const gboolean ok = setup_pool(self, cur);
    gst_caps_unref(cur);
    return ok;
  }
  if (cur) gst_caps_unref(cur);
  // The new stream starts where the audio received so far ends; the frames
  // still inside the old synthesiser's latency window (a frame or two) are lost.
  const GstClockTime t = st->audio.end();
  if (!negotiate_output(self)) return FALSE;
  GST_INFO_OBJECT(self, "renegotiated; the new stream starts at %" GST_TIME_FORMAT, GST_TIME_ARGS(t));
  st->start_at(t);
  return TRUE;
}

/* Renders and pushes every ready frame. */
static GstFlowReturn push_ready(GstSpeechface *self) {
  State *st = self->state;
  if (gst_pad_check_reconfigure(self->srcpad) && !renegotiate(self)) {
    gst_pad_mark_reconfigure(self->srcpad);
    return GST_PAD_IS_FLUSHING(self->srcpad) ? GST_FLOW_FLUSHING : GST_FLOW_NOT_NEGOTIATED;
  }
  Synthesizer &syn = *st->syn;
  GST_OBJECT_LOCK(self);
  const gint want_smoothing = self->synth->smoothing();
  GST_OBJECT_UNLOCK(self);
  if (want_smoothing != st->smoothing_applied) {  // a wider window is more latency: announced
    syn.set_smoothing(want_smoothing);
    st->smoothing_applied = want_smoothing;
    update_latency(self);
  }
  while (syn.frames_ready() > 0) {
    const guint64 n = guint64(syn.next_frame());
    // QoS: a frame already late downstream is dropped (its parameters still advance).
    const GstClockTime pts = st->timing.pts(n), dur = st->timing.duration(n);
    if (st->qos.late(gst_segment_to_running_time(&st->segment, GST_FORMAT_TIME, pts + dur))) {
      syn.skip(&st->info);
      GST_DEBUG_OBJECT(self, "dropping late frame %" G_GUINT64_FORMAT, n);
      st->qos.dropped(GST_ELEMENT(self), false, gst_segment_to_running_time(&st->segment, GST_FORMAT_TIME, pts),
                      gst_segment_to_stream_time(&st->segment, GST_FORMAT_TIME, pts), pts, dur);
      continue;
    }
    GstBuffer *out = nullptr;
    GstFlowReturn fr = gst_buffer_pool_acquire_buffer(st->pool, &out, nullptr);
    if (fr != GST_FLOW_OK) return fr;
    fr = render_frame(GST_ELEMENT(self), syn, st->vinfo, out, st->timing, n, n == 0, &st->info);
    if (fr != GST_FLOW_OK) {
      gst_buffer_unref(out);
      return fr;
    }
    st->qos.processed();
    // No frame before a segment: when upstream's segment never reached us
    // (it was queued behind caps we refused), downstream gets ours.
    if (GstEvent *seg = gst_pad_get_sticky_event(self->srcpad, GST_EVENT_SEGMENT, 0)) gst_event_unref(seg);
    else gst_pad_push_event(self->srcpad, gst_event_new_segment(&st->segment));
    fr = gst_pad_push(self->srcpad, out);
    if (fr != GST_FLOW_OK) return fr;
  }
  return GST_FLOW_OK;
}

/* Pushes n samples of silence (a gap or a discontinuity). */
static GstFlowReturn push_silence(GstSpeechface *self, guint64 n) {
  State *st = self->state;
  static const float zeros[1024] = {0};
  while (n > 0) {
    const size_t k = size_t(std::min<guint64>(n, 1024));
    st->syn->push(zeros, k);
    st->audio.advance(k);
    n -= k;
    const GstFlowReturn r = push_ready(self);
    if (r != GST_FLOW_OK) return r;
  }
  return GST_FLOW_OK;
}

/* The audio goes on at time `to` (a discontinuity, or a gap's end; placed
 * with `tolerance`): a hole is filled with silence, and a jump, a hole of more
 * than AudioTimeline::kMaxFill, restarts the stream at the new time instead
 * of rendering hours of frames at full speed. Returns, in *drop (when
 * given), how many samples of audio at `to` were already covered. */
static GstFlowReturn resume_at(GstSpeechface *self, GstClockTime to, GstClockTime tolerance,
                               guint64 *drop = nullptr) {
  State *st = self->state;
  const AudioTimeline::Place p = st->audio.place(to, tolerance);
  if (drop) *drop = p.kind == AudioTimeline::Kind::Overlap ? p.samples : 0;
  if (p.kind == AudioTimeline::Kind::Hole) return push_silence(self, p.samples);
  if (p.kind != AudioTimeline::Kind::Jump) return GST_FLOW_OK;
  GST_ELEMENT_WARNING(self, STREAM, FAILED, ("The audio timestamps jumped forward."),
                      ("%.1f s ahead of the audio so far (more than %.0f s): the stream restarts at the new time "
                       "instead of filling the hole with silence",
                       double(to - st->audio.end()) / GST_SECOND, double(AudioTimeline::kMaxFill) / GST_SECOND));
  st->syn->finish();
  const GstFlowReturn r = push_ready(self);
  reset_stream(self);
  st->start_at(to);
  return r;
}

static GstFlowReturn gst_speechface_chain(GstPad *, GstObject *parent, GstBuffer *buf) {
  GstSpeechface *self = GST_SPEECHFACE(parent);
  State *st = self->state;
  if (!st || !st->syn) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("No caps were set before the first buffer."), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const int rate = GST_AUDIO_INFO_RATE(&st->ainfo);
  if (!st->audio.started()) st->start_at(GST_BUFFER_PTS_IS_VALID(buf) ? GST_BUFFER_PTS(buf) : st->segment.start);
  GstFlowReturn ret = GST_FLOW_OK;
  // A discontinuity: placed on the timeline (a hole filled with silence, the
  // mouth closed; what was already covered dropped; a jump restarts).
  guint64 drop = 0;
  if (GST_BUFFER_IS_DISCONT(buf) && GST_BUFFER_PTS_IS_VALID(buf) && st->audio.samples() > 0) {
    GST_DEBUG_OBJECT(self, "discontinuity at %" GST_TIME_FORMAT ", the audio so far ends at %" GST_TIME_FORMAT,
                     GST_TIME_ARGS(GST_BUFFER_PTS(buf)), GST_TIME_ARGS(st->audio.end()));
    ret = resume_at(self, GST_BUFFER_PTS(buf), AudioTimeline::kTolerance, &drop);
    if (ret != GST_FLOW_OK) { gst_buffer_unref(buf); return ret; }
  }
  GstMapInfo mi;
  if (!gst_buffer_map(buf, &mi, GST_MAP_READ)) {
    gst_buffer_unref(buf);
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map an input buffer."), (nullptr));
    return GST_FLOW_ERROR;
  }
  // The samples go to the synthesiser straight from the buffer (NaN, Inf and
  // clipping are sanitised there), in frame-sized pieces so that frames
  // leave as soon as they are ready.
  const float *x = reinterpret_cast<const float *>(mi.data);
  const size_t frames = mi.size / sizeof(float);
  const size_t piece = size_t(std::max(1, rate / 50));
  for (size_t i = size_t(std::min<guint64>(drop, frames)); i < frames && ret == GST_FLOW_OK; i += piece) {
    const size_t k = std::min(piece, frames - i);
    st->syn->push(x + i, k);
    st->audio.advance(k);
    ret = push_ready(self);
  }
  gst_buffer_unmap(buf, &mi);
  gst_buffer_unref(buf);
  return ret;
}

static gboolean gst_speechface_sink_event(GstPad *pad, GstObject *parent, GstEvent *event) {
  GstSpeechface *self = GST_SPEECHFACE(parent);
  State *st = self->state;
  switch (GST_EVENT_TYPE(event)) {
    case GST_EVENT_CAPS: {
      GstCaps *caps;
      gst_event_parse_caps(event, &caps);
      const gboolean ok = set_audio_caps(self, caps);
      gst_event_unref(event);
      return ok;
    }
    case GST_EVENT_SEGMENT: {
      if (!st) break;
      const GstSegment *seg;
      gst_event_parse_segment(event, &seg);
      if (seg->format != GST_FORMAT_TIME) {
        gst_event_unref(event);
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Only TIME segments are supported."), (nullptr));
        return FALSE;
      }
      if (seg->rate < 0) {  // speech played backwards drives no mouth; the frame timing assumes forward time
        gst_event_unref(event);
        GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Reverse playback is not supported."),
                          ("the segment's rate is %g", seg->rate));
        return FALSE;
      }
      // A new segment starts a new stream for the synthesiser; drain the old one first.
      if (st->syn && st->syn->next_frame() + st->syn->frames_ready() > 0) {
        st->syn->finish();
        push_ready(self);
      }
      st->segment = *seg;
      reset_stream(self);
      break;
    }
    case GST_EVENT_GAP: {
      if (!st || !st->syn) break;
      GstClockTime ts, dur;
      gst_event_parse_gap(event, &ts, &dur);
      if (!st->audio.started() && GST_CLOCK_TIME_IS_VALID(ts)) st->start_at(ts);
      // A gap's end is exact, and a gap carries no samples to drop.
      if (st->audio.started() && GST_CLOCK_TIME_IS_VALID(ts) && GST_CLOCK_TIME_IS_VALID(dur) &&
          ts <= G_MAXUINT64 - dur)
        resume_at(self, ts + dur, 0);
      gst_event_unref(event);
      return TRUE;
    }
    case GST_EVENT_EOS:
      if (st && st->syn) {
        st->syn->finish();
        push_ready(self);
        GST_INFO_OBJECT(self, "end of stream: %" G_GUINT64_FORMAT " frames pushed, %" G_GUINT64_FORMAT
                        " dropped as late (QoS)", st->qos.processed_count(), st->qos.dropped_count());
      }
      break;
    case GST_EVENT_FLUSH_STOP:
      reset_stream(self);
      break;
    default:
      break;
  }
  return gst_pad_event_default(pad, parent, event);
}

static gboolean gst_speechface_src_event(GstPad *pad, GstObject *parent, GstEvent *event) {
  GstSpeechface *self = GST_SPEECHFACE(parent);
  if (GST_EVENT_TYPE(event) == GST_EVENT_QOS && self->state) self->state->qos.on_event(event);
  return gst_pad_event_default(pad, parent, event);
}

static gboolean gst_speechface_src_query(GstPad *pad, GstObject *parent, GstQuery *query) {
  GstSpeechface *self = GST_SPEECHFACE(parent);
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) {
    if (!gst_pad_peer_query(self->sinkpad, query)) return FALSE;
    gboolean live;
    GstClockTime min, max;
    gst_query_parse_latency(query, &live, &min, &max);
    const GstClockTime ours = self->latency->get();
    min += ours;
    if (GST_CLOCK_TIME_IS_VALID(max)) max += ours;
    gst_query_set_latency(query, live, min, max);
    return TRUE;
  }
  return gst_pad_query_default(pad, parent, query);
}

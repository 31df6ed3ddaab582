/* speechface: speechfaceresync — lip re-sync of the speaker's own footage.
 *
 * Two always sink pads, "video" (RGB) and "audio" (F32LE mono, any rate), and
 * a "src" pad with the video's own caps. Every input video frame comes out,
 * with its own PTS, duration and flags, and only the mouth changed: the face
 * is tracked (a full detection every redetect-interval frames, a local search
 * between), the model's mouth is synthesised from the speech at the frame's
 * time and drawn in at the tracked pose (lib/speechface/resync). Frames
 * without a face pass through unchanged.
 *
 * Built on GstAggregator rather than GstVideoAggregator: the latter mixes
 * video pads (one output frame per output time, inputs converted and
 * composited), while here one pad is audio, and the output is the video
 * pad's own frames, one for one. GstAggregator gives the running-time
 * synchronisation of the two streams, live timeouts and latency handling.
 *
 * Timing: frame n of the synthesiser belongs to running time t0 + n / fps,
 * t0 the first video frame's. Audio is placed on that timeline by its running
 * time: a gap is filled with silence (the mouth closes), an overlap is
 * dropped. A video frame waits until the audio reaches its time plus the
 * synthesis latency (reported as the element's latency), or the audio pad is
 * at EOS, or, live, the aggregator's deadline passes: the missing speech is
 * then silence, so the video never stalls.
 */
#include "gstspeechfaceresync.h"

#include <gst/audio/audio.h>
#include <gst/video/video.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "speechface/error.h"
#include "speechface/resync/resync.h"
#include "synth_core.h"
#include "synth_props.h"

GST_DEBUG_CATEGORY_STATIC(gst_speechface_resync_debug);
#define GST_CAT_DEFAULT gst_speechface_resync_debug

using namespace speechface;

enum {
  PROP_0,
  PROP_MODEL,
  PROP_REDETECT_INTERVAL,
  PROP_FITS,
  PROP_SYNTHESIS_LATENCY,
  PROP_FRAMES_RESYNCED,
  PROP_FRAMES_PASSED,
};

#define DEFAULT_REDETECT_INTERVAL 10

static GstStaticPadTemplate video_template = GST_STATIC_PAD_TEMPLATE(
    "video", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(SPEECHFACE_VIDEO_CAPS("RGB")));
static GstStaticPadTemplate audio_template =
    GST_STATIC_PAD_TEMPLATE("audio", GST_PAD_SINK, GST_PAD_ALWAYS, GST_STATIC_CAPS(SPEECHFACE_AUDIO_CAPS));
static GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(SPEECHFACE_VIDEO_CAPS("RGB")));

namespace {
// Streaming state: made when both caps are known, reset on flush.
struct Stream {
  std::unique_ptr<Resyncer> rs;
  FrameTiming timing;  // timing.base: running time of synthesiser frame 0, none until the first video frame
  AudioTimeline audio; // the samples given to the synthesiser, from timing.base
  bool warned = false;
  Stream() { timing.base = GST_CLOCK_TIME_NONE; }
  // Frame 0 and the audio's first sample at running time t.
  void start_at(GstClockTime t, int rate) {
    timing.base = t;
    audio.start(t, rate);
  }
};

// Streaming state, as speechface's and speechfacesrc's: made in start (the
// model and the tracker's landmark model loaded), dropped in stop. Only the
// streaming threads touch it, between the two.
struct State {
  std::shared_ptr<const Model> model;
  std::shared_ptr<const void> predictor;  // the tracker's landmark model
  GstVideoInfo vinfo;
  bool have_vinfo = false;
  int rate = 0;                   // the audio's, 0 before its caps
  std::unique_ptr<Stream> stream;  // made when both caps are known, reset on flush
  std::vector<float> silence = std::vector<float>(4800, 0.0f);  // pushed in pieces: never resized
};
}  // namespace

struct _GstSpeechfaceResync {
  GstAggregator parent;
  GstAggregatorPad *vpad, *apad;
  /* settings (object lock) */
  gchar *model;
  SynthSettings *synth;  // the synthesis properties; copied when a stream starts
  gint redetect_interval;
  gint fits;
  guint64 resynced, passed;
  PublishedLatency *latency;
  gulong unlinked_probe[2];  // require_other_pad on the video and the audio pad, while it waits for a first buffer
  /* streaming state: between start and stop */
  State *state;
};

G_DEFINE_TYPE_WITH_CODE(GstSpeechfaceResync, gst_speechface_resync, GST_TYPE_AGGREGATOR,
                        GST_DEBUG_CATEGORY_INIT(gst_speechface_resync_debug, "speechfaceresync", 0,
                                                "lip re-sync"));
GST_ELEMENT_REGISTER_DEFINE(speechfaceresync, "speechfaceresync", GST_RANK_NONE, GST_TYPE_SPEECHFACE_RESYNC);

static GstPadProbeReturn require_other_pad(GstPad *pad, GstPadProbeInfo *info, gpointer element);

static void remove_unlinked_probes(GstSpeechfaceResync *self) {
  GstAggregatorPad *pads[2] = {self->vpad, self->apad};
  for (int k = 0; k < 2; ++k) {
    GST_OBJECT_LOCK(self);
    const gulong id = self->unlinked_probe[k];
    self->unlinked_probe[k] = 0;
    GST_OBJECT_UNLOCK(self);
    if (id) gst_pad_remove_probe(GST_PAD(pads[k]), id);
  }
}

static SynthOptions synth_options(GstSpeechfaceResync *self) {
  GST_OBJECT_LOCK(self);
  SynthOptions o = self->synth->effective();
  GST_OBJECT_UNLOCK(self);
  o.eyes = Eyes::Open;  // the eyes are the footage's; only the mouth node is drawn
  return o;
}

static void set_latency(GstSpeechfaceResync *self, double seconds) {
  const GstClockTime l = GstClockTime(std::llround(seconds * GST_SECOND));
  gst_aggregator_set_latency(GST_AGGREGATOR(self), l, l);
  publish_latency(GST_ELEMENT(self), *self->latency, l);
}

static void drop_stream(GstSpeechfaceResync *self) {
  if (self->state) self->state->stream.reset();
}

/* The stream needs the video's frame rate and the audio's sample rate. */
static gboolean make_stream(GstSpeechfaceResync *self) {
  State &st = *self->state;
  if (st.stream) return TRUE;
  if (!st.have_vinfo || st.rate <= 0) return FALSE;
  TrackerOptions to;
  GST_OBJECT_LOCK(self);
  to.redetect_interval = self->redetect_interval;
  to.fits = self->fits;
  GST_OBJECT_UNLOCK(self);
  auto s = std::make_unique<Stream>();
  try {
    s->rs = std::make_unique<Resyncer>(st.model, synth_options(self), to, st.rate, GST_VIDEO_INFO_FPS_N(&st.vinfo),
                                       GST_VIDEO_INFO_FPS_D(&st.vinfo));
    s->timing.set_rate(st.vinfo);
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Cannot set up lip re-sync."), ("%s", e.what()));
    return FALSE;
  }
  set_latency(self, s->rs->synth().latency_seconds());
  st.stream = std::move(s);
  return TRUE;
}

static gboolean gst_speechface_resync_start(GstAggregator *agg) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  GST_OBJECT_LOCK(self);
  gchar *path = g_strdup(self->model);
  self->resynced = self->passed = 0;
  GST_OBJECT_UNLOCK(self);
  const char *env = g_getenv("SPEECHFACE_MODEL");
  if ((!path || !*path) && env && *env) {  // a model named in the environment is the user's choice too
    g_free(path);
    path = g_strdup(env);
  }
  if (!path || !*path) {
    // The default model is the virtual speaker: its mouth on a real person's
    // face is a cartoon pasted in. A re-sync needs a model of this person.
    g_free(path);
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS,
                      ("speechfaceresync needs a model of the person in the video: set model=M.sfm."),
                      ("train one on their footage with speechface-train --video FOOTAGE -o M.sfm, or let "
                       "speechface-resync train one; the default model is the virtual speaker, not this person"));
    return FALSE;
  }
  auto st = std::make_unique<State>();
  st->model = load_model_or_post_error(GST_ELEMENT(self), path);
  g_free(path);
  if (!st->model) return FALSE;
  if (st->model->nodes.size() < 2) {
    GST_ELEMENT_ERROR(self, RESOURCE, SETTINGS, ("The speechface model has no mouth node to re-sync."),
                      ("a model trained with speechface-train has one; this one has %zu node(s)",
                       st->model->nodes.size()));
    return FALSE;
  }
  try {
    // The latency before caps are known: the model's frame rate, 48 kHz.
    Synthesizer probe(st->model, synth_options(self), 48000);
    set_latency(self, probe.latency_seconds());
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, LIBRARY, SETTINGS, ("Cannot set up lip re-sync."), ("%s", e.what()));
    return FALSE;
  }
  try {
    // The tracker's landmark model now, not on the first frame (1-2 s).
    st->predictor = FaceTracker::preload();
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(self, RESOURCE, OPEN_READ, ("Could not load the face tracker's landmark model."),
                      ("%s", e.what()));
    return FALSE;
  }
  delete self->state;
  self->state = st.release();
  remove_unlinked_probes(self);
  GstAggregatorPad *pads[2] = {self->vpad, self->apad};
  for (int k = 0; k < 2; ++k) {
    const gulong id = gst_pad_add_probe(
        GST_PAD(pads[k]), GstPadProbeType(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_BUFFER_LIST),
        require_other_pad, self, nullptr);
    GST_OBJECT_LOCK(self);
    self->unlinked_probe[k] = id;
    GST_OBJECT_UNLOCK(self);
  }
  return TRUE;
}

static gboolean gst_speechface_resync_stop(GstAggregator *agg) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  remove_unlinked_probes(self);
  delete self->state;
  self->state = nullptr;
  return TRUE;
}

static GstFlowReturn gst_speechface_resync_flush(GstAggregator *agg) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  if (self->state && self->state->stream) {
    Stream &s = *self->state->stream;
    s.rs->reset();
    s.timing.base = GST_CLOCK_TIME_NONE;
    s.audio.clear();
  }
  return GST_FLOW_OK;
}

static gboolean gst_speechface_resync_sink_event(GstAggregator *agg, GstAggregatorPad *pad, GstEvent *event) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  if (GST_EVENT_TYPE(event) == GST_EVENT_CAPS && self->state) {
    State &st = *self->state;
    GstCaps *caps;
    gst_event_parse_caps(event, &caps);
    if (pad == self->vpad) {
      GstVideoInfo vi;
      if (!gst_video_info_from_caps(&vi, caps)) {
        GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Invalid video caps."), ("%" GST_PTR_FORMAT, caps));
        gst_event_unref(event);
        return FALSE;
      }
      const bool same = st.have_vinfo && GST_VIDEO_INFO_FPS_N(&vi) == GST_VIDEO_INFO_FPS_N(&st.vinfo) &&
                        GST_VIDEO_INFO_FPS_D(&vi) == GST_VIDEO_INFO_FPS_D(&st.vinfo);
      st.vinfo = vi;
      st.have_vinfo = true;
      if (!same) drop_stream(self);
      gst_pad_mark_reconfigure(GST_AGGREGATOR_SRC_PAD(agg));
    } else {
      GstAudioInfo ai;
      if (!gst_audio_info_from_caps(&ai, caps)) {
        GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("Invalid audio caps."), ("%" GST_PTR_FORMAT, caps));
        gst_event_unref(event);
        return FALSE;
      }
      if (GST_AUDIO_INFO_RATE(&ai) != st.rate) drop_stream(self);
      st.rate = GST_AUDIO_INFO_RATE(&ai);
    }
  } else if (GST_EVENT_TYPE(event) == GST_EVENT_SEGMENT) {
    const GstSegment *seg;
    gst_event_parse_segment(event, &seg);
    if (seg->format != GST_FORMAT_TIME) {
      GST_ELEMENT_ERROR(self, STREAM, FORMAT, ("Only TIME segments are supported."), (nullptr));
      gst_event_unref(event);
      return FALSE;
    }
    // (A negative rate never gets here: refuse_reverse drops it first.)
  } else if (GST_EVENT_TYPE(event) == GST_EVENT_GAP && pad->segment.format != GST_FORMAT_TIME) {
    // A gap on a pad whose segment never arrived (its caps were refused, so
    // the sticky segment behind them was not delivered): nothing to fill,
    // and GstAggregator would clip it against an undefined segment.
    gst_event_unref(event);
    return TRUE;
  }
  return GST_AGGREGATOR_CLASS(gst_speechface_resync_parent_class)->sink_event(agg, pad, event);
}

static GstFlowReturn gst_speechface_resync_update_src_caps(GstAggregator *agg, GstCaps *, GstCaps **ret) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  GstCaps *vc = gst_pad_get_current_caps(GST_PAD(self->vpad));
  if (!vc) {
    *ret = nullptr;
    return GST_AGGREGATOR_FLOW_NEED_DATA;
  }
  *ret = vc;  // the output is the input video, frame for frame
  return GST_FLOW_OK;
}

/* The running time an audio buffer starts at; GST_CLOCK_TIME_NONE when it
 * has no usable timestamp (it then follows the audio so far). */
static GstClockTime audio_time(GstSpeechfaceResync *self, GstBuffer *buf) {
  const GstClockTime pts = GST_BUFFER_PTS(buf);
  if (!GST_CLOCK_TIME_IS_VALID(pts)) return GST_CLOCK_TIME_NONE;
  return gst_segment_to_running_time(&self->apad->segment, GST_FORMAT_TIME, pts);
}

/* Gives the synthesiser n samples of silence (the mouth closes), in pieces
 * of the state's silence buffer. */
static void push_silence(State &st, guint64 n) {
  Stream &s = *st.stream;
  while (n > 0) {
    const size_t k = size_t(std::min<guint64>(n, st.silence.size()));
    s.rs->synth().push(st.silence.data(), k);
    s.audio.advance(k);
    n -= k;
  }
}

/* Gives the synthesiser one audio buffer, placed on the stream's audio
 * timeline at running time `at` (GST_CLOCK_TIME_NONE: right after the audio
 * so far): a hole before it is silence (the mouth closes), what was already
 * covered (by silence, or an overlap) is dropped. The caller has filled any
 * hole longer than a frame. */
static void push_audio(GstSpeechfaceResync *self, GstBuffer *buf, GstClockTime at) {
  Stream &s = *self->state->stream;
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_READ)) return;
  const float *x = reinterpret_cast<const float *>(map.data);
  size_t n = map.size / sizeof(float);
  const AudioTimeline::Place p =
      GST_CLOCK_TIME_IS_VALID(at) ? s.audio.place(at) : AudioTimeline::Place{};
  if (p.kind == AudioTimeline::Kind::Hole) {
    GST_DEBUG_OBJECT(self, "audio gap of %" G_GUINT64_FORMAT " samples", p.samples);
    push_silence(*self->state, p.samples);
  } else if (p.kind == AudioTimeline::Kind::Overlap) {
    const size_t drop = size_t(std::min<guint64>(p.samples, n));
    x += drop;
    n -= drop;
  }
  if (n > 0) {
    s.rs->synth().push(x, n);
    s.audio.advance(n);
  }
  gst_buffer_unmap(buf, &map);
}

static GstFlowReturn gst_speechface_resync_aggregate(GstAggregator *agg, gboolean timeout) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(agg);
  GstBuffer *vb = gst_aggregator_pad_peek_buffer(self->vpad);
  if (!vb) return gst_aggregator_pad_is_eos(self->vpad) ? GST_FLOW_EOS : GST_FLOW_OK;
  State &st = *self->state;
  if (!st.have_vinfo) {
    gst_buffer_unref(vb);
    GST_ELEMENT_ERROR(self, CORE, NEGOTIATION, ("No caps on the video pad before its first buffer."), (nullptr));
    return GST_FLOW_NOT_NEGOTIATED;
  }
  const bool audio_eos = gst_aggregator_pad_is_eos(self->apad);
  if (st.rate <= 0) {
    if (!audio_eos && !timeout) {  // the audio's caps come with its first buffer
      gst_buffer_unref(vb);
      return GST_FLOW_OK;
    }
    st.rate = 48000;  // no audio at all: silence, at any rate
  }
  if (!make_stream(self)) {
    gst_buffer_unref(vb);
    return GST_FLOW_ERROR;
  }
  Stream &s = *st.stream;
  Synthesizer &syn = s.rs->synth();
  const GstClockTime rt = gst_segment_to_running_time(&self->vpad->segment, GST_FORMAT_TIME, GST_BUFFER_PTS(vb));
  if (!GST_CLOCK_TIME_IS_VALID(s.timing.base)) s.start_at(GST_CLOCK_TIME_IS_VALID(rt) ? rt : 0, st.rate);
  // The synthesiser frame for this video frame.
  const int fn = s.timing.fn, fd = s.timing.fd;
  long target = syn.next_frame();
  if (GST_CLOCK_TIME_IS_VALID(rt) && rt > s.timing.base)
    target = std::max(target, long(s.timing.nearest_frame(rt - s.timing.base)));
  // Speech until that frame is ready.
  // A video jump of more than AudioTimeline::kMaxFill (a DISCONT, a new
  // segment far on) starts the synthesiser's timeline again there, rather
  // than rendering the hole.
  if (target - syn.next_frame() > long(AudioTimeline::max_fill_frames(fn, fd))) {
    GST_DEBUG_OBJECT(self, "video jumped %ld frames ahead: the timeline starts again", target - syn.next_frame());
    s.rs->reset();
    s.start_at(GST_CLOCK_TIME_IS_VALID(rt) ? rt : 0, st.rate);
    target = 0;
  }
  const size_t frame_samples = size_t(s.timing.samples_before(1, st.rate));
  while (syn.frames_ready() <= target - syn.next_frame()) {
    GstBuffer *ab = gst_aggregator_pad_peek_buffer(self->apad);
    if (ab) {
      // Audio that starts further on than a frame from here (a hole in the
      // speech, or a timestamp far ahead): silence, one frame's worth at a
      // time and only as far as the video needs; the buffer waits.
      const GstClockTime at = audio_time(self, ab);
      const AudioTimeline::Place p = GST_CLOCK_TIME_IS_VALID(at) ? s.audio.place(at) : AudioTimeline::Place{};
      const bool ahead = p.kind == AudioTimeline::Kind::Hole || p.kind == AudioTimeline::Kind::Jump;
      if (ahead && p.samples > frame_samples) {
        gst_buffer_unref(ab);
        push_silence(st, frame_samples);
        continue;
      }
      push_audio(self, ab, at);
      gst_buffer_unref(ab);
      gst_aggregator_pad_drop_buffer(self->apad);
      continue;
    }
    if (!gst_aggregator_pad_is_eos(self->apad) && !timeout) {
      gst_buffer_unref(vb);
      return GST_FLOW_OK;  // wait for more audio
    }
    // Audio ended, or is late past the deadline: silence, one frame's worth.
    push_silence(st, frame_samples);
  }
  gst_buffer_unref(vb);
  while (syn.next_frame() < target) syn.skip(nullptr);
  GstBuffer *out = gst_aggregator_pad_pop_buffer(self->vpad);
  out = gst_buffer_make_writable(out);
  GstVideoFrame frame;
  if (!gst_video_frame_map(&frame, &st.vinfo, out, GST_MAP_READWRITE)) {
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Cannot map a video frame."), (nullptr));
    return GST_FLOW_ERROR;
  }
  ResyncResult r;
  try {
    ImageView v{static_cast<uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&frame, 0)), GST_VIDEO_FRAME_WIDTH(&frame),
                GST_VIDEO_FRAME_HEIGHT(&frame), size_t(GST_VIDEO_FRAME_PLANE_STRIDE(&frame, 0)), 3, false};
    r = s.rs->process(v);
  } catch (const std::exception &e) {
    gst_video_frame_unmap(&frame);
    gst_buffer_unref(out);
    GST_ELEMENT_ERROR(self, STREAM, FAILED, ("Lip re-sync failed."), ("%s", e.what()));
    return GST_FLOW_ERROR;
  }
  gst_video_frame_unmap(&frame);
  GST_OBJECT_LOCK(self);
  if (r.face) ++self->resynced;
  else ++self->passed;
  GST_OBJECT_UNLOCK(self);
  if (!s.warned && s.rs->misfit()) {
    s.warned = true;
    GST_ELEMENT_WARNING(self, STREAM, WRONG_TYPE, ("The model does not fit this face: it is probably a model of someone else."),
                        ("median fit error %.3f of the eye distance over the first faces, above %.2f; train a model "
                         "on this person's footage (speechface-train)",
                         double(s.rs->median_fit_error()), double(Resyncer::kMisfit)));
  }
  GstSegment *seg = &GST_AGGREGATOR_PAD(agg->srcpad)->segment;
  if (GST_BUFFER_PTS_IS_VALID(out))
    seg->position = GST_BUFFER_PTS(out) + (GST_BUFFER_DURATION_IS_VALID(out) ? GST_BUFFER_DURATION(out) : 0);
  return gst_aggregator_finish_buffer(agg, out);
}

static GstClockTime gst_speechface_resync_get_next_time(GstAggregator *agg) {
  return gst_aggregator_simple_get_next_time(agg);
}

static void gst_speechface_resync_set_property(GObject *object, guint prop_id, const GValue *value,
                                               GParamSpec *pspec) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(object);
  GST_OBJECT_LOCK(self);
  if (set_synth_prop(*self->synth, prop_id, value)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (prop_id) {
    case PROP_MODEL: g_free(self->model); self->model = g_value_dup_string(value); break;
    case PROP_REDETECT_INTERVAL: self->redetect_interval = g_value_get_int(value); break;
    case PROP_FITS: self->fits = g_value_get_int(value); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_speechface_resync_get_property(GObject *object, guint prop_id, GValue *value, GParamSpec *pspec) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(object);
  GST_OBJECT_LOCK(self);
  if (get_synth_prop(*self->synth, prop_id, value)) {
    GST_OBJECT_UNLOCK(self);
    return;
  }
  switch (prop_id) {
    case PROP_MODEL: g_value_set_string(value, self->model); break;
    case PROP_REDETECT_INTERVAL: g_value_set_int(value, self->redetect_interval); break;
    case PROP_FITS: g_value_set_int(value, self->fits); break;
    case PROP_SYNTHESIS_LATENCY: g_value_set_uint64(value, self->latency->get()); break;
    case PROP_FRAMES_RESYNCED: g_value_set_uint64(value, self->resynced); break;
    case PROP_FRAMES_PASSED: g_value_set_uint64(value, self->passed); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, prop_id, pspec); break;
  }
  GST_OBJECT_UNLOCK(self);
}

static void gst_speechface_resync_finalize(GObject *object) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(object);
  g_free(self->model);
  delete self->synth;
  delete self->latency;
  delete self->state;
  G_OBJECT_CLASS(gst_speechface_resync_parent_class)->finalize(object);
}

static void gst_speechface_resync_class_init(GstSpeechfaceResyncClass *klass) {
  GObjectClass *gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass *element_class = GST_ELEMENT_CLASS(klass);
  GstAggregatorClass *agg_class = GST_AGGREGATOR_CLASS(klass);
  gobject_class->set_property = gst_speechface_resync_set_property;
  gobject_class->get_property = gst_speechface_resync_get_property;
  gobject_class->finalize = gst_speechface_resync_finalize;
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS);
  const GParamFlags ro = GParamFlags(G_PARAM_READABLE | G_PARAM_STATIC_STRINGS);
  g_object_class_install_property(
      gobject_class, PROP_MODEL,
      g_param_spec_string("model", "Model",
                          "Path of the speaker's model (*.sfm), trained on this person's footage (speechface-train). "
                          "Required (unset: $SPEECHFACE_MODEL, else an error): the default model is the virtual "
                          "speaker, whose mouth does not belong on a real face",
                          nullptr, GParamFlags(rw | GST_PARAM_MUTABLE_READY)));
  // The synthesis properties of speechface, but the eyes: they are the footage's.
  install_synth_props(gobject_class, false);
  g_object_class_install_property(
      gobject_class, PROP_REDETECT_INTERVAL,
      g_param_spec_int("redetect-interval", "Re-detection interval",
                       "Search the whole frame for the face at least every N frames (a local search between)", 1,
                       1000, DEFAULT_REDETECT_INTERVAL, GParamFlags(rw | GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gobject_class, PROP_FITS,
      g_param_spec_int("fits", "Shape fits",
                       "Shape fits a frame the face tracker averages to place the mouth (from the face's box and "
                       "from boxes shifted by a few pixels): more is steadier and slower",
                       1, 5, TrackerOptions().fits, GParamFlags(rw | GST_PARAM_MUTABLE_READY)));
  g_object_class_install_property(
      gobject_class, PROP_SYNTHESIS_LATENCY,
      g_param_spec_uint64("synthesis-latency", "Synthesis latency",
                          "How far the speech must run ahead of a video frame before it can be re-synced, ns "
                          "(the element's reported latency). Not the 'latency' property: that one is "
                          "GstAggregator's, the extra time to wait for live inputs, and is set, not read",
                          0, G_MAXUINT64, 0, ro));
  g_object_class_install_property(
      gobject_class, PROP_FRAMES_RESYNCED,
      g_param_spec_uint64("frames-resynced", "Frames re-synced", "Frames whose mouth was re-synced", 0, G_MAXUINT64,
                          0, ro));
  g_object_class_install_property(
      gobject_class, PROP_FRAMES_PASSED,
      g_param_spec_uint64("frames-passed", "Frames passed", "Frames without a face, passed through unchanged", 0,
                          G_MAXUINT64, 0, ro));
  /* SECTION:element-speechfaceresync
   * Lip re-sync: the speaker's own footage on the video pad and new speech on
   * the audio pad give the same video, frame for frame, with only the mouth
   * changed to follow the speech. The model property names the speaker's
   * model (speechface-train), or $SPEECHFACE_MODEL; one of them is required.
   *
   *   gst-launch-1.0 -e filesrc location=speaker.mp4 ! decodebin ! videoconvert ! video/x-raw,format=RGB \
   *       ! speechfaceresync name=r model=speaker.sfm ! videoconvert ! autovideosink \
   *       filesrc location=new-speech.wav ! decodebin ! audioconvert ! audioresample \
   *       ! audio/x-raw,format=F32LE,channels=1 ! r.audio
   */
  gst_element_class_set_static_metadata(element_class, "Speech-driven lip re-sync", "Filter/Effect/Video",
                                        "Re-syncs the mouth of a speaker's footage (video pad) to new speech (audio "
                                        "pad), leaving the rest of each frame untouched; needs the speaker's model. "
                                        "Example: filesrc location=speaker.mp4 ! decodebin ! videoconvert ! "
                                        "video/x-raw,format=RGB ! speechfaceresync name=r model=speaker.sfm ! "
                                        "videoconvert ! autovideosink  filesrc location=new-speech.wav ! decodebin ! "
                                        "audioconvert ! audioresample ! audio/x-raw,format=F32LE,channels=1 ! r.audio",
                                        "speechface developers");
  gst_element_class_add_static_metadata(element_class, GST_ELEMENT_METADATA_DOC_URI,
                                        SPEECHFACE_DOC_URL "element.md#speechfaceresync-lip-re-sync-of-the-speakers-own-footage");
  gst_element_class_add_static_pad_template_with_gtype(element_class, &video_template, GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &audio_template, GST_TYPE_AGGREGATOR_PAD);
  gst_element_class_add_static_pad_template_with_gtype(element_class, &src_template, GST_TYPE_AGGREGATOR_PAD);
  agg_class->start = GST_DEBUG_FUNCPTR(gst_speechface_resync_start);
  agg_class->stop = GST_DEBUG_FUNCPTR(gst_speechface_resync_stop);
  agg_class->flush = GST_DEBUG_FUNCPTR(gst_speechface_resync_flush);
  agg_class->sink_event = GST_DEBUG_FUNCPTR(gst_speechface_resync_sink_event);
  agg_class->update_src_caps = GST_DEBUG_FUNCPTR(gst_speechface_resync_update_src_caps);
  agg_class->aggregate = GST_DEBUG_FUNCPTR(gst_speechface_resync_aggregate);
  agg_class->get_next_time = GST_DEBUG_FUNCPTR(gst_speechface_resync_get_next_time);
}

/* An always sink pad that nothing feeds would hold a non-live aggregator in
 * PAUSED for ever: GstAggregator waits for data on every pad and has no
 * deadline unless the pipeline is live. So when the first buffer reaches one
 * pad, the other must have a peer. A peer linked late (a demuxer's pad linked
 * from pad-added) gets kUnlinkedGraceUs to arrive; a pad still without one is
 * an error naming it. A live pipeline is left alone: the aggregator's deadline
 * already goes on without the late stream (silence, for the audio). */
static constexpr gint64 kUnlinkedGraceUs = G_USEC_PER_SEC;

static gboolean upstream_is_live(GstPad *pad) {
  GstQuery *q = gst_query_new_latency();
  gboolean live = FALSE;
  if (gst_pad_peer_query(pad, q)) gst_query_parse_latency(q, &live, nullptr, nullptr);
  gst_query_unref(q);
  return live;
}

static GstPadProbeReturn require_other_pad(GstPad *pad, GstPadProbeInfo *info, gpointer element) {
  GstSpeechfaceResync *self = GST_SPEECHFACE_RESYNC(element);
  GstPad *other = pad == GST_PAD(self->vpad) ? GST_PAD(self->apad) : GST_PAD(self->vpad);
  const gint64 until = g_get_monotonic_time() + kUnlinkedGraceUs;
  while (!gst_pad_is_linked(other) && !GST_PAD_IS_FLUSHING(pad) && g_get_monotonic_time() < until)
    g_usleep(10000);
  if (gst_pad_is_linked(other) || GST_PAD_IS_FLUSHING(pad) || upstream_is_live(pad)) {
    // Checked once a stream (start() adds the probe again).
    GST_OBJECT_LOCK(self);
    self->unlinked_probe[pad == GST_PAD(self->vpad) ? 0 : 1] = 0;
    GST_OBJECT_UNLOCK(self);
    return GST_PAD_PROBE_REMOVE;
  }
  GST_ELEMENT_ERROR(self, CORE, PAD,
                    ("The \"%s\" pad of speechfaceresync is not linked.", GST_PAD_NAME(other)),
                    ("data arrived on the \"%s\" pad, but nothing feeds the \"%s\" pad; a re-sync needs both the "
                     "footage (video) and the new speech (audio)",
                     GST_PAD_NAME(pad), GST_PAD_NAME(other)));
  gst_mini_object_unref(GST_MINI_OBJECT(GST_PAD_PROBE_INFO_DATA(info)));
  GST_PAD_PROBE_INFO_FLOW_RETURN(info) = GST_FLOW_NOT_LINKED;
  return GST_PAD_PROBE_HANDLED;
}

/* A segment of negative rate is refused before GstAggregator queues it: its
 * time level of a reverse segment without a stop raises GStreamer criticals
 * before sink_event would see the segment. */
static GstPadProbeReturn refuse_reverse(GstPad *pad, GstPadProbeInfo *info, gpointer element) {
  GstEvent *e = GST_PAD_PROBE_INFO_EVENT(info);
  if (GST_EVENT_TYPE(e) != GST_EVENT_SEGMENT) return GST_PAD_PROBE_OK;
  const GstSegment *seg;
  gst_event_parse_segment(e, &seg);
  if (seg->rate >= 0) return GST_PAD_PROBE_OK;
  GST_ELEMENT_ERROR(element, STREAM, NOT_IMPLEMENTED, ("Reverse playback is not supported."),
                    ("segment rate %g on pad %s", seg->rate, GST_PAD_NAME(pad)));
  return GST_PAD_PROBE_DROP;
}

static void gst_speechface_resync_init(GstSpeechfaceResync *self) {
  GstElementClass *klass = GST_ELEMENT_GET_CLASS(self);
  self->vpad = GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "video", "direction", GST_PAD_SINK,
                                               "template", gst_element_class_get_pad_template(klass, "video"),
                                               nullptr));
  gst_element_add_pad(GST_ELEMENT(self), GST_PAD(self->vpad));
  self->apad = GST_AGGREGATOR_PAD(g_object_new(GST_TYPE_AGGREGATOR_PAD, "name", "audio", "direction", GST_PAD_SINK,
                                               "template", gst_element_class_get_pad_template(klass, "audio"),
                                               nullptr));
  gst_element_add_pad(GST_ELEMENT(self), GST_PAD(self->apad));
  for (GstAggregatorPad *p : {self->vpad, self->apad})
    gst_pad_add_probe(GST_PAD(p), GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, refuse_reverse, self, nullptr);
  self->model = nullptr;
  self->synth = new SynthSettings();  // the library's defaults
  self->redetect_interval = DEFAULT_REDETECT_INTERVAL;
  self->fits = TrackerOptions().fits;
  self->resynced = self->passed = 0;
  self->latency = new PublishedLatency();
  self->unlinked_probe[0] = self->unlinked_probe[1] = 0;
  self->state = nullptr;
}

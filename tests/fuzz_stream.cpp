// Hostile audio streams into the speechface element's sink pad (issue 8).
//
// Each stream, from its own seed: random caps within the sink template
// (format, any rate in 8-384 kHz, mono or stereo) and random downstream caps
// within the source template; then a random run of buffers of random sizes
// (empty, a single byte, not a whole number of samples, up to 0.5 s),
// timestamps that go on, jump, go backwards or are missing, DISCONT flags,
// samples that are NaN, +-Inf, denormal, +-1e30, clipped or silent, flushes at
// random points, new segments, gaps, caps changes mid-stream, EOS with no
// data, and data after EOS.
//
// What must hold for every stream:
//  - no crash, no hang (a watchdog aborts a stream that takes over 60 s), no
//    sanitizer report (build with -Dsanitize=true);
//  - every push returns a flow GStreamer defines for it (OK, FLUSHING, EOS,
//    NOT_NEGOTIATED, ERROR), and an ERROR comes with an error message on the
//    bus that names the problem;
//  - every video buffer out has exactly the size of the negotiated caps and a
//    valid timestamp; within one segment, timestamps never go backwards.
//
// With FUZZ_ELEMENT=pair the same streams go into speechfacesink's sink pad
// instead (its template is F32LE 16 kHz mono, so most streams keep to that),
// and a speechfacesrc on the same channel, on a test clock, must make one
// frame for every tick of its clock whatever the sink receives: after every
// step, and after the audio's EOS. It must never post an error.
//
// With FUZZ_ELEMENT=resync they go into speechfaceresync's audio pad (F32LE
// mono at any rate, most of the time), from a thread of their own, while
// small faceless frames with exact timestamps go into its video pad: every
// frame must come out, with its caps' size and timestamps in order, unless an
// error message says why not. Flushes are left out here: a flush of one pad
// of an aggregator alone is not what a seek does.
//
// usage: fuzz-stream STREAMS [FIRST_SEED]   (SPEECHFACE_MODEL names the model)
#include <gst/audio/audio.h>
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <glib.h>

#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

namespace {

volatile sig_atomic_t g_seed = 0;

void on_alarm(int) {
  char msg[96];
  const int n = std::snprintf(msg, sizeof msg, "fuzz-stream: stream with seed %ld hung (over 60 s)\n", long(g_seed));
  if (write(2, msg, size_t(n)) < 0) {}
  _exit(3);
}

struct Failure {
  long seed;
  std::string what;
};
std::vector<Failure> g_failures;
std::map<std::string, long> g_errors;  // error message text -> streams

void fail(long seed, const std::string &what) {
  if (g_failures.size() < 50) g_failures.push_back({seed, what});
}

// A GLib or GStreamer critical or warning (a g_return_if_fail that tripped)
// fails the stream that raised it.
void on_log(const gchar *domain, GLogLevelFlags level, const gchar *message, gpointer) {
  if (level & (G_LOG_LEVEL_CRITICAL | G_LOG_LEVEL_WARNING | G_LOG_LEVEL_ERROR))
    fail(long(g_seed), std::string(domain ? domain : "") + " critical: " + (message ? message : ""));
  else
    g_log_default_handler(domain, level, message, nullptr);
}

const char *kVideoFormats[] = {"RGB", "BGR", "RGBx", "BGRx", "RGBA", "BGRA", "I420"};
const int kRates[] = {8000, 11025, 16000, 22050, 24000, 32000, 44100, 48000, 88200, 96000, 192000, 384000, 8001, 44099};

std::string audio_caps(std::mt19937_64 &rng, const char **fmt, int *rate, int *channels) {
  *fmt = rng() % 2 ? "F32LE" : "S16LE";
  *rate = rng() % 4 == 0 ? 8000 + int(rng() % 376001) : kRates[rng() % (sizeof kRates / sizeof *kRates)];
  *channels = 1 + int(rng() % 2);
  return "audio/x-raw,format=" + std::string(*fmt) + ",rate=" + std::to_string(*rate) +
         ",channels=" + std::to_string(*channels) + ",layout=interleaved";
}

// Mono F32LE, as speechfacesink (16 kHz), speechface and speechfaceresync's
// audio pad (any rate) take it, most of the time; anything else they must
// refuse.
std::string mono_f32_caps(std::mt19937_64 &rng, bool any_rate, const char **fmt, int *rate, int *channels) {
  if (rng() % 5 == 0) return audio_caps(rng, fmt, rate, channels);
  *fmt = "F32LE";
  *rate = !any_rate ? 16000 : rng() % 4 == 0 ? 8000 + int(rng() % 376001) : kRates[rng() % (sizeof kRates / sizeof *kRates)];
  *channels = 1;
  return "audio/x-raw,format=F32LE,rate=" + std::to_string(*rate) + ",channels=1,layout=interleaved";
}

// Caps by hand, not gst_harness_set_src_caps (which asserts that they were
// accepted): refusing caps is the element's right.
void push_caps(GstHarness *h, const std::string &c) {
  GstCaps *caps = gst_caps_from_string(c.c_str());
  const gboolean ok = gst_harness_push_event(h, gst_event_new_caps(caps));
  if (std::getenv("FUZZ_TRACE")) std::printf("  caps %s -> %s\n", c.c_str(), ok ? "accepted" : "refused");
  gst_caps_unref(caps);
}

gboolean push_plain_segment(GstHarness *h) {
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  return gst_harness_push_event(h, gst_event_new_segment(&seg));
}

// A segment that starts late, and now and then plays fast or in reverse.
GstEvent *hostile_segment(std::mt19937_64 &rng) {
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  seg.start = seg.time = GST_SECOND * (rng() % 5);
  if (rng() % 3 == 0) seg.rate = rng() % 2 ? 2.0 : -1.0;
  return gst_event_new_segment(&seg);
}

GstEvent *hostile_gap(std::mt19937_64 &rng) {
  const GstClockTime at = GST_SECOND * (rng() % 3);
  return gst_event_new_gap(at, GST_SECOND / (1 + rng() % 10));
}

// Pops the error messages on a bus; counts the first one's text in g_errors
// when `count`, and fails the stream on an error without text. True if any.
bool pop_errors(GstBus *bus, long seed, bool count, std::string *first = nullptr) {
  bool any = false;
  while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError *err = nullptr;
    gst_message_parse_error(m, &err, nullptr);
    if (!err || !err->message || !*err->message) fail(seed, "an error message with no text");
    else if (!any && count) ++g_errors[err->message];
    if (!any && first) *first = err && err->message ? err->message : "?";
    g_clear_error(&err);
    any = true;
    gst_message_unref(m);
  }
  return any;
}

// formats: 7 for the filter's source template, 6 (no I420) for speechfacesrc's.
std::string video_caps(std::mt19937_64 &rng, unsigned formats = 7) {
  switch (rng() % 4) {
  case 0: return "video/x-raw";  // anything: the element picks
  case 1: return std::string("video/x-raw,format=") + kVideoFormats[rng() % formats];
  default: {
    const int w = 16 + int(rng() % 200), h = 16 + int(rng() % 200), fps = 1 + int(rng() % 120);
    return std::string("video/x-raw,format=") + kVideoFormats[rng() % formats] + ",width=" + std::to_string(w) +
           ",height=" + std::to_string(h) + ",framerate=" + std::to_string(fps) + "/1,pixel-aspect-ratio=1/1";
  }
  }
}

float hostile_sample(std::mt19937_64 &rng, int kind, long i, int rate) {
  switch (kind) {
  case 0: return float(0.3 * std::sin(2 * M_PI * 200.0 * double(i) / rate));
  case 1: return 0.0f;
  case 2: return std::numeric_limits<float>::quiet_NaN();
  case 3: return rng() % 2 ? std::numeric_limits<float>::infinity() : -std::numeric_limits<float>::infinity();
  case 4: return std::numeric_limits<float>::denorm_min() * float(1 + rng() % 100);
  case 5: return rng() % 2 ? 1e30f : -1e30f;
  case 6: return i % 2 ? 1.0f : -1.0f;  // clipped square wave
  default: {  // a mixture
    const int k = int(rng() % 7);
    return hostile_sample(rng, k, i, rate);
  }
  }
}

GstBuffer *hostile_buffer(std::mt19937_64 &rng, const char *fmt, int rate, int channels, long *pos) {
  const int bps = (std::strcmp(fmt, "F32LE") == 0 ? 4 : 2) * channels;
  size_t bytes;
  switch (rng() % 8) {
  case 0: bytes = 0; break;
  case 1: bytes = 1 + rng() % 7; break;  // less than one frame, or not a whole number of them
  case 2: bytes = size_t(bps) * (1 + rng() % size_t(rate / 2 + 1)) + rng() % size_t(bps); break;
  default: bytes = size_t(bps) * (1 + rng() % size_t(rate / 10 + 1)); break;
  }
  GstBuffer *b = gst_buffer_new_allocate(nullptr, bytes, nullptr);
  GstMapInfo mi;
  gst_buffer_map(b, &mi, GST_MAP_WRITE);
  const int kind = int(rng() % 8);
  const long frames = long(bytes) / bps;
  if (std::strcmp(fmt, "F32LE") == 0) {
    for (size_t k = 0; k + 4 <= bytes; k += 4) {
      const float v = hostile_sample(rng, kind, *pos + long(k) / bps, rate);
      std::memcpy(mi.data + k, &v, 4);
    }
  } else {
    for (size_t k = 0; k + 2 <= bytes; k += 2) {
      const float v = hostile_sample(rng, kind == 2 || kind == 3 ? 6 : kind, *pos + long(k) / bps, rate);
      const int16_t s = int16_t(std::isfinite(v) ? std::max(-32768.0f, std::min(32767.0f, v * 32767.0f)) : 0);
      std::memcpy(mi.data + k, &s, 2);
    }
  }
  for (size_t k = size_t(frames) * size_t(bps); k < bytes; ++k) mi.data[k] = uint8_t(rng());
  gst_buffer_unmap(b, &mi);
  const GstClockTime t = gst_util_uint64_scale(guint64(std::max(0L, *pos)), GST_SECOND, guint64(rate));
  switch (rng() % 10) {
  case 0: GST_BUFFER_PTS(b) = GST_CLOCK_TIME_NONE; break;
  case 1: GST_BUFFER_PTS(b) = t > GST_SECOND ? t - GST_SECOND / 2 : 0; break;  // backwards
  case 2: GST_BUFFER_PTS(b) = t + GST_SECOND * (rng() % 3); break;             // a jump
  case 3: GST_BUFFER_PTS(b) = rng() % 2 ? 0 : G_MAXUINT64 / 4; break;          // far off
  default: GST_BUFFER_PTS(b) = t; break;
  }
  if (rng() % 2) GST_BUFFER_DURATION(b) = gst_util_uint64_scale(guint64(frames), GST_SECOND, guint64(rate));
  if (rng() % 6 == 0) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
  *pos += frames;
  return b;
}

// What the element sends downstream, checked in streaming order by a probe
// on its source pad: each buffer against the caps event before it, and its
// timestamp and duration against the frame clock (docs/element.md, Timing):
// frame n of a stream at t0 + n fps_d / fps_n exactly, t0 its first frame's,
// lasting until frame n + 1's. A stream starts after caps, a segment or a
// flush, and at a frame flagged DISCONT (a timestamp jump of over 10 s
// restarts the stream at the new time). speechfaceresync passes its video's
// own timestamps through: its input is on the frame clock, each frame lasting
// `input_duration`, and so must its output be.
struct Watch {
  long seed = 0;
  bool have_caps = false;
  GstVideoInfo vi;
  GstClockTime last_pts = GST_CLOCK_TIME_NONE;
  GstClockTime t0 = GST_CLOCK_TIME_NONE;  // the stream's first frame's PTS
  guint64 n = 0;                          // frames of the stream so far
  GstClockTime input_duration = GST_CLOCK_TIME_NONE;  // resync: every frame's duration
  long frames = 0;
};

GstPadProbeReturn watch_probe(GstPad *, GstPadProbeInfo *info, gpointer data) {
  Watch *w = static_cast<Watch *>(data);
  if (info->type & GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM) {
    GstEvent *e = GST_PAD_PROBE_INFO_EVENT(info);
    if (GST_EVENT_TYPE(e) == GST_EVENT_CAPS) {
      GstCaps *caps;
      gst_event_parse_caps(e, &caps);
      w->have_caps = gst_video_info_from_caps(&w->vi, caps);
      if (!w->have_caps) fail(w->seed, "caps downstream that are not video caps");
      w->t0 = GST_CLOCK_TIME_NONE;
    } else if (GST_EVENT_TYPE(e) == GST_EVENT_SEGMENT || GST_EVENT_TYPE(e) == GST_EVENT_FLUSH_STOP) {
      w->last_pts = GST_CLOCK_TIME_NONE;
      w->t0 = GST_CLOCK_TIME_NONE;
    }
    return GST_PAD_PROBE_OK;
  }
  GstBuffer *b = GST_PAD_PROBE_INFO_BUFFER(info);
  if (!w->have_caps) fail(w->seed, "a video buffer before any caps");
  else if (gst_buffer_get_size(b) != w->vi.size)
    fail(w->seed, "a video buffer of " + std::to_string(gst_buffer_get_size(b)) + " bytes for caps of " +
                      std::to_string(w->vi.size));
  const GstClockTime pts = GST_BUFFER_PTS(b);
  if (std::getenv("FUZZ_TRACE"))
    std::printf("  out pts %" G_GUINT64_FORMAT " dur %" G_GUINT64_FORMAT " size %zu\n", guint64(pts), guint64(GST_BUFFER_DURATION(b)), gst_buffer_get_size(b));
  if (!GST_CLOCK_TIME_IS_VALID(pts)) fail(w->seed, "a video buffer without a timestamp");
  else if (GST_CLOCK_TIME_IS_VALID(w->last_pts) && pts < w->last_pts)
    fail(w->seed, "video timestamps went backwards within a segment");
  w->last_pts = pts;
  if (GST_CLOCK_TIME_IS_VALID(pts) && w->have_caps && GST_VIDEO_INFO_FPS_N(&w->vi) > 0) {
    if (!GST_CLOCK_TIME_IS_VALID(w->t0) || GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_DISCONT)) { w->t0 = pts; w->n = 0; }
    const guint64 fn = guint64(GST_VIDEO_INFO_FPS_N(&w->vi)), fd = guint64(GST_VIDEO_INFO_FPS_D(&w->vi));
    const GstClockTime want = w->t0 + gst_util_uint64_scale(w->n, GST_SECOND * fd, fn);
    const GstClockTime next = w->t0 + gst_util_uint64_scale(w->n + 1, GST_SECOND * fd, fn);
    if (pts != want)
      fail(w->seed, "frame " + std::to_string(w->n) + " of a stream at " + std::to_string(pts) +
                        " ns, where the frame clock puts it at " + std::to_string(want));
    else if (GST_BUFFER_DURATION(b) != (GST_CLOCK_TIME_IS_VALID(w->input_duration) ? w->input_duration : next - want))
      fail(w->seed, "frame " + std::to_string(w->n) + " lasts " + std::to_string(GST_BUFFER_DURATION(b)) +
                        " ns, not the " + std::to_string(next - want) + " to the next frame's time (or the input's)");
    ++w->n;
  }
  ++w->frames;
  return GST_PAD_PROBE_OK;
}

void drain(GstHarness *h) {
  while (GstBuffer *b = gst_harness_try_pull(h)) gst_buffer_unref(b);
}

struct Outcome {
  long frames = 0;
  bool error = false;
};

Outcome run_stream(long seed, const std::string &model, bool pair) {
  std::mt19937_64 rng(uint64_t(seed) * 0x9E3779B97F4A7C15ull + 1);
  const std::string channel = "fuzz" + std::to_string(seed);
  GstHarness *h = gst_harness_new_parse(
      (pair ? "speechfacesink sync=false channel=" + channel : "speechface model=" + model).c_str());
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  // The pair: the source that must keep going, on a clock the test moves.
  GstHarness *hv = nullptr;
  GstBus *vbus = nullptr;
  if (pair) {
    hv = gst_harness_new_parse(("speechfacesrc channel=" + channel + " model=" + model).c_str());
    vbus = gst_bus_new();
    gst_element_set_bus(hv->element, vbus);
    gst_harness_use_testclock(hv);
  }
  GstHarness *out_h = pair ? hv : h;
  Watch watch;
  watch.seed = seed;
  GstPad *esrc = gst_pad_get_peer(out_h->sinkpad);
  const gulong probe = gst_pad_add_probe(esrc, GstPadProbeType(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM), watch_probe,
                    &watch, nullptr);
  gst_harness_set_sink_caps_str(out_h, video_caps(rng, pair ? 6 : 7).c_str());
  if (pair) gst_harness_play(hv);
  long ticks = 0;
  // One tick of the source's clock: it must make exactly one frame.
  auto tick = [&](const char *when) {
    if (!pair) return;
    if (!gst_harness_crank_single_clock_wait(hv)) { fail(seed, std::string("the source did not wait for its clock ") + when); return; }
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) fail(seed, std::string("the source made no frame ") + when);
    else gst_buffer_unref(b);
    ++ticks;
  };
  tick("at the start");
  const char *fmt;
  int rate, channels;
  auto new_caps = [&] {
    return mono_f32_caps(rng, !pair, &fmt, &rate, &channels);
  };
  const gboolean ok0 = gst_harness_push_event(h, gst_event_new_stream_start("fuzz"));
  push_caps(h, new_caps());
  const gboolean ok2 = push_plain_segment(h);
  if (std::getenv("FUZZ_TRACE")) std::printf("stream-start %d segment %d\n", ok0, ok2);
  Outcome out;

  long pos = 0;
  bool eos = false, errored = false;
  const int steps = int(rng() % 40);
  for (int s = 0; s < steps; ++s) {
    const unsigned a = unsigned(rng() % 100);
    GstFlowReturn fr = GST_FLOW_OK;
    if (std::getenv("FUZZ_TRACE")) std::printf("step %d action %u (frames so far %ld)\n", s, a, out.frames);
    if (a < 70) {
      fr = gst_harness_push(h, hostile_buffer(rng, fmt, rate, channels, &pos));
    } else if (a < 76) {
      gst_harness_push_event(h, gst_event_new_flush_start());
      gst_harness_push_event(h, gst_event_new_flush_stop(rng() % 2));
      push_plain_segment(h);  // a flush drops the segment: upstream sends a new one
      drain(h);
      eos = false;
    } else if (a < 81) {
      gst_harness_push_event(h, hostile_segment(rng));
    } else if (a < 85) {
      gst_harness_push_event(h, hostile_gap(rng));
    } else if (a < 91) {
      push_caps(h, new_caps());
    } else if (a < 95) {
      if (!pair) gst_harness_set_sink_caps_str(h, video_caps(rng).c_str());
    } else {
      gst_harness_push_event(h, gst_event_new_eos());
      eos = true;
    }
    if (fr != GST_FLOW_OK && fr != GST_FLOW_FLUSHING && fr != GST_FLOW_EOS && fr != GST_FLOW_NOT_NEGOTIATED &&
        fr != GST_FLOW_ERROR)
      fail(seed, std::string("a push returned ") + gst_flow_get_name(fr));
    if (fr == GST_FLOW_ERROR) errored = true;
    if (fr == GST_FLOW_EOS && !eos) fail(seed, "a push returned EOS before any EOS");
    if (!pair) drain(h);
    tick("after a step");
  }
  if (!eos) gst_harness_push_event(h, gst_event_new_eos());
  if (!pair) drain(h);
  for (int k = 0; k < 5; ++k) tick("after the audio's EOS");
  if (pair && watch.frames != ticks) fail(seed, std::to_string(ticks) + " clock ticks gave " + std::to_string(watch.frames) + " frames");
  std::string source_error;
  if (pair && pop_errors(vbus, seed, false, &source_error)) fail(seed, "the source posted an error: " + source_error);
  const bool error_message = pop_errors(bus, seed, true);
  if (errored && !error_message) fail(seed, "a push returned ERROR with no error message on the bus");
  out.error = error_message;
  out.frames = watch.frames;
  gst_pad_remove_probe(esrc, probe);
  gst_object_unref(esrc);
  if (pair) {
    gst_element_set_bus(hv->element, nullptr);
    gst_object_unref(vbus);
    gst_harness_teardown(hv);
  }
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
  return out;
}

// speechfaceresync: hostile audio on its audio pad, plain faceless video on
// its video pad.
Outcome run_resync_stream(long seed, const std::string &model) {
  std::mt19937_64 rng(uint64_t(seed) * 0x9E3779B97F4A7C15ull + 7);
  GstHarness *hv = gst_harness_new_with_padnames("speechfaceresync", "video", "src");
  g_object_set(hv->element, "model", model.c_str(), nullptr);
  GstHarness *ha = gst_harness_new_with_element(hv->element, "audio", nullptr);
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(hv->element, bus);
  Watch watch;
  watch.seed = seed;
  GstPad *esrc = gst_pad_get_peer(hv->sinkpad);
  const gulong probe = gst_pad_add_probe(esrc, GstPadProbeType(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM),
                                         watch_probe, &watch, nullptr);
  const int w = 16 + int(rng() % 80), h = 16 + int(rng() % 80), fps = 1 + int(rng() % 60);
  watch.input_duration = gst_util_uint64_scale(1, GST_SECOND, guint64(fps));  // the frames below all last this
  gst_harness_set_src_caps_str(hv, ("video/x-raw,format=RGB,width=" + std::to_string(w) + ",height=" + std::to_string(h) +
                                    ",framerate=" + std::to_string(fps) + "/1").c_str());
  gst_harness_play(hv);
  const uint64_t audio_seed = rng();
  bool audio_errored = false;  // written by the audio thread, read after join
  std::thread audio([&] {
    std::mt19937_64 ar(audio_seed);
    const char *fmt;
    int rate, channels;
    gst_harness_push_event(ha, gst_event_new_stream_start("fuzz-audio"));
    push_caps(ha, mono_f32_caps(ar, true, &fmt, &rate, &channels));
    push_plain_segment(ha);
    long pos = 0;
    bool eos = false;
    const int steps = int(ar() % 40);
    for (int k = 0; k < steps && !eos; ++k) {
      const unsigned a = unsigned(ar() % 100);
      GstFlowReturn fr = GST_FLOW_OK;
      if (std::getenv("FUZZ_TRACE")) std::printf("audio step %d action %u rate %d fmt %s\n", k, a, rate, fmt);
      if (a < 76) {
        fr = gst_harness_push(ha, hostile_buffer(ar, fmt, rate, channels, &pos));
      } else if (a < 83) {
        gst_harness_push_event(ha, hostile_segment(ar));
      } else if (a < 88) {
        gst_harness_push_event(ha, hostile_gap(ar));
      } else if (a < 96) {
        push_caps(ha, mono_f32_caps(ar, true, &fmt, &rate, &channels));
      } else {
        eos = true;
      }
      if (fr != GST_FLOW_OK && fr != GST_FLOW_FLUSHING && fr != GST_FLOW_EOS && fr != GST_FLOW_NOT_NEGOTIATED &&
          fr != GST_FLOW_ERROR)
        fail(seed, std::string("an audio push returned ") + gst_flow_get_name(fr));
      if (std::getenv("FUZZ_TRACE")) std::printf("  -> %s\n", gst_flow_get_name(fr));
      if (fr == GST_FLOW_ERROR) audio_errored = true;
      if (fr != GST_FLOW_OK) break;  // upstream stops pushing on a flow that is not OK
    }
    gst_harness_push_event(ha, gst_event_new_eos());
  });
  const int frames = 5 + int(rng() % 30);
  const gsize size = gsize(((w * 3 + 3) & ~3) * h);
  for (int n = 0; n < frames; ++n) {
    GstBuffer *b = gst_buffer_new_allocate(nullptr, size, nullptr);
    gst_buffer_memset(b, 0, uint8_t(90 + n % 40), size);
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(guint64(n), GST_SECOND, guint64(fps));
    GST_BUFFER_DURATION(b) = gst_util_uint64_scale(1, GST_SECOND, guint64(fps));
    const GstFlowReturn fr = gst_harness_push(hv, b);
    if (fr != GST_FLOW_OK) break;
  }
  gst_harness_push_event(hv, gst_event_new_eos());
  audio.join();
  // Every frame out, or an error message that says why not.
  bool error_message = false;
  long out_frames = 0;
  for (int waited = 0; waited < 2000 && out_frames < frames && !error_message; ++waited) {
    while (GstBuffer *b = gst_harness_try_pull(hv)) { ++out_frames; gst_buffer_unref(b); }
    if (out_frames >= frames) break;
    if (pop_errors(bus, seed, true)) error_message = true;
    else g_usleep(10000);
  }
  while (GstBuffer *b = gst_harness_try_pull(hv)) { ++out_frames; gst_buffer_unref(b); }
  if (!error_message) error_message = pop_errors(bus, seed, true);
  if (audio_errored && !error_message) fail(seed, "an audio push returned ERROR with no error message on the bus");
  if (!error_message && out_frames != frames)
    fail(seed, std::to_string(frames) + " frames in, " + std::to_string(out_frames) + " out, and no error message");
  if (out_frames > frames) fail(seed, "more frames out than in");
  Outcome out;
  out.frames = out_frames;
  out.error = error_message;
  gst_pad_remove_probe(esrc, probe);
  gst_object_unref(esrc);
  gst_element_set_bus(hv->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(ha);
  gst_harness_teardown(hv);
  return out;
}

}  // namespace

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  if (std::getenv("FUZZ_TRACE")) std::setvbuf(stdout, nullptr, _IONBF, 0);
  if (argc < 2) {
    std::fprintf(stderr, "usage: fuzz-stream STREAMS [FIRST_SEED]\n");
    return 2;
  }
  const char *model = std::getenv("SPEECHFACE_MODEL");
  if (!model) {
    std::fprintf(stderr, "fuzz-stream: set SPEECHFACE_MODEL to the model to load\n");
    return 2;
  }
  const long n = std::atol(argv[1]), first = argc > 2 ? std::atol(argv[2]) : 1;
  const char *target = std::getenv("FUZZ_ELEMENT");
  const bool pair = target && std::strcmp(target, "pair") == 0;
  const bool resync = target && std::strcmp(target, "resync") == 0;
  if (target && !pair && !resync && std::strcmp(target, "speechface") != 0) {
    std::fprintf(stderr, "fuzz-stream: FUZZ_ELEMENT must be speechface (the default), pair or resync\n");
    return 2;
  }
  std::signal(SIGALRM, on_alarm);
  g_log_set_default_handler(on_log, nullptr);
  long frames = 0, errors = 0;
  for (long k = 0; k < n; ++k) {
    g_seed = sig_atomic_t(first + k);
    alarm(60);
    const Outcome o = resync ? run_resync_stream(first + k, model) : run_stream(first + k, model, pair);
    alarm(0);
    frames += o.frames;
    errors += o.error;
  }
  std::printf("%ld hostile streams into %s (seeds %ld-%ld): %ld video frames out, %ld streams ended in an error message\n",
              n, pair ? "speechfacesink, speechfacesrc on its channel" : resync ? "speechfaceresync's audio pad" : "speechface", first, first + n - 1, frames, errors);
  for (const auto &e : g_errors) std::printf("  %5ld x \"%s\"\n", e.second, e.first.c_str());
  for (const Failure &f : g_failures) std::printf("FAIL seed %ld: %s\n", f.seed, f.what.c_str());
  if (!g_failures.empty()) {
    std::printf("%zu failures; rerun one with: fuzz-stream 1 SEED\n", g_failures.size());
    return 1;
  }
  return 0;
}

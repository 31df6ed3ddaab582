// The speechface element under GstHarness: caps, exact frame timing whatever
// the buffer sizes, EOS, flush, gaps, latency, errors, NaN, meta, threads and
// state changes.
#include <gst/audio/audio.h>
#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "../gst/gstspeechfacemeta.h"
#include "check.h"
#include "propose_pool.h"

static std::string g_model;

static GstHarness *make(const std::string &sink_caps, int rate = 16000, int channels = 1, const char *fmt = "F32LE") {
  GstHarness *h = gst_harness_new_parse(("speechface model=" + g_model).c_str());
  // Downstream's caps first: the element negotiates when the audio caps arrive.
  gst_harness_set_sink_caps_str(h, sink_caps.c_str());
  gst_harness_set_src_caps_str(h, ("audio/x-raw,format=" + std::string(fmt) + ",rate=" + std::to_string(rate) +
                                   ",channels=" + std::to_string(channels) + ",layout=interleaved")
                                      .c_str());
  return h;
}

// A speech-like test signal: modulated tones.
static float sample(long i, int rate) {
  const double t = double(i) / rate;
  return float(0.3 * std::sin(2 * M_PI * 180 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3 * t)) +
               0.1 * std::sin(2 * M_PI * 1200 * t));
}

static GstBuffer *audio_buffer(long start, long n, int rate, bool nan = false) {
  GstBuffer *b = gst_buffer_new_allocate(nullptr, size_t(n) * sizeof(float), nullptr);
  GstMapInfo mi;
  gst_buffer_map(b, &mi, GST_MAP_WRITE);
  float *f = reinterpret_cast<float *>(mi.data);
  for (long i = 0; i < n; ++i) f[i] = nan && i % 7 == 0 ? NAN : sample(start + i, rate);
  gst_buffer_unmap(b, &mi);
  GST_BUFFER_PTS(b) = gst_util_uint64_scale(guint64(start), GST_SECOND, guint64(rate));
  GST_BUFFER_DURATION(b) = gst_util_uint64_scale(guint64(start + n), GST_SECOND, guint64(rate)) - GST_BUFFER_PTS(b);
  return b;
}

// Pushes `seconds` of audio in buffers of `size` samples (0 = random sizes), then EOS.
static void push_audio(GstHarness *h, double seconds, int rate, long size) {
  const long total = long(std::llround(seconds * rate));
  guint32 seed = 12345;
  for (long i = 0; i < total;) {
    long n = size;
    if (size == 0) { seed = seed * 1103515245u + 12345u; n = 1 + long((seed >> 8) % 5000); }
    n = std::min(n, total - i);
    CHECK(gst_harness_push(h, audio_buffer(i, n, rate)) == GST_FLOW_OK);
    i += n;
  }
  CHECK(gst_harness_push_event(h, gst_event_new_eos()));
}

// Pulls every output buffer; checks PTS n = n / fps exactly and contiguous durations.
static guint check_output(GstHarness *h, int fps_n, int fps_d, bool *timing_ok) {
  guint n = 0;
  *timing_ok = true;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    const GstClockTime want = gst_util_uint64_scale(n, GST_SECOND * guint64(fps_d), guint64(fps_n));
    const GstClockTime next = gst_util_uint64_scale(n + 1, GST_SECOND * guint64(fps_d), guint64(fps_n));
    if (GST_BUFFER_PTS(b) != want || GST_BUFFER_DURATION(b) != next - want) *timing_ok = false;
    gst_buffer_unref(b);
    ++n;
  }
  return n;
}

TEST(exact_frame_count_and_timestamps_for_any_buffer_size) {
  for (int fps : {25, 30}) {
    for (long size : {1L, 160L, 640L, 1024L, 4096L, 0L}) {
      const double seconds = size == 1 ? 2.0 : 4.0;
      GstHarness *h = make("video/x-raw,format=RGB,framerate=" + std::to_string(fps) + "/1");
      push_audio(h, seconds, 16000, size);
      bool timing;
      const guint n = check_output(h, fps, 1, &timing);
      if (n != guint(seconds * fps) || !timing)
        std::printf("  fps %d, buffers of %ld: %u frames (want %d), timing %s\n", fps, size, n, int(seconds * fps),
                    timing ? "ok" : "wrong");
      CHECK(n == guint(seconds * fps));
      CHECK(timing);
      gst_harness_teardown(h);
    }
  }
}

TEST(an_hour_at_ntsc_rate_does_not_drift) {
  // 30000/1001 fps is where accumulated rounding shows: 3600 s must give
  // ceil(3600 * 30000 / 1001) = 107893 frames, each PTS exactly n * 1001/30000 s.
  GstHarness *h = make("video/x-raw,format=RGB,width=16,height=16,framerate=30000/1001");
  const long total = 3600L * 16000;
  guint n = 0;
  bool timing = true;
  auto drain = [&] {
    while (GstBuffer *b = gst_harness_try_pull(h)) {
      const GstClockTime want = gst_util_uint64_scale(n, GST_SECOND * 1001, 30000);
      const GstClockTime next = gst_util_uint64_scale(n + 1, GST_SECOND * 1001, 30000);
      if (GST_BUFFER_PTS(b) != want || GST_BUFFER_DURATION(b) != next - want) timing = false;
      gst_buffer_unref(b);
      ++n;
    }
  };
  bool pushed = true;
  for (long i = 0; i < total; i += 4000) {
    pushed = pushed && gst_harness_push(h, audio_buffer(i, 4000, 16000)) == GST_FLOW_OK;
    drain();
  }
  CHECK(pushed);
  CHECK(gst_harness_push_event(h, gst_event_new_eos()));
  drain();
  std::printf("  3600 s at 30000/1001 fps: %u frames (want 107893), timing %s\n", n, timing ? "exact" : "wrong");
  CHECK(n == 107893);
  CHECK(timing);
  gst_harness_teardown(h);
}

TEST(caps_for_each_format_and_a_forced_size) {
  for (const char *f : {"RGB", "BGR", "RGBx", "BGRx", "RGBA", "BGRA"}) {
    GstHarness *h = make(std::string("video/x-raw,format=") + f);
    push_audio(h, 0.2, 16000, 800);
    GstBuffer *b = gst_harness_pull(h);
    GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
    GstVideoInfo vi;
    CHECK(caps && gst_video_info_from_caps(&vi, caps));
    CHECK(std::string(gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&vi))) == f);
    CHECK(GST_VIDEO_INFO_WIDTH(&vi) == 320 && GST_VIDEO_INFO_HEIGHT(&vi) == 320);  // the model's size
    CHECK(GST_VIDEO_INFO_FPS_N(&vi) == 25 && GST_VIDEO_INFO_FPS_D(&vi) == 1);
    CHECK(gst_buffer_get_size(b) == GST_VIDEO_INFO_SIZE(&vi));
    gst_caps_unref(caps);
    gst_buffer_unref(b);
    gst_harness_teardown(h);
  }
  GstHarness *h = make("video/x-raw,format=BGRx,width=640,height=480,framerate=30000/1001");
  push_audio(h, 1.0, 16000, 512);
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo vi;
  gst_video_info_from_caps(&vi, caps);
  CHECK(GST_VIDEO_INFO_WIDTH(&vi) == 640 && GST_VIDEO_INFO_HEIGHT(&vi) == 480);
  bool timing;
  CHECK(check_output(h, 30000, 1001, &timing) == 30);  // ceil(1.0 s * 29.97)
  CHECK(timing);
  gst_caps_unref(caps);
  gst_harness_teardown(h);
}

// Mono F32 at any rate in, packed RGB out: sample formats, downmixing and
// YUV are audioconvert's and videoconvert's (docs/element.md).
TEST(mono_f32_at_other_rates_in_and_conversions_left_to_convert_elements) {
  GstHarness *h = make("video/x-raw,format=RGB", 44100);
  const long n = 44100;
  GstBuffer *b = audio_buffer(0, n, 44100);
  GST_BUFFER_PTS(b) = 0;
  CHECK(gst_harness_push(h, b) == GST_FLOW_OK);
  gst_harness_push_event(h, gst_event_new_eos());
  bool timing;
  CHECK(check_output(h, 25, 1, &timing) == 25);
  CHECK(timing);
  gst_harness_teardown(h);
  GstElement *e = gst_element_factory_make("speechface", nullptr);
  GstPad *sink = gst_element_get_static_pad(e, "sink"), *src = gst_element_get_static_pad(e, "src");
  auto accepts = [](GstPad *pad, const char *caps) {
    GstCaps *c = gst_caps_from_string(caps);
    const bool ok = gst_pad_query_accept_caps(pad, c);
    gst_caps_unref(c);
    return ok;
  };
  CHECK(accepts(sink, "audio/x-raw,format=F32LE,rate=48000,channels=1,layout=interleaved"));
  CHECK(!accepts(sink, "audio/x-raw,format=S16LE,rate=48000,channels=1,layout=interleaved"));
  CHECK(!accepts(sink, "audio/x-raw,format=F32LE,rate=48000,channels=2,layout=interleaved"));
  GstCaps *tmpl = gst_pad_get_pad_template_caps(src);
  GstCaps *i420 = gst_caps_from_string("video/x-raw,format=I420");
  CHECK(!gst_caps_can_intersect(tmpl, i420));
  gst_caps_unref(i420);
  gst_caps_unref(tmpl);
  gst_object_unref(sink);
  gst_object_unref(src);
  gst_object_unref(e);
  // With the converters, as the README's pipelines have them, all of those work.
  GstElement *p = gst_parse_launch(("audiotestsrc num-buffers=10 ! audio/x-raw,format=S16LE,channels=2,rate=44100 ! "
                                    "audioconvert ! speechface model=" + g_model +
                                    " ! videoconvert ! video/x-raw,format=I420 ! fakesink").c_str(), nullptr);
  CHECK(p != nullptr);
  if (p) {
    gst_element_set_state(p, GST_STATE_PLAYING);
    GstMessage *m = gst_bus_timed_pop_filtered(GST_ELEMENT_BUS(p), 60 * GST_SECOND,
                                               GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
    CHECK(m && GST_MESSAGE_TYPE(m) == GST_MESSAGE_EOS);
    if (m) gst_message_unref(m);
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
}

// Upstream's segment can be held up behind caps the element refuses (here
// stereo S16, then good caps): the frames still go out after a segment. Found
// by the stream fuzzer when the template was narrowed; GStreamer raised
// "Got data flow before segment event" criticals.
TEST(frames_follow_a_segment_even_after_refused_caps) {
  GstHarness *h = gst_harness_new_parse(("speechface model=" + g_model).c_str());
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=RGB");
  gst_harness_push_event(h, gst_event_new_stream_start("refused"));
  for (const char *c : {"audio/x-raw,format=S16LE,rate=16000,channels=2,layout=interleaved",
                        "audio/x-raw,format=F32LE,rate=24000,channels=1,layout=interleaved"}) {
    GstCaps *caps = gst_caps_from_string(c);
    gst_harness_push_event(h, gst_event_new_caps(caps));
    gst_caps_unref(caps);
    if (c[20] == 'S') {
      GstSegment seg;
      gst_segment_init(&seg, GST_FORMAT_TIME);
      gst_harness_push_event(h, gst_event_new_segment(&seg));
    }
  }
  GstBuffer *b = audio_buffer(0, 24000, 24000);
  GST_BUFFER_PTS(b) = 0;
  gst_harness_push(h, b);
  gst_harness_push_event(h, gst_event_new_eos());
  GstEvent *seg = gst_pad_get_sticky_event(h->sinkpad, GST_EVENT_SEGMENT, 0);
  CHECK(seg != nullptr);
  if (seg) gst_event_unref(seg);
  int frames = 0;
  while (GstBuffer *o = gst_harness_try_pull(h)) { ++frames; gst_buffer_unref(o); }
  std::printf("    %d frames out, %s segment\n", frames, seg ? "after a" : "with no");
  CHECK(frames > 0);
  gst_harness_teardown(h);
}

TEST(meta_carries_landmarks_and_clusters) {
  GstHarness *h = make("video/x-raw,format=RGB");
  push_audio(h, 0.5, 16000, 1600);
  GstBuffer *b = gst_harness_pull(h);
  GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
  CHECK(m != nullptr);
  if (m) {
    CHECK(m->n_points == 68 && m->n_nodes == 2 && m->frame == 0);
    CHECK(m->landmarks[2 * 36] > 0 && m->landmarks[2 * 36] < 320 && m->landmarks[2 * 45] > m->landmarks[2 * 36]);
    CHECK(m->cluster[0] >= 0 && m->cluster[1] >= 0);
  }
  gst_buffer_unref(b);
  gst_harness_teardown(h);
}

TEST(flush_and_new_segment_restart_the_stream) {
  GstHarness *h = make("video/x-raw,format=RGB");
  for (int i = 0; i < 10; ++i) gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000));
  while (GstBuffer *b = gst_harness_try_pull(h)) gst_buffer_unref(b);
  gst_harness_push_event(h, gst_event_new_flush_start());
  gst_harness_push_event(h, gst_event_new_flush_stop(TRUE));
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  seg.start = seg.time = 10 * GST_SECOND;
  gst_harness_push_event(h, gst_event_new_segment(&seg));
  // One second of audio starting at 10 s.
  for (int i = 0; i < 10; ++i) {
    GstBuffer *b = audio_buffer(i * 1600, 1600, 16000);
    GST_BUFFER_PTS(b) += 10 * GST_SECOND;
    gst_harness_push(h, b);
  }
  gst_harness_push_event(h, gst_event_new_eos());
  guint n = 0;
  bool ok = true;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    if (GST_BUFFER_PTS(b) != 10 * GST_SECOND + gst_util_uint64_scale(n, GST_SECOND, 25)) ok = false;
    GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    if (!m || m->frame != n) ok = false;
    gst_buffer_unref(b);
    ++n;
  }
  CHECK(n == 25);
  CHECK(ok);
  gst_harness_teardown(h);
}

TEST(gaps_and_discontinuities_give_a_closed_mouth) {
  GstHarness *h = make("video/x-raw,format=RGB");
  gst_harness_push(h, audio_buffer(0, 8000, 16000));  // 0.5 s of sound
  gst_harness_push_event(h, gst_event_new_gap(GST_SECOND / 2, GST_SECOND));  // 1 s gap
  GstBuffer *b = audio_buffer(24000, 8000, 16000);  // sound again at 1.5 s, after a hole
  GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
  gst_harness_push(h, b);
  GstBuffer *c = audio_buffer(48000, 8000, 16000);  // a discontinuity: 1 s hole at 2.0 s
  GST_BUFFER_FLAG_SET(c, GST_BUFFER_FLAG_DISCONT);
  gst_harness_push(h, c);
  gst_harness_push_event(h, gst_event_new_eos());
  guint n = 0, closed_in_gap = 0, gap_frames = 0;
  bool timing = true;
  while (GstBuffer *o = gst_harness_try_pull(h)) {
    if (GST_BUFFER_PTS(o) != gst_util_uint64_scale(n, GST_SECOND, 25)) timing = false;
    const double t = double(n) / 25;
    GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(o);
    const bool in_gap = (t > 0.75 && t < 1.3) || (t > 2.25 && t < 2.8);
    if (in_gap) { ++gap_frames; if (m && m->openness < 0.03f) ++closed_in_gap; }
    gst_buffer_unref(o);
    ++n;
  }
  CHECK(n == 88);  // 3.5 s
  CHECK(timing);
  CHECK(gap_frames > 20 && closed_in_gap == gap_frames);
  gst_harness_teardown(h);
}

// A discontinuity stamped before the end of the audio so far (a source that
// resent part of its speech) overlaps it: the samples already covered are
// dropped, so the frame count stays the timeline's, and a hole within the
// tolerance (timestamp rounding, 15 ms) is no hole.
TEST(an_overlapping_discontinuity_drops_what_was_covered) {
  GstHarness *h = make("video/x-raw,format=RGB");
  gst_harness_push(h, audio_buffer(0, 16000, 16000));  // 0 - 1 s
  GstBuffer *b = audio_buffer(8000, 16000, 16000);     // 0.5 - 1.5 s, a DISCONT over the last half second
  GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
  gst_harness_push(h, b);
  GstBuffer *c = audio_buffer(24240, 8000, 16000);     // 1.515 - 2.015 s: 15 ms on, within the tolerance
  GST_BUFFER_FLAG_SET(c, GST_BUFFER_FLAG_DISCONT);
  gst_harness_push(h, c);
  gst_harness_push_event(h, gst_event_new_eos());
  bool timing_ok = true;
  const guint n = check_output(h, 25, 1, &timing_ok);
  std::printf("  %u frames for 2.0 s of timeline (2.5 s of samples sent)\n", n);
  CHECK(n == 50);  // 1.5 s, then 0.5 s more: the 0.5 s overlap dropped, the 15 ms not filled
  CHECK(timing_ok);
  gst_harness_teardown(h);
}

// A timestamp jump (here an hour ahead) is not a pause: the stream restarts at
// the new time with a warning instead of rendering an hour of silence.
TEST(a_timestamp_jump_restarts_the_stream_instead_of_filling_it) {
  GstHarness *h = make("video/x-raw,format=RGB");
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_push(h, audio_buffer(0, 8000, 16000));  // 0.5 s
  GstBuffer *b = audio_buffer(16000L * 3600, 8000, 16000);  // an hour later
  GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
  CHECK(gst_harness_push(h, b) == GST_FLOW_OK);
  gst_harness_push_event(h, gst_event_new_eos());
  guint before = 0, after = 0;
  bool timing = true;
  while (GstBuffer *o = gst_harness_try_pull(h)) {
    const GstClockTime t = GST_BUFFER_PTS(o);
    if (t < GST_SECOND) {
      if (t != gst_util_uint64_scale(before, GST_SECOND, 25)) timing = false;
      ++before;
    } else {
      if (t != 3600 * GST_SECOND + gst_util_uint64_scale(after, GST_SECOND, 25)) timing = false;
      if (after == 0 && !GST_BUFFER_IS_DISCONT(o)) timing = false;
      ++after;
    }
    gst_buffer_unref(o);
  }
  CHECK(before == 13 && after == 13);  // 0.5 s each (the first stream's last frame included)
  CHECK(timing);
  GstMessage *w = gst_bus_pop_filtered(bus, GST_MESSAGE_WARNING);
  CHECK(w != nullptr);
  if (w) {
    GError *err = nullptr;
    gst_message_parse_warning(w, &err, nullptr);
    CHECK(std::string(err->message).find("jumped") != std::string::npos);
    g_clear_error(&err);
    gst_message_unref(w);
  }
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

// New audio caps mid-stream (another rate): the video's timestamps go on.
TEST(an_audio_rate_change_mid_stream_keeps_the_timeline) {
  GstHarness *h = make("video/x-raw,format=RGB");
  gst_harness_push(h, audio_buffer(0, 16000, 16000));  // 1 s at 16 kHz
  gst_harness_set_src_caps_str(h, "audio/x-raw,format=F32LE,rate=48000,channels=1,layout=interleaved");
  gst_harness_push(h, audio_buffer(48000, 48000, 48000));  // 1 s at 48 kHz, from 1 s
  gst_harness_push_event(h, gst_event_new_eos());
  guint n = 0;
  GstClockTime last = 0;
  bool forward = true;
  while (GstBuffer *o = gst_harness_try_pull(h)) {
    if (n > 0 && GST_BUFFER_PTS(o) <= last) forward = false;
    last = GST_BUFFER_PTS(o);
    gst_buffer_unref(o);
    ++n;
  }
  CHECK(forward);
  CHECK(n >= 49 && n <= 51);  // 2 s at 25 fps
  CHECK(last >= 1900 * GST_MSECOND && last <= 2000 * GST_MSECOND);
  gst_harness_teardown(h);
}


TEST(downstream_buffer_pool_is_used) {
  GstBufferPool *pool = gst_video_buffer_pool_new();
  GstHarness *h = gst_harness_new_parse(("speechface model=" + g_model).c_str());
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=RGBx,width=200,height=100");
  gst_pad_add_probe(h->sinkpad, GST_PAD_PROBE_TYPE_QUERY_DOWNSTREAM, propose_pool, pool, nullptr);
  gst_harness_set_src_caps_str(h, "audio/x-raw,format=F32LE,rate=16000,channels=1,layout=interleaved");
  for (int i = 0; i < 5; ++i) gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000));
  gst_harness_push_event(h, gst_event_new_eos());
  int n = 0, from_pool = 0;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    from_pool += b->pool == pool;
    ++n;
    gst_buffer_unref(b);
  }
  std::printf("  %d of %d frames in downstream's pool\n", from_pool, n);
  CHECK(n == 13 && from_pool == n);
  gst_harness_teardown(h);
  gst_object_unref(pool);
}

TEST(downstream_renegotiation_mid_stream) {
  // Downstream changes its mind (RECONFIGURE) after a second: the element
  // switches to the new size and the timestamps keep going forward.
  GstHarness *h = make("video/x-raw,format=RGB,width=320,height=320");
  for (int i = 0; i < 10; ++i) gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000));
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=RGB,width=160,height=90");
  for (int i = 10; i < 20; ++i) gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000));
  gst_harness_push_event(h, gst_event_new_eos());
  int big = 0, small = 0;
  bool forward = true, sized = true;
  GstClockTime last = 0;
  bool first = true;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    if (!first && GST_BUFFER_PTS(b) <= last) forward = false;
    first = false;
    last = GST_BUFFER_PTS(b);
    const gsize sz = gst_buffer_get_size(b);
    if (sz == 320 * 320 * 3) ++big;
    else if (sz >= 160 * 90 * 3 && sz < 320 * 320 * 3) ++small;
    else sized = false;
    gst_buffer_unref(b);
  }
  GstCaps *caps = gst_pad_get_current_caps(h->sinkpad);
  GstVideoInfo vi;
  const bool now_small = caps && gst_video_info_from_caps(&vi, caps) && GST_VIDEO_INFO_WIDTH(&vi) == 160;
  if (caps) gst_caps_unref(caps);
  std::printf("  %d frames at 320x320, then %d at 160x90; timestamps %s\n", big, small,
              forward ? "increasing" : "NOT increasing");
  CHECK(big >= 20 && small >= 20 && big + small >= 46 && sized);
  CHECK(forward);
  CHECK(now_small);
  gst_harness_teardown(h);
}

TEST(latency_is_reported) {
  GstHarness *h = make("video/x-raw,format=RGB");
  gst_harness_push(h, audio_buffer(0, 1600, 16000));
  guint64 lat = 0;
  GstElement *e = gst_harness_find_element(h, "speechface");
  g_object_get(e, "latency", &lat, nullptr);
  gst_object_unref(e);
  std::printf("  element latency %.1f ms\n", double(lat) / GST_MSECOND);
  CHECK(lat > 20 * GST_MSECOND && lat < 200 * GST_MSECOND);
  GstQuery *q = gst_query_new_latency();
  CHECK(gst_pad_peer_query(h->sinkpad, q));
  gboolean live;
  GstClockTime min, max;
  gst_query_parse_latency(q, &live, &min, &max);
  CHECK(min >= lat);
  gst_query_unref(q);
  gst_harness_teardown(h);
}

TEST(changing_smoothing_while_playing_announces_the_new_latency) {
  GstHarness *h = make("video/x-raw,format=RGB");
  GstElement *e = gst_harness_find_element(h, "speechface");
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  gst_harness_push(h, audio_buffer(0, 1600, 16000));
  guint64 before = 0, after = 0;
  g_object_get(e, "latency", &before, nullptr);
  while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_LATENCY)) gst_message_unref(m);
  g_object_set(e, "smoothing", 9, nullptr);
  gst_harness_push(h, audio_buffer(1600, 1600, 16000));
  g_object_get(e, "latency", &after, nullptr);
  int latency_messages = 0;
  while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_LATENCY)) { ++latency_messages; gst_message_unref(m); }
  std::printf("  smoothing 3 -> 9 frames: latency %.1f -> %.1f ms, %d LATENCY message(s)\n", double(before) / GST_MSECOND,
              double(after) / GST_MSECOND, latency_messages);
  CHECK(after > before);
  CHECK(latency_messages >= 1);
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
  gst_harness_teardown(h);
}

// QoS: downstream says it is late (a QoS event); the frames that would end
// before its earliest useful time are dropped, not rendered, the stream goes
// on with exact timestamps after them, and each drop is reported to the
// application as a QoS message with the counts.
TEST(frames_late_downstream_are_dropped_and_reported) {
  GstHarness *h = make("video/x-raw,format=RGB,width=64,height=64,framerate=25/1");
  GstElement *e = gst_harness_find_element(h, "speechface");
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  gst_harness_push(h, audio_buffer(0, 1600, 16000));  // caps, segment, the first frames
  // Frame 10 (0.40 s) reached the sink 0.2 s late: frames ending before
  // 0.40 + 2 x 0.2 = 0.80 s are not worth making.
  CHECK(gst_harness_push_upstream_event(
      h, gst_event_new_qos(GST_QOS_TYPE_UNDERFLOW, 0.5, GstClockTimeDiff(GST_SECOND / 5), 2 * GST_SECOND / 5)));
  for (int i = 1; i < 20; ++i) CHECK(gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000)) == GST_FLOW_OK);
  gst_harness_push_event(h, gst_event_new_eos());
  std::vector<GstClockTime> pts;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    pts.push_back(GST_BUFFER_PTS(b));
    gst_buffer_unref(b);
  }
  int late_out = 0;
  for (GstClockTime t : pts) late_out += t + GST_SECOND / 25 < 4 * GST_SECOND / 5 && t >= GST_SECOND / 10 + GST_SECOND / 25;
  guint64 processed = 0, dropped = 0, messages = 0;
  GstClockTime first_drop = GST_CLOCK_TIME_NONE;
  while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_QOS)) {
    GstFormat f;
    gst_message_parse_qos_stats(m, &f, &processed, &dropped);
    GstClockTime ts;
    gst_message_parse_qos(m, nullptr, nullptr, nullptr, &ts, nullptr);
    if (!GST_CLOCK_TIME_IS_VALID(first_drop)) first_drop = ts;
    ++messages;
    gst_message_unref(m);
  }
  std::printf("    %zu frames out of 50, %d of them late; %" G_GUINT64_FORMAT " QoS messages, the last: %" G_GUINT64_FORMAT
              " processed, %" G_GUINT64_FORMAT " dropped, the first drop at %.2f s\n",
              pts.size(), late_out, messages, processed, dropped, double(first_drop) / GST_SECOND);
  CHECK(late_out == 0);
  // Each message counts the drops so far and the frames made before it.
  CHECK(messages > 0 && dropped == messages && pts.size() + dropped == 50 && processed <= pts.size());
  CHECK(first_drop != GST_CLOCK_TIME_NONE && first_drop < 4 * GST_SECOND / 5);
  // The frames after the late ones keep the exact timeline.
  bool exact = !pts.empty() && pts.back() == 49 * GST_SECOND / 25;
  for (size_t k = 1; k < pts.size(); ++k) exact = exact && pts[k] > pts[k - 1] && pts[k] % (GST_SECOND / 25) == 0;
  CHECK(exact);
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
  gst_harness_teardown(h);
}

TEST(nan_input_is_sanitised) {
  GstHarness *h = make("video/x-raw,format=RGB");
  for (int i = 0; i < 10; ++i) gst_harness_push(h, audio_buffer(i * 1600, 1600, 16000, true));
  gst_harness_push_event(h, gst_event_new_eos());
  guint n = 0;
  bool finite = true;
  while (GstBuffer *b = gst_harness_try_pull(h)) {
    GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    for (guint k = 0; m && k < 2 * m->n_points; ++k) finite = finite && std::isfinite(m->landmarks[k]);
    gst_buffer_unref(b);
    ++n;
  }
  CHECK(n == 25 && finite);
  gst_harness_teardown(h);
}

static std::string error_for(const std::string &model) {
  GstElement *e = gst_element_factory_make("speechface", nullptr);
  g_object_set(e, "model", model.c_str(), nullptr);
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  const GstStateChangeReturn r = gst_element_set_state(e, GST_STATE_READY);
  std::string msg;
  if (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR)) {
    GError *err = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &err, &dbg);
    msg = std::string(err->message) + " | " + (dbg ? dbg : "");
    g_clear_error(&err);
    g_free(dbg);
    gst_message_unref(m);
  }
  gst_element_set_state(e, GST_STATE_NULL);
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
  return r == GST_STATE_CHANGE_FAILURE ? msg : "no failure";
}

TEST(bad_models_post_an_error_naming_the_file) {
  std::string m = error_for("/nonexistent/model.sfm");
  CHECK(m.find("/nonexistent/model.sfm") != std::string::npos && m.find("cannot open") != std::string::npos);
  const std::string cut = "test-element-cut.sfm";
  {
    FILE *in = std::fopen(g_model.c_str(), "rb");
    FILE *out = std::fopen(cut.c_str(), "wb");
    std::vector<char> buf(100000);
    const size_t n = std::fread(buf.data(), 1, buf.size(), in);
    std::fwrite(buf.data(), 1, n, out);
    std::fclose(in);
    std::fclose(out);
  }
  m = error_for(cut);
  CHECK(m.find(cut) != std::string::npos && m.find("truncated") != std::string::npos);
  std::remove(cut.c_str());
}

// A setting the synthesiser cannot take (an even smoothing window) is a
// settings error naming the option, posted when the caps come; not a caps one.
TEST(a_bad_setting_is_a_settings_error_naming_the_option) {
  GstHarness *h = gst_harness_new_parse(("speechface smoothing=4 model=" + g_model).c_str());
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=RGB");
  gst_harness_set_src_caps_str(h, "audio/x-raw,format=F32LE,rate=16000,channels=1,layout=interleaved");
  GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  CHECK(m != nullptr);
  if (m) {
    GError *err = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(m, &err, &dbg);
    std::printf("  %s | %s\n", err->message, dbg ? dbg : "");
    CHECK(err->domain == GST_LIBRARY_ERROR && err->code == GST_LIBRARY_ERROR_SETTINGS);
    CHECK(dbg && std::string(dbg).find("smoothing must be odd") != std::string::npos);
    g_clear_error(&err);
    g_free(dbg);
    gst_message_unref(m);
  }
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(reverse_playback_is_refused_with_an_error) {
  GstHarness *h = make("video/x-raw,format=RGB");
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(h->element, bus);
  GstSegment seg;
  gst_segment_init(&seg, GST_FORMAT_TIME);
  seg.rate = -1.0;
  seg.stop = 10 * GST_SECOND;
  gst_harness_push_event(h, gst_event_new_segment(&seg));  // sticky: stored whatever the element says
  GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
  CHECK(m != nullptr);
  if (m) {
    GError *err = nullptr;
    gst_message_parse_error(m, &err, nullptr);
    CHECK(std::string(err->message).find("Reverse playback") != std::string::npos);
    g_clear_error(&err);
    gst_message_unref(m);
  }
  gst_element_set_bus(h->element, nullptr);
  gst_object_unref(bus);
  gst_harness_teardown(h);
}

TEST(two_instances_in_parallel_share_the_model) {
  std::vector<guint> counts(2, 0);
  std::vector<std::thread> th;
  for (int t = 0; t < 2; ++t)
    th.emplace_back([&, t] {
      GstHarness *h = make("video/x-raw,format=RGBx");
      for (int i = 0; i < 20; ++i) gst_harness_push(h, audio_buffer(i * 800, 800, 16000));
      gst_harness_push_event(h, gst_event_new_eos());
      while (GstBuffer *b = gst_harness_try_pull(h)) { gst_buffer_unref(b); ++counts[size_t(t)]; }
      gst_harness_teardown(h);
    });
  for (auto &t : th) t.join();
  CHECK(counts[0] == 25 && counts[1] == 25);
}

TEST(properties_round_trip_and_report_the_model) {
  GstElement *e = gst_element_factory_make("speechface", nullptr);
  CHECK(e != nullptr);
  if (!e) return;
  g_object_set(e, "model", g_model.c_str(), "gate-db", 20.0, "noise-margin-db", 9.0, "smoothing", 3, nullptr);
  gdouble gate = 0, margin = 0;
  gint smoothing = 0;
  gchar *norm = nullptr;
  g_object_get(e, "gate-db", &gate, "noise-margin-db", &margin, "smoothing", &smoothing, "normalisation", &norm,
               nullptr);
  CHECK(gate == 20.0 && margin == 9.0 && smoothing == 3);
  CHECK(norm == nullptr);  // unknown before the model is loaded
  CHECK(gst_element_set_state(e, GST_STATE_READY) == GST_STATE_CHANGE_SUCCESS);
  g_object_get(e, "normalisation", &norm, nullptr);
  CHECK(norm && std::string(norm) == "speech-cmvn");  // the default model's (models/default.recipe)
  g_free(norm);
  gst_element_set_state(e, GST_STATE_NULL);
  gst_object_unref(e);
}

TEST(the_gate_property_reaches_the_synthesiser) {
  // Steady noise at -30 dBFS: closed mouth with the model's gate, moving with the gate off.
  auto closed_fraction = [](double gate) {
    GstHarness *h = make("video/x-raw,format=RGB");
    GstElement *e = gst_harness_find_element(h, "speechface");
    gst_element_set_state(e, GST_STATE_NULL);
    g_object_set(e, "gate-db", gate, nullptr);
    gst_element_set_state(e, GST_STATE_PLAYING);
    gst_object_unref(e);
    gst_harness_set_src_caps_str(h, "audio/x-raw,format=F32LE,rate=16000,channels=1,layout=interleaved");
    guint32 seed = 99;
    for (int i = 0; i < 40; ++i) {
      GstBuffer *b = gst_buffer_new_allocate(nullptr, 1600 * sizeof(float), nullptr);
      GstMapInfo mi;
      gst_buffer_map(b, &mi, GST_MAP_WRITE);
      float *f = reinterpret_cast<float *>(mi.data);
      for (int k = 0; k < 1600; ++k) { seed = seed * 1103515245u + 12345u; f[k] = 0.055f * (float((seed >> 8) & 0xffff) / 32768.0f - 1.0f); }
      gst_buffer_unmap(b, &mi);
      GST_BUFFER_PTS(b) = GstClockTime(i) * GST_SECOND / 10;
      GST_BUFFER_DURATION(b) = GST_SECOND / 10;
      gst_harness_push(h, b);
    }
    gst_harness_push_event(h, gst_event_new_eos());
    int n = 0, closed = 0;
    while (GstBuffer *b = gst_harness_try_pull(h)) {
      if (GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b)) closed += m->openness < 0.03f;
      gst_buffer_unref(b);
      ++n;
    }
    gst_harness_teardown(h);
    return n ? double(closed) / n : -1.0;
  };
  const double gated = closed_fraction(-1.0), off = closed_fraction(0.0);
  std::printf("  closed fraction in noise: model's gate %.2f, gate-db=0 %.2f\n", gated, off);
  CHECK(gated >= 0.9);
  CHECK(off >= 0 && off < gated);
}

TEST(state_changes_null_playing_loop) {
  GstElement *pipe = gst_parse_launch(("audiotestsrc num-buffers=5 ! speechface model=" + g_model + " ! fakesink").c_str(), nullptr);
  bool ok = pipe != nullptr;
  for (int i = 0; i < 20 && ok; ++i) {
    ok = gst_element_set_state(pipe, GST_STATE_PLAYING) != GST_STATE_CHANGE_FAILURE;
    gst_element_get_state(pipe, nullptr, nullptr, GST_CLOCK_TIME_NONE);
    ok = ok && gst_element_set_state(pipe, GST_STATE_NULL) == GST_STATE_CHANGE_SUCCESS;
  }
  CHECK(ok);
  if (pipe) gst_object_unref(pipe);
}

// What gst-inspect-1.0 shows of each element (issue 29 item 9): a description
// with an example pipeline, a documentation address, and the plugin's origin
// as a URL (the installed documentation), not a phrase.
TEST(gst_inspect_shows_an_example_a_doc_address_and_an_origin_url) {
  for (const char *name : {"speechface", "speechfacesink", "speechfacesrc", "speechfaceresync"}) {
    GstElementFactory *f = gst_element_factory_find(name);
    if (!f && std::string(name) == "speechfaceresync") continue;  // a build without dlib has no re-sync plugin
    CHECK(f != nullptr);
    if (!f) continue;
    const std::string desc = gst_element_factory_get_metadata(f, GST_ELEMENT_METADATA_DESCRIPTION);
    const char *doc = gst_element_factory_get_metadata(f, GST_ELEMENT_METADATA_DOC_URI);
    std::printf("    %s: %zu-character description, documentation %s\n", name, desc.size(), doc ? doc : "(none)");
    CHECK(desc.find("Example: ") != std::string::npos);
    CHECK(desc.find(std::string(name) == "speechfacesink" ? "speechfacesink channel=" : name) != std::string::npos);
    CHECK(doc && g_str_has_prefix(doc, "file:///") && std::strstr(doc, "/element.md#"));
    if (std::string(name) == "speechfaceresync") {  // two latencies: the blurb tells them apart (item 8)
      GstElementFactory *loaded = GST_ELEMENT_FACTORY(gst_plugin_feature_load(GST_PLUGIN_FEATURE(f)));
      gpointer klass = loaded ? g_type_class_ref(gst_element_factory_get_element_type(loaded)) : nullptr;
      GParamSpec *ps = klass ? g_object_class_find_property(G_OBJECT_CLASS(klass), "synthesis-latency") : nullptr;
      CHECK(ps && std::strstr(g_param_spec_get_blurb(ps), "Not the 'latency' property: that one is GstAggregator's"));
      if (klass) g_type_class_unref(klass);
      if (loaded) gst_object_unref(loaded);
    }
    GstPlugin *plugin = gst_plugin_feature_get_plugin(GST_PLUGIN_FEATURE(f));
    CHECK(plugin && g_str_has_prefix(gst_plugin_get_origin(plugin), "file:///") &&
          g_str_has_suffix(gst_plugin_get_origin(plugin), "/README.md"));
    if (plugin) gst_object_unref(plugin);
    gst_object_unref(f);
  }
}

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  const char *m = g_getenv("SPEECHFACE_MODEL");
  if (!m) { std::printf("SPEECHFACE_MODEL must name the model to test with\n"); return 1; }
  g_model = m;
  GstElementFactory *f = gst_element_factory_find("speechface");
  if (!f) { std::printf("the speechface element is not on GST_PLUGIN_PATH\n"); return 1; }
  // The element under test must be the build tree's, not an installed one.
  GstPlugin *plugin = gst_plugin_feature_get_plugin(GST_PLUGIN_FEATURE(f));
  const char *dir = g_getenv("GST_PLUGIN_PATH");
  const bool ours = plugin && dir && g_str_has_prefix(gst_plugin_get_filename(plugin), dir);
  std::printf("element from %s\n", plugin ? gst_plugin_get_filename(plugin) : "?");
  if (plugin) gst_object_unref(plugin);
  gst_object_unref(f);
  if (!ours) { std::printf("the speechface element is not the one in GST_PLUGIN_PATH\n"); return 1; }
  const int r = check::run_all();
  gst_deinit();
  return r;
}

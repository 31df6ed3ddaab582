// speechfacesink + speechfacesrc: the source keeps its frame rate on the
// clock whatever the audio does; the mouth follows the speech and closes when
// it stops; channels are separate; latency is reported; errors are clear.
#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/check/gstharness.h>
#include <gst/check/gsttestclock.h>
#include <gst/video/video.h>
#include <gst/gst.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "../gst/gstspeechfacemeta.h"
#include "check.h"
#include "propose_pool.h"
#include "gst_bus.h"
#include "speechface/corpus/corpus.h"
#include "speechface/synth/synth_options.h"
#include "speechface/synth/synthesizer.h"

using namespace speechface;

static std::string g_model;

namespace {

const std::vector<float> &speech16k() {
  static const std::vector<float> a = [] {
    corpus::CorpusOptions o;
    o.sentences = {corpus::heldout_sentences()[0]};
    const corpus::Corpus c = corpus::make_corpus(o);
    // Resample to the channel's 16 kHz by linear interpolation (the element
    // takes 16 kHz; audioresample would do this in a pipeline).
    std::vector<float> out(size_t(double(c.audio.size()) * 16000 / c.sample_rate));
    for (size_t i = 0; i < out.size(); ++i) {
      const double x = double(i) * c.sample_rate / 16000;
      const size_t k = std::min(size_t(x), c.audio.size() - 2);
      const double f = x - double(k);
      out[i] = float((1 - f) * c.audio[k] + f * c.audio[k + 1]);
    }
    return out;
  }();
  return a;
}

struct Frames {
  std::vector<GstClockTime> pts;
  std::vector<float> openness;
  double seconds = 0;  // wall time from the first frame's arrival to the last's
};

GstElement *launch(const std::string &desc) {
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  if (!p) {
    std::printf("    cannot build '%s': %s\n", desc.c_str(), err ? err->message : "?");
    g_clear_error(&err);
  }
  return p;
}

// Pulls `n` frames from the appsink named "out".
Frames pull(GstElement *pipe, int n) {
  Frames f;
  GstElement *sink = gst_bin_get_by_name(GST_BIN(pipe), "out");
  auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    GstSample *s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 10 * GST_SECOND);
    if (!s) break;
    if (k == 0) t0 = std::chrono::steady_clock::now();
    GstBuffer *b = gst_sample_get_buffer(s);
    f.pts.push_back(GST_BUFFER_PTS(b));
    const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    f.openness.push_back(m ? m->openness : -1.0f);
    gst_sample_unref(s);
  }
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  gst_object_unref(sink);
  return f;
}

bool exact_times(const Frames &f, size_t n) {
  if (f.pts.size() != n) return false;
  for (size_t k = 0; k < n; ++k)
    if (f.pts[k] != k * GST_SECOND / 25) return false;
  return true;
}

// Pushes speech16k() (times `gain`: 0 is silence) into an appsrc in real
// time (0.1 s buffers, stamped on arrival) for `seconds`, then stops: no
// EOS, the speech just ends.
void feed(GstElement *appsrc, double seconds, float gain = 1.0f) {
  const std::vector<float> &a = speech16k();
  const size_t chunk = 1600;
  const size_t total = std::min(a.size(), size_t(seconds * 16000));
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i + chunk <= total; i += chunk) {
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(i * 1000000 / 16000));
    std::vector<float> x(a.begin() + long(i), a.begin() + long(i + chunk));
    for (float &v : x) v *= gain;
    GstBuffer *b = gst_buffer_new_allocate(nullptr, chunk * sizeof(float), nullptr);
    gst_buffer_fill(b, 0, x.data(), chunk * sizeof(float));
    if (gst_app_src_push_buffer(GST_APP_SRC(appsrc), b) != GST_FLOW_OK) break;
  }
}

const char *kAudioCaps = "audio/x-raw,format=F32LE,rate=16000,channels=1,layout=interleaved";

}  // namespace

TEST(frames_come_at_the_frame_rate_with_exact_timestamps) {
  GstElement *p = launch("audiotestsrc is-live=true num-buffers=40 samplesperbuffer=1600 ! " + std::string(kAudioCaps) +
                         " ! speechfacesink channel=rate speechfacesrc channel=rate num-buffers=50 model=" + g_model +
                         " ! appsink name=out sync=true max-buffers=200");
  gst_element_set_state(p, GST_STATE_PLAYING);
  const Frames f = pull(p, 50);
  std::printf("    %zu frames in %.2f s\n", f.pts.size(), f.seconds);
  CHECK(exact_times(f, 50));
  CHECK(f.seconds > 1.7);  // on the clock, not in a burst (49 frame periods after the first = 1.96 s)
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}

// The pair against the element: the same 16 kHz speech through
// speechfacesink/speechfacesrc on a test clock (each 10 ms of audio arriving
// 120 ms before the frame that needs it) and through speechface gives the
// same frames: the same timestamps, and the same mouth, frame for frame (the
// meta's openness). At 25 fps, where a frame is 40 ms exactly, and at
// 30000/1001, where frame times are rounded and rounding errors could add up.
struct Series {
  std::vector<GstClockTime> pts;
  std::vector<float> open;
};

static std::string audio_caps(int rate) {
  return "audio/x-raw,format=F32LE,rate=" + std::to_string(rate) + ",channels=1,layout=interleaved";
}

static Series through_element(const std::vector<float> &a, int fps_n, int fps_d, int rate = 16000,
                              const std::string &props = "") {
  // A pipeline, not a harness: a harness's caps set after it starts make the
  // element renegotiate and start its timeline anew where the audio so far ends.
  const std::string fps = std::to_string(fps_n) + "/" + std::to_string(fps_d);
  GstElement *pipe = launch("appsrc name=in format=time caps=" + audio_caps(rate) + " ! speechface model=" + g_model + " " + props +
                            " ! video/x-raw,format=RGB,width=32,height=32,framerate=" + fps +
                            " ! appsink name=out sync=false max-buffers=0");
  Series s;
  if (!pipe) return s;
  GstElement *src = gst_bin_get_by_name(GST_BIN(pipe), "in"), *sink = gst_bin_get_by_name(GST_BIN(pipe), "out");
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const size_t chunk = size_t(rate / 100);
  for (size_t i = 0; i < a.size(); i += chunk) {
    const size_t n = std::min<size_t>(chunk, a.size() - i);
    GstBuffer *b = gst_buffer_new_allocate(nullptr, n * sizeof(float), nullptr);
    gst_buffer_fill(b, 0, a.data() + i, n * sizeof(float));
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(i, GST_SECOND, guint64(rate));
    GST_BUFFER_DURATION(b) = gst_util_uint64_scale(i + n, GST_SECOND, guint64(rate)) - GST_BUFFER_PTS(b);
    if (gst_app_src_push_buffer(GST_APP_SRC(src), b) != GST_FLOW_OK) break;
  }
  gst_app_src_end_of_stream(GST_APP_SRC(src));
  while (GstSample *smp = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 20 * GST_SECOND)) {
    GstBuffer *b = gst_sample_get_buffer(smp);
    s.pts.push_back(GST_BUFFER_PTS(b));
    const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    s.open.push_back(m ? m->openness : -1.0f);
    gst_sample_unref(smp);
  }
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(src);
  gst_object_unref(sink);
  gst_object_unref(pipe);
  return s;
}

static Series through_pair(const std::vector<float> &a, int fps_n, int fps_d, long frames, const std::string &channel,
                           int rate = 16000) {
  GstHarness *hs = gst_harness_new_parse(("speechfacesink sync=false channel=" + channel).c_str());
  gst_harness_set_src_caps_str(hs, audio_caps(rate).c_str());
  GstHarness *hv = gst_harness_new_parse(("speechfacesrc channel=" + channel + " model=" + g_model).c_str());
  gst_harness_use_testclock(hv);
  gst_harness_set_sink_caps_str(hv, ("video/x-raw,format=RGB,width=32,height=32,framerate=" + std::to_string(fps_n) +
                                     "/" + std::to_string(fps_d)).c_str());
  gst_harness_play(hv);
  Series s;
  size_t pushed = 0;
  for (long n = 0; n < frames; ++n) {
    // The audio up to 120 ms past this frame's time, in 10 ms buffers.
    const GstClockTime until = gst_util_uint64_scale(GstClockTime(n), GST_SECOND * fps_d, GstClockTime(fps_n)) + 120 * GST_MSECOND;
    while (pushed < a.size() && gst_util_uint64_scale(pushed, GST_SECOND, guint64(rate)) < until) {
      const size_t k = std::min<size_t>(size_t(rate / 100), a.size() - pushed);
      GstBuffer *b = gst_buffer_new_allocate(nullptr, k * sizeof(float), nullptr);
      gst_buffer_fill(b, 0, a.data() + pushed, k * sizeof(float));
      GST_BUFFER_PTS(b) = gst_util_uint64_scale(pushed, GST_SECOND, guint64(rate));
      GST_BUFFER_DURATION(b) = gst_util_uint64_scale(pushed + k, GST_SECOND, guint64(rate)) - GST_BUFFER_PTS(b);
      if (gst_harness_push(hs, b) != GST_FLOW_OK) break;
      pushed += k;
    }
    if (!gst_harness_crank_single_clock_wait(hv)) break;
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) break;
    s.pts.push_back(GST_BUFFER_PTS(b));
    const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    s.open.push_back(m ? m->openness : -1.0f);
    gst_buffer_unref(b);
  }
  gst_harness_teardown(hv);
  gst_harness_teardown(hs);
  return s;
}

TEST(the_pair_gives_the_elements_frames) {
  const std::vector<float> &a = speech16k();
  for (const auto &[fn, fd] : {std::pair<int, int>{25, 1}, std::pair<int, int>{30000, 1001}}) {
    const Series e = through_element(a, fn, fd);
    // The last frames wait for speech that never comes in the pair (the
    // channel has no end of stream): compare up to 0.2 s before the speech ends.
    const long n = long(e.pts.size()) - long(std::ceil(0.2 * fn / fd));
    const Series p = through_pair(a, fn, fd, n, "same" + std::to_string(fn));
    long times = 0, mouths = 0, open = 0;
    double worst = 0;
    for (long k = 0; k < n && k < long(p.pts.size()); ++k) {
      times += p.pts[size_t(k)] == e.pts[size_t(k)] &&
               e.pts[size_t(k)] == gst_util_uint64_scale(GstClockTime(k), GST_SECOND * fd, GstClockTime(fn));
      const double d = std::abs(double(p.open[size_t(k)]) - e.open[size_t(k)]);
      worst = std::max(worst, d);
      mouths += d < 1e-6;
      open += e.open[size_t(k)] > 0.03f;
    }
    if (std::getenv("PAIR_SAME_TRACE"))
      for (long k = 0; k < n && k < long(p.pts.size()); ++k)
        std::printf("%ld e %llu %.4f p %llu %.4f\n", k, (unsigned long long)e.pts[size_t(k)], e.open[size_t(k)],
                    (unsigned long long)p.pts[size_t(k)], p.open[size_t(k)]);
    std::printf("    %d/%d fps: %ld frames compared (%zu from the pair); timestamps the same and exact in %ld; "
                "the same mouth in %ld (worst difference %.5f); %ld open\n",
                fn, fd, n, p.pts.size(), times, mouths, worst, open);
    CHECK(long(p.pts.size()) == n);
    CHECK(times == n);
    CHECK(mouths == n);
    CHECK(open > n / 4);  // the speech really moved the mouth
  }
}

// speechfacesink takes speech at any rate speechface takes (8-384 kHz) and
// resamples it into the channel with the library's resampler, as speechface
// does inside (issue 29 item 8): the same 48 kHz and 8 kHz speech through the
// pair and through speechface gives the same mouth, frame for frame.
TEST(the_sink_takes_other_rates_and_the_pair_still_gives_the_elements_frames) {
  const std::vector<float> &a16 = speech16k();
  for (const int rate : {48000, 8000}) {
    // The speech at `rate`: linear interpolation of the 16 kHz speech (any
    // speech will do; the two paths must agree on it).
    std::vector<float> a(size_t(double(a16.size()) * rate / 16000));
    for (size_t i = 0; i < a.size(); ++i) {
      const double x = double(i) * 16000 / rate;
      const size_t j = std::min(a16.size() - 2, size_t(x));
      a[i] = float(a16[j] + (x - double(j)) * (a16[j + 1] - a16[j]));
    }
    const Series e = through_element(a, 25, 1, rate);
    const long n = long(e.pts.size()) - 5;
    const Series p = through_pair(a, 25, 1, n, "rate" + std::to_string(rate), rate);
    long times = 0, mouths = 0, open = 0;
    double worst = 0;
    for (long k = 0; k < n && k < long(p.pts.size()); ++k) {
      times += p.pts[size_t(k)] == e.pts[size_t(k)];
      const double d = std::abs(double(p.open[size_t(k)]) - e.open[size_t(k)]);
      worst = std::max(worst, d);
      mouths += d < 1e-6;
      open += e.open[size_t(k)] > 0.03f;
    }
    std::printf("    %d Hz into the sink: %ld frames compared (%zu from the pair); timestamps the same in %ld; "
                "the same mouth in %ld (worst difference %.5f); %ld open\n",
                rate, n, p.pts.size(), times, mouths, worst, open);
    CHECK(long(p.pts.size()) == n);
    CHECK(times == n);
    CHECK(mouths == n);
    CHECK(open > n / 4);
  }
}

TEST(speech_that_stops_leaves_the_video_running_with_the_mouth_closed) {
  // Two pipelines, as in a broadcast chain: the speech into the channel for
  // 2.5 s, then nothing; the face for 6 s.
  GstElement *a = launch("appsrc name=in is-live=true do-timestamp=true format=time caps=" + std::string(kAudioCaps) +
                         " ! speechfacesink channel=stops");
  GstElement *v = launch("speechfacesrc channel=stops num-buffers=150 model=" + g_model +
                         " ! appsink name=out sync=true max-buffers=400");
  gst_element_set_state(a, GST_STATE_PLAYING);
  gst_element_set_state(v, GST_STATE_PLAYING);
  GstElement *in = gst_bin_get_by_name(GST_BIN(a), "in");
  std::thread t([&] { feed(in, 2.5); });
  const Frames f = pull(v, 150);
  t.join();
  float speech_max = 0, after_max = 0;
  for (size_t k = 0; k < f.openness.size(); ++k) {
    if (k < 62) speech_max = std::max(speech_max, f.openness[k]);
    if (k >= 85) after_max = std::max(after_max, f.openness[k]);  // 0.9 s after the speech stopped
  }
  std::printf("    %zu frames in %.2f s; widest mouth while speaking %.3f, after the speech stopped %.3f\n",
              f.pts.size(), f.seconds, speech_max, after_max);
  CHECK(exact_times(f, 150));
  CHECK(f.seconds > 5.4);  // 149 frame periods = 5.96 s
  CHECK(speech_max > 0.05);  // the speech reached the face
  CHECK(after_max < 0.03);   // and when it stopped the mouth closed
  gst_object_unref(in);
  gst_element_set_state(v, GST_STATE_NULL);
  gst_element_set_state(a, GST_STATE_NULL);
  gst_object_unref(v);
  gst_object_unref(a);
}

// As a user tries it: the face runs live while the audio pipeline is
// started, stopped (set to NULL, as when the speech application quits) and
// started again. The video never stops, keeps its rate and its exact
// timestamps, and the mouth follows each run of speech and closes between.
TEST(the_audio_pipeline_stopped_and_restarted_while_the_face_runs) {
  const std::string audio = "appsrc name=in is-live=true do-timestamp=true format=time caps=" + std::string(kAudioCaps) +
                            " ! speechfacesink channel=restart";
  GstElement *v = launch("speechfacesrc channel=restart num-buffers=200 model=" + g_model +
                         " ! appsink name=out sync=true max-buffers=400");
  gst_element_set_state(v, GST_STATE_PLAYING);
  const auto t0 = std::chrono::steady_clock::now();
  std::thread t([&] {
    for (int run = 0; run < 2; ++run) {
      // Speech from 0.5 s to 2.5 s, then again from 5 s to 7 s.
      std::this_thread::sleep_until(t0 + std::chrono::milliseconds(run == 0 ? 500 : 5000));
      GstElement *a = launch(audio);
      gst_element_set_state(a, GST_STATE_PLAYING);
      GstElement *in = gst_bin_get_by_name(GST_BIN(a), "in");
      feed(in, 2.0);
      gst_object_unref(in);
      gst_element_set_state(a, GST_STATE_NULL);  // the speech application quits
      gst_object_unref(a);
    }
  });
  const Frames f = pull(v, 200);
  t.join();
  // Frames by time since the video started (the first frame is at 0).
  auto widest = [&](double a, double b) {
    float w = 0;
    for (size_t k = size_t(a * 25); k < size_t(b * 25) && k < f.openness.size(); ++k) w = std::max(w, f.openness[k]);
    return w;
  };
  const float first = widest(0.5, 2.6), gap = widest(3.4, 5.0), second = widest(5.0, 7.1), after = widest(7.5, 8.0);
  std::printf("    %zu frames in %.2f s; widest mouth: first speech %.3f, audio pipeline stopped %.3f, restarted "
              "%.3f, after %.3f\n", f.pts.size(), f.seconds, double(first), double(gap), double(second), double(after));
  CHECK(exact_times(f, 200));
  CHECK(f.seconds > 7.4);  // 199 frame periods = 7.96 s: no burst
  CHECK(first > 0.05 && second > 0.05);
  CHECK(gap < 0.03 && after < 0.03);
  gst_element_set_state(v, GST_STATE_NULL);
  gst_object_unref(v);
}

// Two channels in parallel, each with its own sink and source, in four
// pipelines of one process: speech on one, silence on the other; each face
// follows its own channel only.
TEST(channels_are_separate) {
  GstElement *a = launch("appsrc name=in is-live=true do-timestamp=true format=time caps=" + std::string(kAudioCaps) +
                         " ! speechfacesink channel=one");
  GstElement *b = launch("appsrc name=in is-live=true do-timestamp=true format=time caps=" + std::string(kAudioCaps) +
                         " ! speechfacesink channel=two");
  GstElement *v = launch("speechfacesrc channel=one num-buffers=50 model=" + g_model +
                         " ! appsink name=out sync=true max-buffers=200");
  GstElement *w = launch("speechfacesrc channel=two num-buffers=50 model=" + g_model +
                         " ! appsink name=out sync=true max-buffers=200");
  for (GstElement *e : {a, b, v, w}) gst_element_set_state(e, GST_STATE_PLAYING);
  GstElement *in = gst_bin_get_by_name(GST_BIN(a), "in");
  GstElement *in2 = gst_bin_get_by_name(GST_BIN(b), "in");
  std::thread t([&] { feed(in, 2.0); });
  std::thread t2([&] { feed(in2, 2.0, 0.0f); });
  std::thread u;
  Frames fw;
  u = std::thread([&] { fw = pull(w, 50); });
  const Frames fv = pull(v, 50);
  u.join();
  t.join();
  t2.join();
  float vmax = 0, wmax = 0;
  for (float o : fv.openness) vmax = std::max(vmax, o);
  for (float o : fw.openness) wmax = std::max(wmax, o);
  std::printf("    channel one (speech): widest mouth %.3f; channel two (silence): %.3f\n", vmax, wmax);
  CHECK(exact_times(fv, 50) && exact_times(fw, 50));
  CHECK(vmax > 0.05);
  CHECK(wmax < 0.03);
  gst_object_unref(in);
  gst_object_unref(in2);
  for (GstElement *e : {a, b, v, w}) {
    gst_element_set_state(e, GST_STATE_NULL);
    gst_object_unref(e);
  }
}

TEST(latency_is_reported_and_within_100_ms) {
  GstElement *v = launch("speechfacesrc name=speechfacesrc0 channel=lat num-buffers=5 model=" + g_model +
                         " ! appsink name=out sync=true");
  gst_element_set_state(v, GST_STATE_PLAYING);
  pull(v, 5);
  GstQuery *q = gst_query_new_latency();
  const gboolean ok = gst_element_query(v, q);
  gboolean live = FALSE;
  GstClockTime min = 0, max = 0;
  gst_query_parse_latency(q, &live, &min, &max);
  gst_query_unref(q);
  GstElement *src = gst_bin_get_by_name(GST_BIN(v), "speechfacesrc0");
  guint64 ours = 0;
  if (src) {
    g_object_get(src, "latency", &ours, nullptr);
    gst_object_unref(src);
  }
  std::printf("    the source's latency %.1f ms; the pipeline's (with the sink's processing deadline) %.1f ms, live %d\n",
              double(ours) / 1e6, double(min) / 1e6, live);
  CHECK(ok && live);
  CHECK(ours > 40 * GST_MSECOND && ours <= 100 * GST_MSECOND);  // speech to picture, the limit
  CHECK(min >= ours);                                           // and the pipeline accounts for it
  gst_element_set_state(v, GST_STATE_NULL);
  gst_object_unref(v);
}

// smoothing changes while playing on speechfacesrc as on speechface (issue
// 29 item 8): applied from the next frame, the wider window's latency
// reported, the frames going on at their rate.
TEST(smoothing_changes_while_the_source_plays) {
  GstElement *v = launch("speechfacesrc name=s channel=smooth smoothing=3 model=" + g_model +
                         " ! video/x-raw,width=32,height=32 ! appsink name=out sync=true max-buffers=400");
  gst_element_set_state(v, GST_STATE_PLAYING);
  GstElement *src = gst_bin_get_by_name(GST_BIN(v), "s");
  const Frames a = pull(v, 10);
  guint64 before = 0, after = 0;
  g_object_get(src, "latency", &before, nullptr);
  g_object_set(src, "smoothing", 9, nullptr);
  const Frames b = pull(v, 10);
  g_object_get(src, "latency", &after, nullptr);
  std::printf("    latency with smoothing 3: %.1f ms; set to 9 while playing: %.1f ms; %zu + %zu frames\n",
              double(before) / 1e6, double(after) / 1e6, a.pts.size(), b.pts.size());
  CHECK(a.pts.size() == 10 && b.pts.size() == 10);
  // Three frames more of look-ahead (a centred window of 9 against 3): 3 x 40 ms.
  CHECK(after >= before + 110 * GST_MSECOND && after <= before + 130 * GST_MSECOND);
  gst_object_unref(src);
  gst_element_set_state(v, GST_STATE_NULL);
  gst_object_unref(v);
}

static std::string first_error(GstElement *p) { return bus_outcome(p, 10 * GST_SECOND); }

TEST(errors_name_the_problem) {
  GstElement *p = launch("speechfacesrc model=/nonexistent/m.sfm num-buffers=3 ! fakesink");
  gst_element_set_state(p, GST_STATE_PLAYING);
  std::string e = first_error(p);
  std::printf("    %s\n", e.c_str());
  CHECK(e.find("/nonexistent/m.sfm") != std::string::npos);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
  p = launch("audiotestsrc is-live=true num-buffers=5 ! " + std::string(kAudioCaps) +
             " ! speechfacesink channel=dup audiotestsrc is-live=true num-buffers=5 ! " + kAudioCaps +
             " ! speechfacesink channel=dup");
  gst_element_set_state(p, GST_STATE_PLAYING);
  e = first_error(p);
  std::printf("    %s\n", e.c_str());
  CHECK(e.find("already has a speechfacesink") != std::string::npos);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}

TEST(state_cycles) {
  int eos = 0;
  // PAIR_CYCLES: fewer under valgrind (the suite's memcheck run).
  const int cycles = std::getenv("PAIR_CYCLES") ? std::atoi(std::getenv("PAIR_CYCLES")) : 100;
  for (int k = 0; k < cycles; ++k) {
    GstElement *p = launch("audiotestsrc is-live=true num-buffers=2 samplesperbuffer=1600 ! " + std::string(kAudioCaps) +
                           " ! speechfacesink channel=cyc speechfacesrc channel=cyc is-live=false num-buffers=3 model=" +
                           g_model + " ! fakesink");
    gst_element_set_state(p, GST_STATE_PLAYING);
    eos += first_error(p) == "eos";
    gst_element_set_state(p, GST_STATE_NULL);
    gst_object_unref(p);
  }
  std::printf("    %d of %d cycles reached EOS\n", eos, cycles);
  CHECK(eos == cycles);
}

// An hour on test clocks: the speech arrives from a device whose sample clock
// is off by `ppm` (16000 (1 + ppm 1e-6) samples a second, each 10 ms buffer
// stamped with the pipeline clock, as GstAudioBaseSrc stamps a capture
// device's), and the source makes exactly one frame per 40 ms of the clock.
// A sentence starts every 60 s; the delay from its start to the first open
// mouth must not grow over the hour. Returns the lags (ms), one per sentence.
static std::vector<double> drift_hour(double ppm, long frames, long *made, bool *times_exact) {
  const std::string channel = "hour" + std::to_string(int(ppm));
  // Properties in the descriptions: a harness starts its element at once.
  GstHarness *hs = gst_harness_new_parse(("speechfacesink sync=false channel=" + channel).c_str());
  gst_harness_set_src_caps_str(hs, kAudioCaps);
  GstHarness *hv = gst_harness_new_parse(("speechfacesrc channel=" + channel + " model=" + g_model).c_str());
  gst_harness_use_testclock(hv);
  gst_harness_set_sink_caps_str(hv, "video/x-raw,format=RGB,width=32,height=32,framerate=25/1");
  gst_harness_play(hv);
  const std::vector<float> &clip = speech16k();
  const double rate = 16000.0 * (1.0 + ppm * 1e-6);  // device samples per clock second
  long buffers = 0;                                   // 10 ms audio buffers pushed
  std::vector<float> x;
  std::vector<float> open(size_t(frames), 0.0f);
  *times_exact = true;
  *made = 0;
  for (long n = 0; n < frames; ++n) {
    // The device's audio up to 120 ms ahead of this frame (it arrives before it is due).
    while (buffers * 10 < (n + 3) * 40) {
      const long s0 = long(std::floor(double(buffers) * rate / 100)), s1 = long(std::floor(double(buffers + 1) * rate / 100));
      x.assign(size_t(s1 - s0), 0.0f);
      for (long i = s0; i < s1; ++i) {
        // Device sample i belongs to clock time i / rate; sentence k starts at 1 s + 60 k s.
        const double t = double(i) / rate - 1.0;
        if (t < 0) continue;
        const double into = std::fmod(t, 60.0);
        const size_t j = size_t(into * rate);
        if (j < clip.size()) x[size_t(i - s0)] = clip[j];
      }
      GstBuffer *b = gst_buffer_new_allocate(nullptr, x.size() * sizeof(float), nullptr);
      gst_buffer_fill(b, 0, x.data(), x.size() * sizeof(float));
      GST_BUFFER_PTS(b) = GstClockTime(buffers) * 10 * GST_MSECOND;
      GST_BUFFER_DURATION(b) = 10 * GST_MSECOND;
      if (gst_harness_push(hs, b) != GST_FLOW_OK) break;
      ++buffers;
    }
    if (!gst_harness_crank_single_clock_wait(hv)) break;
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) break;
    ++*made;
    if (GST_BUFFER_PTS(b) != GstClockTime(n) * GST_SECOND / 25) *times_exact = false;
    const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    open[size_t(n)] = m ? m->openness : -1.0f;
    gst_buffer_unref(b);
  }
  if (std::getenv("PAIR_HOUR_TRACE"))
    for (long n = 0; n < *made; ++n) std::printf("%ld %.3f\n", n, double(open[size_t(n)]));
  // The delay from the first sound of each sentence (the clip opens with a
  // pause) to the first frame with the mouth open.
  size_t onset = 0;
  while (onset < clip.size() && std::abs(clip[onset]) < 0.02f) ++onset;
  const double onset_ms = 1000.0 * double(onset) / 16000;
  std::vector<double> lags;
  for (long k = 0; (1 + k * 60) * 25 < *made; ++k) {
    const double start_ms = 1000.0 + 60000.0 * double(k) + onset_ms;
    long n = std::max(0L, long(start_ms / 40) - 5);
    while (n < *made && double(n) * 40 < start_ms + 2000 && !(open[size_t(n)] > 0.03f)) ++n;
    lags.push_back(double(n) * 40 < start_ms + 2000 ? double(n) * 40 - start_ms : 1e9);
  }
  gst_harness_teardown(hv);
  gst_harness_teardown(hs);
  return lags;
}

// The audio stops for 10 s (a muted microphone: the sink receives nothing at
// all) and comes back. On a test clock: a frame for every tick throughout,
// with exact timestamps; the mouth closed through the silence; and the
// returning speech opens it again as quickly as the first time.
TEST(audio_that_stops_for_10_s_and_returns) {
  GstHarness *hs = gst_harness_new_parse("speechfacesink sync=false channel=mute");
  gst_harness_set_src_caps_str(hs, kAudioCaps);
  GstHarness *hv = gst_harness_new_parse(("speechfacesrc channel=mute model=" + g_model).c_str());
  gst_harness_use_testclock(hv);
  gst_harness_set_sink_caps_str(hv, "video/x-raw,format=RGB,width=32,height=32,framerate=25/1");
  gst_harness_play(hv);
  const std::vector<float> &clip = speech16k();
  const long clip_frames = long(clip.size() / 640);           // the sentence, in 40 ms frames
  const long resume = clip_frames + 250;                      // 10 s of nothing after it
  const long frames = resume + clip_frames + 25;
  std::vector<float> open;
  bool exact = true;
  long pushed = 0;  // 40 ms audio buffers pushed, of the sentence now playing
  for (long n = 0; n < frames; ++n) {
    // The sentence from frame 0 and again from frame `resume`, 120 ms ahead
    // of the frame as a live device delivers it; nothing in between.
    const long start = n < resume ? 0 : resume;
    if (n == resume) pushed = 0;
    while (pushed < clip_frames && start + pushed < n + 3) {
      GstBuffer *b = gst_buffer_new_allocate(nullptr, 640 * sizeof(float), nullptr);
      gst_buffer_fill(b, 0, clip.data() + pushed * 640, 640 * sizeof(float));
      GST_BUFFER_PTS(b) = GstClockTime(start + pushed) * GST_SECOND / 25;
      GST_BUFFER_DURATION(b) = GST_SECOND / 25;
      if (pushed == 0 && start > 0) GST_BUFFER_FLAG_SET(b, GST_BUFFER_FLAG_DISCONT);
      CHECK(gst_harness_push(hs, b) == GST_FLOW_OK);
      ++pushed;
    }
    if (!gst_harness_crank_single_clock_wait(hv)) break;
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) break;
    if (GST_BUFFER_PTS(b) != GstClockTime(n) * GST_SECOND / 25) exact = false;
    const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
    open.push_back(m ? m->openness : -1.0f);
    gst_buffer_unref(b);
  }
  auto widest = [&](long a, long b) {
    float w = 0;
    for (long k = a; k < b && k < long(open.size()); ++k) w = std::max(w, open[size_t(k)]);
    return w;
  };
  auto first_open = [&](long a) {
    long k = a;
    while (k < long(open.size()) && !(open[size_t(k)] > 0.03f)) ++k;
    return k - a;
  };
  const float silent = widest(clip_frames + 13, resume);  // from 0.5 s after the sentence ended
  std::printf("    %zu frames of %ld, exact timestamps %s; widest mouth: first sentence %.3f, the 10 s without "
              "audio %.3f, the sentence again %.3f; mouth open %ld / %ld frames after each sentence began\n",
              open.size(), frames, exact ? "yes" : "no", double(widest(0, clip_frames)), double(silent),
              double(widest(resume, resume + clip_frames)), first_open(0), first_open(resume));
  CHECK(long(open.size()) == frames && exact);
  CHECK(widest(0, clip_frames) > 0.05);
  CHECK(silent < 0.03);
  CHECK(widest(resume, resume + clip_frames) > 0.05);
  CHECK(std::labs(first_open(resume) - first_open(0)) <= 2);
  gst_harness_teardown(hv);
  gst_harness_teardown(hs);
}

TEST(a_simulated_hour_with_the_audio_clock_off_by_100_ppm_keeps_its_delay) {
  // PAIR_HOUR_FRAMES: a shorter run (the full hour is 90 000 frames).
  const long frames = std::getenv("PAIR_HOUR_FRAMES") ? std::atol(std::getenv("PAIR_HOUR_FRAMES")) : 90000;
  for (double ppm : {100.0, -100.0}) {
    long made = 0;
    bool exact = false;
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<double> lags = drift_hour(ppm, frames, &made, &exact);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double lo = 1e9, hi = -1e9;
    for (double l : lags) { lo = std::min(lo, l); hi = std::max(hi, l); }
    std::printf("    %+g ppm: %ld frames (%.1f simulated minutes, %.0f s to run), exact timestamps %s; "
                "%zu sentences, delay from a sentence's first sound to the open mouth %.0f-%.0f ms (first %.0f, last %.0f)\n",
                ppm, made, made / 25.0 / 60, sec, exact ? "yes" : "no", lags.size(), lo, hi,
                lags.empty() ? 0.0 : lags.front(), lags.empty() ? 0.0 : lags.back());
    CHECK(made == frames);
    CHECK(exact);
    CHECK(lags.size() >= size_t(frames / 1500));
    // Every sentence reached the face, in step with its sound: the mouth opens
    // 34 ms before the first sound in all 60 sentences, at +100 and -100 ppm
    // (the smoothing's look-ahead; two machines, the test clock makes it
    // exact). One frame (40 ms) either side of that, not the +-200 ms this
    // bound once was.
    CHECK(lo > -34 - 40 && hi < -34 + 40);
    CHECK(hi - lo <= 40.0);   // and its delay did not grow: within one frame over the hour
  }
}

// A source held up for 2 s (here: its clock jumps 2 s while it waits) does
// not catch up by sending the 50 frames it missed as fast as it can: it skips
// them and goes on from the present, marking the gap DISCONT. (On the test
// clock a wait for a time already past still waits for a crank, so a burst
// shows as frames whose times lag the clock, one per crank.)
TEST(a_late_source_skips_ahead_instead_of_bursting) {
  GstHarness *hv = gst_harness_new_parse(("speechfacesrc channel=late model=" + g_model).c_str());
  GstElement *e = gst_harness_find_element(hv, "speechfacesrc");
  GstBus *bus = gst_bus_new();
  gst_element_set_bus(e, bus);
  gst_harness_use_testclock(hv);
  gst_harness_set_sink_caps_str(hv, "video/x-raw,format=RGB,width=32,height=32,framerate=25/1");
  gst_harness_play(hv);
  for (int k = 0; k < 3; ++k) {  // three frames on the clock
    CHECK(gst_harness_crank_single_clock_wait(hv));
    gst_buffer_unref(gst_harness_pull(hv));
  }
  // The source waits for frame 3; the clock jumps 2 s past that, then the wait ends.
  CHECK(gst_harness_wait_for_clock_id_waits(hv, 1, 10));
  GstTestClock *tc = gst_harness_get_testclock(hv);
  gst_test_clock_set_time(tc, gst_clock_get_time(GST_CLOCK(tc)) + 2 * GST_SECOND);
  CHECK(gst_harness_crank_single_clock_wait(hv));
  gst_buffer_unref(gst_harness_pull(hv));  // frame 3, rendered after the hold-up
  // The next frame is the present one, not frame 4.
  CHECK(gst_harness_crank_single_clock_wait(hv));
  GstBuffer *x = gst_harness_pull(hv);
  const GstClockTime now = gst_clock_get_time(GST_CLOCK(tc));
  CHECK(x != nullptr);
  if (x) {
    std::printf("    after a 2 s hold-up at 0.12 s: the next frame is at %.2f s (clock %.2f s)%s\n",
                double(GST_BUFFER_PTS(x)) / GST_SECOND, double(now) / GST_SECOND,
                GST_BUFFER_FLAG_IS_SET(x, GST_BUFFER_FLAG_DISCONT) ? ", DISCONT" : "");
    CHECK(GST_BUFFER_FLAG_IS_SET(x, GST_BUFFER_FLAG_DISCONT));
    CHECK(GST_BUFFER_PTS(x) >= GST_SECOND + GST_SECOND / 2 && GST_BUFFER_PTS(x) <= now);
    // And on from there: the next frame one period later, when the clock gets there.
    CHECK(gst_harness_crank_single_clock_wait(hv));
    GstBuffer *y = gst_harness_pull(hv);
    CHECK(y && GST_BUFFER_PTS(y) == GST_BUFFER_PTS(x) + GST_SECOND / 25 &&
          !GST_BUFFER_FLAG_IS_SET(y, GST_BUFFER_FLAG_DISCONT));
    CHECK(gst_clock_get_time(GST_CLOCK(tc)) > now);
    if (y) gst_buffer_unref(y);
    // The application hears of the skip: one QoS message, its frames counted.
    int messages = 0;
    guint64 processed = 0, dropped = 0;
    GstClockTime from = 0, dur = 0;
    while (GstMessage *m = gst_bus_pop_filtered(bus, GST_MESSAGE_QOS)) {
      GstFormat f;
      gst_message_parse_qos_stats(m, &f, &processed, &dropped);
      gst_message_parse_qos(m, nullptr, nullptr, nullptr, &from, &dur);
      ++messages;
      gst_message_unref(m);
    }
    std::printf("    %d QoS message: %" G_GUINT64_FORMAT " frames skipped from %.2f s (%.2f s), %" G_GUINT64_FORMAT
                " made before\n", messages, dropped, double(from) / GST_SECOND, double(dur) / GST_SECOND, processed);
    CHECK(messages == 1 && processed == 4 && dropped * (GST_SECOND / 25) == dur &&
          from + dur == GST_BUFFER_PTS(x) && from == 4 * GST_SECOND / 25);
    gst_buffer_unref(x);
  }
  gst_element_set_bus(e, nullptr);
  gst_object_unref(bus);
  gst_object_unref(e);
  gst_object_unref(tc);
  gst_harness_teardown(hv);
}

// Downstream's QoS events make the source skip the frames downstream would
// get too late, as speechface drops them; and the source draws into
// downstream's buffer pool, with its video meta, when downstream offers one.
TEST(the_source_uses_downstreams_pool_and_its_qos_events) {
  GstBufferPool *pool = gst_video_buffer_pool_new();
  GstHarness *hv = gst_harness_new_parse(("speechfacesrc channel=qos model=" + g_model).c_str());
  gst_harness_use_testclock(hv);  // one frame per tick, so the event lands at a known frame
  gst_pad_add_probe(hv->sinkpad, GST_PAD_PROBE_TYPE_QUERY_DOWNSTREAM, propose_pool, pool, nullptr);
  gst_harness_set_sink_caps_str(hv, "video/x-raw,format=RGBx,width=48,height=32,framerate=25/1");
  gst_harness_play(hv);
  int from_pool = 0, with_meta = 0;
  std::vector<GstClockTime> pts;
  for (int k = 0; k < 5; ++k) {
    if (!gst_harness_crank_single_clock_wait(hv)) break;
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) break;
    from_pool += b->pool == pool;
    with_meta += gst_buffer_get_video_meta(b) != nullptr;
    pts.push_back(GST_BUFFER_PTS(b));
    gst_buffer_unref(b);
  }
  // Downstream: frame 4 came 0.5 s late; frames ending before 0.16 + 1.0 s are not worth making.
  CHECK(gst_harness_push_upstream_event(
      hv, gst_event_new_qos(GST_QOS_TYPE_UNDERFLOW, 0.5, GstClockTimeDiff(GST_SECOND / 2), 4 * GST_SECOND / 25)));
  // The source was already waiting for frame 5 when the event came; the
  // frame after it starts where the QoS says.
  GstClockTime next = GST_CLOCK_TIME_NONE;
  bool discont = false;
  for (int k = 0; k < 3 && !GST_CLOCK_TIME_IS_VALID(next); ++k) {
    if (!gst_harness_crank_single_clock_wait(hv)) break;
    GstBuffer *b = gst_harness_pull(hv);
    if (!b) break;
    if (GST_BUFFER_PTS(b) > pts.back() + GST_SECOND / 25) {
      next = GST_BUFFER_PTS(b);
      discont = GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_DISCONT);
    }
    pts.push_back(GST_BUFFER_PTS(b));
    gst_buffer_unref(b);
  }
  std::printf("    %d of 5 frames from downstream's pool, %d with video meta; after the QoS event the next new "
              "frame is at %.2f s%s\n", from_pool, with_meta, double(next) / GST_SECOND, discont ? ", DISCONT" : "");
  CHECK(from_pool == 5 && with_meta == 5);
  CHECK(next + GST_SECOND / 25 >= 4 * GST_SECOND / 25 + GST_SECOND && next <= 4 * GST_SECOND / 25 + GST_SECOND && discont);
  gst_harness_teardown(hv);
  gst_object_unref(pool);
}

// The synthesis properties come from the library's one option table
// (speechface/synth/synth_options.h): each element has the options it marks
// for the elements (the re-sync all but the eyes', which are the footage's)
// with the table's name, nick, blurb, range and default, plus the paper
// switch, and none of the options the table keeps for the library and tools.
TEST(the_elements_have_the_option_tables_properties) {
  GstElement *f = gst_element_factory_make("speechface", nullptr);
  GstElement *src = gst_element_factory_make("speechfacesrc", nullptr);
  GstElement *rs = gst_element_factory_make("speechfaceresync", nullptr);
#ifdef SPEECHFACE_HAVE_RESYNC
  CHECK(rs != nullptr);  // built with dlib: the element must load, not be skipped
#else
  std::printf("    SKIPPED: the speechfaceresync checks (this build has no dlib, so no speechfaceresync)\n");
#endif
  CHECK(f && src);
  if (!f || !src) return;
  for (GstElement *e : {f, src, rs}) {
    if (!e) continue;
    const bool resync = e == rs;
    int offered = 0, right = 0, absent = 0;
    for (const SynthOptionSpec &o : synth_option_table()) {
      GParamSpec *ps = g_object_class_find_property(G_OBJECT_GET_CLASS(e), o.name);
      if (!o.element || (resync && o.eyes)) {
        absent += ps == nullptr;
        if (ps) std::printf("    %s has %s, which the table keeps from it\n", GST_OBJECT_NAME(e), o.name);
        continue;
      }
      ++offered;
      if (!ps) { std::printf("    %s lacks %s\n", GST_OBJECT_NAME(e), o.name); continue; }
      bool ok = std::string(g_param_spec_get_nick(ps)) == o.nick && std::string(g_param_spec_get_blurb(ps)) == o.blurb;
      const GValue *d = g_param_spec_get_default_value(ps);
      const double def = o.default_value();
      switch (o.type) {
        case OptionType::Int:
          if (G_IS_PARAM_SPEC_UINT64(ps))
            ok = ok && G_PARAM_SPEC_UINT64(ps)->minimum == guint64(o.lo) &&
                 G_PARAM_SPEC_UINT64(ps)->maximum == guint64(o.hi) && g_value_get_uint64(d) == guint64(def);
          else
            ok = ok && G_IS_PARAM_SPEC_INT(ps) && G_PARAM_SPEC_INT(ps)->minimum == int(o.lo) &&
                 G_PARAM_SPEC_INT(ps)->maximum == int(o.hi) && g_value_get_int(d) == int(def);
          break;
        case OptionType::Double:
          ok = ok && G_IS_PARAM_SPEC_DOUBLE(ps) && G_PARAM_SPEC_DOUBLE(ps)->minimum == o.lo &&
               G_PARAM_SPEC_DOUBLE(ps)->maximum == o.hi && g_value_get_double(d) == def;
          break;
        case OptionType::Bool: ok = ok && G_IS_PARAM_SPEC_BOOLEAN(ps) && g_value_get_boolean(d) == (def != 0); break;
        case OptionType::Enum: {
          ok = ok && G_IS_PARAM_SPEC_ENUM(ps) && g_value_get_enum(d) == int(def);
          GEnumClass *ec = G_PARAM_SPEC_ENUM(ps)->enum_class;
          ok = ok && ec->n_values == o.names().names.size();
          for (const OptionName &n : o.names().names) {
            const GEnumValue *v = g_enum_get_value_by_nick(ec, n.nick);
            ok = ok && v && v->value == n.value;
          }
          break;
        }
      }
      if (!ok) std::printf("    %s's %s differs from the table\n", GST_OBJECT_NAME(e), o.name);
      right += ok;
    }
    GParamSpec *paper = g_object_class_find_property(G_OBJECT_GET_CLASS(e), "paper");
    std::printf("    %s: %d options offered, %d as the table has them, %d kept for the tools; paper switch: %s\n",
                GST_OBJECT_NAME(e), offered, right, absent, paper ? "yes" : "no");
    CHECK(right == offered);
    CHECK(offered == (resync ? 5 : 7));  // smoothing, the four gates, and (not the re-sync) eyes, blink-seed
    CHECK(absent == int(synth_option_table().size()) - offered);
    CHECK(paper && G_IS_PARAM_SPEC_BOOLEAN(paper) && !g_value_get_boolean(g_param_spec_get_default_value(paper)));
  }
  if (rs) gst_object_unref(rs);
  gst_object_unref(f);
  gst_object_unref(src);
}

// paper=true gives the paper's value to every option the paper fixes and
// the user has not set, whatever the order the properties are set in.
TEST(the_paper_switch_leaves_what_was_set) {
  GstElement *a = gst_element_factory_make("speechfacesrc", nullptr);
  GstElement *b = gst_element_factory_make("speechfacesrc", nullptr);
  CHECK(a && b);
  if (!a || !b) return;
  gint vad = 9, eyes = 9, smoothing = 9;
  g_object_set(a, "paper", TRUE, nullptr);
  g_object_get(a, "vad", &vad, "eyes", &eyes, nullptr);
  CHECK(vad == 0 && eyes == int(Eyes::Speech));  // the paper's
  g_object_set(a, "vad", 2, nullptr);
  g_object_get(a, "vad", &vad, nullptr);
  CHECK(vad == 2);
  g_object_set(b, "vad", 2, "smoothing", 5, nullptr);
  g_object_set(b, "paper", TRUE, nullptr);
  g_object_get(b, "vad", &vad, "smoothing", &smoothing, "eyes", &eyes, nullptr);
  CHECK(vad == 2 && smoothing == 5 && eyes == int(Eyes::Speech));
  g_object_set(b, "paper", FALSE, nullptr);
  g_object_get(b, "vad", &vad, "eyes", &eyes, nullptr);
  CHECK(vad == 2 && eyes == int(SynthOptions{}.eyes));
  gst_object_unref(a);
  gst_object_unref(b);
}

// paper=true reaches the synthesiser: speechface's mouth, frame by frame, is
// the library's under apply_paper(), and not the library's defaults'.
TEST(the_paper_switch_gives_the_librarys_paper_frames) {
  const std::vector<float> &a = speech16k();
  const Series e = through_element(a, 25, 1, 16000, "paper=true");
  auto library = [&](bool paper) {
    SynthOptions o;
    if (paper) apply_paper(o);
    o.width = o.height = 32;
    Synthesizer syn(load_model(g_model), o, 16000, 25, 1);
    syn.push(a.data(), a.size());
    syn.finish();
    std::vector<float> open;
    FrameInfo info;
    while (syn.frames_ready() > 0) {
      syn.skip(&info);
      open.push_back(info.openness);
    }
    return open;
  };
  const std::vector<float> paper = library(true), product = library(false);
  size_t same = 0, unlike_product = 0;
  for (size_t k = 0; k < e.open.size() && k < paper.size(); ++k) {
    same += std::abs(e.open[k] - paper[k]) < 1e-6f;
    unlike_product += k < product.size() && std::abs(paper[k] - product[k]) > 1e-3f;
  }
  std::printf("    %zu frames from the element, %zu from the library; the paper's mouth in %zu; "
              "the paper's unlike the defaults' in %zu\n", e.open.size(), paper.size(), same, unlike_product);
  CHECK(!e.open.empty() && e.open.size() == paper.size());
  CHECK(same == paper.size());
  CHECK(unlike_product > paper.size() / 4);  // the switch changes something
}

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  const char *m = std::getenv("SPEECHFACE_MODEL");
  if (!m) { std::printf("SPEECHFACE_MODEL must name the model to test with\n"); return 1; }
  g_model = m;
  return check::run_all();
}

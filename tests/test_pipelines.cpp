// The speechface element in whole pipelines, the three ways people use it:
//  - offline transcoding: WAV -> speechface -> H.264 MP4 with the audio muxed in;
//  - broadcast chain: a live source -> speechface -> a sink with sync=true, in
//    real time, no drops, no growing queue; and, with a downstream too slow
//    for real time, QoS drops frames rather than the chain falling behind;
//  - lip re-synching: new speech drives the trained speaker; the muxed video
//    and audio start together and the mouth follows the speech at lag 0.
// Speech is the virtual speaker's held-out sentences in a voice the model
// never heard, so the true mouth openness of every frame is known.
#include <gst/gst.h>
#include <gst/video/video.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "../gst/gstspeechfacemeta.h"
#include "check.h"
#include "metrics.h"
#include "speechface/corpus/corpus.h"

using namespace speechface;

namespace {

std::string g_dir;  // scratch directory

struct Speech {
  std::string wav;
  double seconds = 0;
  std::vector<double> truth;  // true mouth openness per 25 fps frame
};

const Speech &speech() {
  static const Speech sp = [] {
    corpus::CorpusOptions o;
    o.voice = "en-us+f3";  // never heard in training
    o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]};
    const corpus::Corpus c = corpus::make_corpus(o);
    Speech s;
    s.wav = g_dir + "/speech.wav";
    corpus::write_wav(s.wav, c.audio, c.sample_rate);
    s.seconds = c.duration();
    for (auto &shape : c.shapes) s.truth.push_back(metrics::openness(shape));
    return s;
  }();
  return sp;
}

using metrics::pearson;

struct RunResult {
  std::string error;  // empty: reached EOS
  double wall_s = 0;     // from the pipeline reaching PLAYING to EOS: model loading
                         // and start-up under load are not counted
  double startup_s = 0;  // from set_state(PLAYING) to PLAYING reached
  int qos_messages = 0;
};

// Runs a pipeline to EOS (or error, or timeout).
RunResult run(GstElement *pipe, double timeout_s) {
  RunResult r;
  GstBus *bus = gst_element_get_bus(pipe);
  const auto t0 = std::chrono::steady_clock::now();
  auto t_play = t0;
  if (gst_element_set_state(pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) r.error = "cannot go to PLAYING";
  while (r.error.empty()) {
    GstMessage *m = gst_bus_timed_pop_filtered(
        bus, GstClockTime(timeout_s * GST_SECOND),
        GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR | GST_MESSAGE_QOS | GST_MESSAGE_STATE_CHANGED));
    if (!m) { r.error = "timeout"; break; }
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_STATE_CHANGED) {
      GstState old_state, new_state;
      gst_message_parse_state_changed(m, &old_state, &new_state, nullptr);
      if (GST_MESSAGE_SRC(m) == GST_OBJECT(pipe) && new_state == GST_STATE_PLAYING) t_play = std::chrono::steady_clock::now();
      gst_message_unref(m);
      continue;
    }
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_QOS) { ++r.qos_messages; gst_message_unref(m); continue; }
    if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
      GError *e = nullptr;
      gst_message_parse_error(m, &e, nullptr);
      r.error = e ? e->message : "error";
      g_clear_error(&e);
    }
    gst_message_unref(m);
    break;
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_play).count();
  r.startup_s = std::chrono::duration<double>(t_play - t0).count();
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(bus);
  if (!r.error.empty()) std::printf("  pipeline: %s\n", r.error.c_str());
  return r;
}

GstElement *parse(const std::string &desc) {
  GError *e = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &e);
  if (e) {
    std::printf("  cannot build '%s': %s\n", desc.c_str(), e->message);
    g_clear_error(&e);
    if (p) gst_object_unref(p);
    return nullptr;
  }
  return p;
}

// What the element produced: PTS and meta openness of every frame.
struct Frames {
  std::mutex mu;
  std::vector<GstClockTime> pts;
  std::vector<double> open;
  std::vector<guint> queue_level;  // the queue's fill at each frame
  GstElement *queue = nullptr;
};

GstPadProbeReturn on_frame(GstPad *, GstPadProbeInfo *info, gpointer data) {
  auto *f = static_cast<Frames *>(data);
  GstBuffer *b = GST_PAD_PROBE_INFO_BUFFER(info);
  std::lock_guard<std::mutex> lock(f->mu);
  f->pts.push_back(GST_BUFFER_PTS(b));
  const GstSpeechfaceMeta *m = gst_buffer_get_speechface_meta(b);
  f->open.push_back(m ? m->openness : -1.0);
  if (f->queue) {
    guint level = 0;
    g_object_get(f->queue, "current-level-buffers", &level, nullptr);
    f->queue_level.push_back(level);
  }
  return GST_PAD_PROBE_OK;
}

void probe(GstElement *pipe, const char *name, Frames *f) {
  GstElement *e = gst_bin_get_by_name(GST_BIN(pipe), name);
  GstPad *pad = gst_element_get_static_pad(e, "src");
  gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, on_frame, f, nullptr);
  gst_object_unref(pad);
  gst_object_unref(e);
}

// What a demuxed MP4 holds: caps, buffer count, and the running times a
// player shows them at (the first start, the last end) per stream. The edit
// list's offset for B-frames is in the segment, not the buffers' PTS.
struct Track {
  std::string caps;
  GstClockTime first = GST_CLOCK_TIME_NONE, last_end = 0;
  int buffers = 0;
  GstSegment segment;
  Track() { gst_segment_init(&segment, GST_FORMAT_TIME); }
};

GstPadProbeReturn on_track(GstPad *pad, GstPadProbeInfo *info, gpointer data) {
  auto *t = static_cast<Track *>(data);
  if (GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM) {
    GstEvent *e = GST_PAD_PROBE_INFO_EVENT(info);
    if (GST_EVENT_TYPE(e) == GST_EVENT_SEGMENT) gst_event_copy_segment(e, &t->segment);
    return GST_PAD_PROBE_OK;
  }
  GstBuffer *b = GST_PAD_PROBE_INFO_BUFFER(info);
  if (t->caps.empty())
    if (GstCaps *c = gst_pad_get_current_caps(pad)) {
      t->caps = gst_structure_get_name(gst_caps_get_structure(c, 0));
      gst_caps_unref(c);
    }
  const auto running = [t](GstClockTime pts) {
    return gst_segment_to_running_time(&t->segment, GST_FORMAT_TIME, pts);
  };
  if (!GST_CLOCK_TIME_IS_VALID(t->first) && GST_BUFFER_PTS_IS_VALID(b)) t->first = running(GST_BUFFER_PTS(b));
  if (GST_BUFFER_PTS_IS_VALID(b) && GST_BUFFER_DURATION_IS_VALID(b))
    t->last_end = std::max(t->last_end, running(GST_BUFFER_PTS(b)) + GST_BUFFER_DURATION(b));
  ++t->buffers;
  return GST_PAD_PROBE_OK;
}

bool demux(const std::string &mp4, Track *video, Track *audio) {
  GstElement *p = parse("filesrc location=" + mp4 +
                        " ! qtdemux name=d d.video_0 ! queue ! fakesink name=v d.audio_0 ! queue ! fakesink name=a");
  if (!p) return false;
  for (auto [name, t] : {std::pair<const char *, Track *>{"v", video}, {"a", audio}}) {
    GstElement *e = gst_bin_get_by_name(GST_BIN(p), name);
    GstPad *pad = gst_element_get_static_pad(e, "sink");
    gst_pad_add_probe(pad, GstPadProbeType(GST_PAD_PROBE_TYPE_BUFFER | GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM), on_track,
                      t, nullptr);
    gst_object_unref(pad);
    gst_object_unref(e);
  }
  const RunResult r = run(p, 60);
  gst_object_unref(p);
  return r.error.empty();
}

// The README's pipelines, with a name for probing. Offline: a WAV file.
// `rate` is a frame rate for the caps after speechface ("" = the model's).
std::string rate_caps(const std::string &rate) {
  return rate.empty() ? "" : "video/x-raw,framerate=" + rate + " ! ";
}

std::string transcode_pipeline(const std::string &wav, const std::string &mp4, const std::string &rate = "") {
  return "filesrc location=" + wav + " ! wavparse ! audioconvert ! audioresample ! tee name=t ! queue ! "
         "speechface name=sf ! " + rate_caps(rate) + "videoconvert ! x264enc ! queue ! mp4mux name=mux ! filesink location=" + mp4 +
         " t. ! queue ! audioconvert ! avenc_aac ! queue ! mux.";
}

// Lip re-synching: the new speech in any container or codec (here the
// transcoded MP4's own AAC track), decoded and re-timed from zero.
std::string resync_pipeline(const std::string &in, const std::string &mp4, const std::string &rate = "") {
  return "uridecodebin uri=file://" + in + " expose-all-streams=false caps=audio/x-raw ! audioconvert ! "
         "audioresample ! tee name=t ! queue ! speechface name=sf ! " + rate_caps(rate) +
         "videoconvert ! x264enc tune=zerolatency ! "
         "queue ! mp4mux name=mux ! filesink location=" + mp4 + " t. ! queue ! audioconvert ! avenc_aac ! queue ! mux.";
}

// The frame rates every whole-pipeline test runs at: 25 fps, where a frame is
// 40 ms exactly, and NTSC's 30000/1001, where frame times are rounded, so
// that rounding that adds up over a clip would show.
struct Rate {
  int n, d;
  std::string caps() const { return std::to_string(n) + "/" + std::to_string(d); }
  GstClockTime time(size_t k) const { return gst_util_uint64_scale(k, GST_SECOND * guint64(d), guint64(n)); }
  // Frames of `seconds` of speech: one per started frame period.
  size_t frames(double seconds) const { return size_t(std::ceil(seconds * n / d - 1e-9)); }
};
const Rate kRates[] = {{25, 1}, {30000, 1001}};

// Runs `desc` to EOS, with speechface (named sf) probed into f.
RunResult run_probed(const std::string &desc, Frames *f) {
  GstElement *p = parse(desc);
  if (!p) {
    RunResult r;
    r.error = "cannot build the pipeline";
    return r;
  }
  probe(p, "sf", f);
  const RunResult r = run(p, 120);
  gst_object_unref(p);
  return r;
}

// The truth (one value per 25 fps frame) at frame k of `r`, interpolated.
double truth_at(const std::vector<double> &truth, const Rate &r, size_t k) {
  const double t = double(k) * r.d / r.n * 25;
  const size_t i = size_t(t);
  if (i + 1 >= truth.size()) return truth.empty() ? 0 : truth.back();
  return truth[i] + (t - double(i)) * (truth[i + 1] - truth[i]);
}

}  // namespace

TEST(offline_transcoding_gives_an_h264_mp4_with_the_audio) {
  const Speech &sp = speech();
  for (const Rate &rate : kRates) {
    const std::string mp4 = g_dir + "/transcode.mp4";
    Frames f;
    const RunResult r = run_probed(transcode_pipeline(sp.wav, mp4, rate.caps()), &f);
    CHECK(r.error.empty());
    if (!r.error.empty()) return;
    const int want = int(rate.frames(sp.seconds));
    bool exact = int(f.pts.size()) == want;  // each frame stamped at its own rounded time
    for (size_t i = 0; exact && i < f.pts.size(); ++i) exact = f.pts[i] == rate.time(i);
    std::printf("  %s fps, %.2f s of speech: %zu frames (want %d), timestamps %s, in %.2f s\n", rate.caps().c_str(),
                sp.seconds, f.pts.size(), want, exact ? "exact" : "WRONG", r.wall_s);
    CHECK(exact);
    Track v, a;
    CHECK(demux(mp4, &v, &a));
    std::printf("  mp4: video %s, %d frames, %.3f-%.3f s; audio %s, %d buffers, %.3f-%.3f s\n", v.caps.c_str(),
                v.buffers, double(v.first) / GST_SECOND, double(v.last_end) / GST_SECOND, a.caps.c_str(), a.buffers,
                double(a.first) / GST_SECOND, double(a.last_end) / GST_SECOND);
    CHECK(v.caps == "video/x-h264");
    CHECK(a.caps == "audio/mpeg");
    CHECK(v.buffers == want);
    CHECK(std::abs(double(a.last_end) / GST_SECOND - sp.seconds) < 0.1);
    CHECK(v.first == 0 && a.first == 0);  // they start together
    // The video ends within a frame of the speech, however the times round.
    CHECK(std::abs(double(v.last_end) / GST_SECOND - sp.seconds) <= double(rate.d) / rate.n + 1e-3);
  }
}

TEST(lip_resync_video_and_audio_in_sync) {
  const Speech &sp = speech();
  for (const Rate &rate : kRates) {
    const std::string mp4 = g_dir + "/resync.mp4";
    Frames f;
    const RunResult r = run_probed(resync_pipeline(sp.wav, mp4, rate.caps()), &f);
    CHECK(r.error.empty());
    if (!r.error.empty()) return;
    // The mouth follows the speech: the openness in the meta, indexed by the
    // frames' own timestamps, correlates best with the truth at lag 0.
    const size_t frames = rate.frames(sp.seconds);
    std::vector<double> truth(frames), syn(frames, 0.0);
    for (size_t k = 0; k < frames; ++k) truth[k] = truth_at(sp.truth, rate, k);
    bool meta = !f.open.empty();
    for (size_t i = 0; i < f.pts.size(); ++i) {
      const size_t n = size_t(std::llround(double(f.pts[i]) * rate.n / rate.d / GST_SECOND));
      if (n < syn.size()) syn[n] = f.open[i];
      meta = meta && f.open[i] >= 0;
    }
    CHECK(meta);
    int best_lag = 99;
    double best = -2;
    for (int lag = -6; lag <= 6; ++lag) {
      const double v = pearson(truth, syn, lag);
      if (v > best) { best = v; best_lag = lag; }
    }
    const double r0 = pearson(truth, syn, 0);
    std::printf("  %s fps: openness vs truth through the pipeline: r = %.3f at lag 0, best lag %d\n",
                rate.caps().c_str(), r0, best_lag);
    CHECK(std::abs(best_lag) <= 1);
    CHECK(r0 >= 0.6);  // the floor for a voice never heard in training
    // ... and the muxed streams start together and last as long as each other.
    Track v, a;
    CHECK(demux(mp4, &v, &a));
    const double v0 = double(v.first) / GST_SECOND, a0 = double(a.first) / GST_SECOND;
    const double v1 = double(v.last_end) / GST_SECOND, a1 = double(a.last_end) / GST_SECOND;
    std::printf("  mp4: video starts %.3f s, ends %.3f s (%d frames); audio starts %.3f s, ends %.3f s\n", v0, v1,
                v.buffers, a0, a1);
    CHECK(v.buffers == int(frames));
    CHECK(std::abs(v0 - a0) <= 0.04);
    CHECK(std::abs(v1 - a1) <= 0.08);
  }
}

TEST(a_seek_restarts_the_frames_at_the_new_position) {
  const Speech &sp = speech();
  GstElement *p = parse("filesrc location=" + sp.wav + " ! wavparse ! audioconvert ! speechface name=sf ! "
                        "fakesink sync=false");
  CHECK(p != nullptr);
  if (!p) return;
  Frames f;
  probe(p, "sf", &f);
  gst_element_set_state(p, GST_STATE_PAUSED);
  gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND);
  const GstClockTime to = 2 * GST_SECOND;
  CHECK(gst_element_seek_simple(p, GST_FORMAT_TIME, GstSeekFlags(GST_SEEK_FLAG_FLUSH | GST_SEEK_FLAG_ACCURATE), to));
  gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND);
  const RunResult r = run(p, 60);
  gst_object_unref(p);
  CHECK(r.error.empty());
  // The frames after the seek: from the last frame stamped at the seek time on.
  size_t start = f.pts.size();
  for (size_t i = 0; i < f.pts.size(); ++i)
    if (f.pts[i] == to) start = i;
  const int want = int(std::ceil((sp.seconds - 2.0) * 25 - 1e-6));
  bool contiguous = start < f.pts.size();
  for (size_t i = start; i < f.pts.size(); ++i)
    contiguous = contiguous && f.pts[i] == to + gst_util_uint64_scale(i - start, GST_SECOND, 25);
  std::printf("  seek to 2 s: %zu frames before, %zu after (want %d), contiguous from 2 s: %s\n", start,
              f.pts.size() - start, want, contiguous ? "yes" : "no");
  CHECK(contiguous);
  CHECK(std::abs(int(f.pts.size() - start) - want) <= 1);
}

static std::string live_pipeline(int buffers, const char *slow) {
  // 1600 samples at 16 kHz = 100 ms per buffer.
  return "audiotestsrc is-live=true wave=sine freq=220 volume=0.3 samplesperbuffer=1600 num-buffers=" +
         std::to_string(buffers) + " ! audio/x-raw,rate=16000,channels=1 ! audioconvert ! speechface name=sf ! " +
         "queue name=q ! " + slow + "fakesink name=sink sync=true qos=true max-lateness=20000000";
}

TEST(live_chain_runs_in_real_time_with_no_drops) {
  GstElement *p = parse(live_pipeline(40, ""));
  CHECK(p != nullptr);
  if (!p) return;
  Frames f;
  f.queue = gst_bin_get_by_name(GST_BIN(p), "q");
  probe(p, "sf", &f);
  const RunResult r = run(p, 30);
  // The queue holds the frames made ahead of their time (the pipeline's
  // latency, some 4 frames); it must not grow while playing.
  const size_t half = f.queue_level.size() / 2;
  guint peak1 = 0, peak2 = 0;
  for (size_t i = 0; i < f.queue_level.size(); ++i) (i < half ? peak1 : peak2) = std::max(i < half ? peak1 : peak2, f.queue_level[i]);
  std::printf("  4 s live: %zu frames in %.2f s wall once PLAYING (start-up %.2f s), %d QoS messages, queue peak %u "
              "buffers (first half), %u (second)\n",
              f.pts.size(), r.wall_s, r.startup_s, r.qos_messages, peak1, peak2);
  CHECK(r.error.empty());
  CHECK(f.pts.size() == 100);     // every frame made it
  if (check::kTimingChecks) {
    CHECK(r.qos_messages == 0);     // no sink dropped anything as late
    CHECK(r.wall_s >= 3.9);         // paced by the clock (sync=true), not faster
    CHECK(r.wall_s <= 5.0);         // and not behind: 4 s of audio + latency
    CHECK(peak2 <= peak1);          // no growing queue
    CHECK(peak1 <= 8);              // and no more than 320 ms of frames in it
  }
  gst_object_unref(f.queue);
  gst_object_unref(p);
}

TEST(live_latency_is_reported_to_the_pipeline) {
  GstElement *p = parse(live_pipeline(20, ""));
  CHECK(p != nullptr);
  if (!p) return;
  gst_element_set_state(p, GST_STATE_PLAYING);
  gst_element_get_state(p, nullptr, nullptr, 10 * GST_SECOND);
  GstQuery *q = gst_query_new_latency();
  const bool ok = gst_element_query(p, q);
  gboolean live = FALSE;
  GstClockTime min = 0, max = 0;
  if (ok) gst_query_parse_latency(q, &live, &min, &max);
  guint64 ours = 0;
  GstElement *sf = gst_bin_get_by_name(GST_BIN(p), "sf");
  g_object_get(sf, "latency", &ours, nullptr);
  gst_object_unref(sf);
  std::printf("  pipeline latency: live %d, min %.1f ms (speechface %.1f ms)\n", live, double(min) / GST_MSECOND,
              double(ours) / GST_MSECOND);
  CHECK(ok && live);
  CHECK(ours > 0 && min >= ours);
  gst_query_unref(q);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(p);
}

TEST(qos_drops_frames_when_downstream_is_too_slow) {
  // Downstream spends 60 ms on each 40 ms frame: without QoS the chain would
  // need 6 s for 4 s of audio and fall ever further behind.
  GstElement *p = parse(live_pipeline(40, "identity sleep-time=60000 ! "));
  CHECK(p != nullptr);
  if (!p) return;
  Frames f;
  probe(p, "sf", &f);
  const RunResult r = run(p, 30);
  std::printf("  slow downstream: %zu of 100 frames pushed in %.2f s wall once PLAYING (start-up %.2f s), %d QoS "
              "messages\n", f.pts.size(), r.wall_s, r.startup_s, r.qos_messages);
  CHECK(r.error.empty());
  CHECK(f.pts.size() < 100);   // some frames were dropped ...
  CHECK(f.pts.size() >= 40);   // ... not all of them
  if (check::kTimingChecks) CHECK(r.wall_s <= 5.5);  // and the chain kept up (it would need >= 6 s otherwise)
  gst_object_unref(p);
}

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  if (!gst_element_factory_find("speechface")) {
    std::printf("the speechface element is not on GST_PLUGIN_PATH\n");
    return 1;
  }
  char tmpl[] = "/tmp/speechface-pipelines-XXXXXX";
  if (!mkdtemp(tmpl)) return 1;
  g_dir = tmpl;
  const int r = check::run_all();
  for (const char *f : {"speech.wav", "transcode.mp4", "resync.mp4"}) std::remove((g_dir + "/" + f).c_str());
  rmdir(g_dir.c_str());
  gst_deinit();
  return r;
}

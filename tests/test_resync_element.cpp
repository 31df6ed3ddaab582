// speechfaceresync, the element: every input frame comes out with its own
// timestamps whatever the audio's buffer sizes, gaps or absence; at 25 fps
// and at 30000/1001 its frames are the library's Resyncer's, byte for byte;
// faceless frames pass through untouched; errors name the problem; state
// cycles.
#include <gst/check/gstharness.h>
#include <gst/gst.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "check.h"
#include "gst_bus.h"
#include "speechface/corpus/corpus.h"
#include "speechface/model/model.h"
#include "speechface/resync/resync.h"

using namespace speechface;

static std::string g_model;

namespace {

struct Feed {
  int w = 320, h = 320, rate = 0, fps_n = 25, fps_d = 1;
  std::vector<std::vector<uint8_t>> frames;
  std::vector<float> audio;
};

// The virtual speaker (the default model's own face) saying a held-out
// sentence, filmed at fps_n/fps_d.
const Feed &feed(int fps_n = 25, int fps_d = 1) {
  static std::map<std::pair<int, int>, Feed> made;
  auto it = made.find({fps_n, fps_d});
  if (it != made.end()) return it->second;
  Feed &out = made[{fps_n, fps_d}];
  out = [&] {
    corpus::CorpusOptions o;
    o.sentences = {corpus::heldout_sentences()[0]};
    o.seed = 3;
    o.fps_n = fps_n;
    o.fps_d = fps_d;
    const corpus::Corpus c = corpus::make_corpus(o);
    Feed f;
    f.rate = c.sample_rate;
    f.fps_n = fps_n;
    f.fps_d = fps_d;
    f.audio = c.audio;
    corpus::FaceRenderer r(o.width, o.height, o.eye_px, o.seed);
    for (int n = 0; n < c.frames(); ++n) {
      std::vector<uint8_t> rgb;
      r.render(c.states[size_t(n)], c.shapes[size_t(n)], rgb);
      f.frames.push_back(std::move(rgb));
    }
    return f;
  }();
  return out;
}

struct Audio {
  size_t chunk = 1000;          // samples a buffer; 0 = random sizes 1..9000
  double gap_at = -1, gap_s = 0;  // leave out gap_s seconds from gap_at (a timestamp jump)
  double stop_at = -1;          // EOS after this many seconds
  double jump_at = -1;          // from here on, timestamps lie jump_s seconds ahead
  double jump_s = 0;
};

GstClockTime frame_time(size_t n, const Feed &f) {
  return gst_util_uint64_scale(n, GST_SECOND * guint64(f.fps_d), guint64(f.fps_n));
}

struct Result {
  std::vector<GstClockTime> pts, dur;
  std::vector<std::vector<uint8_t>> frames;
  guint64 resynced = 0, passed = 0, latency = 0;
  std::string caps;
};

// The frames through the element at f's frame rate, with f's audio.
Result run(const std::vector<std::vector<uint8_t>> &frames, const Audio &a, int w = 320, int h = 320, int fits = 1,
           const Feed &f = feed()) {
  GstHarness *hv = gst_harness_new_with_padnames("speechfaceresync", "video", "src");
  g_object_set(hv->element, "model", g_model.c_str(), "fits", fits, nullptr);
  GstHarness *ha = gst_harness_new_with_element(hv->element, "audio", nullptr);
  gst_harness_set_src_caps_str(
      hv, ("video/x-raw,format=RGB,width=" + std::to_string(w) + ",height=" + std::to_string(h) +
              ",framerate=" + std::to_string(f.fps_n) + "/" + std::to_string(f.fps_d)).c_str());
  gst_harness_set_src_caps_str(ha, ("audio/x-raw,format=F32LE,rate=" + std::to_string(f.rate) +
                                    ",channels=1,layout=interleaved").c_str());
  gst_harness_play(hv);
  // The two streams from two threads, as two upstream branches would push.
  std::thread audio([&] {
    std::mt19937 rng(7);
    const size_t stop = a.stop_at >= 0 ? size_t(a.stop_at * f.rate) : f.audio.size();
    for (size_t i = 0; i < std::min(stop, f.audio.size());) {
      const size_t n = std::min(a.chunk ? a.chunk : size_t(1 + rng() % 9000), f.audio.size() - i);
      if (a.gap_at >= 0 && i >= size_t(a.gap_at * f.rate) && i < size_t((a.gap_at + a.gap_s) * f.rate)) {
        i += n;
        continue;
      }
      GstBuffer *b = gst_buffer_new_allocate(nullptr, n * sizeof(float), nullptr);
      gst_buffer_fill(b, 0, f.audio.data() + i, n * sizeof(float));
      GST_BUFFER_PTS(b) = gst_util_uint64_scale(i, GST_SECOND, guint64(f.rate));
      if (a.jump_at >= 0 && i >= size_t(a.jump_at * f.rate)) GST_BUFFER_PTS(b) += GstClockTime(a.jump_s * GST_SECOND);
      GST_BUFFER_DURATION(b) = gst_util_uint64_scale(n, GST_SECOND, guint64(f.rate));
      if (gst_harness_push(ha, b) != GST_FLOW_OK) break;
      i += n;
    }
    gst_harness_push_event(ha, gst_event_new_eos());
  });
  for (size_t n = 0; n < frames.size(); ++n) {
    GstBuffer *b = gst_buffer_new_allocate(nullptr, frames[n].size(), nullptr);
    gst_buffer_fill(b, 0, frames[n].data(), frames[n].size());
    GST_BUFFER_PTS(b) = frame_time(n, f);
    GST_BUFFER_DURATION(b) = frame_time(n + 1, f) - frame_time(n, f);
    if (gst_harness_push(hv, b) != GST_FLOW_OK) break;
  }
  gst_harness_push_event(hv, gst_event_new_eos());
  audio.join();
  Result r;
  for (size_t n = 0; n < frames.size(); ++n) {
    GstBuffer *b = gst_harness_pull(hv);  // waits (up to a minute) for the frame
    if (!b) break;
    r.pts.push_back(GST_BUFFER_PTS(b));
    r.dur.push_back(GST_BUFFER_DURATION(b));
    GstMapInfo m;
    gst_buffer_map(b, &m, GST_MAP_READ);
    r.frames.emplace_back(m.data, m.data + m.size);
    gst_buffer_unmap(b, &m);
    gst_buffer_unref(b);
  }
  CHECK(gst_harness_try_pull(hv) == nullptr);  // nothing beyond the input's frames
  GstCaps *caps = gst_pad_get_current_caps(hv->sinkpad);
  if (caps) {
    gchar *s = gst_caps_to_string(caps);
    r.caps = s;
    g_free(s);
    gst_caps_unref(caps);
  }
  g_object_get(hv->element, "frames-resynced", &r.resynced, "frames-passed", &r.passed, "synthesis-latency",
               &r.latency, nullptr);
  gst_harness_teardown(ha);
  gst_harness_teardown(hv);
  return r;
}

// Every frame out, each with its input's timestamp and duration.
bool same_timing(const Result &r, size_t n, const Feed &f = feed()) {
  if (r.pts.size() != n) return false;
  for (size_t k = 0; k < n; ++k)
    if (r.pts[k] != frame_time(k, f) || r.dur[k] != frame_time(k + 1, f) - frame_time(k, f)) return false;
  return true;
}

}  // namespace

TEST(every_frame_out_with_its_timestamps_whatever_the_audio_buffers) {
  const Feed &f = feed();
  for (size_t chunk : {size_t(160), size_t(1013), size_t(7919), size_t(0)}) {
    const Result r = run(f.frames, Audio{chunk});
    std::printf("    audio in %zu-sample buffers: %zu of %zu frames out, %llu re-synced, %llu passed through\n", chunk,
                r.pts.size(), f.frames.size(), (unsigned long long)r.resynced, (unsigned long long)r.passed);
    CHECK(same_timing(r, f.frames.size()));
    CHECK(r.resynced >= guint64(0.9 * double(f.frames.size())));
    CHECK(r.resynced + r.passed == f.frames.size());
    CHECK(r.caps.find("width=(int)320") != std::string::npos && r.caps.find("framerate=(fraction)25/1") != std::string::npos);
    // The mouth changed, so some frames differ from the input.
    size_t differ = 0;
    for (size_t k = 0; k < r.frames.size(); ++k) differ += r.frames[k] != f.frames[k];
    CHECK(differ > f.frames.size() / 2);
  }
}

// At 25 fps a frame is 40 ms exactly; at 30000/1001 frame times are rounded
// to nanoseconds and audio samples, so an element that counted in either
// would drift from the library over a sentence. The element's frames are the
// library's Resyncer's at the same rate, fed the same speech, byte for byte.
TEST(at_25_and_30000_1001_fps_the_frames_are_the_librarys) {
  const auto model = load_model(g_model);
  for (const auto &[fn, fd] : {std::pair<int, int>{25, 1}, std::pair<int, int>{30000, 1001}}) {
    const Feed &f = feed(fn, fd);
    // The video stops 5 frames before the speech does, so that every frame's
    // speech (up to the synthesis latency past it) is the sentence's own.
    const std::vector<std::vector<uint8_t>> frames(f.frames.begin(), f.frames.end() - 5);
    const Result r = run(frames, Audio{1013}, 320, 320, 1, f);
    SynthOptions so;
    so.eyes = Eyes::Open;  // as the element sets it
    TrackerOptions to;
    to.fits = 1;
    to.redetect_interval = 10;  // the element's defaults
    Resyncer rs(model, so, to, f.rate, fn, fd);
    rs.synth().push(f.audio.data(), f.audio.size());
    size_t same = 0, changed = 0, faces = 0;
    for (size_t n = 0; n < frames.size() && n < r.frames.size(); ++n) {
      std::vector<uint8_t> img = frames[n];
      if (rs.synth().frames_ready() <= 0) break;
      faces += rs.process(ImageView{img.data(), f.w, f.h, size_t(f.w) * 3, 3, false}).face;
      same += img == r.frames[n];
      changed += img != frames[n];
    }
    std::printf("    %d/%d fps: %zu frames, %zu the library's to the byte, %zu with a face, %zu re-drawn\n", fn, fd,
                frames.size(), same, faces, changed);
    CHECK(same_timing(r, frames.size(), f));
    CHECK(same == frames.size());
    CHECK(faces >= frames.size() * 9 / 10 && changed > frames.size() / 2);
  }
}

// fits reaches the tracker that places the mouth: five fits a frame place it
// a little differently from one, and every frame still comes out on time.
TEST(fits_set_how_many_shape_fits_place_the_mouth) {
  const Feed &f = feed();
  const Result one = run(f.frames, Audio{1013}), five = run(f.frames, Audio{1013}, 320, 320, 5);
  size_t differ = 0;
  for (size_t k = 0; k < one.frames.size() && k < five.frames.size(); ++k) differ += one.frames[k] != five.frames[k];
  std::printf("    fits=1: %llu re-synced; fits=5: %llu re-synced, %zu of %zu frames unlike fits=1's\n",
              (unsigned long long)one.resynced, (unsigned long long)five.resynced, differ, f.frames.size());
  CHECK(same_timing(one, f.frames.size()) && same_timing(five, f.frames.size()));
  CHECK(five.resynced >= guint64(0.9 * double(f.frames.size())));
  CHECK(differ > f.frames.size() / 2);
  GstElement *e = gst_element_factory_make("speechfaceresync", nullptr);
  gint fits = 0;
  g_object_get(e, "fits", &fits, nullptr);
  CHECK(fits == 1);
  gst_object_unref(e);
}

TEST(frames_without_a_face_pass_through_untouched) {
  std::vector<std::vector<uint8_t>> grey(30, std::vector<uint8_t>(size_t(320) * 240 * 3));
  for (size_t k = 0; k < grey.size(); ++k) std::fill(grey[k].begin(), grey[k].end(), uint8_t(30 + 4 * k));
  const Result r = run(grey, Audio{}, 320, 240);
  CHECK(same_timing(r, grey.size()));
  CHECK(r.passed == grey.size() && r.resynced == 0);
  bool identical = r.frames.size() == grey.size();
  for (size_t k = 0; identical && k < grey.size(); ++k) identical = r.frames[k] == grey[k];
  CHECK(identical);
}

TEST(gaps_early_ends_and_no_audio_never_stall_the_video) {
  const Feed &f = feed();
  Audio gap;
  gap.gap_at = 0.8;
  gap.gap_s = 1.0;
  CHECK(same_timing(run(f.frames, gap), f.frames.size()));
  Audio early;
  early.stop_at = 1.0;  // the speech ends long before the video
  CHECK(same_timing(run(f.frames, early), f.frames.size()));
  Audio none;
  none.stop_at = 0;  // EOS before any audio
  const Result r = run(f.frames, none);
  CHECK(same_timing(r, f.frames.size()));
  CHECK(r.resynced >= guint64(0.9 * double(f.frames.size())));
}

TEST(audio_timestamps_far_ahead_never_stall_the_video) {
  // Found by fuzz-stream (FUZZ_ELEMENT=resync): audio stamped a century on
  // made the element fill the hole with silence sample by sample, for ever.
  // Silence now goes in only as far as the video needs it.
  const Feed &f = feed();
  for (double jump : {3.0, 100.0 * 365 * 86400}) {
    Audio a;
    a.jump_at = 1.0;
    a.jump_s = jump;
    const auto t0 = std::chrono::steady_clock::now();
    const Result r = run(f.frames, a);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  audio %.3g s ahead after 1 s: %zu of %zu frames in %.1f s, %llu resynced\n", jump, r.pts.size(),
                f.frames.size(), sec, (unsigned long long)r.resynced);
    CHECK(same_timing(r, f.frames.size()));
  }
}

TEST(latency_is_the_synthesis_latency) {
  const Result r = run(std::vector<std::vector<uint8_t>>(feed().frames.begin(), feed().frames.begin() + 5), Audio{});
  std::printf("    synthesis latency %.1f ms\n", double(r.latency) / 1e6);
  CHECK(r.latency > 20 * GST_MSECOND && r.latency < 100 * GST_MSECOND);  // the limit: 100 ms
}

static std::string error_of(const std::string &desc, GstClockTime timeout = 30 * GST_SECOND) {
  GError *err = nullptr;
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  if (!pipe) {
    std::string m = err ? err->message : "?";
    g_clear_error(&err);
    return "parse: " + m;
  }
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  const std::string out = bus_outcome(pipe, timeout);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  return out;
}

TEST(a_bad_model_posts_an_error_naming_the_file) {
  const std::string e = error_of(
      "videotestsrc num-buffers=3 ! video/x-raw,format=RGB,width=64,height=64 ! speechfaceresync name=r "
      "model=/nonexistent/m.sfm ! fakesink audiotestsrc num-buffers=3 ! audio/x-raw,format=F32LE,channels=1 ! r.audio");
  std::printf("    %s\n", e.c_str());
  CHECK(e.find("/nonexistent/m.sfm") != std::string::npos);
}

// The default model is the virtual speaker: a re-sync without a model of the
// person is refused, not drawn with a cartoon mouth.
TEST(a_resync_without_a_model_is_refused_with_advice) {
  const std::string keep = g_getenv("SPEECHFACE_MODEL") ? g_getenv("SPEECHFACE_MODEL") : "";
  unsetenv("SPEECHFACE_MODEL");
  const std::string e = error_of(
      "videotestsrc num-buffers=3 ! video/x-raw,format=RGB,width=64,height=64 ! speechfaceresync name=r "
      "! fakesink audiotestsrc num-buffers=3 ! audio/x-raw,format=F32LE,channels=1 ! r.audio");
  if (!keep.empty()) setenv("SPEECHFACE_MODEL", keep.c_str(), 1);
  std::printf("    %s\n", e.c_str());
  CHECK(e.find("needs a model of the person in the video") != std::string::npos);
}

TEST(a_missing_landmark_model_posts_an_error_naming_it) {
  setenv("SPEECHFACE_SHAPE_PREDICTOR", "/nonexistent/predictor.dat", 1);
  const std::string e = error_of(
      "videotestsrc num-buffers=3 ! video/x-raw,format=RGB,width=64,height=64 ! speechfaceresync name=r model=" +
      g_model + " ! fakesink audiotestsrc num-buffers=3 ! audio/x-raw,format=F32LE,channels=1 ! r.audio");
  unsetenv("SPEECHFACE_SHAPE_PREDICTOR");
  std::printf("    %s\n", e.c_str());
  CHECK(e.find("landmark model") != std::string::npos && e.find("/nonexistent/predictor.dat") != std::string::npos);
}

// A pad nothing feeds held the pipeline in PAUSED for ever, with nothing on
// the bus (GstAggregator waits for data on every pad unless it is live).
TEST(an_unlinked_pad_is_an_error_naming_it_not_a_hang) {
  const std::string video = "videotestsrc num-buffers=8 ! video/x-raw,format=RGB,width=96,height=64,framerate=25/1";
  const std::string audio = "audiotestsrc num-buffers=6 samplesperbuffer=1600 ! "
                            "audio/x-raw,format=F32LE,channels=1,rate=16000";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string no_audio = error_of(video + " ! speechfaceresync model=" + g_model + " ! fakesink", 20 * GST_SECOND);
  const std::string no_video = error_of(audio + " ! speechfaceresync model=" + g_model + " ! fakesink", 20 * GST_SECOND);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("    audio unlinked: %s\n    video unlinked: %s\n    both in %.1f s\n", no_audio.c_str(),
              no_video.c_str(), sec);
  CHECK(no_audio.find("\"audio\" pad of speechfaceresync is not linked") != std::string::npos);
  CHECK(no_video.find("\"video\" pad of speechfaceresync is not linked") != std::string::npos);
  // Linked pads are never refused, however late the other stream starts.
  CHECK(error_of(video + " ! speechfaceresync name=r model=" + g_model + " ! fakesink " + audio +
                 " ! queue ! identity sleep-time=300000 ! r.audio") == "eos");
  // Live, the aggregator's deadline goes on without the missing speech: silence.
  CHECK(error_of("videotestsrc is-live=true num-buffers=8 ! video/x-raw,format=RGB,width=96,height=64,framerate=25/1"
                 " ! speechfaceresync model=" + g_model + " ! fakesink", 20 * GST_SECOND) == "eos");
}

TEST(state_cycles) {
  const std::string desc = "videotestsrc num-buffers=8 ! video/x-raw,format=RGB,width=96,height=64,framerate=25/1 ! "
                           "speechfaceresync name=r model=" + g_model + " ! fakesink audiotestsrc num-buffers=6 "
                           "samplesperbuffer=1600 ! audio/x-raw,format=F32LE,channels=1,rate=16000 ! r.audio";
  int eos = 0;
  for (int k = 0; k < 20; ++k) eos += error_of(desc) == "eos";
  CHECK(eos == 20);
}

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  const char *m = std::getenv("SPEECHFACE_MODEL");
  if (!m) { std::printf("SPEECHFACE_MODEL must name the model to test with\n"); return 1; }
  g_model = m;
  return check::run_all();
}

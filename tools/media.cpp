#include "media.h"
#include "progress.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <functional>

#include <sys/stat.h>
#include <unistd.h>

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/pbutils/pbutils.h>

#include "speechface/error.h"
#include "speechface/synth/motion.h"

using speechface::Error;

namespace media {

void init() {
  static bool done = [] {
    gst_init(nullptr, nullptr);
    return true;
  }();
  (void)done;
}

namespace {
std::string bus_error(GstElement *pipe, GstClockTime timeout, bool *eos) {
  GstBus *bus = gst_element_get_bus(pipe);
  GstMessage *msg = gst_bus_timed_pop_filtered(bus, timeout, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  std::string err;
  if (eos) *eos = false;
  if (msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(msg, &e, &dbg);
    err = e ? e->message : "unknown error";
    g_clear_error(&e);
    g_free(dbg);
  } else if (msg && eos) {
    *eos = true;
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  return err;
}

// Where a file's picture starts: the running time of its video's first frame,
// the least presentation time among its first buffers (with B-frames, decode
// order is not presentation order), or -1 without video. Read with parsebin,
// so nothing is decoded, and only as far as those first buffers. Running time
// applies the container's edit lists, as OpenCV's frame 0 and the decoded
// speech do (an MP4's video starting at 80 ms and its AAC at 64 ms both
// begin at 0). Frames stamped outside their own segment (seen with an MPEG
// program stream) give no time, and the speech is then left as decoded.
//
// With `whole`, the scan reads the whole file (still without decoding) and
// counts the picture's frames: one parsed buffer a frame.
struct FirstFrame {
  GMutex lock;
  GstClockTimeDiff least = -1, most = -1;  // the least and greatest running times seen
  int seen = 0, video_pads = 0;
  long long frames = 0;
  double fps = 0;  // from the video pad's caps; 0 when they give none (variable rate)
  bool all_pads = false;
  GstElement *pipe = nullptr;  // not owned
};
constexpr int kFirstBuffers = 16;

GstPadProbeReturn first_frame_probe(GstPad *pad, GstPadProbeInfo *info, gpointer data) {
  auto *ff = static_cast<FirstFrame *>(data);
  GstBuffer *b = GST_PAD_PROBE_INFO_BUFFER(info);
  GstEvent *ev = gst_pad_get_sticky_event(pad, GST_EVENT_SEGMENT, 0);
  g_mutex_lock(&ff->lock);
  // Some streams stamp only some frames (an MPEG program stream's H.264: the
  // decode time where the presentation time is missing).
  const GstClockTime t = b ? (GST_BUFFER_PTS_IS_VALID(b) ? GST_BUFFER_PTS(b) : GST_BUFFER_DTS(b)) : GST_CLOCK_TIME_NONE;
  if (ev && GST_CLOCK_TIME_IS_VALID(t)) {
    const GstSegment *seg = nullptr;
    gst_event_parse_segment(ev, &seg);
    GstClockTime rt = gst_segment_to_running_time(seg, GST_FORMAT_TIME, t);
    if (GST_CLOCK_TIME_IS_VALID(rt) && (ff->least < 0 || GstClockTimeDiff(rt) < ff->least)) ff->least = GstClockTimeDiff(rt);
    if (GST_CLOCK_TIME_IS_VALID(rt) && GstClockTimeDiff(rt) > ff->most) ff->most = GstClockTimeDiff(rt);
  }
  ++ff->seen;
  // A frame, unless an unstamped header (Theora's three setup packets); an
  // H.264 key frame carrying its parameter sets is flagged a header too.
  if (b && (GST_CLOCK_TIME_IS_VALID(t) || !GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_HEADER))) ++ff->frames;
  if (ff->fps <= 0) {
    if (GstCaps *caps = gst_pad_get_current_caps(pad)) {
      int n = 0, d = 0;
      if (gst_caps_get_size(caps) > 0 &&
          gst_structure_get_fraction(gst_caps_get_structure(caps, 0), "framerate", &n, &d) && n > 0 && d > 0)
        ff->fps = double(n) / d;
      gst_caps_unref(caps);
    }
  }
  g_mutex_unlock(&ff->lock);
  if (ev) gst_event_unref(ev);
  return GST_PAD_PROBE_OK;
}

struct VideoScan {
  GstClockTimeDiff first = -1;  // the first frame's running time; -1 without video
  double picture_s = -1;        // frames / fps (whole scans with a known rate only)
  double stamped_s = -1;        // the same by the frames' timestamps: last - first + one frame
  double fps = 0;
};

VideoScan scan_video(const std::string &path, bool whole) {
  GstElement *pipe = gst_pipeline_new(nullptr);
  GstElement *src = gst_element_factory_make("filesrc", nullptr);
  GstElement *parse = gst_element_factory_make("parsebin", nullptr);
  if (!pipe || !src || !parse) {
    if (pipe) gst_object_unref(pipe);
    if (src) gst_object_unref(src);
    if (parse) gst_object_unref(parse);
    return {};
  }
  g_object_set(src, "location", path.c_str(), nullptr);
  gst_bin_add_many(GST_BIN(pipe), src, parse, nullptr);
  gst_element_link(src, parse);
  FirstFrame ff;
  ff.pipe = pipe;
  g_mutex_init(&ff.lock);
  g_signal_connect(parse, "pad-added", G_CALLBACK(+[](GstElement *, GstPad *pad, gpointer data) {
                     auto *ff = static_cast<FirstFrame *>(data);
                     GstElement *bin = ff->pipe;
                     GstElement *sink = gst_element_factory_make("fakesink", nullptr);
                     // async=false: a sink waiting for its preroll would hold the demuxer's one
                     // streaming thread, and the other streams' sinks would never preroll.
                     g_object_set(sink, "sync", FALSE, "async", FALSE, nullptr);
                     gst_bin_add(GST_BIN(bin), sink);
                     gst_element_sync_state_with_parent(sink);
                     GstPad *sp = gst_element_get_static_pad(sink, "sink");
                     gst_pad_link(pad, sp);
                     gst_object_unref(sp);
                     GstCaps *caps = gst_pad_get_current_caps(pad);
                     if (!caps) caps = gst_pad_query_caps(pad, nullptr);
                     const GstStructure *st = caps && gst_caps_get_size(caps) > 0 ? gst_caps_get_structure(caps, 0) : nullptr;
                     // video/..., or image/jpeg for motion JPEG
                     if (st && (g_str_has_prefix(gst_structure_get_name(st), "video/") ||
                                g_str_has_prefix(gst_structure_get_name(st), "image/"))) {
                       g_mutex_lock(&ff->lock);
                       ++ff->video_pads;
                       g_mutex_unlock(&ff->lock);
                       gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_BUFFER, first_frame_probe, ff, nullptr);
                     }
                     if (caps) gst_caps_unref(caps);
                   }),
                   &ff);
  g_signal_connect(parse, "no-more-pads", G_CALLBACK(+[](GstElement *, gpointer data) {
                     auto *ff = static_cast<FirstFrame *>(data);
                     g_mutex_lock(&ff->lock);
                     ff->all_pads = true;
                     g_mutex_unlock(&ff->lock);
                   }),
                   &ff);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  GstBus *bus = gst_element_get_bus(pipe);
  // The first buffers of a local file come in milliseconds: at most 10 s for
  // them; a whole scan reads on to the end (parsing only, far faster than
  // decoding), or until nothing has arrived for 10 s.
  bool at_end = false;
  for (int idle = 0, last_seen = 0; idle < 500;) {
    GstMessage *msg = gst_bus_timed_pop_filtered(bus, 20 * GST_MSECOND, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
    if (msg) {
      at_end = GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS;
      gst_message_unref(msg);
      break;
    }
    g_mutex_lock(&ff.lock);
    const bool no_video = ff.all_pads && ff.video_pads == 0;
    const bool done = no_video || (!whole && ((ff.seen >= kFirstBuffers && ff.least >= 0) || ff.seen >= 16 * kFirstBuffers));
    const int seen = ff.seen;
    g_mutex_unlock(&ff.lock);
    if (done) break;
    if (whole && seen != last_seen) idle = 0, last_seen = seen;
    else ++idle;
  }
  gst_object_unref(bus);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  VideoScan v;
  g_mutex_lock(&ff.lock);
  v.first = ff.video_pads > 0 ? ff.least : -1;
  if (whole && at_end && ff.video_pads == 1 && ff.fps > 0 && ff.frames > 0 && ff.least >= 0) {
    v.fps = ff.fps;
    v.picture_s = double(ff.frames) / ff.fps;
    v.stamped_s = double(ff.most - ff.least) / GST_SECOND + 1.0 / ff.fps;
  }
  g_mutex_unlock(&ff.lock);
  g_mutex_clear(&ff.lock);
  return v;
}
}  // namespace

std::vector<float> decode_audio(const std::string &path, int rate, AudioTiming *timing, const std::string &advice) {
  init();
  if (!g_file_test(path.c_str(), G_FILE_TEST_IS_REGULAR)) throw Error(path + ": no such file");
  GError *err = nullptr;
  const std::string desc = "filesrc name=src ! decodebin ! audioconvert ! audioresample ! "
                           "audio/x-raw,format=F32LE,channels=1,rate=" + std::to_string(rate) +
                           ",layout=interleaved ! appsink name=sink sync=false";
  GstElement *pipe = gst_parse_launch(desc.c_str(), &err);
  if (!pipe) {
    std::string m = err ? err->message : "?";
    g_clear_error(&err);
    throw Error("GStreamer cannot build an audio decoder: " + m);
  }
  GstElement *src = gst_bin_get_by_name(GST_BIN(pipe), "src");
  g_object_set(src, "location", path.c_str(), nullptr);
  gst_object_unref(src);
  GstElement *sink = gst_bin_get_by_name(GST_BIN(pipe), "sink");
  std::vector<float> out;
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  std::string error, missing;
  GstClockTimeDiff audio_start = -1;  // the running time of the first decoded sample
  // Holes in the timestamps: (where in the samples, how many samples long).
  std::vector<std::pair<size_t, size_t>> gaps;
  bool backwards = false;             // a buffer stamped before the previous one's end
  GstClockTimeDiff last_rt = -1;      // the last stamped buffer's running time
  size_t last_at = 0;                 // ... and where its samples begin
  GstBus *bus = gst_element_get_bus(pipe);
  for (;;) {
    GstSample *s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 50 * GST_MSECOND);
    if (!s) {
      if (gst_app_sink_is_eos(GST_APP_SINK(sink))) break;
      bool failed = false;
      while (GstMessage *msg = gst_bus_pop_filtered(bus, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_ELEMENT))) {
        if (gst_is_missing_plugin_message(msg)) {
          // decodebin says what it lacked before it fails: "MPEG-2 System
          // Stream demuxer", "MPEG-1 Layer 2 (MP2) decoder", ...
          gchar *d = gst_missing_plugin_message_get_description(msg);
          if (d && missing.find(d) == std::string::npos) missing += (missing.empty() ? "" : ", ") + std::string(d);
          g_free(d);
        } else if (GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
          GError *e = nullptr;
          gst_message_parse_error(msg, &e, nullptr);
          error = e ? e->message : "unknown error";
          g_clear_error(&e);
          failed = true;
        }
        gst_message_unref(msg);
        if (failed) break;
      }
      if (failed) break;
      continue;
    }
    GstBuffer *b = gst_sample_get_buffer(s);
    GstClockTimeDiff rt = -1;  // this buffer's running time
    if (b && GST_BUFFER_PTS_IS_VALID(b) && gst_sample_get_segment(s)) {
      const GstClockTime t = gst_segment_to_running_time(gst_sample_get_segment(s), GST_FORMAT_TIME, GST_BUFFER_PTS(b));
      if (GST_CLOCK_TIME_IS_VALID(t)) rt = GstClockTimeDiff(t);
    }
    if (out.empty() && audio_start < 0 && rt >= 0) audio_start = rt;
    if (rt >= 0 && last_rt >= 0) {
      // Where this buffer should start if the samples since the last stamp had no holes.
      const GstClockTimeDiff expect = last_rt + GstClockTimeDiff(double(out.size() - last_at) * GST_SECOND / rate);
      const GstClockTimeDiff d = rt - expect;
      if (d >= GstClockTimeDiff(kAudioGapS * GST_SECOND)) {
        gaps.push_back({out.size(), size_t(std::llround(double(d) * rate / GST_SECOND))});
      } else if (-d >= GstClockTimeDiff(kAudioGapS * GST_SECOND)) {
        backwards = true;
      }
    }
    if (rt >= 0) last_rt = rt, last_at = out.size();
    GstMapInfo mi;
    if (gst_buffer_map(b, &mi, GST_MAP_READ)) {
      const float *f = reinterpret_cast<const float *>(mi.data);
      out.insert(out.end(), f, f + mi.size / sizeof(float));
      gst_buffer_unmap(b, &mi);
    }
    gst_sample_unref(s);
  }
  gst_object_unref(bus);
  const bool at_eos = error.empty() && gst_app_sink_is_eos(GST_APP_SINK(sink));
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(sink);
  gst_object_unref(pipe);
  if (out.empty()) {
    // Nothing decoded and something missing: name it (a missing piece for a
    // stream that is not needed, the video's decoder, does not stop the audio).
    if (!missing.empty())
      throw Error(path + ": cannot decode audio: GStreamer has no " + missing +
                  " (install the GStreamer plugin package that has it; debian-packages.txt lists the ones speechface uses)");
    if (!error.empty() && error.find("not-linked") == std::string::npos &&
        error.find("Internal data stream error") == std::string::npos)
      throw Error(path + ": cannot decode audio: " + error);
    throw Error(path + ": no audio track found" + (advice.empty() ? std::string() : " (" + advice + ")"));
  }
  if (!at_eos && !error.empty()) throw Error(path + ": audio decoding failed: " + error);
  // Sample 0 at the first frame's time, when there is a picture.
  AudioTiming tm;
  size_t gap_samples = 0;
  for (const auto &g : gaps) gap_samples += g.second;
  tm.gaps = int(gaps.size());
  tm.backwards = backwards;
  tm.gap_s = double(gap_samples) / rate;
  // A whole scan only when there are gaps to judge: it reads the whole file.
  const VideoScan video = audio_start >= 0 ? scan_video(path, !gaps.empty() && !backwards) : VideoScan{};
  const GstClockTimeDiff video_start = video.first;
  double start = 0;
  if (video_start >= 0) {
    start = double(audio_start - video_start) / GST_SECOND;
    if (std::abs(start) > 600)
      throw Error(path + ": the speech starts " + std::to_string(start) +
                  " s from the first frame of the picture (the container's timestamps): more than 600 s");
  }
  if (!gaps.empty() && !backwards && video.picture_s > 0) {
    tm.picture_s = video.picture_s;
    // The picture is read frame after frame (OpenCV's frame n is the n-th):
    // when its own timestamps jump too (they span more than its frames do),
    // the jump is the file's timeline, not lost audio, and the samples in
    // order stay in step with the frames in order.
    const double two_frames = 2.0 / video.fps;
    tm.picture_jumps = std::abs(video.stamped_s - video.picture_s) > two_frames;
    const double filled_end = start + double(out.size() + gap_samples) / rate;
    if (!tm.picture_jumps && filled_end <= video.picture_s + std::max(0.1, two_frames)) {
      std::vector<float> filled;
      filled.reserve(out.size() + gap_samples);
      size_t from = 0;
      for (const auto &g : gaps) {
        filled.insert(filled.end(), out.begin() + long(from), out.begin() + long(g.first));
        filled.insert(filled.end(), g.second, 0.0f);
        from = g.first;
      }
      filled.insert(filled.end(), out.begin() + long(from), out.end());
      out.swap(filled);
      tm.gaps_filled = true;
    }
  }
  if (video_start >= 0) {
    const long long n = std::llround(start * rate);
    if (n > 0) out.insert(out.begin(), size_t(n), 0.0f);
    if (n < 0) out.erase(out.begin(), out.begin() + std::min<long long>(-n, (long long)out.size()));
    if (out.empty()) throw Error(path + ": all of the speech comes before the first frame of the picture");
  }
  tm.start_s = start;
  if (timing) *timing = tm;
  return out;
}

std::vector<std::string> audio_timing_notes(const AudioTiming &t) {
  std::vector<std::string> notes;
  char b[320];
  if (std::abs(t.start_s) >= 0.0005) {
    std::snprintf(b, sizeof b, "the speech starts %.3f s %s the first frame (the container's timestamps); it is placed there",
                  std::abs(t.start_s), t.start_s > 0 ? "after" : "before");
    notes.push_back(b);
  }
  if (t.gaps > 0 && t.gaps_filled) {
    std::snprintf(b, sizeof b, "the audio has %d gap%s in its timestamps, %.3f s in all (audio lost in recording or transmission): filled with silence "
                  "to keep the speech in step with the picture", t.gaps, t.gaps == 1 ? "" : "s", t.gap_s);
    notes.push_back(b);
  } else if (t.gaps > 0 || t.backwards) {
    if (t.backwards)
      std::snprintf(b, sizeof b, "the audio's timestamps run backwards: taken as false stamps, the samples are played in order");
    else if (t.picture_jumps)
      std::snprintf(b, sizeof b, "the audio's timestamps jump %d time%s, %.3f s in all, and the picture's jump too while its "
                    "frames run on: the samples are played in order, in step with the frames", t.gaps, t.gaps == 1 ? "" : "s",
                    t.gap_s);
    else if (t.picture_s > 0)
      std::snprintf(b, sizeof b, "the audio's timestamps jump %d time%s, %.3f s in all, which would run the speech past the "
                    "picture's %.3f s: taken as false stamps, the samples are played in order", t.gaps, t.gaps == 1 ? "" : "s",
                    t.gap_s, t.picture_s);
    else
      std::snprintf(b, sizeof b, "the audio's timestamps jump %d time%s, %.3f s in all, and no picture's length tells lost "
                    "audio from false stamps: the samples are played in order (if the speech drifts, give it with --audio)",
                    t.gaps, t.gaps == 1 ? "" : "s", t.gap_s);
    notes.push_back(b);
  }
  return notes;
}

namespace {
// The temporaries of live Outputs, for the signal handler (fixed storage:
// only async-signal-safe calls there).
constexpr int kOutputs = 8;
char g_tmp[kOutputs][4096];
volatile sig_atomic_t g_used[kOutputs];

void remove_temporaries(int sig) {
  for (int i = 0; i < kOutputs; ++i)
    if (g_used[i]) ::unlink(g_tmp[i]);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

std::string folder_of(const std::string &path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string partial_infix() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || !host[0]) std::strcpy(host, "localhost");
  for (char *c = host; *c; ++c)
    if (*c == '/' || *c == '.') *c = '_';  // a name in the folder; "." would look like a suffix
  return std::string(".partial-") + host + "-";
}

void check_writable(const std::string &path) {
  using speechface::Error;
  if (path.empty()) throw Error("an output's name is empty");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw Error(path + ": is a folder, not a file to write");
    if (!S_ISREG(st.st_mode)) {  // a device or a FIFO
      if (::access(path.c_str(), W_OK) != 0) throw Error(path + ": cannot write (" + std::strerror(errno) + ")");
      return;
    }
  }
  const std::string dir = folder_of(path);
  if (::stat(dir.c_str(), &st) != 0) throw Error(path + ": no such folder " + dir);
  if (!S_ISDIR(st.st_mode)) throw Error(path + ": " + dir + " is not a folder");
  if (::access(dir.c_str(), W_OK) != 0)
    throw Error(path + ": cannot write in " + dir + " (" + std::strerror(errno) + ")");
}

Output::Output(const std::string &path) : path_(path) {
  check_writable(path);
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) return;  // a device or FIFO: as it is
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "" : path.substr(0, slash + 1);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  tmp_ = dir + "." + base + partial_infix() + std::to_string(::getpid());
  if (tmp_.size() >= sizeof g_tmp[0]) throw speechface::Error(path + ": the name is too long");
  static bool handlers = [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, remove_temporaries);
    return true;
  }();
  (void)handlers;
  for (int i = 0; i < kOutputs; ++i)
    if (!g_used[i]) {
      std::strcpy(g_tmp[i], tmp_.c_str());
      g_used[i] = 1;
      slot_ = i;
      break;
    }
}

Output::~Output() {
  if (tmp_.empty()) return;
  ::unlink(tmp_.c_str());
  if (slot_ >= 0) g_used[slot_] = 0;
}

void Output::commit() {
  if (tmp_.empty()) return;
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    throw speechface::Error(path_ + ": cannot move the finished file into place (" + std::strerror(errno) + ")");
  if (slot_ >= 0) g_used[slot_] = 0;
  tmp_.clear();
}

std::shared_ptr<const speechface::Model> motion_stage(bool quiet) {
  const std::string path = speechface::default_model_path();
  try {
    return std::make_shared<const speechface::Model>(speechface::motion_stage(*speechface::load_model(path)));
  } catch (const std::exception &e) {
    if (!quiet)
      std::printf("note: no shared motion (%s): the model will follow only its own speaker's voice\n", e.what());
    return nullptr;
  }
}

speechface::FootageOptions footage_options(bool quiet, const std::string &no_audio_advice) {
  speechface::FootageOptions fo;
  fo.decode_audio = [quiet, no_audio_advice](const std::string &path, int rate) {
    AudioTiming timing;
    std::vector<float> a = decode_audio(path, rate, &timing, no_audio_advice);
    if (!quiet)
      for (const std::string &note : audio_timing_notes(timing)) std::printf("%s: %s\n", path.c_str(), note.c_str());
    return a;
  };
  fo.audio_rate = kAnalysisRate;
  if (!quiet) {
    auto bar = std::make_shared<Progress>(false);
    fo.progress = [bar](const std::string &stage, double f) { (*bar)(stage, f); };
    fo.say = [](const std::string &line) { std::printf("%s\n", line.c_str()); };
  }
  return fo;
}

struct Mp4Writer::Impl {
  GstElement *pipe = nullptr, *vsrc = nullptr, *asrc = nullptr;
  int w, h, fps_n, fps_d;
  guint64 n = 0;
  std::string path;
};

Mp4Writer::Mp4Writer(const std::string &path, int width, int height, int fps_n, int fps_d,
                     const std::vector<float> &audio, int audio_rate)
    : impl_(new Impl) {
  init();
  Impl &m = *impl_;
  m.w = width; m.h = height; m.fps_n = fps_n; m.fps_d = fps_d; m.path = path;
  for (const char *e : {"x264enc", "mp4mux", "avenc_aac"})
    if (!gst_element_factory_find(e))
      throw Error(std::string("GStreamer element '") + e + "' is missing (install gstreamer1.0-plugins-ugly, "
                  "-good and gstreamer1.0-libav)");
  const std::string desc =
      "appsrc name=v format=time block=true max-bytes=4000000 ! videoconvert ! video/x-raw,format=I420 ! "
      "x264enc speed-preset=faster bitrate=2000 key-int-max=50 threads=1 ! video/x-h264,profile=high ! mp4mux name=mux ! "
      "filesink name=out "
      "appsrc name=a format=time ! audioconvert ! audioresample ! avenc_aac bitrate=128000 ! mux.";
  GError *err = nullptr;
  m.pipe = gst_parse_launch(desc.c_str(), &err);
  if (!m.pipe) {
    std::string e = err ? err->message : "?";
    g_clear_error(&err);
    throw Error("GStreamer cannot build the MP4 writer: " + e);
  }
  GstElement *out = gst_bin_get_by_name(GST_BIN(m.pipe), "out");
  g_object_set(out, "location", path.c_str(), nullptr);
  gst_object_unref(out);
  m.vsrc = gst_bin_get_by_name(GST_BIN(m.pipe), "v");
  m.asrc = gst_bin_get_by_name(GST_BIN(m.pipe), "a");
  GstCaps *vc = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "RGB", "width", G_TYPE_INT, width,
                                    "height", G_TYPE_INT, height, "framerate", GST_TYPE_FRACTION, fps_n, fps_d,
                                    "pixel-aspect-ratio", GST_TYPE_FRACTION, 1, 1, nullptr);
  gst_app_src_set_caps(GST_APP_SRC(m.vsrc), vc);
  gst_caps_unref(vc);
  GstCaps *ac = gst_caps_new_simple("audio/x-raw", "format", G_TYPE_STRING, "F32LE", "channels", G_TYPE_INT, 1,
                                    "rate", G_TYPE_INT, audio_rate, "layout", G_TYPE_STRING, "interleaved", nullptr);
  gst_app_src_set_caps(GST_APP_SRC(m.asrc), ac);
  gst_caps_unref(ac);
  if (gst_element_set_state(m.pipe, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE)
    throw Error(path + ": cannot start the MP4 writer");
  // All the audio up front, in 0.1 s buffers with exact timestamps.
  const size_t chunk = size_t(audio_rate / 10);
  for (size_t i = 0; i < audio.size(); i += chunk) {
    const size_t n = std::min(chunk, audio.size() - i);
    GstBuffer *b = gst_buffer_new_allocate(nullptr, n * sizeof(float), nullptr);
    gst_buffer_fill(b, 0, audio.data() + i, n * sizeof(float));
    GST_BUFFER_PTS(b) = gst_util_uint64_scale(i, GST_SECOND, guint64(audio_rate));
    GST_BUFFER_DURATION(b) = gst_util_uint64_scale(i + n, GST_SECOND, guint64(audio_rate)) - GST_BUFFER_PTS(b);
    gst_app_src_push_buffer(GST_APP_SRC(m.asrc), b);
  }
  gst_app_src_end_of_stream(GST_APP_SRC(m.asrc));
}

Mp4Writer::~Mp4Writer() {
  if (!impl_->pipe) return;
  gst_element_set_state(impl_->pipe, GST_STATE_NULL);
  gst_object_unref(impl_->vsrc);
  gst_object_unref(impl_->asrc);
  gst_object_unref(impl_->pipe);
}

void Mp4Writer::push(const uint8_t *rgb) {
  push(rgb, double(impl_->n) * impl_->fps_d / impl_->fps_n);
}

void Mp4Writer::push(const uint8_t *rgb, double t_s) {
  Impl &m = *impl_;
  const size_t size = size_t(m.w) * m.h * 3;
  GstBuffer *b = gst_buffer_new_allocate(nullptr, size, nullptr);
  gst_buffer_fill(b, 0, rgb, size);
  GST_BUFFER_PTS(b) = GstClockTime(std::llround(std::max(0.0, t_s) * GST_SECOND));
  GST_BUFFER_DURATION(b) = gst_util_uint64_scale(1, GST_SECOND * guint64(m.fps_d), guint64(m.fps_n));
  ++m.n;
  if (gst_app_src_push_buffer(GST_APP_SRC(m.vsrc), b) != GST_FLOW_OK) {
    const std::string e = bus_error(m.pipe, 0, nullptr);
    throw Error(m.path + ": video encoding failed" + (e.empty() ? "" : ": " + e));
  }
}

void Mp4Writer::finish() {
  Impl &m = *impl_;
  gst_app_src_end_of_stream(GST_APP_SRC(m.vsrc));
  bool eos = false;
  const std::string e = bus_error(m.pipe, GST_CLOCK_TIME_NONE, &eos);
  gst_element_set_state(m.pipe, GST_STATE_NULL);
  if (!eos) throw Error(m.path + ": writing failed: " + (e.empty() ? "no end of stream" : e));
  clear_mp4_times(m.path);
}

void clear_mp4_times(const std::string &path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return;  // /dev/null, a FIFO: nothing to mend
  std::FILE *f = std::fopen(path.c_str(), "r+b");
  if (!f) throw Error(path + ": cannot reopen the finished file (" + std::strerror(errno) + ")");
  const uint64_t file_size = uint64_t(st.st_size);
  auto be = [](const uint8_t *p, int n) { uint64_t v = 0; for (int i = 0; i < n; ++i) v = v << 8 | p[i]; return v; };
  // Walks the boxes in [begin, end), descending into the containers that hold
  // the three time-stamped boxes (ISO/IEC 14496-12: moov > mvhd, moov > trak >
  // tkhd, moov > trak > mdia > mdhd).
  std::function<void(uint64_t, uint64_t)> walk = [&](uint64_t at, uint64_t end) {
    uint8_t h[16];
    while (at + 8 <= end) {
      if (std::fseek(f, long(at), SEEK_SET) != 0 || std::fread(h, 1, 16, f) < 8) return;
      uint64_t size = be(h, 4), header = 8;
      if (size == 1) { size = be(h + 8, 8); header = 16; }
      if (size == 0) size = end - at;
      if (size < header || at + size > end) return;  // not a box: leave the rest as it is
      const std::string type(reinterpret_cast<const char *>(h + 4), 4);
      if (type == "moov" || type == "trak" || type == "mdia") walk(at + header, at + size);
      if ((type == "mvhd" || type == "tkhd" || type == "mdhd") && size >= header + 4 + 16) {
        uint8_t version = 0;
        std::fseek(f, long(at + header), SEEK_SET);
        if (std::fread(&version, 1, 1, f) != 1) return;
        const uint8_t zeros[16] = {};
        std::fseek(f, long(at + header + 4), SEEK_SET);  // after version and flags: creation, modification
        if (std::fwrite(zeros, 1, version == 1 ? 16 : 8, f) != (version == 1 ? 16u : 8u)) return;
      }
      at += size;
    }
  };
  walk(0, file_size);
  const bool ok = std::fflush(f) == 0;
  std::fclose(f);
  if (!ok) throw Error(path + ": cannot write the finished file");
}

}  // namespace media

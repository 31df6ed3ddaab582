#include "media.h"
#include "progress.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/pbutils/pbutils.h>

#include "speechface/error.h"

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
}  // namespace

std::vector<float> decode_audio(const std::string &path, int rate) {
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
    throw Error(path + ": no audio track found (give the speech with --audio FILE)");
  }
  if (!at_eos && !error.empty()) throw Error(path + ": audio decoding failed: " + error);
  return out;
}

speechface::FootageOptions footage_options(bool quiet) {
  speechface::FootageOptions fo;
  fo.decode_audio = [](const std::string &path, int rate) { return decode_audio(path, rate); };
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
      "x264enc speed-preset=faster bitrate=2000 key-int-max=50 ! video/x-h264,profile=high ! mp4mux name=mux ! "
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
}

}  // namespace media

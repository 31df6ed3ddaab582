#include "media.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <gst/app/gstappsink.h>
#include <gst/app/gstappsrc.h>
#include <gst/gst.h>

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
  std::string error;
  GstBus *bus = gst_element_get_bus(pipe);
  for (;;) {
    GstSample *s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink), 50 * GST_MSECOND);
    if (!s) {
      if (gst_app_sink_is_eos(GST_APP_SINK(sink))) break;
      GstMessage *msg = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
      if (msg) {
        GError *e = nullptr;
        gst_message_parse_error(msg, &e, nullptr);
        error = e ? e->message : "unknown error";
        g_clear_error(&e);
        gst_message_unref(msg);
        break;
      }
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
    if (!error.empty() && error.find("not-linked") == std::string::npos &&
        error.find("Internal data stream error") == std::string::npos)
      throw Error(path + ": cannot decode audio: " + error);
    throw Error(path + ": no audio track found (give the speech with --audio FILE)");
  }
  if (!at_eos && !error.empty()) throw Error(path + ": audio decoding failed: " + error);
  return out;
}

namespace {
struct SizeWatch {
  std::vector<std::string> sizes;
  bool have_video = false;
};

GstPadProbeReturn size_probe(GstPad *, GstPadProbeInfo *info, gpointer data) {
  GstEvent *e = GST_PAD_PROBE_INFO_EVENT(info);
  if (GST_EVENT_TYPE(e) != GST_EVENT_CAPS) return GST_PAD_PROBE_OK;
  GstCaps *caps;
  gst_event_parse_caps(e, &caps);
  const GstStructure *st = gst_caps_get_structure(caps, 0);
  int w = 0, h = 0;
  if (st && gst_structure_get_int(st, "width", &w) && gst_structure_get_int(st, "height", &h)) {
    auto *sw = static_cast<SizeWatch *>(data);
    const std::string sz = std::to_string(w) + "x" + std::to_string(h);
    if (sw->sizes.empty() || sw->sizes.back() != sz) sw->sizes.push_back(sz);
  }
  return GST_PAD_PROBE_OK;
}

// Each decoded stream into a fakesink; the first video stream watched.
void size_pad_added(GstElement *dec, GstPad *pad, gpointer data) {
  auto *sw = static_cast<SizeWatch *>(data);
  GstCaps *caps = gst_pad_get_current_caps(pad);
  if (!caps) caps = gst_pad_query_caps(pad, nullptr);
  const GstStructure *st = caps ? gst_caps_get_structure(caps, 0) : nullptr;
  const bool video = st && g_str_has_prefix(gst_structure_get_name(st), "video/");
  if (caps) gst_caps_unref(caps);
  GstElement *pipe = GST_ELEMENT(gst_element_get_parent(dec));
  GstElement *sink = gst_element_factory_make("fakesink", nullptr);
  g_object_set(sink, "sync", FALSE, nullptr);
  gst_bin_add(GST_BIN(pipe), sink);
  gst_element_sync_state_with_parent(sink);
  GstPad *sp = gst_element_get_static_pad(sink, "sink");
  if (video && !sw->have_video) {
    sw->have_video = true;
    gst_pad_add_probe(sp, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, size_probe, sw, nullptr);
  }
  gst_pad_link(pad, sp);
  gst_object_unref(sp);
  gst_object_unref(pipe);
}
}  // namespace

std::vector<std::string> video_frame_sizes(const std::string &path) {
  init();
  SizeWatch sw;
  GstElement *pipe = gst_pipeline_new(nullptr);
  GstElement *src = gst_element_factory_make("filesrc", nullptr);
  GstElement *dec = gst_element_factory_make("decodebin", nullptr);
  if (!src || !dec) {
    if (src) gst_object_unref(src);
    if (dec) gst_object_unref(dec);
    gst_object_unref(pipe);
    return {};
  }
  g_object_set(src, "location", path.c_str(), nullptr);
  gst_bin_add_many(GST_BIN(pipe), src, dec, nullptr);
  gst_element_link(src, dec);
  g_signal_connect(dec, "pad-added", G_CALLBACK(size_pad_added), &sw);
  gst_element_set_state(pipe, GST_STATE_PLAYING);
  bool eos = false;
  const std::string error = bus_error(pipe, GST_CLOCK_TIME_NONE, &eos);
  gst_element_set_state(pipe, GST_STATE_NULL);
  gst_object_unref(pipe);
  (void)error;  // an undecodable file: OpenCV's reader says so, with its own words
  return sw.sizes;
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

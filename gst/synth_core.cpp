#include "synth_core.h"

#include <algorithm>
#include <exception>
#include <string>

#include "model_cache.h"

namespace speechface {

std::shared_ptr<const Model> load_model_or_post_error(GstElement *element, const gchar *path) {
  const std::string p = path && *path ? path : default_model_path();
  try {
    auto m = shared_model(p);
    GST_INFO_OBJECT(element, "model %s: %dx%d at %g fps", p.c_str(), m->frame_width, m->frame_height, m->fps());
    return m;
  } catch (const std::exception &e) {
    GST_ELEMENT_ERROR(element, RESOURCE, OPEN_READ, ("Could not load speechface model \"%s\".", p.c_str()),
                      ("%s", e.what()));
    return nullptr;
  }
}

GstCaps *fixate_output_caps(GstCaps *caps, const Model *model) {
  caps = gst_caps_truncate(gst_caps_make_writable(caps));
  GstStructure *s = gst_caps_get_structure(caps, 0);
  gst_structure_fixate_field_nearest_int(s, "width", model ? model->frame_width : 320);
  gst_structure_fixate_field_nearest_int(s, "height", model ? model->frame_height : 320);
  gst_structure_fixate_field_nearest_fraction(s, "framerate", model ? model->fps_n : 25, model ? model->fps_d : 1);
  gst_structure_fixate_field_string(s, "format", "RGB");
  return gst_caps_fixate(caps);
}

SynthOptions options_for_output(SynthOptions o, const GstVideoInfo &vi) {
  o.width = GST_VIDEO_INFO_WIDTH(&vi);
  o.height = GST_VIDEO_INFO_HEIGHT(&vi);
  const GstVideoFormat f = GST_VIDEO_INFO_FORMAT(&vi);
  o.channels = (f == GST_VIDEO_FORMAT_RGB || f == GST_VIDEO_FORMAT_BGR) ? 3 : 4;
  o.bgr = f == GST_VIDEO_FORMAT_BGR || f == GST_VIDEO_FORMAT_BGRx || f == GST_VIDEO_FORMAT_BGRA;
  return o;
}

GstBufferPool *configure_output_pool(GstObject *element, GstQuery *allocation, GstCaps *caps,
                                     const GstVideoInfo &vi, guint *size_out, guint *min_out, guint *max_out) {
  const guint vsize = guint(GST_VIDEO_INFO_SIZE(&vi));
  GstBufferPool *pool = nullptr;
  guint size = vsize, min = 2, max = 0;
  if (gst_query_get_n_allocation_pools(allocation) > 0) {
    gst_query_parse_nth_allocation_pool(allocation, 0, &pool, &size, &min, &max);
    size = std::max(size, vsize);
    min = std::max(min, 2u);
  }
  const gboolean video_meta = gst_query_find_allocation_meta(allocation, GST_VIDEO_META_API_TYPE, nullptr);
  for (int attempt = 0; attempt < 2; ++attempt) {
    const bool theirs = pool != nullptr;
    if (!pool) pool = gst_video_buffer_pool_new();
    GstStructure *cfg = gst_buffer_pool_get_config(pool);
    gst_buffer_pool_config_set_params(cfg, caps, size, min, max);
    if (video_meta) gst_buffer_pool_config_add_option(cfg, GST_BUFFER_POOL_OPTION_VIDEO_META);
    gboolean ok = gst_buffer_pool_set_config(pool, cfg);
    if (!ok) {  // the pool changed the configuration: accept it if it still fits
      cfg = gst_buffer_pool_get_config(pool);
      ok = gst_buffer_pool_config_validate_params(cfg, caps, vsize, min, max) && gst_buffer_pool_set_config(pool, cfg);
      if (!ok && cfg) gst_structure_free(cfg);
    }
    if (ok) {
      GST_DEBUG_OBJECT(element, "output pool %" GST_PTR_FORMAT " (%s%s)", pool, theirs ? "downstream's" : "ours",
                       video_meta ? ", with video meta" : "");
      *size_out = size;
      *min_out = min;
      *max_out = max;
      return pool;
    }
    gst_object_unref(pool);
    pool = nullptr;  // downstream's does not take our caps: our own
    size = vsize;
    min = 2;
    max = 0;
  }
  return nullptr;
}

void Qos::on_event(GstEvent *qos) {
  GstQOSType type;
  gdouble proportion;
  GstClockTimeDiff diff;
  GstClockTime ts;
  gst_event_parse_qos(qos, &type, &proportion, &diff, &ts);
  earliest_.store(diff > 0 && GST_CLOCK_TIME_IS_VALID(ts) ? ts + 2 * GstClockTime(diff) : GST_CLOCK_TIME_NONE,
                  std::memory_order_relaxed);
}

bool Qos::late(GstClockTime end) const {
  const GstClockTime earliest = earliest_.load(std::memory_order_relaxed);
  return GST_CLOCK_TIME_IS_VALID(earliest) && GST_CLOCK_TIME_IS_VALID(end) && end < earliest;
}

void Qos::dropped(GstElement *element, bool live, GstClockTime rt, GstClockTime st, GstClockTime pts,
                  GstClockTime dur, guint64 n) {
  dropped_ += n;
  GstMessage *m = gst_message_new_qos(GST_OBJECT(element), live, rt, st, pts, dur);
  gst_message_set_qos_stats(m, GST_FORMAT_BUFFERS, processed_, dropped_);
  gst_element_post_message(element, m);
}

void publish_latency(GstElement *element, PublishedLatency &latency, GstClockTime l) {
  if (latency.publish(l)) gst_element_post_message(element, gst_message_new_latency(GST_OBJECT(element)));
}

}  // namespace speechface

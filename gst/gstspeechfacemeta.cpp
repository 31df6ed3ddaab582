#include "gstspeechfacemeta.h"

#include <cstring>

GType gst_speechface_meta_api_get_type(void) {
  static GType type = 0;
  static const gchar *tags[] = {nullptr};
  if (g_once_init_enter(&type)) {
    // Idempotent across copies of this file (the plugin and an application
    // that compiles it in both register by name).
    GType t = g_type_from_name("GstSpeechfaceMetaAPI");
    if (!t) t = gst_meta_api_type_register("GstSpeechfaceMetaAPI", tags);
    g_once_init_leave(&type, t);
  }
  return type;
}

static gboolean meta_init(GstMeta *meta, gpointer, GstBuffer *) {
  GstSpeechfaceMeta *m = reinterpret_cast<GstSpeechfaceMeta *>(meta);
  m->frame = 0;
  m->n_points = 0;
  m->n_nodes = 0;
  m->openness = 0;
  std::memset(m->landmarks, 0, sizeof m->landmarks);
  std::memset(m->cluster, 0, sizeof m->cluster);
  return TRUE;
}

static gboolean meta_transform(GstBuffer *dest, GstMeta *meta, GstBuffer *, GQuark type, gpointer) {
  if (!GST_META_TRANSFORM_IS_COPY(type)) return FALSE;
  GstSpeechfaceMeta *src = reinterpret_cast<GstSpeechfaceMeta *>(meta);
  GstSpeechfaceMeta *d = gst_buffer_add_speechface_meta(dest);
  if (!d) return FALSE;
  std::memcpy(reinterpret_cast<char *>(d) + sizeof(GstMeta), reinterpret_cast<char *>(src) + sizeof(GstMeta),
              sizeof(GstSpeechfaceMeta) - sizeof(GstMeta));
  return TRUE;
}

const GstMetaInfo *gst_speechface_meta_get_info(void) {
  static const GstMetaInfo *info = nullptr;
  if (g_once_init_enter(&info)) {
    const GstMetaInfo *i = gst_meta_get_info("GstSpeechfaceMeta");
    if (!i) i = gst_meta_register(GST_SPEECHFACE_META_API_TYPE, "GstSpeechfaceMeta",
                                             sizeof(GstSpeechfaceMeta), meta_init, nullptr, meta_transform);
    g_once_init_leave(&info, i);
  }
  return info;
}

GstSpeechfaceMeta *gst_buffer_add_speechface_meta(GstBuffer *buffer) {
  return reinterpret_cast<GstSpeechfaceMeta *>(gst_buffer_add_meta(buffer, GST_SPEECHFACE_META_INFO, nullptr));
}

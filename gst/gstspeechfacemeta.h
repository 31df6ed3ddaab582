/* speechface: per-frame metadata — the synthesised landmarks and the chosen
 * clusters, for appsink users who drive their own rigs.
 *
 * Every video buffer the speechface element pushes carries one
 * GstSpeechfaceMeta. Applications compile gstspeechfacemeta.cpp (a few dozen
 * lines, installed in $datadir/speechface/src/) into themselves and read it
 * with gst_buffer_get_speechface_meta(buf); registration is by name, so the
 * plugin's and the application's copies agree. Reference: docs/element.md.
 */
#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_SPEECHFACE_META_MAX_POINTS 128
#define GST_SPEECHFACE_META_MAX_NODES 8

typedef struct {
  GstMeta meta;
  /* < public > */
  guint64 frame;           /* frame number since the last segment or flush */
  guint n_points;          /* landmarks in the scheme (68 for ibug68) */
  gfloat landmarks[2 * GST_SPEECHFACE_META_MAX_POINTS]; /* x0, y0, x1, y1 ... in output pixels */
  guint n_nodes;           /* hierarchy nodes (face, mouth) */
  gint cluster[GST_SPEECHFACE_META_MAX_NODES];           /* chosen (most probable) cluster per node */
  gfloat openness;         /* mean inner-lip gap / eye-corner distance */
} GstSpeechfaceMeta;

GType gst_speechface_meta_api_get_type(void);
#define GST_SPEECHFACE_META_API_TYPE (gst_speechface_meta_api_get_type())
const GstMetaInfo *gst_speechface_meta_get_info(void);
#define GST_SPEECHFACE_META_INFO (gst_speechface_meta_get_info())

#define gst_buffer_get_speechface_meta(b) \
  ((GstSpeechfaceMeta *)gst_buffer_get_meta((b), GST_SPEECHFACE_META_API_TYPE))
GstSpeechfaceMeta *gst_buffer_add_speechface_meta(GstBuffer *buffer);

G_END_DECLS

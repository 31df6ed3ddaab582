#include "frame_meta.h"

#include <algorithm>

#include "gstspeechfacemeta.h"

namespace speechface {

void attach_frame_meta(GstBuffer *buf, guint64 n, const FrameInfo &info) {
  GstSpeechfaceMeta *meta = gst_buffer_add_speechface_meta(buf);
  if (!meta) return;
  meta->frame = n;
  meta->n_points = guint(std::min<size_t>(GST_SPEECHFACE_META_MAX_POINTS, info.landmarks.size() / 2));
  std::copy_n(info.landmarks.begin(), 2 * meta->n_points, meta->landmarks);
  meta->n_nodes = guint(std::min<size_t>(GST_SPEECHFACE_META_MAX_NODES, info.cluster.size()));
  std::copy_n(info.cluster.begin(), meta->n_nodes, meta->cluster);
  meta->openness = info.openness;
}

}  // namespace speechface

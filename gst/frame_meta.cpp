#include "frame_meta.h"

#include <algorithm>
#include <exception>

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

GstFlowReturn render_frame(GstElement *element, Synthesizer &syn, const GstVideoInfo &vi, GstBuffer *buf,
                           const FrameTiming &timing, guint64 n, bool discont, FrameInfo *info) {
  GstVideoFrame vf;
  if (!gst_video_frame_map(&vf, &vi, buf, GST_MAP_WRITE)) {
    GST_ELEMENT_ERROR(element, STREAM, FAILED, ("Cannot map an output buffer."), (nullptr));
    return GST_FLOW_ERROR;
  }
  try {
    const SynthOptions &o = syn.options();
    ImageView v{static_cast<uint8_t *>(GST_VIDEO_FRAME_PLANE_DATA(&vf, 0)), syn.width(), syn.height(),
                size_t(GST_VIDEO_FRAME_PLANE_STRIDE(&vf, 0)), o.channels, o.bgr};
    syn.render(v, info);
  } catch (const std::exception &e) {
    gst_video_frame_unmap(&vf);
    GST_ELEMENT_ERROR(element, STREAM, FAILED, ("Synthesis failed."), ("%s", e.what()));
    return GST_FLOW_ERROR;
  }
  gst_video_frame_unmap(&vf);
  GST_BUFFER_PTS(buf) = timing.pts(n);
  GST_BUFFER_DTS(buf) = GST_CLOCK_TIME_NONE;
  GST_BUFFER_DURATION(buf) = timing.duration(n);
  GST_BUFFER_OFFSET(buf) = n;
  GST_BUFFER_OFFSET_END(buf) = n + 1;
  if (discont) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
  attach_frame_meta(buf, n, *info);
  return GST_FLOW_OK;
}

}  // namespace speechface

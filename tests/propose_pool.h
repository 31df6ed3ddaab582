// speechface tests: a downstream that offers its own buffer pool, with video
// meta, in answer to the allocation query (a pad probe on the harness's sink pad).
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

// gst_pad_add_probe(h->sinkpad, GST_PAD_PROBE_TYPE_QUERY_DOWNSTREAM, propose_pool, pool, nullptr)
inline GstPadProbeReturn propose_pool(GstPad *, GstPadProbeInfo *info, gpointer pool) {
  GstQuery *q = GST_PAD_PROBE_INFO_QUERY(info);
  if (GST_QUERY_TYPE(q) != GST_QUERY_ALLOCATION) return GST_PAD_PROBE_OK;
  GstCaps *caps = nullptr;
  gst_query_parse_allocation(q, &caps, nullptr);
  GstVideoInfo vi;
  if (!caps || !gst_video_info_from_caps(&vi, caps)) return GST_PAD_PROBE_OK;
  gst_query_add_allocation_pool(q, GST_BUFFER_POOL(pool), guint(GST_VIDEO_INFO_SIZE(&vi)), 3, 0);
  gst_query_add_allocation_meta(q, GST_VIDEO_META_API_TYPE, nullptr);
  return GST_PAD_PROBE_HANDLED;
}

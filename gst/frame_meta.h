/* speechface elements that make frames of their own (speechface,
 * speechfacesrc): one frame rendered into a buffer, stamped, and its
 * per-frame meta, the same way in both (part of the core, synth_core.h). */
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include "speechface/synth/synthesizer.h"
#include "synth_core.h"

namespace speechface {
// Attaches a GstSpeechfaceMeta with frame n's landmarks, clusters and openness.
void attach_frame_meta(GstBuffer *buf, guint64 n, const FrameInfo &info);

// Renders the synthesiser's next frame into `buf` (laid out as `vi`, or as
// its GstVideoMeta) and stamps it as frame n of `timing`: PTS, duration,
// offsets, DISCONT when asked, and a GstSpeechfaceMeta. Posts an error and
// returns GST_FLOW_ERROR when the buffer cannot be mapped or synthesis fails.
GstFlowReturn render_frame(GstElement *element, Synthesizer &syn, const GstVideoInfo &vi, GstBuffer *buf,
                           const FrameTiming &timing, guint64 n, bool discont, FrameInfo *info);

}  // namespace speechface

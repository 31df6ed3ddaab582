/* speechface elements: the per-frame meta, filled the same way by every
 * element that synthesises frames. */
#pragma once

#include <gst/gst.h>

#include "speechface/synth/synthesizer.h"

namespace speechface {
// Attaches a GstSpeechfaceMeta with frame n's landmarks, clusters and openness.
void attach_frame_meta(GstBuffer *buf, guint64 n, const FrameInfo &info);
}  // namespace speechface

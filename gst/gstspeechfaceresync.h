/* speechface: speechfaceresync, lip re-sync of the speaker's own footage —
 * video and new speech in, the same video with the mouth re-synced out. */
#pragma once

#include <gst/base/gstaggregator.h>
#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_TYPE_SPEECHFACE_RESYNC (gst_speechface_resync_get_type())
G_DECLARE_FINAL_TYPE(GstSpeechfaceResync, gst_speechface_resync, GST, SPEECHFACE_RESYNC, GstAggregator)

GST_ELEMENT_REGISTER_DECLARE(speechfaceresync);

G_END_DECLS

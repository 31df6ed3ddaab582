/* speechface: the GStreamer element — audio caps in, raw video out. */
#pragma once

#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_TYPE_SPEECHFACE (gst_speechface_get_type())
G_DECLARE_FINAL_TYPE(GstSpeechface, gst_speechface, GST, SPEECHFACE, GstElement)

GST_ELEMENT_REGISTER_DECLARE(speechface);

G_END_DECLS

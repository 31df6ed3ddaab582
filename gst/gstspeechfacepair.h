/* speechface: the audio-sink/video-source pair, joined by a named channel.
 * speechfacesink takes the speech; speechfacesrc is a live video source that
 * produces the face at its frame rate whatever the audio does. */
#pragma once

#include <gst/base/gstbasesink.h>
#include <gst/base/gstpushsrc.h>
#include <gst/gst.h>

G_BEGIN_DECLS

#define GST_TYPE_SPEECHFACE_SINK (gst_speechface_sink_get_type())
G_DECLARE_FINAL_TYPE(GstSpeechfaceSink, gst_speechface_sink, GST, SPEECHFACE_SINK, GstBaseSink)
#define GST_TYPE_SPEECHFACE_SRC (gst_speechface_src_get_type())
G_DECLARE_FINAL_TYPE(GstSpeechfaceSrc, gst_speechface_src, GST, SPEECHFACE_SRC, GstPushSrc)

GST_ELEMENT_REGISTER_DECLARE(speechfacesink);
GST_ELEMENT_REGISTER_DECLARE(speechfacesrc);

G_END_DECLS

/* speechfaceresync: a plugin of its own (it needs dlib; gst/meson.build). */
#include <gst/gst.h>

#include "gstspeechfaceresync.h"

static gboolean plugin_init(GstPlugin *plugin) { return GST_ELEMENT_REGISTER(speechfaceresync, plugin); }

#define PACKAGE "speechface"
GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, speechfaceresync,
                  "Lip re-sync of a speaker's own footage (speechface's hierarchical speech-appearance model)",
                  plugin_init, SPEECHFACE_VERSION, "LGPL", "speechface", SPEECHFACE_DOC_URL "README.md")

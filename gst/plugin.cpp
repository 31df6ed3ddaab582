/* speechface: the plugin only registers its elements. */
#include <gst/gst.h>

#include "gstspeechface.h"
#include "gstspeechfacepair.h"

static gboolean plugin_init(GstPlugin *plugin) {
  gboolean ok = GST_ELEMENT_REGISTER(speechface, plugin);
  ok = GST_ELEMENT_REGISTER(speechfacesink, plugin) && ok;
  ok = GST_ELEMENT_REGISTER(speechfacesrc, plugin) && ok;
  return ok;
}

#define PACKAGE "speechface"
GST_PLUGIN_DEFINE(GST_VERSION_MAJOR, GST_VERSION_MINOR, speechface,
                  "Speech-driven facial animation (Cosker et al., hierarchical speech-appearance model)",
                  plugin_init, SPEECHFACE_VERSION, "LGPL", "speechface", SPEECHFACE_DOC_URL "README.md")

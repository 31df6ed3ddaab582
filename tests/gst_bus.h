// speechface tests: how a running pipeline ended, read from its bus.
#pragma once

#include <gst/gst.h>

#include <string>

// Waits (up to `timeout`) for an error or EOS on pipe's bus: "eos", the
// error's message and debug text joined by " | ", or "timeout".
inline std::string bus_outcome(GstElement *pipe, GstClockTime timeout = 30 * GST_SECOND) {
  GstBus *bus = gst_element_get_bus(pipe);
  GstMessage *msg = gst_bus_timed_pop_filtered(bus, timeout, GstMessageType(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
  std::string out = "timeout";
  if (msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_ERROR) {
    GError *e = nullptr;
    gchar *dbg = nullptr;
    gst_message_parse_error(msg, &e, &dbg);
    out = std::string(e ? e->message : "?") + " | " + (dbg ? dbg : "");
    g_clear_error(&e);
    g_free(dbg);
  } else if (msg) {
    out = "eos";
  }
  if (msg) gst_message_unref(msg);
  gst_object_unref(bus);
  return out;
}

#include "option_enum.h"

GType option_enum_type(const char *type_name, const speechface::OptionTable &t, GType *once) {
  if (g_once_init_enter(once)) {
    // Both plugins (speechface's and the re-sync's) register these types from
    // the same tables: the second one loaded takes the first one's.
    if (const GType known = g_type_from_name(type_name)) {
      g_once_init_leave(once, known);
      return *once;
    }
    // Static for the life of the process, as GLib requires of an enum's values.
    GEnumValue *v = g_new0(GEnumValue, t.names.size() + 1);
    for (size_t i = 0; i < t.names.size(); ++i) {
      v[i].value = t.names[i].value;
      v[i].value_name = t.names[i].description;
      v[i].value_nick = t.names[i].nick;
    }
    g_once_init_leave(once, g_enum_register_static(type_name, v));
  }
  return *once;
}

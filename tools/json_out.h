// speechface tools: writing JSON with json-glib, GLib's own JSON library
// (speechface-batch's records and manifests, speechface-eval's figures).
#pragma once

#include <cstdint>
#include <string>

#include <json-glib/json-glib.h>

namespace jsonout {

// Owns a GObject for the length of a scope.
template <class T>
struct Ref {
  T *p;
  explicit Ref(T *x) : p(x) {}
  ~Ref() { if (p) g_object_unref(p); }
  Ref(const Ref &) = delete;
  Ref &operator=(const Ref &) = delete;
};

// What the builder built, as text.
inline std::string text(JsonBuilder *b, bool pretty) {
  JsonNode *root = json_builder_get_root(b);
  Ref<JsonGenerator> gen(json_generator_new());
  json_generator_set_root(gen.p, root);
  json_generator_set_pretty(gen.p, pretty);
  gchar *t = json_generator_to_data(gen.p, nullptr);
  std::string s = t;
  g_free(t);
  json_node_unref(root);
  return s;
}

// One member of the JSON object being built: "key": value.
inline void put(JsonBuilder *b, const char *key, const std::string &value) {
  json_builder_set_member_name(b, key);
  json_builder_add_string_value(b, value.c_str());
}
inline void put(JsonBuilder *b, const char *key, int64_t value) {
  json_builder_set_member_name(b, key);
  json_builder_add_int_value(b, value);
}
inline void put(JsonBuilder *b, const char *key, double value) {
  json_builder_set_member_name(b, key);
  json_builder_add_double_value(b, value);
}

}  // namespace jsonout

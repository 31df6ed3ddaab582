// speechface tools: writing JSON with json-glib, GLib's own JSON library
// (speechface-batch's records and manifests, speechface-eval's figures).
#pragma once

#include <cstdint>
#include <cstring>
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

// json-glib writes every double with 17 significant digits (0.5965 comes out
// as 0.59650000000000003). Each number outside a string is written again as
// the shortest decimal that reads back as the same double: the same values,
// as a person reads them.
inline std::string shortest_numbers(const std::string &in) {
  std::string out;
  out.reserve(in.size());
  bool str = false, esc = false;
  for (size_t i = 0; i < in.size();) {
    const char c = in[i];
    if (str) {
      out += c;
      ++i;
      if (esc) esc = false;
      else if (c == '\\') esc = true;
      else if (c == '"') str = false;
      continue;
    }
    if (c == '"') { str = true; out += c; ++i; continue; }
    if (c != '-' && !(c >= '0' && c <= '9')) { out += c; ++i; continue; }
    size_t j = i + 1;
    while (j < in.size() && (std::strchr("0123456789.eE+-", in[j]) != nullptr)) ++j;
    const std::string tok = in.substr(i, j - i);
    i = j;
    if (tok.find_first_of(".eE") == std::string::npos) { out += tok; continue; }  // an integer: as written
    const double v = g_ascii_strtod(tok.c_str(), nullptr);
    char buf[G_ASCII_DTOSTR_BUF_SIZE];
    std::string best = tok;
    for (int p = 1; p <= 17; ++p) {
      const std::string fmt = "%." + std::to_string(p) + "g";
      g_ascii_formatd(buf, sizeof buf, fmt.c_str(), v);
      if (g_ascii_strtod(buf, nullptr) == v) { best = buf; break; }
    }
    // Still a JSON double where it was one: 3.0 stays 3.0, not 3.
    if (best.find_first_of(".eE") == std::string::npos && best.find_first_of("ni") == std::string::npos) best += ".0";
    out += best;
  }
  return out;
}

// What the builder built, as text.
inline std::string text(JsonBuilder *b, bool pretty) {
  JsonNode *root = json_builder_get_root(b);
  Ref<JsonGenerator> gen(json_generator_new());
  json_generator_set_root(gen.p, root);
  json_generator_set_pretty(gen.p, pretty);
  gchar *t = json_generator_to_data(gen.p, nullptr);
  std::string s = shortest_numbers(t);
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

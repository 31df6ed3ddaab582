#include "synth_props.h"

#include <climits>
#include <string>

#include <gst/gst.h>

#include "option_enum.h"

using namespace speechface;

namespace {

const std::vector<SynthOptionSpec> &table() { return synth_option_table(); }

// The table's option behind a property id, or null.
const SynthOptionSpec *spec_of(guint id, size_t *index) {
  if (id < kSynthPropFirst || id - kSynthPropFirst >= table().size()) return nullptr;
  *index = id - kSynthPropFirst;
  const SynthOptionSpec &s = table()[*index];
  return s.element ? &s : nullptr;
}

// "motion-range" -> "GstSpeechfaceMotionRange".
std::string enum_type_name(const char *option) {
  std::string out = "GstSpeechface";
  bool up = true;
  for (const char *c = option; *c; ++c) {
    if (*c == '-') { up = true; continue; }
    out += up ? char(g_ascii_toupper(*c)) : *c;
    up = false;
  }
  return out;
}

// One GType per enum option, registered once (the GTypes of both plugins'
// copies of this table are the same types).
GType enum_type(const SynthOptionSpec &s) {
  static GType types[64] = {};
  const size_t i = size_t(&s - table().data());
  return option_enum_type(g_intern_string(enum_type_name(s.name).c_str()), s.names(), &types[i]);
}

// uint64 where the range needs it (the blink seed), as GObject spells it.
bool wide(const SynthOptionSpec &s) { return s.type == OptionType::Int && s.hi > double(G_MAXINT); }

GParamSpec *param_spec(const SynthOptionSpec &s, GParamFlags flags) {
  const double d = s.default_value();
  switch (s.type) {
    case OptionType::Int:
      if (wide(s))
        return g_param_spec_uint64(s.name, s.nick, s.blurb, guint64(s.lo), guint64(s.hi), guint64(d), flags);
      return g_param_spec_int(s.name, s.nick, s.blurb, int(s.lo), int(s.hi), int(d), flags);
    case OptionType::Double: return g_param_spec_double(s.name, s.nick, s.blurb, s.lo, s.hi, d, flags);
    case OptionType::Bool: return g_param_spec_boolean(s.name, s.nick, s.blurb, gboolean(d != 0), flags);
    case OptionType::Enum: return g_param_spec_enum(s.name, s.nick, s.blurb, enum_type(s), int(d), flags);
  }
  return nullptr;
}

}  // namespace

SynthOptions SynthSettings::effective() const {
  SynthOptions o;
  if (paper) apply_paper(o);
  for (size_t i = 0; i < table().size(); ++i)
    if (set & (uint64_t(1) << i)) table()[i].set(o, table()[i].get(user));
  return o;
}

void install_synth_props(GObjectClass *klass, bool eyes, bool smoothing_while_playing) {
  static_assert(kSynthPropPaper < kSynthPropFirst, "the paper switch's id is below the table's");
  g_assert(table().size() <= 64);  // SynthSettings::set has a bit each
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  g_object_class_install_property(
      klass, kSynthPropPaper,
      g_param_spec_boolean("paper", "The paper's settings",
                           "All of the paper's settings, as published (the options set explicitly still apply)",
                           FALSE, rw));
  for (size_t i = 0; i < table().size(); ++i) {
    const SynthOptionSpec &s = table()[i];
    if (!s.element || (s.eyes && !eyes)) continue;
    const bool live = smoothing_while_playing && std::string(s.name) == "smoothing";
    g_object_class_install_property(klass, guint(kSynthPropFirst + i),
                                    param_spec(s, live ? GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING) : rw));
  }
}

bool set_synth_prop(SynthSettings &st, guint id, const GValue *v) {
  if (id == kSynthPropPaper) {
    st.paper = g_value_get_boolean(v);
    return true;
  }
  size_t i = 0;
  const SynthOptionSpec *s = spec_of(id, &i);
  if (!s) return false;
  double x = 0;
  switch (s->type) {
    case OptionType::Int: x = wide(*s) ? double(g_value_get_uint64(v)) : double(g_value_get_int(v)); break;
    case OptionType::Double: x = g_value_get_double(v); break;
    case OptionType::Bool: x = g_value_get_boolean(v) ? 1 : 0; break;
    case OptionType::Enum: x = g_value_get_enum(v); break;
  }
  s->set(st.user, x);
  st.set |= uint64_t(1) << i;
  return true;
}

bool get_synth_prop(const SynthSettings &st, guint id, GValue *v) {
  if (id == kSynthPropPaper) {
    g_value_set_boolean(v, st.paper);
    return true;
  }
  size_t i = 0;
  const SynthOptionSpec *s = spec_of(id, &i);
  if (!s) return false;
  const double x = s->get(st.effective());
  switch (s->type) {
    case OptionType::Int:
      if (wide(*s)) g_value_set_uint64(v, guint64(x));
      else g_value_set_int(v, int(x));
      break;
    case OptionType::Double: g_value_set_double(v, x); break;
    case OptionType::Bool: g_value_set_boolean(v, x != 0); break;
    case OptionType::Enum: g_value_set_enum(v, int(x)); break;
  }
  return true;
}

void mark_synth_prop_types() {
  for (const SynthOptionSpec &s : table())
    if (s.element && s.type == OptionType::Enum) gst_type_mark_as_plugin_api(enum_type(s), GstPluginAPIFlags(0));
}

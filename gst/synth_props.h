// The synthesis properties of speechface, speechfacesrc and speechfaceresync,
// made from the library's one option table (speechface/synth/synth_options.h):
// the options it marks for the elements, each with the table's name, blurb,
// range and default, plus `paper`, the paper's settings as one switch. The
// element keeps them as SynthSettings under the object lock and takes
// effective() when a stream starts. Their property ids start at
// kSynthPropFirst, above the element's own.
#pragma once

#include <cstdint>

#include <glib-object.h>

#include "speechface/synth/synth_options.h"

inline constexpr guint kSynthPropFirst = 64;  // + the option's place in the table
inline constexpr guint kSynthPropPaper = 63;  // the paper switch

// What the synthesis properties were set to.
struct SynthSettings {
  speechface::SynthOptions user;  // the values set (the library's defaults where none was)
  uint64_t set = 0;               // bit i: the table's i-th option was set
  bool paper = false;             // paper=true
  // The library's defaults, the paper's settings over them when paper is on,
  // and every option that was set over those, whatever the order it was set in.
  speechface::SynthOptions effective() const;
  // effective().smoothing without the rest, for the streaming thread's check
  // on every buffer: the paper fixes no smoothing, so it is the value set or
  // the library's default, which user holds either way.
  int smoothing() const { return user.smoothing; }
};

// Installs the table's element options (without the eyes' when !eyes) and
// `paper`. All are mutable in READY; smoothing also while playing when
// smoothing_while_playing (the element then applies it on the next frame).
void install_synth_props(GObjectClass *klass, bool eyes, bool smoothing_while_playing = false);

// set_property/get_property for the synthesis properties, with the object
// lock held by the caller: false when `id` is not one of them.
bool set_synth_prop(SynthSettings &s, guint id, const GValue *value);
bool get_synth_prop(const SynthSettings &s, guint id, GValue *value);

// Marks the enum types of the properties as plugin API (for gst-inspect's docs).
void mark_synth_prop_types();

// The synthesis properties of speechface, speechfacesrc and speechfaceresync:
// each defined once (name, blurb, range, and the library's default, from
// SynthOptions), kept in the element as a SynthOptions under the object lock,
// and copied out whole when a stream starts. Each element installs the ones
// it offers; their property ids start at kSynthPropFirst, above the
// element's own.
#pragma once

#include <initializer_list>

#include <glib-object.h>

#include "speechface/synth/synthesizer.h"

enum SynthProp : guint {
  kSynthPropFirst = 64,
  SYNTH_PROP_SMOOTHING = kSynthPropFirst,
  SYNTH_PROP_MAPPING,
  SYNTH_PROP_SELECTION,
  SYNTH_PROP_CLAMP_SD,
  SYNTH_PROP_FEATHER,
  SYNTH_PROP_REST_POSE,
  SYNTH_PROP_EYES,
  SYNTH_PROP_BLINK_SEED,
  SYNTH_PROP_INTENSITY_MATCH,
  SYNTH_PROP_GATE_DB,
  SYNTH_PROP_NOISE_MARGIN_DB,
  SYNTH_PROP_SPEECH_HOLD_S,
  SYNTH_PROP_VAD,
  SYNTH_PROP_ENERGY_DRIVE,
  SYNTH_PROP_QUIET_REST,
  SYNTH_PROP_DRIVE_LOW_HZ,
  SYNTH_PROP_TEMPERATURE,
  SYNTH_PROP_DISTANCE_WEIGHT,
  SYNTH_PROP_TEXTURE,
  SYNTH_PROP_SHARED_MOTION,
  SYNTH_PROP_MOTION_RANGE,
  SYNTH_PROP_FRAME_CORRECTION,
};

// Installs `which`. All are mutable in READY; smoothing also while playing
// when smoothing_while_playing (the element then applies it on the next frame).
void install_synth_props(GObjectClass *klass, std::initializer_list<SynthProp> which,
                         bool smoothing_while_playing = false);

// set_property/get_property for the synthesis properties, with the object
// lock held by the caller: false when `id` is not one of them.
bool set_synth_prop(speechface::SynthOptions &o, guint id, const GValue *value);
bool get_synth_prop(const speechface::SynthOptions &o, guint id, GValue *value);

// Marks the enum types of the properties as plugin API (for gst-inspect's docs).
void mark_synth_prop_types();

#include "synth_props.h"

#include <gst/gst.h>

#include "option_enum.h"

using namespace speechface;

namespace {

GType mapping_get_type() {
  static GType t = 0;
  return option_enum_type("GstSpeechfaceMapping", mapping_names(), &t);
}

GType selection_get_type() {
  static GType t = 0;
  return option_enum_type("GstSpeechfaceSelection", selection_names(), &t);
}

GType eyes_get_type() {
  static GType t = 0;
  return option_enum_type("GstSpeechfaceEyes", eyes_names(), &t);
}

GType texture_get_type() {
  static GType t = 0;
  return option_enum_type("GstSpeechfaceTexture", texture_names(), &t);
}

GType motion_range_get_type() {
  static GType t = 0;
  return option_enum_type("GstSpeechfaceMotionRange", motion_range_names(), &t);
}

GParamSpec *spec(SynthProp id, bool smoothing_while_playing) {
  const SynthOptions d;  // the defaults are the library's
  const GParamFlags rw = GParamFlags(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  switch (id) {
    case SYNTH_PROP_SMOOTHING:
      return smoothing_while_playing
                 ? g_param_spec_int("smoothing", "Smoothing",
                                    "Local averaging window in frames (section 4.5; odd, 1 = off, 0 = the model's "
                                    "default). Changes while playing take effect on the next frame",
                                    0, 25, d.smoothing, GParamFlags(rw | GST_PARAM_MUTABLE_PLAYING))
                 : g_param_spec_int("smoothing", "Smoothing",
                                    "Local averaging window in frames (section 4.5; odd, 1 = off, 0 = the model's "
                                    "default)",
                                    0, 25, d.smoothing, rw);
    case SYNTH_PROP_MAPPING:
      return g_param_spec_enum("mapping", "Mapping", "How speech parameters become appearance parameters within a "
                               "cluster", mapping_get_type(), int(d.mapping), rw);
    case SYNTH_PROP_SELECTION:
      return g_param_spec_enum("selection", "Selection", "How the cluster is chosen for each frame",
                               selection_get_type(), int(d.selection), rw);
    case SYNTH_PROP_TEMPERATURE:
      return g_param_spec_double("temperature", "Selection temperature",
                                 "selection=soft: the blend's temperature T, each cluster's weight being exp(l / T) "
                                 "of its log weight l; lower is closer to the nearest cluster",
                                 0.01, 100.0, d.soft_temperature, rw);
    case SYNTH_PROP_DISTANCE_WEIGHT:
      return g_param_spec_double("distance-weight", "Distance weight",
                                 "selection=soft: how much the choice of cluster goes by how near the speech is to each "
                                 "cluster (the paper's eq. (8) distance) rather than by how likely each cluster is given "
                                 "the speech. 0 = likelihood alone; 1 = distance alone (with a small temperature, the "
                                 "paper's hard choice). Each cluster's weight: (1 - w) log p(cluster | speech) + w (-D / 2)",
                                 0.0, 1.0, d.distance_weight, rw);
    case SYNTH_PROP_CLAMP_SD:
      return g_param_spec_double("clamp-sd", "Clamp",
                                 "Clamp appearance parameters to +- this many s.d. of their cluster (0 = off)", 0.0,
                                 100.0, d.clamp_sd, rw);
    case SYNTH_PROP_FEATHER:
      return g_param_spec_boolean("feather", "Feather", "Blend the mouth patch with a feathered seam (off = the paper)",
                                  gboolean(d.feather), rw);
    case SYNTH_PROP_REST_POSE:
      return g_param_spec_boolean("rest-pose", "Rest pose",
                                  "Show the model's rest pose (lips together) in the frames the silence gate marks "
                                  "silent (off = the paper: silence goes through the clusters like speech)",
                                  gboolean(d.rest_pose), rw);
    case SYNTH_PROP_EYES:
      return g_param_spec_enum("eyes", "Eyes", "What moves the eyelids", eyes_get_type(), int(d.eyes), rw);
    case SYNTH_PROP_TEXTURE:
      return g_param_spec_enum("texture", "Mouth texture",
                               "Where the mouth's texture comes from: the speaker's own frames (models trained on "
                               "footage keep them) or the paper's texture PCA",
                               texture_get_type(), int(d.texture), rw);
    case SYNTH_PROP_FRAME_CORRECTION:
      return g_param_spec_double("frame-correction", "Frame correction",
                                 "texture=frames: how far the texture PCA moves the chosen frame toward the "
                                 "synthesised opening, as a share of the frames' range (0 = the frame as filmed)",
                                 0.0, 1.0, d.frame_correction, rw);
    case SYNTH_PROP_SHARED_MOTION:
      return g_param_spec_double("shared-motion", "Shared motion",
                                 "Models trained on footage with the shared stage: the share of the mouth's opening "
                                 "and width taken from the speaker-independent stage (learnt from many voices) "
                                 "against the model's own mapping; 0 = the speaker's own only (the paper), 1 = the "
                                 "stage's, -1 = by whose voice it is: the speaker's own voice keeps the own mapping, "
                                 "another's takes the stage's",
                                 -1.0, 1.0, d.shared_motion, rw);
    case SYNTH_PROP_MOTION_RANGE:
      return g_param_spec_enum("motion-range", "Shared motion's range",
                               "How far the shared stage's mouth moves on this face", motion_range_get_type(),
                               int(d.motion_range), rw);
    case SYNTH_PROP_BLINK_SEED:
      return g_param_spec_uint64("blink-seed", "Blink seed",
                                 "Seed of the blink timing (eyes=blink): the same seed, the same blinks", 0,
                                 G_MAXUINT64, d.blink_seed, rw);
    case SYNTH_PROP_INTENSITY_MATCH:
      return g_param_spec_boolean("intensity-match", "Intensity match",
                                  "Match the mouth patch's mean and variance to the face (section 5)",
                                  gboolean(d.intensity_match), rw);
    case SYNTH_PROP_GATE_DB:
      return g_param_spec_double("gate-db", "Silence gate",
                                 "Frames this many dB below the running speech peak count as silence (mouth closed); "
                                 "-1 = the model's setting, 0 = no gate (the paper). Lower it if noise opens the mouth",
                                 -1.0, 120.0, d.gate_db, rw);
    case SYNTH_PROP_NOISE_MARGIN_DB:
      return g_param_spec_double("noise-margin-db", "Noise margin",
                                 "Frames within this many dB of the noise floor count as silence; -1 = the model's "
                                 "setting. Raise it for noisy input",
                                 -1.0, 60.0, d.noise_margin_db, rw);
    case SYNTH_PROP_SPEECH_HOLD_S:
      return g_param_spec_double("speech-hold-s", "Speech hold",
                                 "How long quiet sound still counts as speech after the last loud frame, in seconds. "
                                 "Past it, sound within 15 dB of the noise floor (breaths, room noise in pauses) closes "
                                 "the mouth. 0 = off, -1 = the model's setting",
                                 -1.0, 10.0, d.speech_hold_s, rw);
    case SYNTH_PROP_VAD:
      return g_param_spec_int("vad", "Voice activity gate",
                              "Frames in which WebRTC's voice activity detector hears no voice count as silence "
                              "(breaths and clicks in pauses): 1-4 = very low to high likelihood of calling sound "
                              "voice, 0 = off (the paper), -1 = the model's setting",
                              -1, 4, d.vad, rw);
    case SYNTH_PROP_ENERGY_DRIVE:
      return g_param_spec_double("energy-drive", "Energy drive",
                                 "The drive band's envelope over its running peak, times this, added to the mouth's "
                                 "opening (inner-lip gap over eye-corner distance); 0 = off (the paper)",
                                 0.0, 1.0, d.energy_drive, rw);
    case SYNTH_PROP_DRIVE_LOW_HZ:
      return g_param_spec_double("drive-low-hz", "Drive band low edge",
                                 "The energy drive's band is this many Hz to 3000 Hz: 1000 leaves out the voicing and "
                                 "nasal murmur heard while the lips are shut, 300 takes the whole voice band",
                                 50.0, 2999.0, d.drive_low_hz, rw);
    case SYNTH_PROP_QUIET_REST:
      return g_param_spec_double("quiet-rest", "Quiet rest",
                                 "How quiet speech must be before the mouth eases toward rest, so that the murmurs in "
                                 "a speaker's pauses barely move it: a frame keeps min(1, a / this) of its movement, a "
                                 "being the voice's loudest moment in the last 0.12 s against its running peak. "
                                 "0 = off (the paper)",
                                 0.0, 1.0, d.quiet_rest, rw);
  }
  return nullptr;
}

}  // namespace

void install_synth_props(GObjectClass *klass, std::initializer_list<SynthProp> which, bool smoothing_while_playing) {
  for (SynthProp id : which) g_object_class_install_property(klass, id, spec(id, smoothing_while_playing));
}

bool set_synth_prop(SynthOptions &o, guint id, const GValue *v) {
  switch (id) {
    case SYNTH_PROP_SMOOTHING: o.smoothing = g_value_get_int(v); return true;
    case SYNTH_PROP_MAPPING: o.mapping = Mapping(g_value_get_enum(v)); return true;
    case SYNTH_PROP_SELECTION: o.selection = Selection(g_value_get_enum(v)); return true;
    case SYNTH_PROP_CLAMP_SD: o.clamp_sd = g_value_get_double(v); return true;
    case SYNTH_PROP_FEATHER: o.feather = g_value_get_boolean(v); return true;
    case SYNTH_PROP_REST_POSE: o.rest_pose = g_value_get_boolean(v); return true;
    case SYNTH_PROP_EYES: o.eyes = Eyes(g_value_get_enum(v)); return true;
    case SYNTH_PROP_TEXTURE: o.texture = MouthTexture(g_value_get_enum(v)); return true;
    case SYNTH_PROP_FRAME_CORRECTION: o.frame_correction = g_value_get_double(v); return true;
    case SYNTH_PROP_SHARED_MOTION: {
      // -1 is the automatic setting; values between -1 and 0 mean nothing and become it.
      const double w = g_value_get_double(v);
      o.shared_motion = w < 0 ? -1.0 : w;
      return true;
    }
    case SYNTH_PROP_MOTION_RANGE: o.motion_range = MotionRange(g_value_get_enum(v)); return true;
    case SYNTH_PROP_BLINK_SEED: o.blink_seed = g_value_get_uint64(v); return true;
    case SYNTH_PROP_INTENSITY_MATCH: o.intensity_match = g_value_get_boolean(v); return true;
    case SYNTH_PROP_GATE_DB: o.gate_db = g_value_get_double(v); return true;
    case SYNTH_PROP_NOISE_MARGIN_DB: o.noise_margin_db = g_value_get_double(v); return true;
    case SYNTH_PROP_SPEECH_HOLD_S: o.speech_hold_s = g_value_get_double(v); return true;
    case SYNTH_PROP_VAD: o.vad = g_value_get_int(v); return true;
    case SYNTH_PROP_ENERGY_DRIVE: o.energy_drive = g_value_get_double(v); return true;
    case SYNTH_PROP_QUIET_REST: o.quiet_rest = g_value_get_double(v); return true;
    case SYNTH_PROP_DRIVE_LOW_HZ: o.drive_low_hz = g_value_get_double(v); return true;
    case SYNTH_PROP_TEMPERATURE: o.soft_temperature = g_value_get_double(v); return true;
    case SYNTH_PROP_DISTANCE_WEIGHT: o.distance_weight = g_value_get_double(v); return true;
    default: return false;
  }
}

bool get_synth_prop(const SynthOptions &o, guint id, GValue *v) {
  switch (id) {
    case SYNTH_PROP_SMOOTHING: g_value_set_int(v, o.smoothing); return true;
    case SYNTH_PROP_MAPPING: g_value_set_enum(v, int(o.mapping)); return true;
    case SYNTH_PROP_SELECTION: g_value_set_enum(v, int(o.selection)); return true;
    case SYNTH_PROP_CLAMP_SD: g_value_set_double(v, o.clamp_sd); return true;
    case SYNTH_PROP_FEATHER: g_value_set_boolean(v, o.feather); return true;
    case SYNTH_PROP_REST_POSE: g_value_set_boolean(v, o.rest_pose); return true;
    case SYNTH_PROP_EYES: g_value_set_enum(v, int(o.eyes)); return true;
    case SYNTH_PROP_TEXTURE: g_value_set_enum(v, int(o.texture)); return true;
    case SYNTH_PROP_FRAME_CORRECTION: g_value_set_double(v, o.frame_correction); return true;
    case SYNTH_PROP_SHARED_MOTION: g_value_set_double(v, o.shared_motion); return true;
    case SYNTH_PROP_MOTION_RANGE: g_value_set_enum(v, int(o.motion_range)); return true;
    case SYNTH_PROP_BLINK_SEED: g_value_set_uint64(v, o.blink_seed); return true;
    case SYNTH_PROP_INTENSITY_MATCH: g_value_set_boolean(v, o.intensity_match); return true;
    case SYNTH_PROP_GATE_DB: g_value_set_double(v, o.gate_db); return true;
    case SYNTH_PROP_NOISE_MARGIN_DB: g_value_set_double(v, o.noise_margin_db); return true;
    case SYNTH_PROP_SPEECH_HOLD_S: g_value_set_double(v, o.speech_hold_s); return true;
    case SYNTH_PROP_VAD: g_value_set_int(v, o.vad); return true;
    case SYNTH_PROP_ENERGY_DRIVE: g_value_set_double(v, o.energy_drive); return true;
    case SYNTH_PROP_QUIET_REST: g_value_set_double(v, o.quiet_rest); return true;
    case SYNTH_PROP_DRIVE_LOW_HZ: g_value_set_double(v, o.drive_low_hz); return true;
    case SYNTH_PROP_TEMPERATURE: g_value_set_double(v, o.soft_temperature); return true;
    case SYNTH_PROP_DISTANCE_WEIGHT: g_value_set_double(v, o.distance_weight); return true;
    default: return false;
  }
}

void mark_synth_prop_types() {
  gst_type_mark_as_plugin_api(mapping_get_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(selection_get_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(eyes_get_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(texture_get_type(), GstPluginAPIFlags(0));
  gst_type_mark_as_plugin_api(motion_range_get_type(), GstPluginAPIFlags(0));
}

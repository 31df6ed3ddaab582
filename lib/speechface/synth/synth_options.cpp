#include "speechface/synth/synth_options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "speechface/error.h"

namespace speechface {

const OptionTable &mapping_names() {
  static const OptionTable t{"mapping",
                             {{int(Mapping::Paper), "paper", "The paper's d = R_s^T (s - s_i), eq. (11)"},
                              {int(Mapping::Conditional), "conditional",
                               "Conditional expectation of d under the cluster's Gaussian"}}};
  return t;
}

const OptionTable &selection_names() {
  static const OptionTable t{"selection",
                             {{int(Selection::Hard), "hard", "Nearest cluster by Mahalanobis distance, eq. (8)"},
                              {int(Selection::Soft), "soft",
                               "Blend of clusters weighted by p(cluster | speech)"}}};
  return t;
}

const OptionTable &eyes_names() {
  static const OptionTable t{
      "eyes",
      {{int(Eyes::Speech), "speech",
        "Driven by the speech through the face's clusters, like the rest of the face (the paper)"},
       {int(Eyes::Open), "open", "Open at the model's mean aperture, no blinks"},
       {int(Eyes::Blink), "blink",
        "Open, with natural blinks (about 17 a minute, 0.29 s each; seeded by blink-seed)"}}};
  return t;
}

const OptionTable &texture_names() {
  static const OptionTable t{
      "texture",
      {{int(MouthTexture::Pca), "pca", "The mouth's texture from the texture PCA, eq. (2) (the paper)"},
       {int(MouthTexture::Frames), "frames",
        "The mouth's texture from the speaker's own nearest training frame, where the model has them"}}};
  return t;
}

const OptionTable &motion_range_names() {
  static const OptionTable t{
      "motion range",
      {{int(MotionRange::Speaker), "speaker",
        "The shared stage's mouth mapped through its quantiles onto the speaker's own range in training"},
       {int(MotionRange::Voice), "voice",
        "The shared stage's departures from its closed and median mouth, in eye-corner distances, added to "
        "the speaker's: the voice's own range"}}};
  return t;
}

const OptionTable &mouth_pose_names() {
  static const OptionTable t{
      "mouth pose",
      {{int(MouthPose::Face), "face",
        "The mouth at the pose of the whole face, fitted at its rigid points (eyes, nose bridge, upper jaw)"},
       {int(MouthPose::Local), "local",
        "Then refitted at the nose's base and the jaw beside the mouth, which the lips move little"}}};
  return t;
}

const char *to_string(Eyes e) { return eyes_names().nick(int(e)); }

namespace {

// An option's accessors, from its SynthOptions member.
#define SF_FIELD(f)                                                      \
  [](const SynthOptions &o) { return double(o.f); },                     \
  [](SynthOptions &o, double v) { o.f = static_cast<decltype(o.f)>(v); }

constexpr double kNoPaper = 0;
// The largest blink seed: every integer up to it is exact in a double.
constexpr double kMaxSeed = 9007199254740991.0;  // 2^53 - 1

const std::vector<SynthOptionSpec> &table() {
  using T = OptionType;
  // name, nick, blurb, type, lo, hi, names, element, eyes, in_paper, paper, word, word_value, get, set
  static const std::vector<SynthOptionSpec> t = {
      {"smoothing", "Smoothing",
       "Local averaging window in frames (section 4.5): odd, 1 = off, 0 = the model's default",
       T::Int, 0, 25, nullptr, true, false, false, kNoPaper, nullptr, 0, SF_FIELD(smoothing)},
      {"mapping", "Mapping", "How speech parameters become appearance parameters within a cluster",
       T::Enum, 0, 0, mapping_names, false, false, true, double(Mapping::Paper), nullptr, 0, SF_FIELD(mapping)},
      {"selection", "Selection", "How the cluster is chosen for each frame",
       T::Enum, 0, 0, selection_names, false, false, true, double(Selection::Hard), nullptr, 0, SF_FIELD(selection)},
      {"temperature", "Selection temperature",
       "selection=soft: each cluster weighs exp(l / T) of its log weight l; below 1 is nearer the hard choice",
       T::Double, 1e-6, 1e6, nullptr, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(soft_temperature)},
      {"distance-weight", "Distance weight",
       "selection=soft: the share of the eq. (8) distance, against the posterior, in each cluster's log weight",
       T::Double, 0, 1, nullptr, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(distance_weight)},
      {"clamp-sd", "Clamp", "Clamp appearance parameters to +- this many s.d. of their cluster (0 = off)",
       T::Double, 0, 100, nullptr, false, false, true, 3.0, nullptr, 0, SF_FIELD(clamp_sd)},
      {"feather", "Feather", "Blend the mouth into the face with a feathered seam (false = the paper)",
       T::Bool, 0, 1, nullptr, false, false, true, 0, nullptr, 0, SF_FIELD(feather)},
      {"intensity-match", "Intensity match", "Match the mouth patch to the face (section 5): in mean and variance; a re-synced filmed frame in mean only",
       T::Bool, 0, 1, nullptr, false, false, true, 1, nullptr, 0, SF_FIELD(intensity_match)},
      {"mouth-pose", "Mouth pose",
       "Re-sync: where the mouth goes in the footage: at the whole face's pose, or refitted around the mouth",
       T::Enum, 0, 0, mouth_pose_names, false, false, true, double(MouthPose::Face), nullptr, 0,
       SF_FIELD(mouth_pose)},
      {"mouth-node", "Mouth node", "Synthesise the mouth node and recombine it into the face (false = the face only)",
       T::Bool, 0, 1, nullptr, false, false, true, 1, nullptr, 0, SF_FIELD(mouth_node)},
      {"rest-pose", "Rest pose",
       "Silent frames show the model's rest pose, lips together (false = the paper: through the clusters)",
       T::Bool, 0, 1, nullptr, false, false, true, 0, nullptr, 0, SF_FIELD(rest_pose)},
      {"gate-db", "Silence gate",
       "Frames this many dB below the running speech peak are silence; -1 = the model's, 0 = no gate",
       T::Double, -1, 120, nullptr, true, false, false, kNoPaper, nullptr, 0, SF_FIELD(gate_db)},
      {"noise-margin-db", "Noise margin",
       "Frames within this many dB of the noise floor are silence; -1 = the model's. Raise it for noisy input",
       T::Double, -1, 60, nullptr, true, false, false, kNoPaper, nullptr, 0, SF_FIELD(noise_margin_db)},
      {"speech-hold-s", "Speech hold",
       "Quiet sound this many seconds after the last loud frame is silence; 0 = off, -1 = the model's",
       T::Double, -1, 10, nullptr, true, false, false, kNoPaper, nullptr, 0, SF_FIELD(speech_hold_s)},
      {"vad", "Voice activity gate",
       "Frames the voice activity detector hears no voice in are silence: 1-4 = strictness, 0 = off, -1 = the model's",
       T::Int, -1, 4, nullptr, true, false, true, 0, nullptr, 0, SF_FIELD(vad)},
      {"energy-drive", "Energy drive",
       "The drive band's envelope over its running peak, times this, added to the mouth's opening (0 = off)",
       T::Double, 0, 1, nullptr, false, false, true, 0, nullptr, 0, SF_FIELD(energy_drive)},
      {"drive-low-hz", "Drive band low edge", "energy-drive: the drive band runs from this many Hz to 3000 Hz",
       T::Double, 50, 2999, nullptr, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(drive_low_hz)},
      {"quiet-rest", "Quiet rest",
       "A frame keeps min(1, a / this) of its departure from rest, a its voice's recent peak (0 = off)",
       T::Double, 0, 1, nullptr, false, false, true, 0, nullptr, 0, SF_FIELD(quiet_rest)},
      {"texture", "Mouth texture", "Where the mouth's texture comes from: the speaker's own frames, or the PCA",
       T::Enum, 0, 0, texture_names, false, false, true, double(MouthTexture::Pca), nullptr, 0, SF_FIELD(texture)},
      {"frame-correction", "Frame correction",
       "texture=frames: how far the PCA moves the chosen frame toward the wanted opening (0 = as filmed)",
       T::Double, 0, 1, nullptr, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(frame_correction)},
      {"frame-shading", "Frame shading",
       "Re-sync, texture=frames: the frame's shading coarser than this many mouth widths from the PCA (0 = as filmed)",
       T::Double, 0, 0.5, nullptr, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(frame_shading)},
      {"shared-motion", "Shared motion",
       "Share of the mouth's motion from the shared stage: 0 = own, 1 = the stage's, -1 = by whose voice it is",
       T::Double, -1, 1, nullptr, false, false, true, 0, "auto", -1,
       [](const SynthOptions &o) { return o.shared_motion; },
       // -1 is the automatic setting; values between -1 and 0 mean nothing and become it.
       [](SynthOptions &o, double v) { o.shared_motion = v < 0 ? -1.0 : v; }},
      {"motion-range", "Shared motion's range", "How far the shared stage's mouth moves on this face",
       T::Enum, 0, 0, motion_range_names, false, false, false, kNoPaper, nullptr, 0, SF_FIELD(motion_range)},
      {"eyes", "Eyes", "What moves the eyelids",
       T::Enum, 0, 0, eyes_names, true, true, true, double(Eyes::Speech), nullptr, 0, SF_FIELD(eyes)},
      {"blink-seed", "Blink seed", "Seed of the blink times (eyes=blink): the same seed, the same blinks",
       T::Int, 0, kMaxSeed, nullptr, true, true, false, kNoPaper, nullptr, 0, SF_FIELD(blink_seed)},
  };
  return t;
}

#undef SF_FIELD

std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.16g", x);
  return b;
}

}  // namespace

const std::vector<SynthOptionSpec> &synth_option_table() { return table(); }

const SynthOptionSpec *find_synth_option(const std::string &name) {
  for (const SynthOptionSpec &s : table())
    if (name == s.name) return &s;
  return nullptr;
}

void apply_paper(SynthOptions &o) {
  for (const SynthOptionSpec &s : table())
    if (s.in_paper) s.set(o, s.paper);
}

std::string SynthOptionSpec::format(double v) const {
  if (word && v == word_value) return word;
  switch (type) {
    case OptionType::Bool: return v != 0 ? "true" : "false";
    case OptionType::Enum: return names().nick(int(v));
    default: return num(v);
  }
}

std::string SynthOptionSpec::range_text(bool markdown) const {
  switch (type) {
    case OptionType::Bool: return "bool";
    case OptionType::Enum: {
      std::string out;
      if (!markdown) return names().choices();
      for (const OptionName &n : names().names) out += std::string(out.empty() ? "" : " / ") + "`" + n.nick + "`";
      return out;
    }
    case OptionType::Int: return "int " + num(lo) + " to " + num(hi);
    case OptionType::Double: return "double " + num(lo) + " to " + num(hi);
  }
  return "";
}

double SynthOptionSpec::parse(const std::string &text) const {
  if (word && text == word) return word_value;
  switch (type) {
    case OptionType::Bool:
      if (text == "true" || text == "yes" || text == "1") return 1;
      if (text == "false" || text == "no" || text == "0") return 0;
      throw Error(std::string(name) + " must be true or false, not '" + text + "'");
    case OptionType::Enum:
      for (const OptionName &n : names().names)
        if (text == n.nick) return n.value;
      throw Error(std::string(name) + " must be " + names().choices() + ", not '" + text + "'");
    case OptionType::Int:
    case OptionType::Double: {
      char *end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      const bool whole = type == OptionType::Double || std::floor(v) == v;
      if (text.empty() || !end || *end || !(v >= lo && v <= hi) || !whole)
        throw Error(std::string(name) + " must be " + (type == OptionType::Int ? "an integer" : "a number") +
                    " in [" + num(lo) + ", " + num(hi) + "]" + (word ? std::string(" or ") + word : "") +
                    ", got '" + text + "'");
      return v;
    }
  }
  return 0;
}

void SynthOptions::validate() const {
  for (const SynthOptionSpec &s : table()) {
    const double v = s.get(*this);
    bool ok = true;
    switch (s.type) {
      case OptionType::Bool: ok = true; break;
      case OptionType::Enum: ok = std::string(s.names().nick(int(v))) != "?"; break;
      default: ok = (v >= s.lo && v <= s.hi) || (s.word && v == s.word_value); break;
    }
    if (!ok)
      throw Error(std::string(s.name) + " must be " +
                  (s.type == OptionType::Enum ? s.names().choices()
                                              : "in [" + num(s.lo) + ", " + num(s.hi) + "]") +
                  ", not " + num(v));
  }
  if (smoothing % 2 == 0 && smoothing != 0)
    throw Error("smoothing must be odd (a window centred on the frame), or 0 for the model's; got " +
                std::to_string(smoothing));
  if (shared_motion < 0 && shared_motion != -1)
    throw Error("shared-motion must be in [0, 1], or -1 (by whose voice it is), not " + num(shared_motion));
  if (width < 0 || height < 0 || (width && (width < kMinFrameSide || width > kMaxFrameSide)) ||
      (height && (height < kMinFrameSide || height > kMaxFrameSide)))
    throw Error("output size " + std::to_string(width) + "x" + std::to_string(height) + " is outside " +
                std::to_string(kMinFrameSide) + ".." + std::to_string(kMaxFrameSide));
  if (channels != 3 && channels != 4) throw Error("output must have 3 or 4 bytes per pixel");
}

std::string SynthOptions::to_string() const {
  std::ostringstream o;
  for (const SynthOptionSpec &s : table()) o << (&s == &table().front() ? "" : " ") << s.name << '=' << s.format(s.get(*this));
  return o.str();
}

}  // namespace speechface

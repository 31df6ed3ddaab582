// speechface: the synthesis options, and the one table that describes them.
//
// Each option is described once, in synth_option_table(): its name (the
// elements' property and the tools' --flag), its type and range, a one-line
// blurb, whether the elements offer it, and the paper's value. Its default is
// SynthOptions{}'s. SynthOptions::validate() and to_string(), the elements'
// GObject properties (gst/synth_props.h), the tools' parser, --help and
// --paper (tools/synth_args.h) and the batch manifests' options all read the
// table, and a test holds docs/element.md to it (tests/test_option_table.cpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "speechface/options.h"

namespace speechface {

// The sides of a synthesised frame, in pixels, everywhere: the tools' --size,
// the elements' caps (gst/, which spell the same numbers), SynthOptions.
inline constexpr int kMinFrameSide = 16, kMaxFrameSide = 8192;

enum class Mapping { Paper, Conditional };      // d = R_s^T (s - s̄) (eq. 11) | E[d | s] under the cluster's Gaussian
enum class Selection { Hard, Soft };            // nearest cluster (eq. 8) | blend by p(cluster | s)
// Eyes: Speech = the paper (the root node's clusters drive the lids like the
// rest of the face, so speech can half-close them); Open = the lids at the
// model's mean aperture relative to the eye corners, the eye texture at the
// mean; Blink = Open plus natural blinks, seeded (docs/how-it-works.md).
enum class Eyes { Speech, Open, Blink };
// A child node's (the mouth's) texture: Pca = the paper's eq. (2); Frames =
// the speaker's own training frame nearest in appearance space, where the
// model has them (footage models), else Pca (synth/node_texture.h).
enum class MouthTexture { Pca, Frames };
// Shared motion's range (synth/motion.h): Speaker = the stage's mouth mapped
// through the quantiles onto the speaker's own range in training; Voice = the
// stage's departures from its closed (openness) and median (width) mouth,
// in eye-corner distances, added to the speaker's: the voice's own range.
enum class MotionRange { Speaker, Voice };
// Re-sync only (resync/compositor.h): where the synthesised mouth is placed in
// the footage. Face = the pose of the whole face, a similarity fitted at its
// rigid points (eye corners, nose bridge, upper jaw), as the paper places a
// child node by its parent; Local = then refitted at the points around the
// mouth that the lips move little (the nose's base and the jaw beside the
// mouth), so that a head turned, tilted or pitched away from the model's
// mean pose keeps its mouth where the footage has it.
enum class MouthPose { Face, Local };

// The names users type for each enum's values, and a line on each.
const OptionTable &mapping_names();
const OptionTable &selection_names();
const OptionTable &eyes_names();
const OptionTable &texture_names();
const OptionTable &motion_range_names();
const OptionTable &mouth_pose_names();
const char *to_string(Eyes e);

// The product's defaults, used by the tools and the elements alike. What each
// option does, its range and the paper's value: synth_option_table().
struct SynthOptions {
  int smoothing = 0;              // local averaging window in frames (odd); 0 = the model's default; 1 = off
  Mapping mapping = Mapping::Conditional;
  Selection selection = Selection::Soft;
  double soft_temperature = 1.0;  // Selection::Soft: weights p(i | s)^(1/T) under each cluster's speech Gaussian
  // Selection::Soft: the share w of eq. (8)'s distance in each cluster's log
  // weight, (1 - w) log p(i | s) + w (-D_i / 2), D_i under the speech's shared
  // diagonal covariance. 0 = the posterior alone; 1 = a Gaussian kernel over
  // the paper's distance, which is Selection::Hard as T -> 0.
  double distance_weight = 0.0;
  double clamp_sd = 3.0;          // clamp c to +- this many s.d. of its cluster (section 4.4); 0 = off
  bool feather = true;            // feathered mouth seam; false = the paper's direct substitution
  bool intensity_match = true;    // the mouth patch matched to the face (section 5): mean and variance;
                                  // a re-synced filmed frame (texture=frames) in mean only
  MouthPose mouth_pose = MouthPose::Local;  // re-sync: where the mouth is placed in the footage
  bool mouth_node = true;         // false: render the root node only
  bool rest_pose = true;          // frames the silence gate marks silent show the model's rest pose
                                  // (lips together), where the model has one; false: the paper
                                  // (silence goes through the clusters like any speech)
  // Silence gate overrides (docs/how-it-works.md); negative = the model's own
  // setting. gate_db = 0 turns the level gate off altogether (the paper).
  double gate_db = -1.0;
  double noise_margin_db = -1.0;
  // Over a noise floor, frames below the model's speech margin that come this
  // long (seconds) after the last frame above it are silence; 0 = off.
  double speech_hold_s = -1.0;
  // Frames in which the voice activity detector hears no voice are silence:
  // level 1-4 (very low to high likelihood of calling sound voice), 0 = off
  // (the paper), -1 = the model's setting.
  int vad = -1;
  // The drive band's envelope added to the mouth's opening: each speech frame's
  // drive_low_hz-3000 Hz amplitude over its running peak (decaying 6 dB/s), times this,
  // in openness (inner-lip gap over eye-corner distance), along the direction
  // in c that opens the mouth (docs/how-it-works.md). 0 = off (the paper).
  double energy_drive = 0.04;
  double drive_low_hz = 1000.0;   // the drive band's low edge in Hz; it ends at 3000 Hz
  // Quiet speech eased toward the rest pose: a speech frame keeps
  // min(1, a / quiet_rest) of its departure from the rest pose, where a is the
  // largest voice-band (300-3000 Hz) amplitude over its running peak in the
  // last kQuietRestHoldS seconds. 0 = off (the paper).
  double quiet_rest = 0.25;
  MouthTexture texture = MouthTexture::Frames;
  // texture=frames: how far the texture PCA may move the chosen frame's
  // texture toward the synthesised opening, as a share of the range of
  // openings (and widths) the frames span (synth/node_texture.h,
  // frames_pca_correction). 0 = the frame as filmed.
  double frame_correction = 0.2;
  // Re-sync with texture=frames: the chosen frame's shading, its texture
  // blurred with a Gaussian of this s.d. in mouth widths, replaced by the
  // texture PCA's at the synthesised c; the frame keeps the detail finer than
  // that (synth/node_texture.h, FrameShading). 0 = the frame as filmed. The
  // synthesised face keeps the frame as filmed: there it cost the mouth's
  // motion a little and gained nothing measured (docs/quality.md).
  double frame_shading = 0.05;
  // Motion from any voice (synth/motion.h), where the model has a shared
  // stage: the share w of the mouth's openness and width taken from the
  // speaker-independent stage, against the speaker's own mapping (1 - w).
  // 0 = the speaker's own only (the paper); -1 = by whose voice it is
  // (VoiceMatch): the speaker's own voice keeps the own mapping, another's
  // takes the stage's.
  double shared_motion = -1.0;
  MotionRange motion_range = MotionRange::Voice;
  Eyes eyes = Eyes::Blink;
  uint64_t blink_seed = 1;        // Eyes::Blink: the same seed gives the same blinks
  // Not in the table: set by the caller from its output (caps, --size).
  int width = 0, height = 0;      // output size; 0 = the model's frame size. Another aspect
                                  // ratio keeps the face's: the frame is scaled to fit and
                                  // centred, with black borders (as videoscale add-borders)
  int channels = 3;               // 3 = RGB/BGR, 4 = RGBx/BGRx/RGBA/BGRA
  bool bgr = false;
  // A frame whose parameters are bit for bit those of a frame already drawn
  // (the rest pose held through a pause) is copied from it: the same pixels,
  // without drawing. false draws every frame (for tests and benchmarks).
  bool reuse_frames = true;

  // Throws Error naming the first option outside its range (the table's), or
  // an output layout the synthesiser cannot draw.
  void validate() const;
  // "name=value" for every option in the table, in its order.
  std::string to_string() const;
};

// One synthesis option, described once.
enum class OptionType { Int, Double, Bool, Enum };
struct SynthOptionSpec {
  const char *name;   // "clamp-sd": the elements' property, the tools' --clamp-sd, the manifests' key
  const char *nick;   // "Clamp": the property's nickname
  const char *blurb;  // one line, for --help, gst-inspect-1.0 and docs/element.md
  OptionType type;
  double lo, hi;                      // Int, Double: the range, both ends included
  const OptionTable &(*names)();      // Enum: its values' names; else null
  bool element;       // an element property (what a user of the elements tunes); else the library's
                      // and the tools' only (docs/element.md, "Options of the library and the tools")
  bool eyes;          // about the eyes: not offered by the re-sync, which keeps the footage's
  bool in_paper;      // the paper fixes it; paper is its value there (--paper, paper=true)
  double paper;
  const char *word;   // a word the tools and manifests take for word_value ("auto"), or null
  double word_value;
  double (*get)(const SynthOptions &);
  void (*set)(SynthOptions &, double);  // v within [lo, hi] (an enum's value for Enum)

  double default_value() const { return get(SynthOptions{}); }
  // The value as users write it: "conditional", "true", "0.25", "auto".
  std::string format(double v) const;
  // Parses text as users write it: a number in range, true/false (yes/no, 1/0)
  // for a Bool, an enum's name, or word. Throws Error naming the option, its
  // range and the text.
  double parse(const std::string &text) const;
  // "double 0 to 100", "bool", "`paper` / `conditional`" (markdown) or
  // "paper or conditional": the type and range as the docs and --help show them.
  std::string range_text(bool markdown = true) const;
};

const std::vector<SynthOptionSpec> &synth_option_table();
const SynthOptionSpec *find_synth_option(const std::string &name);  // null when there is none
// The paper's settings for every option the paper fixes; the rest untouched.
void apply_paper(SynthOptions &o);

}  // namespace speechface

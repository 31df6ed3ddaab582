// speechface tools: synthesis options from the command line, shared by
// speechface-render and the evaluation programs.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"

inline const char *kSynthUsage =
    "  --smoothing N      local averaging window in frames, odd (default: the model's)\n"
    "  --mapping M        paper (d = R_s^T (s - s_i), eq. 11) or conditional (default)\n"
    "  --selection S      hard (nearest cluster, eq. 8) or soft (posterior blend, default)\n"
    "  --temperature T    soft selection: weights exp(l / T) of each cluster's log weight l; below 1\n"
    "                     sharpens (default 1)\n"
    "  --distance-weight W  soft selection: l = (1 - W) log p(cluster | s) + W (-D / 2), D the eq. (8)\n"
    "                     distance under the speech's shared covariance (default 0; 1 with a small T = hard)\n"
    "  --clamp SD         clamp c to +-SD s.d. of its cluster (default 3; 0 = off)\n"
    "  --no-feather       paste the mouth with a hard edge (the paper)\n"
    "  --no-match         no mean/variance intensity matching of the mouth\n"
    "  --root-only        synthesise the root node only (no mouth node)\n"
    "  --texture T        the mouth's texture: frames (default: the speaker's own nearest training frame,\n"
    "                     where the model keeps them, as speechface-train does) or pca (the paper, eq. 2)\n"
    "  --frame-correction F  texture frames: how far the texture PCA moves the chosen frame toward the\n"
    "                     synthesised opening, as a share of the frames' range of openings (default 0.2;\n"
    "                     0 = the frame as filmed)\n"
    "  --shared-motion W  where the model has the shared motion stage (footage models, speechface-train):\n"
    "                     the share of the mouth's opening and width taken from the speaker-independent\n"
    "                     stage against the model's own mapping: 0 = the speaker's own only (the paper),\n"
    "                     1 = the stage's (another voice: dubbing), auto (default) = by whose voice it is\n"
    "  --motion-range R   voice (default: the stage's mouth moves as far as the voice makes it) or\n"
    "                     speaker (mapped onto the speaker's own range in training)\n"
    "  --no-rest          silent frames go through the clusters (the paper) instead of the rest pose\n"
    "  --gate-db DB       silence gate below the speech peak (default: the model's; 0 = off)\n"
    "  --noise-margin-db DB  frames this close to the noise floor are silence (default: the model's)\n"
    "  --speech-hold-s S  over a noise floor, quiet frames this long after the last loud one are\n"
    "                     silence (default: the model's; 0 = off)\n"
    "  --vad L            frames the voice activity detector hears no voice in are silence: 1-4 (very\n"
    "                     low to high likelihood of calling sound voice), 0 = off (default: the model's)\n"
    "  --eyes E           blink (default: open eyes with natural, seeded blinks), open (no blinks) or\n"
    "                     speech (the paper: the face's clusters move the lids with the speech)\n"
    "  --blink-seed N     blink timing seed (default 1): the same seed gives the same blinks\n"
    "  --energy-drive W   add the drive band's envelope (over its running peak) times W to the\n"
    "                     mouth's opening, in openness units (default 0.04; 0 = off, the paper)\n"
    "  --drive-low-hz F   the drive band is F to 3000 Hz (default 1000; 300 = the whole voice band)\n"
    "  --quiet-rest Q     ease quiet speech toward the rest pose: a frame keeps min(1, a / Q) of\n"
    "                     its departure from it, a being the voice band's largest amplitude over its\n"
    "                     running peak in the last 0.12 s (default 0.25; 0 = off, the paper)\n"
    "  --paper            all of the paper's settings: paper mapping, hard selection, no feather, no rest\n"
    "                     pose, no energy drive, no quiet rest, no voice activity gate, eyes driven by speech,\n"
    "                     the texture PCA, the speaker's own motion only\n";

inline const std::set<std::string> kSynthOptions = {"--smoothing", "--mapping", "--selection", "--texture", "--frame-correction", "--clamp", "--temperature", "--distance-weight",
                                                     "--gate-db", "--noise-margin-db", "--speech-hold-s", "--vad", "--eyes",
                                                     "--blink-seed", "--energy-drive", "--drive-low-hz", "--quiet-rest",
                                                     "--shared-motion", "--motion-range"};
inline const std::set<std::string> kSynthFlags = {"--no-feather", "--no-match", "--root-only", "--paper", "--no-rest"};

inline speechface::SynthOptions synth_options(const cli::Args &a) {
  speechface::SynthOptions o;  // the product's defaults
  if (a.flag("--paper")) {
    o.mapping = speechface::Mapping::Paper;
    o.selection = speechface::Selection::Hard;
    o.feather = false;
    o.rest_pose = false;
    o.energy_drive = 0;
    o.quiet_rest = 0;
    o.vad = 0;
    o.eyes = speechface::Eyes::Speech;
    o.texture = speechface::MouthTexture::Pca;
    o.shared_motion = 0;
  }
  o.smoothing = a.get_int("--smoothing", 0, 0, 25);
  if (o.smoothing % 2 == 0 && o.smoothing != 0)  // a centred window: the synthesiser would take the next odd one
    a.fail("--smoothing must be odd (a window centred on the frame), or 0 for the model's; got " +
           std::to_string(o.smoothing));
  o.mapping = cli::named(a, "--mapping", speechface::mapping_names(), o.mapping);
  o.selection = cli::named(a, "--selection", speechface::selection_names(), o.selection);
  o.clamp_sd = a.get_double("--clamp", 3.0, 0.0, 100.0);
  o.soft_temperature = a.get_double("--temperature", o.soft_temperature, 0.01, 100.0);
  o.distance_weight = a.get_double("--distance-weight", o.distance_weight, 0.0, 1.0);
  if (a.flag("--no-feather")) o.feather = false;
  if (a.flag("--no-match")) o.intensity_match = false;
  if (a.flag("--root-only")) o.mouth_node = false;
  if (a.flag("--no-rest")) o.rest_pose = false;
  o.eyes = cli::named(a, "--eyes", speechface::eyes_names(), o.eyes);
  o.texture = cli::named(a, "--texture", speechface::texture_names(), o.texture);
  o.frame_correction = a.get_double("--frame-correction", o.frame_correction, 0.0, 1.0);
  o.blink_seed = uint64_t(a.get_int("--blink-seed", 1, 0, 2147483647));
  o.gate_db = a.get_double("--gate-db", -1.0, -1.0, 120.0);
  o.noise_margin_db = a.get_double("--noise-margin-db", -1.0, -1.0, 60.0);
  o.speech_hold_s = a.get_double("--speech-hold-s", -1.0, -1.0, 10.0);
  o.vad = a.get_int("--vad", o.vad, 0, 4);
  o.energy_drive = a.get_double("--energy-drive", o.energy_drive, 0.0, 1.0);
  o.drive_low_hz = a.get_double("--drive-low-hz", o.drive_low_hz, 50.0, 2999.0);
  o.quiet_rest = a.get_double("--quiet-rest", o.quiet_rest, 0.0, 1.0);
  if (a.has("--shared-motion") && a.get("--shared-motion") == "auto") o.shared_motion = -1;
  else o.shared_motion = a.get_double("--shared-motion", o.shared_motion, 0.0, 1.0);
  o.motion_range = cli::named(a, "--motion-range", speechface::motion_range_names(), o.motion_range);
  return o;
}

// --size WxH into o.width/height, sides in [kMinFrameSide, kMaxFrameSide];
// absent: the model's size.
inline void size_option(const cli::Args &a, speechface::SynthOptions &o) {
  const int lo = speechface::kMinFrameSide, hi = speechface::kMaxFrameSide;
  if (!a.has("--size")) return;
  int w = 0, h = 0;
  if (std::sscanf(a.get("--size").c_str(), "%dx%d", &w, &h) != 2 || w < lo || h < lo || w > hi || h > hi)
    a.fail("--size must be WxH with sides in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  o.width = w;
  o.height = h;
}

using speechface::default_model_path;  // $SPEECHFACE_MODEL, the build tree's, or the installed one

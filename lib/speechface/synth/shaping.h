// speechface: what happens to a frame's appearance parameters c after the
// estimate, none of it in the paper (each is off in its paper setting):
// - the rest pose: frames the silence gate marks silent show the model's rest
//   pose (lips together) instead of the clusters' estimate (rest_pose);
// - the energy drive: the drive band's envelope over its running peak opens
//   the mouth along the model's opening direction (energy_drive);
// - quiet rest: quiet stretches of speech are eased toward the rest pose
//   (quiet_rest).
//
// Streaming: record() the band amplitudes of each MFCC frame in order;
// begin() each speech frame in order, apply() it to every node's c, then
// end() it. Nothing is allocated after construction.
#pragma once

#include <vector>

#include "speechface/model/model.h"

namespace speechface {

struct SynthOptions;

class Shaping {
public:
  // The model must outlive the stage. fps: the stream's frame rate.
  Shaping(const Model &m, const SynthOptions &opt, double fps);
  // One MFCC frame's voice-band (300-3000 Hz) and drive-band RMS, in frame order.
  void record(double band_rms, double drive_rms);
  // Speech frame `frame` (the pipeline's frames in order, from 0), silent or not.
  void begin(long frame, bool silent);
  // The stage on node `node`'s c (n_c floats), in place.
  void apply(size_t node, float *c) const;
  // Whether the frame begun shows node's rest pose (silent, rest_pose, and
  // the node has one): what apply() sets it to.
  bool rests(size_t node) const;
  void end();
  void reset();

  static constexpr double kQuietRestHoldS = 0.12;  // quiet_rest's hold, seconds

private:
  // A band's amplitude by frame index (a ring) and its running peak.
  struct BandLevel {
    std::vector<float> ring;
    double peak = 0;
    // Frame `slot`'s amplitude over the running peak, which it updates; 0 when silent.
    double level(size_t slot, double decay, bool silent);
  };
  static constexpr int kQuietRestRing = 8;  // frames of level kept for quiet_rest's hold
  const Model &m_;
  bool rest_pose_;
  double energy_drive_, quiet_rest_;
  BandLevel voice_band_;         // 300-3000 Hz, for quiet_rest
  BandLevel drive_band_;         // drive_low_hz-3000 Hz, for energy_drive
  long band_frames_ = 0;         // frames whose band amplitudes are in the rings
  double band_decay_ = 1;        // the peaks' decay per frame
  float level_hist_[kQuietRestRing] = {};  // the last frames' voice-band level (0 when silent)
  int quiet_hold_ = 0;           // kQuietRestHoldS in frames, at most kQuietRestRing - 1
  // The frame begun: its number, whether silent, its levels, and the share
  // of its departure from the rest pose it keeps.
  long frame_ = 0;
  bool silent_ = false;
  double level_ = 0, drive_ = 0;
  float keep_ = 1;
};

}  // namespace speechface

// speechface-train --report DIR: an HTML page with PNG plots of what training
// learned, and a verdict in plain words on whether the footage was good enough.
#pragma once

#include <string>
#include <vector>

#include "speechface/train/trainer.h"

namespace report {

struct Verdict {
  bool good = true;                 // false: the model will be weak, and why is in the lines
  std::vector<std::string> lines;   // plain sentences
};

// landmarked / frames: automatic landmarking's counts (0, 0 when a file gave them).
// landmarked of frames had a usable face; frozen of the others were one
// picture repeated (FaceTracker stats.frozen).
Verdict assess(const speechface::TrainSummary &s, int landmarked, int frames, int frozen, double fps);

// Writes DIR/index.html, modes.png, variance.png, clusters.png,
// reconstructions.png and landmarks.png. Throws speechface::Error naming the
// file that cannot be written.
void write(const std::string &dir, const speechface::TrainReport &r, const speechface::TrainSummary &s,
           const Verdict &v, const std::vector<std::string> &notes);

}  // namespace report

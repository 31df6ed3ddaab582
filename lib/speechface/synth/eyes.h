// speechface: the eyes under Eyes::Open and Eyes::Blink (not the paper's:
// under Eyes::Speech the root node's clusters move the lids with the speech,
// and this stage does nothing).
//
// - Open: the lids at the model's mean aperture relative to the eye corners,
//   and the root texture at its mean over the eyes.
// - Blink: Open plus natural blinks, seeded: the warp closes the lids part of
//   the way, and the rest of the closure is painted into the root texture
//   (lid skin and a lash line), so that the skin between lid and brow is not
//   stretched over the brow.
//
// Built once per stream from the model's root node; nothing is allocated per
// frame.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "speechface/model/model.h"

namespace speechface {

struct SynthOptions;

class EyeAnimator {
public:
  // root_local: landmark index -> position among the root node's points, or -1.
  // fps_n / fps_d: the stream's frame rate.
  EyeAnimator(const Model &m, const SynthOptions &opt, const std::vector<int> &root_local, int fps_n, int fps_d);
  // Places the lids of frame n in `shape` (the composite aligned shape, 2N)
  // and returns how far they are shut, 0 open .. 1 (Eyes::Blink).
  float place(long n, float *shape);
  // The root texture g (normalised, eq. (2)'s) over the eyes: the mean
  // texture there, and the painted part of a blink `blink` shut.
  void paint(const VecF &mean, VecF &g, float blink) const;
  // Landmarks (2N, any frame) of a face whose lids are drawn `blink` shut:
  // where a full warp would put them, which is what a viewer sees.
  void shut(float blink, std::vector<float> &landmarks) const;
  // The mean lid gap (37-41, 38-40, 43-47, 44-46) over `eye`, the eye-corner distance.
  static float openness(const LandmarkScheme &sch, const float *landmarks, float eye);

private:
  float blink_at(long n);
  // Per eye, the outline's points and their mean position in the frame of
  // the eye's two corners.
  struct EyeRef {
    std::vector<int> pts;        // 6 landmark indices: corner, 2 upper lid, corner, 2 lower lid
    std::vector<float> uv;       // 2 per point: along and across the corner-to-corner axis
  };
  void paint_closed_eye(const NodeModel &root, const std::vector<int> &rl, const EyeRef &e);
  bool blink_on_;
  uint64_t seed_;
  std::vector<EyeRef> eyes_;
  std::vector<std::pair<int, float>> eye_tex_;  // (root texture sample, weight): 1 inside the eyes, feathered outward
  std::vector<int> lid_at_;      // root texture samples inside the eyes
  std::vector<float> lid_tex_;   // 3 per lid_at_ sample: the closed eye (lid skin, lash line)
  uint64_t rng_ = 0;
  double start_ = 0;             // start time of the current or next blink, seconds
  double last_t_ = -1;           // the last frame time asked
  int fps_n_, fps_d_;
};

}  // namespace speechface

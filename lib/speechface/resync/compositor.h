// speechface: lip re-sync's compositor: draws a synthesised mouth node into
// a real frame of the model's speaker, in place.
//
// The paper's recombination (section 5) with the footage in the root's place:
// - the pose: a least-squares similarity from the synthesised face to the
//   tracked one at the rigid points (eye corners, nose bridge, upper jaw), so
//   the mouth follows the head, not the model's mean pose; with
//   mouth-pose=local (the default) the mouth is then refitted at the points
//   beside it (the nose's base, the jaw at the mouth's sides);
// - intensity matching: the patch matched to the frame's own skin under its
//   feathered border, in mean and variance (the PCA's texture, section 5) or
//   in mean only (a filmed frame, which keeps its own contrast);
// - the feathered seam (or, feather = false, the paper's hard edge); pixels
//   outside the patch are not touched.
#pragma once

#include <array>
#include <vector>

#include "speechface/synth/synthesizer.h"

namespace speechface {

class MouthCompositor {
public:
  // The model must have a mouth node (nodes[1]) and outlive the compositor.
  MouthCompositor(const Model &m, const SynthOptions &opt);
  // in: syn, which has just shaped a frame (Synthesizer::skip); face, the
  // frame's 68 tracked landmarks (frame pixels). out: frame, with the mouth
  // drawn in; info (may be null): the tracked face with the mouth node's
  // points replaced, its openness, and fit_error (the RMS distance of the
  // tracked rigid points from the model's after the fit, over the eye-corner
  // distance). frame may be any size; its channels/bgr are its own.
  void draw(const Synthesizer &syn, const ImageView &frame, const float *face, FrameInfo *info);

  // The ibug68 points the mouth and the lids do not move: the jaw's top
  // (0-2, 14-16), the nose bridge (27-30) and the eye corners (36, 39, 42, 45).
  static constexpr int kRigidPoints[] = {0, 1, 2, 14, 15, 16, 27, 28, 29, 30, 36, 39, 42, 45};
  // mouth-pose=local: the points the mouth is refitted at, the jaw beside
  // the mouth (5, 11) and the nose's base (31-35).
  static constexpr std::array<int, 7> kLocalPoints = {5, 11, 31, 32, 33, 34, 35};

private:
  const Model &m_;
  bool feather_, intensity_match_, mouth_node_;
  bool frames_;              // texture=frames, and the model has the mouth's frames
  float frame_correction_;   // SynthOptions::frame_correction
  const TextureFrame &tex_frame() const { return frames_ ? m_.nodes[1].frames.frame : m_.nodes[1].frame; }
  std::vector<int> rigid_;   // points the pose is fitted on
  std::vector<int> local_;   // mouth-pose=local: kLocalPoints; empty: the face's pose only
  std::vector<int> ring_;    // mouth samples under the feathered border
  // Scratch, sized once.
  VecF g_;
  FramesScratch scratch_;
  FrameShading shading_;     // SynthOptions::frame_shading
  TextureCanvas canvas_;
  std::vector<float> pts_;
};

}  // namespace speechface

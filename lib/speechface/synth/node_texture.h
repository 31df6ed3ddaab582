// speechface: how a node's shape-free texture is made for a frame.
//
// - texture=pca, the paper: eq. (2), g = ḡ + P_g Q_g c. A frame's c is
//   estimated, blended over clusters and smoothed, so its texture averages
//   many of the footage's frames: teeth and lip edges lose their detail.
// - texture=frames: the speaker's own training frame nearest to c in
//   appearance space (eq. (3)'s c, so shape and texture both count), chosen
//   with continuity, as Video Rewrite (Bregler et al. 1997) and "Synthesizing
//   Obama" (Suwajanakorn et al. 2017) build mouths from real frames. The shape
//   stays the synthesised one (eq. 1): the frame's texture is warped to it.
//   A frame's natural successor in the footage (the next frame, or itself)
//   costs nothing to go on to; any other frame costs kSwitchCost times the
//   footage's typical frame-to-frame change, so a held sound holds one frame
//   and speech plays runs of real frames. A jump cuts (or cross-fades over
//   kFadeFrames frames). Then the frame's texture moves, through the texture
//   PCA, by what its opening lacks against the synthesised one
//   (frames_pca_correction), and, in the re-sync, its coarse shading becomes
//   the PCA's (FrameShading).
#pragma once

#include "speechface/model/model.h"

namespace speechface {

// eq. (2): g = ḡ + P_g Q_g c, with the float16 copy of P_g Q_g where the CPU
// runs the AVX2 kernel (half the bytes streamed per frame). g keeps its size
// after the first call, so the per-frame path allocates nothing.
void pca_texture(const Model::Derived &d, const VecF &mean, const VecF &c, VecF &g);

// Which training frames a frame's texture comes from: (1 - alpha) of frame
// `from` and alpha of frame `to` (indices into NodeModel::frames).
struct FrameChoice {
  int from = 0, to = 0;
  float alpha = 1;
};

// Chooses each stream frame's training frame from its c, in order.
// Allocation-free after construction; one per node and stream.
class FrameChooser {
public:
  static constexpr double kSwitchCost = 2.0;  // in the footage's median squared frame-to-frame change of c
  // Frames a jump's cross-fade takes after its first. 0: a jump cuts, as the
  // footage itself does. A fade blends two openings into one blurred mouth
  // that lags the speech; with frame_correction's continuous opening, cuts
  // measured sharper and followed real voices better than fades of 1 or 2
  // frames, for a little more frame-to-frame change (docs/quality.md).
  static constexpr int kFadeFrames = 0;

  explicit FrameChooser(const NodeModel &node);  // requires node.frames.count > 0
  // in: c (n_c). Returns the choice for this frame and moves on.
  FrameChoice next(const VecF &c);
  void reset();
  double switch_cost() const { return switch_cost_; }

private:
  const NodeModel::Frames &f_;
  int nc_;
  std::vector<int> succ_;   // each frame's successor in the footage, or -1
  double switch_cost_ = 0;
  FrameChoice cur_;
  int fade_ = 0;            // frames of the cross-fade still to come
  bool started_ = false;
};

// in: node (with frames), choice. out: g, the node's texture in the frames'
// own texture frame (3 * node.frames.frame.samples()), photometrically
// normalised as pca_texture's is.
void frames_texture(const NodeModel &node, const FrameChoice &choice, VecF &g);

// in: node (with frames), choice. out: gain, offset per channel (RGB) that
// undo the photometric normalisation frames_texture applied, with the chosen
// frames' own statistics (a blend's, weighted): the frame's contrast and
// colour as filmed. Where the node is not normalised, gain 1 and offset 0.
void frames_denormalisation(const NodeModel &node, const FrameChoice &choice, float gain[3], float offset[3]);

// texture=frames, then the opening the frame lacks: the chosen frame shows
// the mouth's features (openness, width; f = f0 + G c, eq. (1)) of its own c,
// the synthesised c wants others. The texture PCA gives the change that
// difference makes to the texture: the most probable change of c with that
// Δf (Model::Derived::motion_D), through eq. (2), read into the frames'
// texture frame bilinearly, g += P_g Q_g D Δf. The wanted features are held
// to the range the frames span, and Δf to `limit` times that range: beyond
// them the linear PCA paints the inside of the mouth black and tinted (seen
// on the anchor driven by another voice). The frame keeps its detail; between
// two frames the texture now follows the opening continuously. limit 0 = the
// frame as filmed. Scratch keeps its size after the first call.
struct FramesScratch {
  VecF dc, diff, zero;
};
void frames_pca_correction(const NodeModel &node, const Model::Derived &d, const FrameChoice &choice, const VecF &c,
                           float limit, FramesScratch &scratch, VecF &g);

// texture=frames, the shading from the PCA: the chosen frame keeps its fine
// detail, and its low frequencies (a Gaussian of s.d. `sigma` mouth widths,
// over the mesh only) are the texture PCA's at the synthesised c, eq. (2):
// g += B(ḡ + P_g Q_g c - g) / B(1). A training frame's own shading (its head
// turned, a shadow, its own opening's darkness) gives way to the model's for
// this appearance, which moves with c every frame. The blur runs on a grid of
// cells sigma / sqrt(2) wide (three boxes of radius 1 there; cells of one
// pixel for a blur finer than that), into which the PCA's texture is summed
// once at preparation (Agc: each cell's sum of the PCA's bilinear reads, as
// rows of P_g Q_g), so a frame costs one small product, one pass over the
// samples each way and a blur of a thousand or so cells. The re-sync's
// (SynthOptions::frame_shading); the synthesised face keeps the frame as
// filmed. One per node and stream; allocation-free after prepare().
class FrameShading {
public:
  // sigma 0 (or a node without frames): off, and apply() does nothing.
  void prepare(const NodeModel &node, const Model::Derived &d, float sigma);
  bool on() const { return on_; }
  // in: c (n_c); g, the frame's texture (frames_texture's frame and units).
  void apply(const VecF &c, VecF &g);

private:
  bool on_ = false;
  int cw_ = 0, ch_ = 0, radius_ = 3;
  std::vector<int32_t> cell_;     // per frames sample: its cell, or -1 (no PCA sample beside it)
  std::vector<int32_t> read_;     // 4 per sample: the cells of the bilinear read back
  std::vector<float> read_w_;     // 4 per sample: their weights over the blurred mask read there
  std::vector<int32_t> used_;     // the cells the mesh reaches, in Agc's order
  MatF Agc_;                      // 3 per used cell: the cell's sum of the PCA's reads of P_g Q_g ...
  VecF mc_;                       // ... and of ḡ
  VecF pc_;                       // scratch: the cells' sums of the PCA's texture at c
  std::vector<float> img_, tmp_;  // scratch: the cells, and a line of them
};

}  // namespace speechface

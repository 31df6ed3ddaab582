// speechface: a frame's pixels from its shape and appearance parameters
// (paper section 5): each node's texture by eq. (2), the photometric
// normalisation undone, the child matched in mean and variance to the root
// over the same area, each warped to its points in the output, top-down, over
// the background plate scaled to the output size.
//
// Built once per stream (plate, intensity-matching pairs, canvases); draw()
// allocates nothing.
#pragma once

#include <vector>

#include "speechface/model/model.h"
#include "speechface/synth/node_texture.h"

namespace speechface {

struct SynthOptions;
class EyeAnimator;

class Renderer {
public:
  // w x h: the output size; the model must outlive the renderer.
  // frames_on: per node, whether its texture comes from the speaker's frames.
  Renderer(const Model &m, const SynthOptions &opt, int w, int h, const std::vector<int> &root_local,
           const std::vector<char> &frames_on);
  // Model frame -> output: a uniform scale, then an offset (the frame centred).
  float scale() const { return scale_; }
  float offset_x() const { return ox_; }
  float offset_y() const { return oy_; }
  const std::vector<uint8_t> &plate() const { return plate_; }
  // in: img_shape, the composite shape in output pixels (2N); c, each node's
  // appearance parameters; eyes and blink, for the root's texture over the
  // eyes. out: dst, which already holds the plate; nodes are drawn over it.
  // choice: per node, its frames (where frames_on).
  void draw(const std::vector<float> &img_shape, const std::vector<const VecF *> &c,
            const std::vector<FrameChoice> &choice, const EyeAnimator &eyes, float blink, const ImageView &dst);

private:
  // The texture frame node ni's texture is in: the frames' own under texture=frames.
  const TextureFrame &frame_of(size_t ni) const {
    return frames_on_[ni] ? m_.nodes[ni].frames.frame : m_.nodes[ni].frame;
  }
  struct Node {
    VecF g;
    FramesScratch scratch;  // texture=frames' PCA correction
    TextureCanvas canvas;
    std::vector<std::pair<int, int>> match;  // (child sample, root sample) for intensity matching
    std::vector<float> pts;                  // node points in output pixels
  };
  const Model &m_;
  bool feather_, intensity_match_, mouth_node_, bgr_;
  float frame_correction_;
  std::vector<Node> nodes_;
  std::vector<char> frames_on_;
  std::vector<uint8_t> plate_;  // plate at output size and layout
  float scale_ = 1, ox_ = 0, oy_ = 0;
};

}  // namespace speechface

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

namespace speechface {

struct SynthOptions;
class EyeAnimator;

class Renderer {
public:
  // w x h: the output size; the model must outlive the renderer.
  Renderer(const Model &m, const SynthOptions &opt, int w, int h, const std::vector<int> &root_local);
  // Model frame -> output: a uniform scale, then an offset (the frame centred).
  float scale() const { return scale_; }
  float offset_x() const { return ox_; }
  float offset_y() const { return oy_; }
  const std::vector<uint8_t> &plate() const { return plate_; }
  // in: img_shape, the composite shape in output pixels (2N); c, each node's
  // appearance parameters; eyes and blink, for the root's texture over the
  // eyes. out: dst, which already holds the plate; nodes are drawn over it.
  void draw(const std::vector<float> &img_shape, const std::vector<const VecF *> &c, const EyeAnimator &eyes,
            float blink, const ImageView &dst);

private:
  struct Node {
    VecF g;
    TextureCanvas canvas;
    std::vector<std::pair<int, int>> match;  // (child sample, root sample) for intensity matching
    std::vector<float> pts;                  // node points in output pixels
  };
  const Model &m_;
  bool feather_, intensity_match_, mouth_node_, bgr_;
  std::vector<Node> nodes_;
  std::vector<uint8_t> plate_;  // plate at output size and layout
  float scale_ = 1, ox_ = 0, oy_ = 0;
};

}  // namespace speechface

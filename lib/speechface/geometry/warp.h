// speechface: the shape-free texture frame of a node and piecewise-affine warps.
//
// A TextureFrame is the node's mean shape drawn at a fixed resolution with its
// Delaunay triangles; every pixel inside the mesh is one texture sample. Per-
// pixel tables (triangle, barycentric coordinates, feather weight) are derived
// from the vertices and triangles when the frame is built or loaded, so
// sampling and rendering do no searching.
//
// sample_texture(): image + shape  -> shape-free texture g (training, section 4.1)
// render_texture(): texture + shape -> image, alpha-blended (synthesis, section 5)
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace speechface {

struct ImageView {
  uint8_t *data = nullptr;
  int width = 0, height = 0;
  size_t stride = 0;     // bytes per row
  int channels = 3;      // 3 (RGB/BGR) or 4 (RGBx/BGRx/RGBA/BGRA: the 4th byte set to 255)
  bool bgr = false;      // byte order of the colour channels
};

struct ConstImageView {
  const uint8_t *data = nullptr;
  int width = 0, height = 0;
  size_t stride = 0;
  int channels = 3;  // RGB order
};

struct TextureFrame {
  // Stored:
  int width = 0, height = 0;                // frame size in pixels
  std::vector<float> vertices;              // 2P: node points in frame pixels
  std::vector<std::array<int, 3>> triangles;
  float feather_px = 0.0f;                  // width of the alpha ramp at the mesh border; 0 = hard edge
  // Derived by prepare():
  std::vector<int> pixels;                  // y * width + x of each sample
  std::vector<int> pixel_tri;               // triangle of each sample
  std::vector<float> bary;                  // 3 per sample
  std::vector<float> alpha;                 // feather weight per sample, in (0, 1]
  std::vector<std::pair<int, int>> pad;     // (outside pixel, inside pixel) ring for bilinear reads

  int samples() const { return int(pixels.size()); }
  // Builds the derived tables; throws Error when triangles reference missing
  // vertices or the mesh covers no pixel.
  void prepare();
};

// Builds a frame for a mean shape given in model units: scales it by px_per_unit,
// adds a margin, and triangulates it (Delaunay; triangles with a vertex outside
// the point set are discarded).
TextureFrame make_texture_frame(const Eigen::VectorXd &mean_shape, double px_per_unit, int margin_px,
                                float feather_px);

// Delaunay triangulation of 2P points; triangles as index triples.
std::vector<std::array<int, 3>> delaunay(const std::vector<float> &pts);

// in: RGB8 image, node points in image pixels (2P, same order as frame.vertices).
// out: g, 3 * samples() floats in [0, 255] (R, G, B per sample), bilinear reads,
// clamped at the image border; cubic: Catmull-Rom reads instead (sharper).
void sample_texture(const TextureFrame &frame, const ConstImageView &img, const float *shape, float *g,
                    bool cubic = false);

// Per-frame render scratch: a padded RGBA float image of the texture frame.
struct TextureCanvas {
  std::vector<float> rgba;   // 4 * width * height
  void resize(const TextureFrame &f) { rgba.assign(size_t(4) * f.width * f.height, 0.0f); }
};

// Scatters g (3 * samples) into the canvas with the frame's alpha, then pads the
// border ring so bilinear reads never see zeros. gain/offset (3 each, may be
// null) apply per channel: v' = gain * v + offset.
// With feather false every sample gets alpha 1 (a hard edge).
void fill_canvas(const TextureFrame &frame, const float *g, const float *gain, const float *offset,
                 TextureCanvas &canvas, bool feather = true);

// Warps the canvas onto dst with the destination points dst_shape (2P, output
// pixels), blending by the canvas alpha times `opacity`. Allocation-free.
// cubic: Catmull-Rom reads of the colour inside the patch (one
// interpolation's low-pass instead of bilinear's; about 4 times the time).
void render_texture(const TextureFrame &frame, const TextureCanvas &canvas, const float *dst_shape,
                    const ImageView &dst, float opacity = 1.0f, bool cubic = false);

}  // namespace speechface

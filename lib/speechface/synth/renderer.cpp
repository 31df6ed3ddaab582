#include "speechface/synth/renderer.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "speechface/synth/eyes.h"
#include "speechface/synth/node_texture.h"
#include "speechface/synth/synthesizer.h"

namespace speechface {

Renderer::Renderer(const Model &m, const SynthOptions &opt, int w, int h, const std::vector<int> &root_local,
                   const std::vector<char> &frames_on)
    : m_(m), feather_(opt.feather), intensity_match_(opt.intensity_match), mouth_node_(opt.mouth_node),
      bgr_(opt.bgr), frame_correction_(float(opt.frame_correction)), frames_on_(frames_on) {
  nodes_.resize(m.nodes.size());
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const TextureFrame &tf = frame_of(ni);
    nodes_[ni].g.resize(3 * Eigen::Index(tf.samples()));
    nodes_[ni].canvas.resize(tf);
    nodes_[ni].pts.resize(2 * m.nodes[ni].points.size());
  }
  // Intensity matching pairs: each child sample's position in the root's frame.
  const NodeModel &root = m.nodes[0];
  std::vector<int> root_at(size_t(root.frame.width) * root.frame.height, -1);
  for (size_t i = 0; i < root.frame.pixels.size(); ++i) root_at[size_t(root.frame.pixels[i])] = int(i);
  for (size_t ni = 1; ni < m.nodes.size(); ++ni) {
    const NodeModel &node = m.nodes[ni];
    const TextureFrame &tf = frame_of(ni);
    for (size_t j = 0; j < tf.pixels.size(); j += 3) {
      const auto &t = tf.triangles[size_t(tf.pixel_tri[j])];
      float u = 0, v = 0;
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        const int rl = root_local[size_t(node.points[size_t(t[size_t(k)])])];
        if (rl < 0) { ok = false; break; }
        u += tf.bary[3 * j + size_t(k)] * root.frame.vertices[2 * size_t(rl)];
        v += tf.bary[3 * j + size_t(k)] * root.frame.vertices[2 * size_t(rl) + 1];
      }
      if (!ok) continue;
      const int iu = int(std::lround(u)), iv = int(std::lround(v));
      if (iu < 0 || iv < 0 || iu >= root.frame.width || iv >= root.frame.height) continue;
      const int ri = root_at[size_t(iv) * root.frame.width + iu];
      if (ri >= 0) nodes_[ni].match.emplace_back(int(j), ri);
    }
  }
  // Plate at the output size and layout: the model frame scaled uniformly to
  // fit and centred; black borders where the aspect ratios differ.
  scale_ = std::min(float(w) / m.frame_width, float(h) / m.frame_height);
  const int fw = std::max(1, std::min(w, int(std::lround(m.frame_width * double(scale_))))),
            fh = std::max(1, std::min(h, int(std::lround(m.frame_height * double(scale_)))));
  const int ox = (w - fw) / 2, oy = (h - fh) / 2;
  ox_ = float(ox);
  oy_ = float(oy);
  cv::Mat src(m.plate.height, m.plate.width, CV_8UC3, const_cast<uint8_t *>(m.plate.rgb.data()));
  cv::Mat sized(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  if (fw == m.frame_width && fh == m.frame_height) src.copyTo(sized(cv::Rect(ox, oy, fw, fh)));
  else cv::resize(src, sized(cv::Rect(ox, oy, fw, fh)), cv::Size(fw, fh), 0, 0,
                  fw < m.frame_width ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::Mat conv;
  if (opt.channels == 3) {
    if (opt.bgr) cv::cvtColor(sized, conv, cv::COLOR_RGB2BGR);
    else conv = sized;
  } else {
    cv::cvtColor(sized, conv, opt.bgr ? cv::COLOR_RGB2BGRA : cv::COLOR_RGB2RGBA);
  }
  plate_.assign(conv.data, conv.data + conv.total() * conv.elemSize());
}

void Renderer::draw(const std::vector<float> &img_shape, const std::vector<const VecF *> &c,
                    const std::vector<FrameChoice> &choice, const EyeAnimator &eyes, float blink,
                    const ImageView &dst) {
  const Model &m = m_;
  ImageView out = dst;
  out.bgr = bgr_;
  float root_mean[3] = {0, 0, 0}, root_var[3] = {0, 0, 0};
  const size_t nodes = mouth_node_ ? nodes_.size() : 1;
  for (size_t ni = 0; ni < nodes; ++ni) {
    Node &st = nodes_[ni];
    const NodeModel &node = m.nodes[ni];
    if (frames_on_[ni]) {  // texture=frames
      frames_texture(node, choice[ni], st.g);
      frames_pca_correction(node, m.derived[ni], choice[ni], *c[ni], frame_correction_, st.scratch, st.g);
    }
    else pca_texture(m.derived[ni], node.texture.mean, *c[ni], st.g);  // eq. (2)
    if (ni == 0) eyes.paint(node.texture.mean, st.g, blink);
    // Undo the photometric normalisation with the training's average statistics.
    float gain[3], offset[3];
    for (int k = 0; k < 3; ++k) { gain[k] = node.tex_sd[k]; offset[k] = node.tex_mean[k]; }
    if (ni > 0 && intensity_match_ && !st.match.empty()) {
      // Section 5: scale the child's pixels to the mean and variance of the
      // root texture over the same area.
      double sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
      for (const auto &pr : st.match)
        for (int k = 0; k < 3; ++k) {
          const double v = st.g(3 * pr.first + k);
          sm[k] += v; sq[k] += v * v;
        }
      const double cnt = double(st.match.size());
      for (int k = 0; k < 3; ++k) {
        const double mu = sm[k] / cnt, var = std::max(1e-8, sq[k] / cnt - mu * mu);
        // child value v -> gain v + offset has the root's mean/var.
        const double gk = std::sqrt(double(root_var[k]) / var);
        gain[k] = float(gk);
        offset[k] = float(root_mean[k] - gk * mu);
      }
    }
    if (ni == 0 && nodes_.size() > 1 && intensity_match_) {
      // Statistics of the root texture over each child's area (child 1 used).
      const auto &match = nodes_[1].match;
      double sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
      for (const auto &pr : match)
        for (int k = 0; k < 3; ++k) {
          const double v = gain[k] * st.g(3 * pr.second + k) + offset[k];
          sm[k] += v; sq[k] += v * v;
        }
      const double cnt = std::max<double>(1.0, double(match.size()));
      for (int k = 0; k < 3; ++k) {
        root_mean[k] = float(sm[k] / cnt);
        root_var[k] = float(std::max(1e-8, sq[k] / cnt - (sm[k] / cnt) * (sm[k] / cnt)));
      }
    }
    const TextureFrame &tf = frame_of(ni);
    fill_canvas(tf, st.g.data(), gain, offset, st.canvas, ni == 0 || feather_);
    for (size_t k = 0; k < node.points.size(); ++k) {
      st.pts[2 * k] = img_shape[2 * size_t(node.points[k])];
      st.pts[2 * k + 1] = img_shape[2 * size_t(node.points[k]) + 1];
    }
    // The speaker's frames are read with Catmull-Rom, to keep their detail.
    render_texture(tf, st.canvas, st.pts.data(), out, 1.0f, bool(frames_on_[ni]));
  }
}

}  // namespace speechface

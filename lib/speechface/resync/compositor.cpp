#include "speechface/resync/compositor.h"

#include <algorithm>
#include <cmath>

#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/synth/node_texture.h"

namespace speechface {

namespace {
// Fewer border samples than this and the whole patch is matched instead.
constexpr size_t kMinRing = 20;
// Fewer border samples inside the frame than this and no matching is done.
constexpr int kMinMatched = 10;
// Variance matching is bounded: the border is small and a shadow or a hand
// over it should not wash the mouth out.
constexpr double kGainLo = 0.5, kGainHi = 2.0;
}  // namespace

MouthCompositor::MouthCompositor(const Model &m, const SynthOptions &opt)
    : m_(m), feather_(opt.feather), intensity_match_(opt.intensity_match), mouth_node_(opt.mouth_node),
      frames_(m.nodes.size() > 1 && opt.texture == MouthTexture::Frames && m.nodes[1].frames.count > 0),
      frame_correction_(float(opt.frame_correction)) {
  const LandmarkScheme &sch = m.scheme();
  const NodeModel &root = m.nodes[0];
  std::vector<int> local(size_t(sch.n_points), -1);
  for (size_t k = 0; k < root.points.size(); ++k) local[size_t(root.points[k])] = int(k);
  for (int p : kRigidPoints)
    if (p < sch.n_points && local[size_t(p)] >= 0) rigid_.push_back(p);
  if (opt.mouth_pose == MouthPose::Local) {
    for (int p : kLocalPoints)
      if (p < sch.n_points && local[size_t(p)] >= 0) local_.push_back(p);
    if (local_.size() < kLocalPoints.size()) local_.clear();  // another scheme: the face's pose only
  }
  if (m.nodes.size() > 1) {
    const TextureFrame &mf = tex_frame();
    for (size_t j = 0; j < mf.alpha.size(); ++j)
      if (mf.alpha[j] < 1.0f) ring_.push_back(int(j));
    if (ring_.size() < kMinRing) {
      ring_.clear();
      for (size_t j = 0; j < mf.alpha.size(); ++j) ring_.push_back(int(j));
    }
    g_.resize(3 * Eigen::Index(mf.samples()));
    if (frames_) shading_.prepare(m.nodes[1], m.derived[1], float(opt.frame_shading));
    canvas_.resize(mf);
    pts_.resize(2 * m.nodes[1].points.size());
  }
}

void MouthCompositor::draw(const Synthesizer &syn, const ImageView &frame, const float *face, FrameInfo *info) {
  if (!face) throw Error("re-sync: the compositor needs the frame's landmarks");
  const Model &m = m_;
  const LandmarkScheme &sch = m.scheme();
  const std::vector<float> &shape = syn.aligned_shape();
  // The pose: least-squares similarity from the synthesised face (aligned
  // coordinates) to the tracked one at the rigid points.
  double mx = 0, my = 0, fx = 0, fy = 0;
  const double nr = double(rigid_.size());
  for (int p : rigid_) {
    mx += shape[2 * size_t(p)]; my += shape[2 * size_t(p) + 1];
    fx += face[2 * p]; fy += face[2 * p + 1];
  }
  mx /= nr; my /= nr; fx /= nr; fy /= nr;
  double sxx = 0, sa = 0, sb = 0;
  for (int p : rigid_) {
    const double x = shape[2 * size_t(p)] - mx, y = shape[2 * size_t(p) + 1] - my;
    const double u = face[2 * p] - fx, v = face[2 * p + 1] - fy;
    sxx += x * x + y * y;
    sa += x * u + y * v;
    sb += x * v - y * u;
  }
  const double a = sxx > 0 ? sa / sxx : 1.0, b = sxx > 0 ? sb / sxx : 0.0;
  auto place = [&](size_t k, float *out) {
    const double x = shape[2 * k] - mx, y = shape[2 * k + 1] - my;
    out[0] = float(a * x - b * y + fx);
    out[1] = float(b * x + a * y + fy);
  };
  double res = 0;
  for (int p : rigid_) {
    float q[2];
    place(size_t(p), q);
    res += (q[0] - face[2 * p]) * (q[0] - face[2 * p]) + (q[1] - face[2 * p + 1]) * (q[1] - face[2 * p + 1]);
  }
  const double eye = std::hypot(face[2 * sch.eye_outer_left] - face[2 * sch.eye_outer_right],
                                face[2 * sch.eye_outer_left + 1] - face[2 * sch.eye_outer_right + 1]);
  if (info) {
    info->landmarks.assign(face, face + 2 * sch.n_points);
    info->fit_error = eye > 0 ? float(std::sqrt(res / nr) / eye) : 0.0f;
  }
  if (m.nodes.size() < 2 || !mouth_node_) return;
  const NodeModel &node = m.nodes[1];
  const TextureFrame &tf = tex_frame();
  for (size_t k = 0; k < node.points.size(); ++k) place(size_t(node.points[k]), &pts_[2 * k]);
  if (!local_.empty()) {
    // mouth-pose=local: the placed mouth refitted to the tracked face where
    // it meets it, a least-squares similarity from the placed synthesised
    // points around the mouth to the tracked ones, about their centroid. The
    // whole face's similarity cannot turn, tilt or pitch the mouth with the
    // head (a pitched head brings the mouth nearer the eyes); these points
    // show where the footage's mouth is, and the lips move them little (the
    // jaw's 5 and 11 follow its opening a little).
    std::array<float, 2 * kLocalPoints.size()> q;  // the placed synthesised points
    double ax = 0, ay = 0, bx = 0, by = 0;
    for (size_t k = 0; k < local_.size(); ++k) {
      const int p = local_[k];
      place(size_t(p), &q[2 * k]);
      ax += q[2 * k]; ay += q[2 * k + 1]; bx += face[2 * p]; by += face[2 * p + 1];
    }
    const double n = double(local_.size());
    ax /= n; ay /= n; bx /= n; by /= n;
    double s2 = 0, s_a = 0, s_b = 0;
    for (size_t k = 0; k < local_.size(); ++k) {
      const int p = local_[k];
      const double x = q[2 * k] - ax, y = q[2 * k + 1] - ay, u = face[2 * p] - bx, v = face[2 * p + 1] - by;
      s2 += x * x + y * y;
      s_a += x * u + y * v;
      s_b += x * v - y * u;
    }
    const double la = s2 > 0 ? s_a / s2 : 1.0, lb = s2 > 0 ? s_b / s2 : 0.0;
    for (size_t k = 0; k < node.points.size(); ++k) {
      const double x = pts_[2 * k] - ax, y = pts_[2 * k + 1] - ay;
      pts_[2 * k] = float(la * x - lb * y + bx);
      pts_[2 * k + 1] = float(lb * x + la * y + by);
    }
  }
  if (syn.uses_frames(1) != frames_) throw Error("re-sync: the compositor and the synthesiser disagree on the texture");
  if (frames_) {  // texture=frames
    frames_texture(node, syn.frame_choice(1), g_);
    frames_pca_correction(node, m.derived[1], syn.frame_choice(1), syn.appearance(1), frame_correction_, scratch_, g_);
    shading_.apply(syn.appearance(1), g_);
  }
  else pca_texture(m.derived[1], node.texture.mean, syn.appearance(1), g_);  // eq. (2)
  // Undo the photometric normalisation: texture=frames with the chosen
  // frame's own statistics (its contrast and colour as filmed), the PCA with
  // the training's average ones.
  float gain[3], offset[3];
  if (frames_) frames_denormalisation(node, syn.frame_choice(1), gain, offset);
  else for (int k = 0; k < 3; ++k) { gain[k] = node.tex_sd[k]; offset[k] = node.tex_mean[k]; }
  if (intensity_match_) {
    // The frame's pixels where the patch's border samples land, against the
    // patch's own values there. The PCA's texture is matched in mean and
    // variance (section 5). A filmed frame keeps its own contrast and is
    // matched in mean only: the border is a thin ring of skin whose variance
    // is mostly the footage's shading and grain, and matching it scaled the
    // lips' contrast per channel (on a real woman's footage by 1.43, 1.32 and
    // 1.30 in red, green and blue: her crimson lips turned magenta and the
    // inside of her mouth black; docs/experiments/2026-12-25-frame-contrast.md).
    const bool variance = !frames_;  // the PCA's texture: mean and variance; a filmed frame: mean only
    const int ri = frame.bgr ? 2 : 0, bi = frame.bgr ? 0 : 2;
    double fm[3] = {0, 0, 0}, fq[3] = {0, 0, 0}, sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
    int cnt = 0;
    for (int j : ring_) {
      const auto &t = tf.triangles[size_t(tf.pixel_tri[size_t(j)])];
      float x = 0, y = 0;
      for (int k = 0; k < 3; ++k) {
        x += tf.bary[3 * size_t(j) + size_t(k)] * pts_[2 * size_t(t[size_t(k)])];
        y += tf.bary[3 * size_t(j) + size_t(k)] * pts_[2 * size_t(t[size_t(k)]) + 1];
      }
      const int ix = int(std::lround(x)), iy = int(std::lround(y));
      if (ix < 0 || iy < 0 || ix >= frame.width || iy >= frame.height) continue;
      const uint8_t *px = frame.data + size_t(iy) * frame.stride + size_t(ix) * size_t(frame.channels);
      const int chan[3] = {ri, 1, bi};
      for (int k = 0; k < 3; ++k) {
        const double f = px[chan[k]], v = gain[k] * g_(3 * Eigen::Index(j) + k) + offset[k];
        fm[k] += f; sm[k] += v;
        if (variance) { fq[k] += f * f; sq[k] += v * v; }
      }
      ++cnt;
    }
    if (cnt >= kMinMatched && !variance)
      for (int k = 0; k < 3; ++k) offset[k] = float(offset[k] + (fm[k] - sm[k]) / cnt);
    else if (cnt >= kMinMatched)
      for (int k = 0; k < 3; ++k) {
        const double fmu = fm[k] / cnt, smu = sm[k] / cnt;
        const double fv = std::max(1.0, fq[k] / cnt - fmu * fmu), sv = std::max(1.0, sq[k] / cnt - smu * smu);
        const double gk = std::clamp(std::sqrt(fv / sv), kGainLo, kGainHi);
        gain[k] = float(gk * gain[k]);
        offset[k] = float(gk * (offset[k] - smu) + fmu);
      }
  }
  fill_canvas(tf, g_.data(), gain, offset, canvas_, feather_);
  // The speaker's frames are read with Catmull-Rom, to keep their detail.
  render_texture(tf, canvas_, pts_.data(), frame, 1.0f, frames_);
  if (info) {
    for (size_t k = 0; k < node.points.size(); ++k) {
      info->landmarks[2 * size_t(node.points[k])] = pts_[2 * k];
      info->landmarks[2 * size_t(node.points[k]) + 1] = pts_[2 * k + 1];
    }
    const double o = lipsync::openness(info->landmarks.data(), sch);
    info->openness = std::isfinite(o) ? float(o) : 0.0f;
  }
}

}  // namespace speechface

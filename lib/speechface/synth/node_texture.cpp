#include "speechface/synth/node_texture.h"

#include <algorithm>
#include <cmath>

#include "speechface/simd/simd.h"

namespace speechface {

void pca_texture(const Model::Derived &d, const VecF &mean, const VecF &c, VecF &g) {
  g.resize(mean.size());
  if (simd::active() == simd::Level::Avx2 && !d.Ag16.empty()) {
    simd::apply_f16(d.Ag16, mean.data(), c.data(), g.data());
    return;
  }
  g = mean;
  g.noalias() += d.Ag * c;  // eq. (2)
}

namespace {
double sq_dist(const float *a, const float *b, int n) {
  double d = 0;
  for (int k = 0; k < n; ++k) {
    const double e = double(a[k]) - b[k];
    d += e * e;
  }
  return d;
}
}  // namespace

FrameChooser::FrameChooser(const NodeModel &node) : f_(node.frames), nc_(node.n_c()) {
  succ_.assign(size_t(f_.count), -1);
  std::vector<double> steps;
  for (int q = 0; q + 1 < f_.count; ++q)
    if (f_.seq[size_t(q)] == f_.seq[size_t(q) + 1] && f_.index[size_t(q) + 1] > f_.index[size_t(q)] &&
        f_.index[size_t(q) + 1] - f_.index[size_t(q)] <= 2) {
      succ_[size_t(q)] = q + 1;
      steps.push_back(sq_dist(&f_.c[size_t(q) * nc_], &f_.c[size_t(q + 1) * nc_], nc_));
    }
  double typical = 0;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + long(steps.size() / 2), steps.end());
    typical = steps[steps.size() / 2];
  }
  switch_cost_ = kSwitchCost * typical;
}

void FrameChooser::reset() {
  started_ = false;
  fade_ = 0;
  cur_ = FrameChoice{};
}

FrameChoice FrameChooser::next(const VecF &c) {
  // The frame shown now (the fade's target), and where it goes on to.
  const int at = cur_.to, go_on = started_ ? succ_[size_t(at)] : -1;
  int best = at;
  double best_cost = 1e300;
  for (int q = 0; q < f_.count; ++q) {
    double cost = sq_dist(c.data(), &f_.c[size_t(q) * nc_], nc_);
    if (started_ && q != at && q != go_on) cost += switch_cost_;
    if (cost < best_cost || (cost == best_cost && q == at)) {
      best_cost = cost;
      best = q;
    }
  }
  if (!started_) {
    started_ = true;
    cur_ = FrameChoice{best, best, 1.0f};
    return cur_;
  }
  if (best == at || best == go_on) {
    // Going on: a fade under way goes on too, carried along with its target.
    if (fade_ > 0) {
      --fade_;
      cur_.alpha = 1.0f - float(fade_) / float(kFadeFrames + 1);
      if (fade_ == 0) cur_.from = best;
    } else {
      cur_.from = best;
    }
    cur_.to = best;
    if (fade_ == 0) cur_.alpha = 1.0f;
    return cur_;
  }
  // A jump: fade from what is mostly shown now to the new frame.
  cur_.from = cur_.alpha >= 0.5f ? cur_.to : cur_.from;
  cur_.to = best;
  fade_ = kFadeFrames;
  cur_.alpha = 1.0f / float(kFadeFrames + 1);
  return cur_;
}

void frames_texture(const NodeModel &node, const FrameChoice &ch, VecF &g) {
  const NodeModel::Frames &f = node.frames;
  const size_t n = size_t(3) * size_t(f.frame.samples());
  const bool normalise = node.photometric == Photometric::MeanVariance;
  g.resize(Eigen::Index(n));
  auto frame = [&](int q, float w, bool add) {
    const uint8_t *t = &f.tex[size_t(q) * n];
    const float *st = &f.stats[size_t(q) * 6];
    float inv[3], mu[3];
    for (int k = 0; k < 3; ++k) {
      mu[k] = normalise ? st[k] : 0.0f;
      inv[k] = normalise ? w / st[3 + k] : w;  // the photometric normalisation of training, weighted
    }
    float *gp = g.data();
    for (size_t i = 0; i < n; i += 3)
      for (int k = 0; k < 3; ++k) {
        const float v = (float(t[i + size_t(k)]) - mu[k]) * inv[k];
        gp[i + size_t(k)] = add ? gp[i + size_t(k)] + v : v;
      }
  };
  if (ch.alpha >= 1.0f || ch.from == ch.to) {
    frame(ch.to, 1.0f, false);
    return;
  }
  frame(ch.from, 1.0f - ch.alpha, false);
  frame(ch.to, ch.alpha, true);
}

void frames_denormalisation(const NodeModel &node, const FrameChoice &ch, float gain[3], float offset[3]) {
  if (node.photometric != Photometric::MeanVariance) {
    for (int k = 0; k < 3; ++k) { gain[k] = 1.0f; offset[k] = 0.0f; }
    return;
  }
  const float *to = &node.frames.stats[size_t(ch.to) * 6], *from = &node.frames.stats[size_t(ch.from) * 6];
  const float a = (ch.alpha >= 1.0f || ch.from == ch.to) ? 1.0f : ch.alpha;
  for (int k = 0; k < 3; ++k) {
    offset[k] = a * to[k] + (1.0f - a) * from[k];
    gain[k] = a * to[3 + k] + (1.0f - a) * from[3 + k];
  }
}

void frames_pca_correction(const NodeModel &node, const Model::Derived &d, const FrameChoice &ch, const VecF &c,
                           float limit, FramesScratch &sc, VecF &g) {
  if (!(limit > 0) || d.frames_pca_idx.empty() || d.motion_D.size() == 0) return;
  const NodeModel::Frames &f = node.frames;
  const int nc = node.n_c();
  const Eigen::Map<const VecF> to(&f.c[size_t(ch.to) * size_t(nc)], nc), from(&f.c[size_t(ch.from) * size_t(nc)], nc);
  // The mouth's features (openness, width; f = f0 + G c) wanted and shown by
  // the chosen frames (a blend's: its own c), the wanted ones held to the
  // range the frames span: beyond it the PCA would extrapolate (a black,
  // tinted mouth for an opening wider than any filmed).
  Eigen::Matrix<float, SharedMotion::kFeatures, 1> want, shown, was;  // fixed size: no allocation
  want.noalias() = d.motion_G * c;
  shown.noalias() = d.motion_G * to;
  if (ch.alpha < 1.0f && ch.from != ch.to) {
    was.noalias() = d.motion_G * from;
    shown = (1.0f - ch.alpha) * was + ch.alpha * shown;
  }
  for (int k = 0; k < SharedMotion::kFeatures; ++k)
    want(k) = std::clamp(want(k), d.frames_f_lo(k), d.frames_f_hi(k));
  // The most probable change of c that makes that difference (motion_D), and
  // the texture the PCA gives it, eq. (2): the texture the frame would have
  // at the wanted opening, not the PCA's picture of the whole mouth.
  sc.dc.resize(nc);
  Eigen::Matrix<float, SharedMotion::kFeatures, 1> delta = want - shown;  // Δf
  for (int k = 0; k < SharedMotion::kFeatures; ++k) {
    const float r = limit * (d.frames_f_hi(k) - d.frames_f_lo(k));
    delta(k) = std::clamp(delta(k), -r, r);
  }
  sc.dc.noalias() = d.motion_D * delta;
  sc.diff.resize(d.Ag.rows());
  if (simd::active() == simd::Level::Avx2 && !d.Ag16.empty()) {
    if (sc.zero.size() != d.Ag.rows()) sc.zero = VecF::Zero(d.Ag.rows());
    simd::apply_f16(d.Ag16, sc.zero.data(), sc.dc.data(), sc.diff.data());
  } else {
    sc.diff.noalias() = d.Ag * sc.dc;  // eq. (2), the change only
  }
  const size_t S = d.frames_pca_w.size() / 4;
  const int32_t *idx = d.frames_pca_idx.data();
  const float *w = d.frames_pca_w.data(), *df = sc.diff.data();
  float *gp = g.data();
  for (size_t i = 0; i < S; ++i, idx += 4, w += 4)
    for (int k = 0; k < 3; ++k)
      gp[3 * i + size_t(k)] += w[0] * df[3 * idx[0] + k] + w[1] * df[3 * idx[1] + k] + w[2] * df[3 * idx[2] + k] +
                               w[3] * df[3 * idx[3] + k];
}

namespace {
// Three passes of a box of radius r along one line of n values, stride `step`
// (floats), C interleaved channels, zero outside. tmp holds n * C floats.
void box3_line(float *p, int n, size_t step, int C, int r, float *tmp) {
  for (int pass = 0; pass < 3; ++pass) {
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < C; ++k) tmp[size_t(i) * size_t(C) + size_t(k)] = p[size_t(i) * step + size_t(k)];
    for (int k = 0; k < C; ++k) {
      double acc = 0;
      for (int i = 0; i < std::min(r, n); ++i) acc += tmp[size_t(i) * size_t(C) + size_t(k)];
      for (int i = 0; i < n; ++i) {
        if (i + r < n) acc += tmp[size_t(i + r) * size_t(C) + size_t(k)];
        if (i - r - 1 >= 0) acc -= tmp[size_t(i - r - 1) * size_t(C) + size_t(k)];
        p[size_t(i) * step + size_t(k)] = float(acc / double(2 * r + 1));
      }
    }
  }
}
void box3(float *img, int W, int H, int C, int r, float *tmp) {
  for (int y = 0; y < H; ++y) box3_line(img + size_t(y) * size_t(W) * size_t(C), W, size_t(C), C, r, tmp);
  for (int x = 0; x < W; ++x) box3_line(img + size_t(x) * size_t(C), H, size_t(W) * size_t(C), C, r, tmp);
}
}  // namespace

void FrameShading::prepare(const NodeModel &node, const Model::Derived &d, float sigma) {
  on_ = sigma > 0 && node.frames.count > 0 && !d.frames_pca_idx.empty();
  if (!on_) return;
  const TextureFrame &tf = node.frames.frame;
  const int S = tf.samples(), nc = node.n_c();
  // Three boxes of radius r have variance r (r + 1): 2 at r = 1, in cells.
  const double s_px = double(sigma) * std::max(1.0f, d.frames_mouth_px);
  double cell = s_px / std::sqrt(2.0);
  radius_ = 1;
  if (cell < 1) {
    cell = 1;
    radius_ = std::max(1, int(std::lround(0.5 * (std::sqrt(1 + 4 * s_px * s_px) - 1))));
  }
  cw_ = std::max(1, int(std::ceil(tf.width / cell)));
  ch_ = std::max(1, int(std::ceil(tf.height / cell)));
  const size_t cells = size_t(cw_) * size_t(ch_);
  // Each sample's cell; the cells the mesh reaches get a row of Agc each.
  cell_.assign(size_t(S), -1);
  read_.assign(size_t(S) * 4, 0);
  read_w_.assign(size_t(S) * 4, 0.0f);
  std::vector<float> count(cells, 0.0f);
  std::vector<int32_t> row(cells, -1);
  used_.clear();
  const int32_t *idx = d.frames_pca_idx.data();
  const float *w = d.frames_pca_w.data();
  for (int i = 0; i < S; ++i, idx += 4, w += 4) {
    if (!(w[0] + w[1] + w[2] + w[3] > 0.5f)) continue;  // no PCA sample beside it: takes no part
    const int px = tf.pixels[size_t(i)];
    const int cx = std::min(cw_ - 1, int((px % tf.width + 0.5) / cell)),
              cy = std::min(ch_ - 1, int((px / tf.width + 0.5) / cell));
    const int32_t at = cy * cw_ + cx;
    cell_[size_t(i)] = at;
    count[size_t(at)] += 1.0f;
    if (row[size_t(at)] < 0) {
      row[size_t(at)] = int32_t(used_.size());
      used_.push_back(at);
    }
  }
  Agc_ = MatF::Zero(Eigen::Index(3 * used_.size()), nc);
  mc_ = VecF::Zero(Eigen::Index(3 * used_.size()));
  idx = d.frames_pca_idx.data();
  w = d.frames_pca_w.data();
  for (int i = 0; i < S; ++i, idx += 4, w += 4) {
    if (cell_[size_t(i)] < 0) continue;
    const int32_t r = row[size_t(cell_[size_t(i)])];
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 3; ++k) {
        Agc_.row(3 * r + k) += w[j] * d.Ag.row(3 * idx[j] + k);
        mc_(3 * r + k) += w[j] * node.texture.mean(3 * idx[j] + k);
      }
  }
  tmp_.assign(size_t(std::max(cw_, ch_)) * 3, 0.0f);
  box3(count.data(), cw_, ch_, 1, radius_, tmp_.data());
  for (int i = 0; i < S; ++i) {
    if (cell_[size_t(i)] < 0) continue;
    const int px = tf.pixels[size_t(i)];
    const double u = std::clamp((px % tf.width + 0.5) / cell - 0.5, 0.0, double(cw_ - 1)),
                 v = std::clamp((px / tf.width + 0.5) / cell - 0.5, 0.0, double(ch_ - 1));
    const int x0 = int(u), y0 = int(v), x1 = std::min(x0 + 1, cw_ - 1), y1 = std::min(y0 + 1, ch_ - 1);
    const float fx = float(u - x0), fy = float(v - y0);
    const int32_t c4[4] = {y0 * cw_ + x0, y0 * cw_ + x1, y1 * cw_ + x0, y1 * cw_ + x1};
    const float w4[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
    double den = 0;
    for (int j = 0; j < 4; ++j) den += double(w4[j]) * count[size_t(c4[j])];
    for (int j = 0; j < 4; ++j) {
      read_[4 * size_t(i) + size_t(j)] = c4[j];
      read_w_[4 * size_t(i) + size_t(j)] = den > 1e-6 ? float(w4[j] / den) : 0.0f;
    }
  }
  pc_.resize(Agc_.rows());
  img_.assign(3 * cells, 0.0f);
}

void FrameShading::apply(const VecF &c, VecF &g) {
  if (!on_) return;
  pc_ = mc_;
  pc_.noalias() += Agc_ * c;  // eq. (2), summed over each cell
  float *img = img_.data(), *gp = g.data();
  std::fill(img_.begin(), img_.end(), 0.0f);
  for (size_t r = 0; r < used_.size(); ++r)
    for (int k = 0; k < 3; ++k) img[3 * size_t(used_[r]) + size_t(k)] = pc_(Eigen::Index(3 * r) + k);
  const size_t S = cell_.size();
  for (size_t i = 0; i < S; ++i) {
    const int32_t at = cell_[i];
    if (at < 0) continue;
    for (int k = 0; k < 3; ++k) img[3 * size_t(at) + size_t(k)] -= gp[3 * i + size_t(k)];
  }
  box3(img, cw_, ch_, 3, radius_, tmp_.data());
  const int32_t *r = read_.data();
  const float *w = read_w_.data();
  for (size_t i = 0; i < S; ++i, r += 4, w += 4)
    for (int k = 0; k < 3; ++k)
      gp[3 * i + size_t(k)] += w[0] * img[3 * size_t(r[0]) + size_t(k)] + w[1] * img[3 * size_t(r[1]) + size_t(k)] +
                               w[2] * img[3 * size_t(r[2]) + size_t(k)] + w[3] * img[3 * size_t(r[3]) + size_t(k)];
}

}  // namespace speechface

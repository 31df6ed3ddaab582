#include "speechface/synth/node_texture.h"

#include <algorithm>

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

}  // namespace speechface

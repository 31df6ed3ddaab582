#include "speechface/synth/estimator.h"

#include <algorithm>
#include <cmath>

#include "speechface/synth/synthesizer.h"

namespace speechface {

NodeEstimator::NodeEstimator(const Model &m, size_t node, const SynthOptions &opt)
    : m_(m), maps_(m.derived[node].maps), nc_(m.nodes[node].n_c()), paper_mapping_(opt.mapping == Mapping::Paper),
      hard_(opt.selection == Selection::Hard), temperature_(opt.soft_temperature),
      distance_weight_(float(opt.distance_weight)), clamp_sd_(float(opt.clamp_sd)) {
  const NodeModel &nm = m.nodes[node];
  const float dk = float(opt.clamp_sd > 0 ? opt.clamp_sd : 1e6);
  for (size_t ci = 0; ci < nm.clusters.size(); ++ci) {
    const Model::Derived::ClusterMap &cm = maps_[ci];
    // d is clamped to +-clamp_sd s.d. of the cluster's own variation before
    // eq. (9), so speech unlike anything in the cluster cannot extrapolate.
    dsd_.push_back(cm.d_sd * dk);
    const VecF half = float(opt.clamp_sd) * nm.clusters[ci].c_sd;
    lo_.push_back(cm.o - half);
    hi_.push_back(cm.o + half);
  }
  Eigen::Index mmax = 0;
  for (const Cluster &cl : nm.clusters) mmax = std::max(mmax, cl.R.cols());
  d_.resize(mmax);
  const int ns = m.speech.n_s();
  cs_.resize(nc_);
  diff_.resize(ns);
  tmp_.resize(ns);
  logp_.resize(nm.clusters.size());
}

// Cluster i's estimate of c for the speech in diff_ (s - s̄_i).
void NodeEstimator::one(size_t i, VecF &out) {
  const Model::Derived::ClusterMap &cm = maps_[i];
  if (paper_mapping_) {
    out.noalias() = cm.K * diff_;  // eqs. (11), (9)
  } else if (cm.D.size() > 0) {
    auto d = d_.head(cm.D.rows());
    d.noalias() = cm.D * diff_;
    d = d.cwiseMax(-dsd_[i]).cwiseMin(dsd_[i]);
    out.noalias() = cm.Rc * d;  // eq. (9) with the conditional d
  } else {
    out.setZero();  // a one-frame cluster: its mean
  }
  out += cm.o;
  if (clamp_sd_ > 0) out = out.cwiseMax(lo_[i]).cwiseMin(hi_[i]);  // +-3 s.d. of the cluster
}

int NodeEstimator::estimate(const float *s, float *c) {
  const VecF &lam = m_.speech.pca.lambda;
  const Eigen::Map<const VecF> sv(s, Eigen::Index(m_.speech.n_s()));
  // eq. (8): D_i = (s - s̄_i)^T Σ^-1 (s - s̄_i), Σ = diag of the speech variances.
  int best = 0;
  float bd = 1e30f;
  for (size_t i = 0; i < maps_.size(); ++i) {
    const float d = ((sv - maps_[i].sbar).array().square() / lam.array()).sum();
    logp_[i] = -0.5f * d;  // soft selection's distance term, eq. (8)
    if (d < bd) { bd = d; best = int(i); }
  }
  Eigen::Map<VecF> cv(c, nc_);
  if (hard_) {
    diff_ = sv - maps_[size_t(best)].sbar;
    one(size_t(best), cs_);
    cv = cs_;
    return best;
  }
  cv.setZero();
  double wsum = 0;
  // Each cluster's log weight: (1 - w) log p(i | s), the posterior under its
  // own speech Gaussian and prior, plus w (-D_i / 2), eq. (8)'s distance
  // under the shared diagonal covariance (w = distance_weight).
  float best_lp = -0.5f * bd;
  const float w_dist = distance_weight_;
  if (w_dist < 1) {
    best_lp = -1e30f;
    for (size_t i = 0; i < maps_.size(); ++i) {
      diff_ = sv - maps_[i].sbar;
      tmp_.noalias() = maps_[i].Sinv * diff_;
      logp_[i] = (1 - w_dist) * (maps_[i].logw - 0.5f * diff_.dot(tmp_)) + w_dist * logp_[i];
      best_lp = std::max(best_lp, logp_[i]);
    }
  }
  for (size_t i = 0; i < maps_.size(); ++i) {
    const double w = std::exp((double(logp_[i]) - best_lp) / temperature_);
    if (w < 1e-4) continue;
    diff_ = sv - maps_[i].sbar;
    one(i, cs_);
    cv += float(w) * cs_;
    wsum += w;
  }
  cv /= float(wsum);
  return best;
}

}  // namespace speechface

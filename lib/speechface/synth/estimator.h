// speechface: one node's appearance parameters from the speech (paper
// sections 4.3-4.4): the cluster chosen by eq. (8), its mapping from speech to
// appearance by eqs. (11) and (9), clamped to +-clamp_sd s.d. of the cluster.
//
// The model's per-cluster mappings (Model::Derived::maps) are shared and
// immutable; an estimator holds this stream's clamps and scratch, sized at
// construction, so estimate() allocates nothing.
#pragma once

#include <vector>

#include "speechface/model/model.h"

namespace speechface {

struct SynthOptions;

class NodeEstimator {
public:
  // in: the model, the node's index, the options that choose selection,
  // mapping and clamp. The model must outlive the estimator.
  NodeEstimator(const Model &m, size_t node, const SynthOptions &opt);
  int n_c() const { return nc_; }
  // in: s, the frame's speech parameters (n_s). out: c, the node's appearance
  // parameters (n_c). Returns the nearest cluster by eq. (8), also under soft
  // selection.
  int estimate(const float *s, float *c);

private:
  const Model &m_;
  const std::vector<Model::Derived::ClusterMap> &maps_;
  int nc_;
  bool paper_mapping_, hard_;
  double temperature_;
  float distance_weight_, clamp_sd_;
  // c to [lo_i, hi_i] (+-clamp_sd s.d. of the cluster), the conditional d to +-dsd_i.
  std::vector<VecF> lo_, hi_, dsd_;
  VecF d_, tmp_, cs_, diff_;
  std::vector<float> logp_;
  void one(size_t i, VecF &out);
};

}  // namespace speechface

// speechface: similarity transforms and generalised Procrustes alignment.
//
// Shapes are stacked vectors (x0, y0, x1, y1, ...). A similarity maps
// p -> [a -b; b a] p + t, i.e. scale s = |(a, b)|, rotation atan2(b, a).
#pragma once

#include <vector>

#include <Eigen/Dense>

namespace speechface {

struct Similarity {
  double a = 1.0, b = 0.0, tx = 0.0, ty = 0.0;
  Eigen::VectorXd apply(const Eigen::VectorXd &shape) const;
  Similarity inverse() const;
  Similarity then(const Similarity &next) const;  // next ∘ this
  double scale() const;
};

// Least-squares similarity that maps src onto dst (both 2N). Optional weights
// per point (N); empty means all ones.
Similarity align_similarity(const Eigen::VectorXd &src, const Eigen::VectorXd &dst,
                            const std::vector<double> &weights = {});

struct ProcrustesResult {
  Eigen::VectorXd mean;                 // 2N, centred, unit scale (RMS distance 1/sqrt(N)... norm 1)
  std::vector<Eigen::VectorXd> aligned; // each input mapped into the mean's frame
  std::vector<Similarity> to_image;     // aligned -> original image coordinates, per shape
  int iterations = 0;
};

// Generalised Procrustes analysis: iteratively aligns every shape to the
// running mean until the mean changes by less than tol. The mean is kept
// centred at the origin with unit Frobenius norm and the orientation of the
// first shape.
ProcrustesResult generalized_procrustes(const std::vector<Eigen::VectorXd> &shapes, int max_iter = 50,
                                        double tol = 1e-9);

}  // namespace speechface

// speechface: principal component analysis.
//
// A Pca represents x ~ mean + P b with P's columns orthonormal, ordered by
// decreasing variance (eigenvalues of the sample covariance, divided by n-1).
// Fitting uses the covariance when samples >= dimensions and the Gram matrix
// (the "snapshot" trick) otherwise, so texture models with tens of thousands of
// pixels and hundreds of frames fit in seconds. Each component's sign is fixed
// (its largest-magnitude entry is positive) so fits are reproducible.
#pragma once

#include <Eigen/Dense>

namespace speechface {

struct Pca {
  Eigen::VectorXd mean;
  Eigen::MatrixXd P;        // d x k, orthonormal columns
  Eigen::VectorXd lambda;   // k variances
  double total_variance = 0.0;  // trace of the sample covariance (all modes)

  int dim() const { return int(mean.size()); }
  int modes() const { return int(P.cols()); }
  double kept_fraction() const { return total_variance > 0 ? lambda.sum() / total_variance : 1.0; }
  Eigen::VectorXd project(const Eigen::VectorXd &x) const { return P.transpose() * (x - mean); }
  Eigen::VectorXd reconstruct(const Eigen::VectorXd &b) const { return mean + P * b; }
};

// in: X, one sample per row (n x d), n >= 1; keep: fraction of variance in (0, 1]
// (smallest number of modes reaching it), max_modes caps the count (0 = no cap).
// Modes with variance below 1e-12 of the total are never kept.
Pca fit_pca(const Eigen::MatrixXd &X, double keep, int max_modes = 0);
// The same for large single-precision data (textures): the Gram or covariance
// product runs in float, the eigen-decomposition in double.
Pca fit_pca(const Eigen::MatrixXf &X, double keep, int max_modes = 0);

}  // namespace speechface

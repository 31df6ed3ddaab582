// speechface: k-means++ and a Gaussian mixture fitted by EM (paper section 4.2:
// "a mixture of Gaussians initialised using a k-means algorithm").
//
// Deterministic: the same data and seed give the same result on every run.
// Covariances are diagonal (a full covariance per cluster needs more frames per
// cluster than 30 s of video gives at k = 60), floored at var_floor times the
// data's overall variance per dimension.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace speechface {

// SplitMix64: small, fast, identical on every platform.
class Rng {
public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double normal();

private:
  uint64_t s_;
};

struct KMeansResult {
  Eigen::MatrixXd centres;     // k x d
  std::vector<int> labels;     // n
  double inertia = 0.0;
};

// in: X (n x d), k in [1, n]. k-means++ seeding then Lloyd iterations.
KMeansResult kmeans(const Eigen::MatrixXd &X, int k, uint64_t seed, int max_iter = 100);

struct Gmm {
  Eigen::VectorXd weights;     // k
  Eigen::MatrixXd means;       // k x d
  Eigen::MatrixXd variances;   // k x d (diagonal covariances)
  std::vector<int> labels;     // hard assignment of each training sample (max posterior)
  double log_likelihood = 0.0; // per sample, at the end
  int iterations = 0;
};

// in: X (n x d), initial labels from k-means. Clusters that end up with fewer
// than min_size samples are merged away (their samples reassigned), so the
// returned k may be smaller than asked.
Gmm fit_gmm(const Eigen::MatrixXd &X, const KMeansResult &init, int max_iter = 50, double var_floor = 1e-3,
            int min_size = 2);

}  // namespace speechface

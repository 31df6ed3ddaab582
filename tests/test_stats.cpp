// PCA, k-means and the Gaussian mixture against independent checks.
#include "check.h"
#include "speechface/stats/cluster.h"
#include "speechface/stats/pca.h"

using namespace speechface;

static Eigen::MatrixXd low_rank(int n, int d, int rank, double noise, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd A(n, rank), B(rank, d), N(n, d);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < rank; ++k) A(i, k) = rng.normal() * (rank - k);
  for (int k = 0; k < rank; ++k)
    for (int j = 0; j < d; ++j) B(k, j) = rng.normal();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) N(i, j) = noise * rng.normal();
  Eigen::MatrixXd X = A * B + N;
  X.rowwise() += Eigen::RowVectorXd::LinSpaced(d, -3, 5);
  return X;
}

static double residual_fraction(const Pca &p, const Eigen::MatrixXd &X) {
  double res = 0, tot = 0;
  for (int i = 0; i < X.rows(); ++i) {
    const Eigen::VectorXd x = X.row(i).transpose();
    res += (x - p.reconstruct(p.project(x))).squaredNorm();
    tot += (x - p.mean).squaredNorm();
  }
  return res / tot;
}

TEST(pca_reconstructs_to_the_variance_kept) {
  for (int d : {12, 300}) {  // covariance path (n >= d) and Gram path (n < d)
    const Eigen::MatrixXd X = low_rank(80, d, 6, 0.3, 7);
    for (double keep : {0.5, 0.8, 0.95, 0.99}) {
      const Pca p = fit_pca(X, keep);
      const double res = residual_fraction(p, X);
      CHECK(res <= 1.0 - keep + 1e-9);  // kept at least `keep`
      CHECK_NEAR(p.kept_fraction(), 1.0 - res, 1e-9);
      // Minimal: one mode fewer would not reach `keep`.
      CHECK(p.lambda.head(p.modes() - 1).sum() < keep * p.total_variance);
      const Eigen::MatrixXd I = p.P.transpose() * p.P;
      CHECK((I - Eigen::MatrixXd::Identity(p.modes(), p.modes())).cwiseAbs().maxCoeff() < 1e-9);
    }
  }
}

TEST(pca_gram_and_covariance_paths_agree) {
  const Eigen::MatrixXd X = low_rank(40, 60, 5, 0.1, 3);
  const Pca gram = fit_pca(X, 1.0, 8);  // n < d: Gram trick
  Eigen::MatrixXd C = (X.rowwise() - X.colwise().mean()).transpose() * (X.rowwise() - X.colwise().mean()) / 39.0;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
  const Eigen::VectorXd ev = es.eigenvalues().reverse();
  for (int k = 0; k < 8; ++k) {
    CHECK_NEAR(gram.lambda(k), ev(k), 1e-8 * ev(0));
    CHECK_NEAR(std::abs(gram.P.col(k).dot(es.eigenvectors().col(59 - k))), 1.0, 1e-6);
  }
  const Pca gf = fit_pca(Eigen::MatrixXf(X.cast<float>()), 1.0, 8);
  for (int k = 0; k < 5; ++k) CHECK_NEAR(gf.lambda(k), ev(k), 1e-4 * ev(0));
}

// A texture-sized float PCA takes the Gram matrix on two threads: the same
// modes as the double-precision path, and the same bytes on every run.
TEST(large_float_pca_on_two_threads_agrees_and_repeats) {
  const Eigen::MatrixXd X = low_rank(96, 120000, 6, 0.5, 13);  // 96^2 x 120000 > 1e9: the split path
  const Eigen::MatrixXf Xf = X.cast<float>();
  const Pca d = fit_pca(X, 1.0, 10);
  const Pca a = fit_pca(Xf, 1.0, 10), b = fit_pca(Xf, 1.0, 10);
  CHECK(a.modes() == 10 && b.modes() == 10);
  for (int k = 0; k < 10; ++k) {
    CHECK_NEAR(a.lambda(k), d.lambda(k), 1e-4 * d.lambda(0));
    if (k < 6) CHECK_NEAR(std::abs(a.P.col(k).dot(d.P.col(k))), 1.0, 1e-4);  // the signal's modes
  }
  CHECK((a.P - b.P).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.lambda - b.lambda).cwiseAbs().maxCoeff() == 0.0);
}

TEST(pca_is_reproducible) {
  const Eigen::MatrixXd X = low_rank(50, 30, 4, 0.2, 9);
  const Pca a = fit_pca(X, 0.9), b = fit_pca(X, 0.9);
  CHECK(a.modes() == b.modes());
  CHECK((a.P - b.P).cwiseAbs().maxCoeff() == 0.0);
}

TEST(gmm_recovers_known_clusters) {
  Rng rng(5);
  const int k = 5, per = 60, d = 4;
  Eigen::MatrixXd centres(k, d);
  for (int c = 0; c < k; ++c)
    for (int j = 0; j < d; ++j) centres(c, j) = 10.0 * rng.normal();
  Eigen::MatrixXd X(k * per, d);
  std::vector<int> truth;
  for (int c = 0; c < k; ++c)
    for (int i = 0; i < per; ++i) {
      for (int j = 0; j < d; ++j) X(c * per + i, j) = centres(c, j) + (0.5 + 0.2 * c) * rng.normal();
      truth.push_back(c);
    }
  const KMeansResult km = kmeans(X, k, 1);
  const Gmm g = fit_gmm(X, km);
  CHECK(g.means.rows() == k);
  // Each found cluster is pure and matches one true centre.
  int pure = 0;
  for (int c = 0; c < g.means.rows(); ++c) {
    std::vector<int> count(k, 0);
    int total = 0;
    for (size_t i = 0; i < truth.size(); ++i)
      if (g.labels[i] == c) { ++count[size_t(truth[i])]; ++total; }
    const int best = int(std::max_element(count.begin(), count.end()) - count.begin());
    if (total == per && count[size_t(best)] == per) ++pure;
    CHECK((g.means.row(c) - centres.row(best)).norm() < 0.5);
    // Variances near the generating ones.
    const double sd = 0.5 + 0.2 * best;
    CHECK_NEAR(std::sqrt(g.variances.row(c).mean()), sd, 0.25 * sd);
  }
  CHECK(pure == k);
  CHECK_NEAR(g.weights.sum(), 1.0, 1e-9);
}

TEST(kmeans_handles_k_equal_n_and_duplicates) {
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(6, 2);
  X(5, 0) = 1;
  const KMeansResult km = kmeans(X, 6, 2);
  CHECK(km.labels.size() == 6);
  const Gmm g = fit_gmm(X, km);  // tiny clusters are merged, never empty
  for (int c = 0; c < g.means.rows(); ++c) CHECK(std::count(g.labels.begin(), g.labels.end(), c) >= 1);
}

TEST_MAIN

#include "speechface/stats/pca.h"

#include <algorithm>

#include "speechface/alongside.h"
#include "speechface/error.h"

namespace speechface {

namespace {
Pca finish_pca(Pca pca, Eigen::VectorXd evals, Eigen::MatrixXd evecs, double keep, int max_modes);
}

Pca fit_pca(const Eigen::MatrixXf &X, double keep, int max_modes) {
  const Eigen::Index n = X.rows(), d = X.cols();
  if (n < 1 || d < 1) throw Error("PCA needs at least one sample of at least one dimension");
  if (!(keep > 0.0 && keep <= 1.0)) throw Error("PCA: variance fraction must be in (0, 1]");
  if (n >= d) return fit_pca(Eigen::MatrixXd(X.cast<double>()), keep, max_modes);
  Pca pca;
  pca.mean = X.cast<double>().colwise().mean().transpose();
  const Eigen::VectorXf meanf = pca.mean.cast<float>();
  const Eigen::MatrixXf Xc = X.rowwise() - meanf.transpose();
  const double denom = n > 1 ? double(n - 1) : 1.0;
  Eigen::MatrixXf Gf(n, n);
  Gf.setZero();
  // The Gram matrix's lower triangle, on two threads when it is large (a
  // texture PCA: hundreds of frames of tens of thousands of values): the
  // first half of the rows against themselves and the second half against
  // themselves on this thread, the second half against the first on another.
  // The split is fixed, so the result is the same on every run.
  const Eigen::Index h = n / 2;
  if (h >= 32 && double(n) * double(n) * double(d) >= 1e9) {
    alongside([&] { Gf.bottomLeftCorner(n - h, h).noalias() = Xc.bottomRows(n - h) * Xc.topRows(h).transpose(); },
              [&] {
                Gf.topLeftCorner(h, h).selfadjointView<Eigen::Lower>().rankUpdate(Xc.topRows(h));
                Gf.bottomRightCorner(n - h, n - h).selfadjointView<Eigen::Lower>().rankUpdate(Xc.bottomRows(n - h));
              });
  } else {
    Gf.selfadjointView<Eigen::Lower>().rankUpdate(Xc);
  }
  const Eigen::MatrixXd G = Gf.cast<double>().selfadjointView<Eigen::Lower>().toDenseMatrix() / denom;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
  Eigen::VectorXd evals = es.eigenvalues().reverse();
  const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse();
  // Only the modes we may keep need mapping back to pixel space.
  Eigen::Index kmax = n;
  if (max_modes > 0) kmax = std::min<Eigen::Index>(kmax, max_modes);
  {
    const double total = std::max(0.0, evals.cwiseMax(0.0).sum());
    double acc = 0;
    Eigen::Index k = 0;
    while (k < kmax && evals(k) > 1e-12 * total) { acc += evals(k); ++k; if (acc >= keep * total * (1.0 - 1e-12)) break; }
    kmax = std::max<Eigen::Index>(k, 1);
  }
  Eigen::MatrixXf Vk(n, kmax);
  for (Eigen::Index j = 0; j < kmax; ++j)
    Vk.col(j) = (V.col(j) / std::sqrt(std::max(evals(j), 1e-300) * denom)).cast<float>();
  const Eigen::MatrixXf E = Xc.transpose() * Vk;
  Eigen::MatrixXd evecs = Eigen::MatrixXd::Zero(d, n);
  evecs.leftCols(kmax) = E.cast<double>();
  // Re-orthonormalise the kept columns (float rounding).
  for (Eigen::Index j = 0; j < kmax; ++j) {
    const double nrm = evecs.col(j).norm();
    if (nrm > 0) evecs.col(j) /= nrm;
  }
  return finish_pca(std::move(pca), evals, evecs, keep, int(kmax));
}

Pca fit_pca(const Eigen::MatrixXd &X, double keep, int max_modes) {
  const Eigen::Index n = X.rows(), d = X.cols();
  if (n < 1 || d < 1) throw Error("PCA needs at least one sample of at least one dimension");
  if (!(keep > 0.0 && keep <= 1.0)) throw Error("PCA: variance fraction must be in (0, 1]");
  Pca pca;
  pca.mean = X.colwise().mean().transpose();
  const Eigen::MatrixXd Xc = X.rowwise() - pca.mean.transpose();
  const double denom = n > 1 ? double(n - 1) : 1.0;
  Eigen::VectorXd evals;
  Eigen::MatrixXd evecs;
  if (n >= d) {
    Eigen::MatrixXd C = (Xc.transpose() * Xc) / denom;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
    evals = es.eigenvalues().reverse();
    evecs = es.eigenvectors().rowwise().reverse();
  } else {
    // Gram trick: eigenvectors of Xc Xc^T / (n-1) map to those of the covariance.
    Eigen::MatrixXd G = (Xc * Xc.transpose()) / denom;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
    evals = es.eigenvalues().reverse();
    const Eigen::MatrixXd V = es.eigenvectors().rowwise().reverse();
    evecs.resize(d, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      if (evals(j) <= 0) { evecs.col(j).setZero(); continue; }
      evecs.col(j) = Xc.transpose() * V.col(j) / std::sqrt(evals(j) * denom);
    }
  }
  return finish_pca(std::move(pca), evals, evecs, keep, max_modes);
}

namespace {
Pca finish_pca(Pca pca, Eigen::VectorXd evals, Eigen::MatrixXd evecs, double keep, int max_modes) {
  for (Eigen::Index j = 0; j < evals.size(); ++j) evals(j) = std::max(0.0, evals(j));
  pca.total_variance = evals.sum();
  const double tiny = 1e-12 * std::max(pca.total_variance, 1e-300);
  int k = 0;
  double acc = 0.0;
  const int limit = int(std::min<Eigen::Index>(evals.size(), max_modes > 0 ? max_modes : evals.size()));
  while (k < limit && evals(k) > tiny) {
    acc += evals(k);
    ++k;
    if (acc >= keep * pca.total_variance * (1.0 - 1e-12)) break;
  }
  pca.P = evecs.leftCols(k);
  pca.lambda = evals.head(k);
  for (int j = 0; j < k; ++j) {
    Eigen::Index imax = 0;
    pca.P.col(j).cwiseAbs().maxCoeff(&imax);
    if (pca.P(imax, j) < 0) pca.P.col(j) *= -1.0;
  }
  return pca;
}
}  // namespace

}  // namespace speechface

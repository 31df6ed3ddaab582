#include "speechface/stats/cluster.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "speechface/error.h"

namespace speechface {

double Rng::normal() {
  // Box-Muller; one value per call keeps the stream simple to reason about.
  double u1 = uniform();
  if (u1 < 1e-300) u1 = 1e-300;
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

KMeansResult kmeans(const Eigen::MatrixXd &X, int k, uint64_t seed, int max_iter) {
  const int n = int(X.rows()), d = int(X.cols());
  if (k < 1 || k > n) throw Error("k-means: k=" + std::to_string(k) + " must be in [1, " + std::to_string(n) + "]");
  Rng rng(seed);
  KMeansResult r;
  r.centres.resize(k, d);
  // k-means++ seeding.
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  int first = int(rng.uniform() * n);
  r.centres.row(0) = X.row(first);
  for (int c = 1; c < k; ++c) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      dist[i] = std::min(dist[i], (X.row(i) - r.centres.row(c - 1)).squaredNorm());
      sum += dist[i];
    }
    int pick = n - 1;
    if (sum > 0) {
      double u = rng.uniform() * sum;
      for (int i = 0; i < n; ++i) {
        u -= dist[i];
        if (u < 0) { pick = i; break; }
      }
    } else {
      pick = int(rng.uniform() * n);
    }
    r.centres.row(c) = X.row(pick);
  }
  r.labels.assign(n, -1);
  for (int it = 0; it < max_iter; ++it) {
    bool changed = false;
    r.inertia = 0.0;
    for (int i = 0; i < n; ++i) {
      int best = 0;
      double bd = std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double dd = (X.row(i) - r.centres.row(c)).squaredNorm();
        if (dd < bd) { bd = dd; best = c; }
      }
      if (r.labels[i] != best) { r.labels[i] = best; changed = true; }
      r.inertia += bd;
    }
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(k, d);
    std::vector<int> count(k, 0);
    for (int i = 0; i < n; ++i) { sums.row(r.labels[i]) += X.row(i); ++count[r.labels[i]]; }
    for (int c = 0; c < k; ++c) {
      if (count[c] > 0) {
        r.centres.row(c) = sums.row(c) / count[c];
      } else {
        // Empty cluster: move it to the sample farthest from its centre.
        int far = 0;
        double fd = -1;
        for (int i = 0; i < n; ++i) {
          const double dd = (X.row(i) - r.centres.row(r.labels[i])).squaredNorm();
          if (dd > fd) { fd = dd; far = i; }
        }
        r.centres.row(c) = X.row(far);
        changed = true;
      }
    }
    if (!changed) break;
  }
  return r;
}

Gmm fit_gmm(const Eigen::MatrixXd &X, const KMeansResult &init, int max_iter, double var_floor, int min_size) {
  const int n = int(X.rows()), d = int(X.cols());
  std::vector<int> labels = init.labels;
  const Eigen::RowVectorXd mu_all = X.colwise().mean();
  const Eigen::RowVectorXd var_all =
      ((X.rowwise() - mu_all).array().square().colwise().sum() / std::max(1, n - 1)).max(1e-12);
  const Eigen::RowVectorXd floor = var_all * var_floor;

  Gmm g;
  // Start from hard k-means labels, dropping clusters too small to estimate.
  auto from_labels = [&](std::vector<int> &lab) {
    int k = 0;
    for (int v : lab) k = std::max(k, v + 1);
    std::vector<int> count(k, 0);
    for (int v : lab) ++count[v];
    std::vector<int> remap(k, -1);
    int kk = 0;
    for (int c = 0; c < k; ++c)
      if (count[c] >= min_size) remap[c] = kk++;
    if (kk == 0) { remap.assign(k, 0); kk = 1; }
    g.means = Eigen::MatrixXd::Zero(kk, d);
    g.variances = Eigen::MatrixXd::Zero(kk, d);
    g.weights = Eigen::VectorXd::Zero(kk);
    // Means of surviving clusters.
    for (int i = 0; i < n; ++i)
      if (remap[lab[i]] >= 0) { g.means.row(remap[lab[i]]) += X.row(i); g.weights(remap[lab[i]]) += 1; }
    for (int c = 0; c < kk; ++c) g.means.row(c) /= std::max(1.0, g.weights(c));
    // Orphans go to the nearest surviving mean.
    for (int i = 0; i < n; ++i) {
      if (remap[lab[i]] >= 0) { lab[i] = remap[lab[i]]; continue; }
      int best = 0;
      double bd = std::numeric_limits<double>::infinity();
      for (int c = 0; c < kk; ++c) {
        const double dd = (X.row(i) - g.means.row(c)).squaredNorm();
        if (dd < bd) { bd = dd; best = c; }
      }
      lab[i] = best;
    }
    g.means.setZero();
    g.weights.setZero();
    for (int i = 0; i < n; ++i) { g.means.row(lab[i]) += X.row(i); g.weights(lab[i]) += 1; }
    for (int c = 0; c < kk; ++c) g.means.row(c) /= std::max(1.0, g.weights(c));
    for (int i = 0; i < n; ++i) g.variances.row(lab[i]) += (X.row(i) - g.means.row(lab[i])).array().square().matrix();
    for (int c = 0; c < kk; ++c)
      g.variances.row(c) = (g.variances.row(c) / std::max(1.0, g.weights(c))).cwiseMax(floor);
    g.weights /= double(n);
  };
  from_labels(labels);

  Eigen::MatrixXd resp(n, g.means.rows());
  double prev_ll = -std::numeric_limits<double>::infinity();
  int it = 0;
  for (; it < max_iter; ++it) {
    const int k = int(g.means.rows());
    resp.resize(n, k);
    // E step (log domain).
    Eigen::VectorXd logdet(k);
    for (int c = 0; c < k; ++c) logdet(c) = g.variances.row(c).array().log().sum();
    double ll = 0.0;
    for (int i = 0; i < n; ++i) {
      double mx = -std::numeric_limits<double>::infinity();
      for (int c = 0; c < k; ++c) {
        const double m = ((X.row(i) - g.means.row(c)).array().square() / g.variances.row(c).array()).sum();
        const double lp = std::log(std::max(g.weights(c), 1e-300)) - 0.5 * (m + logdet(c) + d * std::log(2 * M_PI));
        resp(i, c) = lp;
        mx = std::max(mx, lp);
      }
      double s = 0.0;
      for (int c = 0; c < k; ++c) { resp(i, c) = std::exp(resp(i, c) - mx); s += resp(i, c); }
      resp.row(i) /= s;
      ll += mx + std::log(s);
    }
    ll /= n;
    g.log_likelihood = ll;
    if (std::abs(ll - prev_ll) < 1e-6 * std::max(1.0, std::abs(ll))) break;
    prev_ll = ll;
    // M step.
    const Eigen::VectorXd nk = resp.colwise().sum().transpose();
    for (int c = 0; c < k; ++c) {
      const double w = std::max(nk(c), 1e-12);
      g.means.row(c) = (resp.col(c).transpose() * X) / w;
      Eigen::RowVectorXd v = Eigen::RowVectorXd::Zero(d);
      for (int i = 0; i < n; ++i) v += resp(i, c) * (X.row(i) - g.means.row(c)).array().square().matrix();
      g.variances.row(c) = (v / w).cwiseMax(floor);
      g.weights(c) = nk(c) / n;
    }
  }
  g.iterations = it;
  // Hard labels by maximum posterior, then drop clusters that lost their members.
  labels.assign(n, 0);
  for (int i = 0; i < n; ++i) resp.row(i).maxCoeff(&labels[i]);
  from_labels(labels);
  g.labels = labels;
  return g;
}

}  // namespace speechface

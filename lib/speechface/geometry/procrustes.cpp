#include "speechface/geometry/procrustes.h"

#include <cmath>

#include "speechface/error.h"

namespace speechface {

Eigen::VectorXd Similarity::apply(const Eigen::VectorXd &s) const {
  Eigen::VectorXd o(s.size());
  for (Eigen::Index i = 0; i + 1 < s.size(); i += 2) {
    o(i) = a * s(i) - b * s(i + 1) + tx;
    o(i + 1) = b * s(i) + a * s(i + 1) + ty;
  }
  return o;
}

Similarity Similarity::inverse() const {
  const double d = a * a + b * b;
  Similarity r;
  r.a = a / d;
  r.b = -b / d;
  r.tx = -(r.a * tx - r.b * ty);
  r.ty = -(r.b * tx + r.a * ty);
  return r;
}

Similarity Similarity::then(const Similarity &n) const {
  Similarity r;
  r.a = n.a * a - n.b * b;
  r.b = n.b * a + n.a * b;
  r.tx = n.a * tx - n.b * ty + n.tx;
  r.ty = n.b * tx + n.a * ty + n.ty;
  return r;
}

double Similarity::scale() const { return std::sqrt(a * a + b * b); }

Similarity align_similarity(const Eigen::VectorXd &src, const Eigen::VectorXd &dst, const std::vector<double> &w) {
  const Eigen::Index n = src.size() / 2;
  if (src.size() != dst.size() || n < 2) throw Error("similarity alignment needs two shapes of >= 2 equal points");
  double sw = 0, mx = 0, my = 0, nx = 0, ny = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double wi = w.empty() ? 1.0 : w[size_t(i)];
    sw += wi;
    mx += wi * src(2 * i); my += wi * src(2 * i + 1);
    nx += wi * dst(2 * i); ny += wi * dst(2 * i + 1);
  }
  mx /= sw; my /= sw; nx /= sw; ny /= sw;
  double sxx = 0, sab = 0, sba = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double wi = w.empty() ? 1.0 : w[size_t(i)];
    const double x = src(2 * i) - mx, y = src(2 * i + 1) - my;
    const double u = dst(2 * i) - nx, v = dst(2 * i + 1) - ny;
    sxx += wi * (x * x + y * y);
    sab += wi * (x * u + y * v);
    sba += wi * (x * v - y * u);
  }
  Similarity t;
  if (sxx <= 0) throw Error("similarity alignment: source shape is degenerate (all points equal)");
  t.a = sab / sxx;
  t.b = sba / sxx;
  t.tx = nx - (t.a * mx - t.b * my);
  t.ty = ny - (t.b * mx + t.a * my);
  return t;
}

static void normalise(Eigen::VectorXd &m) {
  const Eigen::Index n = m.size() / 2;
  double cx = 0, cy = 0;
  for (Eigen::Index i = 0; i < n; ++i) { cx += m(2 * i); cy += m(2 * i + 1); }
  cx /= n; cy /= n;
  for (Eigen::Index i = 0; i < n; ++i) { m(2 * i) -= cx; m(2 * i + 1) -= cy; }
  m /= m.norm();
}

ProcrustesResult generalized_procrustes(const std::vector<Eigen::VectorXd> &shapes, int max_iter, double tol) {
  if (shapes.empty()) throw Error("Procrustes alignment needs at least one shape");
  ProcrustesResult r;
  Eigen::VectorXd mean = shapes[0];
  normalise(mean);
  const Eigen::VectorXd ref = mean;
  r.aligned.resize(shapes.size());
  for (int it = 0; it < max_iter; ++it) {
    r.iterations = it + 1;
    Eigen::VectorXd acc = Eigen::VectorXd::Zero(mean.size());
    for (size_t i = 0; i < shapes.size(); ++i) {
      r.aligned[i] = align_similarity(shapes[i], mean).apply(shapes[i]);
      acc += r.aligned[i];
    }
    acc /= double(shapes.size());
    // Keep the reference orientation and unit scale.
    Eigen::VectorXd next = align_similarity(acc, ref).apply(acc);
    normalise(next);
    const double change = (next - mean).norm();
    mean = next;
    if (change < tol) break;
  }
  r.to_image.resize(shapes.size());
  for (size_t i = 0; i < shapes.size(); ++i) {
    const Similarity s = align_similarity(shapes[i], mean);
    r.aligned[i] = s.apply(shapes[i]);
    r.to_image[i] = s.inverse();
  }
  r.mean = mean;
  return r;
}

}  // namespace speechface

// speechface tests: the evaluation measures shared by the quality program and
// the tests (docs/quality.md defines them).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "speechface/eval/lipsync.h"
#include "speechface/geometry/landmarks.h"

namespace metrics {

// Pearson r of a[n] against b[n + lag] over the overlap; 0 when either is constant.
inline double pearson(const std::vector<double> &a, const std::vector<double> &b, int lag = 0) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (int i = 0; i < int(a.size()); ++i) {
    const int j = i + lag;
    if (j < 0 || j >= int(b.size())) continue;
    sa += a[size_t(i)]; sb += b[size_t(j)]; saa += a[size_t(i)] * a[size_t(i)]; sbb += b[size_t(j)] * b[size_t(j)];
    sab += a[size_t(i)] * b[size_t(j)];
    ++n;
  }
  if (n < 3) return 0;
  const double cov = sab / n - sa / n * sb / n, va = saa / n - sa / n * sa / n, vb = sbb / n - sb / n * sb / n;
  return va > 0 && vb > 0 ? cov / std::sqrt(va * vb) : 0;
}

// Mouth openness: the library's one definition (eval/lipsync.h), for any 2N
// container of float or double with data().
template <class Shape>
double openness(const Shape &s, const speechface::LandmarkScheme &sch = speechface::ibug68()) {
  return speechface::lipsync::openness(s.data(), sch);
}

}  // namespace metrics

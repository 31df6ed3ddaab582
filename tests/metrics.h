// speechface tests: the evaluation measures shared by the quality program and
// the tests (docs/quality.md defines them).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "speechface/eval/lipsync.h"
#include "speechface/geometry/landmarks.h"

namespace metrics {

// Pearson r of a[n] against b[n + lag]: the library's one definition
// (eval/lipsync.h), which leaves NaN frames out, as speechface-eval does.
using speechface::lipsync::pearson;

// Mouth openness: the library's one definition (eval/lipsync.h), for any 2N
// container of float or double with data().
template <class Shape>
double openness(const Shape &s, const speechface::LandmarkScheme &sch = speechface::ibug68()) {
  return speechface::lipsync::openness(s.data(), sch);
}

}  // namespace metrics

#include "speechface/video/fps.h"

#include <cmath>

namespace speechface {

void fps_fraction(double fps, int &n, int &d) {
  if (std::abs(fps - std::round(fps)) < 1e-3) { n = int(std::round(fps)); d = 1; return; }
  if (std::abs(fps * 1.001 - std::round(fps * 1.001)) < 1e-3) { n = int(std::round(fps * 1.001)) * 1000; d = 1001; return; }
  n = int(std::round(fps * 1000)); d = 1000;
}

}  // namespace speechface

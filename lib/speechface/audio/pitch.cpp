// speechface: YIN pitch (audio/pitch.h).
#include "speechface/audio/pitch.h"

#include <cmath>
#include <string>

#include "speechface/error.h"

namespace speechface {

Pitch::Pitch(int rate) : rate_(rate) {
  if (rate < 8000) throw Error("pitch: sample rate " + std::to_string(rate) + " Hz is under 8000");
  w_ = int(std::lround(kWindowS * rate));
  tmin_ = int(std::floor(rate / kMaxHz));
  tmax_ = int(std::ceil(rate / kMinHz));
  d_.assign(size_t(tmax_) + 2, 0.0);
}

double Pitch::estimate(const float *x) {
  // eq. (6): the difference function, τ = 1 .. tmax + 1.
  for (int t = 1; t <= tmax_ + 1; ++t) {
    float acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // eight partial sums: the compiler keeps them in one vector
    const float *y = x + t;
    int j = 0;
    for (; j + 8 <= w_; j += 8)
      for (int k = 0; k < 8; ++k) {
        const float q = x[j + k] - y[j + k];
        acc[k] += q * q;
      }
    float s = 0;
    for (; j < w_; ++j) s += (x[j] - y[j]) * (x[j] - y[j]);
    for (float a : acc) s += a;
    d_[size_t(t)] = s;
  }
  // eq. (8): the cumulative mean normalised difference; d'(0) = 1.
  d_[0] = 1;
  double run = 0;
  for (int t = 1; t <= tmax_ + 1; ++t) {
    run += d_[size_t(t)];
    d_[size_t(t)] = run > 0 ? d_[size_t(t)] * t / run : 1.0;
  }
  // Step 4: the first dip under the threshold, followed down to its minimum.
  for (int t = tmin_; t <= tmax_; ++t) {
    if (d_[size_t(t)] >= kThreshold) continue;
    while (t + 1 <= tmax_ && d_[size_t(t) + 1] < d_[size_t(t)]) ++t;
    // Step 5: parabolic interpolation through τ - 1, τ, τ + 1.
    const double a = d_[size_t(t) - 1], b = d_[size_t(t)], c = d_[size_t(t) + 1];
    const double den = a - 2 * b + c;
    const double off = den > 0 ? 0.5 * (a - c) / den : 0.0;
    return double(rate_) / (t + off);
  }
  return 0.0;
}

}  // namespace speechface

#include "speechface/eval/lipsync.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace speechface::lipsync {

double pearson(const std::vector<double> &a, const std::vector<double> &b, int lag) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  long n = 0;
  for (long i = 0; i < long(a.size()); ++i) {
    const long j = i + lag;
    if (j < 0 || j >= long(b.size())) continue;
    const double x = a[size_t(i)], y = b[size_t(j)];
    if (std::isnan(x) || std::isnan(y)) continue;
    sa += x; sb += y; saa += x * x; sbb += y * y; sab += x * y;
    ++n;
  }
  if (n < 3) return 0;
  const double cov = sab / n - sa / n * sb / n, va = saa / n - sa / n * sa / n, vb = sbb / n - sb / n * sb / n;
  return va > 1e-20 && vb > 1e-20 ? cov / std::sqrt(va * vb) : 0;
}

template <class T>
static double openness_of(const T *s, const LandmarkScheme &sch) {
  double g = 0;
  for (auto &p : sch.inner_lip_pairs) g += std::abs(double(s[2 * p.second + 1]) - double(s[2 * p.first + 1]));
  const double ex = double(s[2 * sch.eye_outer_left]) - double(s[2 * sch.eye_outer_right]);
  const double ey = double(s[2 * sch.eye_outer_left + 1]) - double(s[2 * sch.eye_outer_right + 1]);
  const double eye = std::sqrt(ex * ex + ey * ey);
  return eye > 0 ? g / double(sch.inner_lip_pairs.size()) / eye : NAN;
}
double openness(const float *s, const LandmarkScheme &sch) { return openness_of(s, sch); }
double openness(const double *s, const LandmarkScheme &sch) { return openness_of(s, sch); }

std::vector<double> highpass(const std::vector<double> &x, int window) {
  const long n = long(x.size()), h = window / 2;
  std::vector<double> y(x.size(), NAN);
  for (long i = 0; i < n; ++i) {
    if (std::isnan(x[size_t(i)])) continue;
    double s = 0;
    int c = 0;
    for (long j = std::max(0L, i - h); j <= std::min(n - 1, i + h); ++j)
      if (!std::isnan(x[size_t(j)])) { s += x[size_t(j)]; ++c; }
    y[size_t(i)] = x[size_t(i)] - s / c;
  }
  return y;
}

namespace {
// A second-order section (RBJ cookbook), direct form I.
struct Biquad {
  double b0, b1, b2, a1, a2, x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  Biquad(bool high, double f, int rate) {
    const double w = 2 * M_PI * f / rate, c = std::cos(w), al = std::sin(w) / (2 * std::sqrt(0.5));
    const double a0 = 1 + al;
    if (high) { b0 = (1 + c) / 2; b1 = -(1 + c); b2 = (1 + c) / 2; }
    else { b0 = (1 - c) / 2; b1 = 1 - c; b2 = (1 - c) / 2; }
    b0 /= a0; b1 /= a0; b2 /= a0; a1 = -2 * c / a0; a2 = (1 - al) / a0;
  }
  double operator()(double x) {
    const double y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1; x1 = x; y2 = y1; y1 = y;
    return y;
  }
};

// Mean of v[i]^2 over [a, b), by prefix sums.
struct Power {
  std::vector<double> cum;
  explicit Power(const std::vector<double> &v) : cum(v.size() + 1, 0.0) {
    for (size_t i = 0; i < v.size(); ++i) cum[i + 1] = cum[i] + v[i] * v[i];
  }
  double mean(long a, long b) const {
    a = std::clamp(a, 0L, long(cum.size()) - 1); b = std::clamp(b, 0L, long(cum.size()) - 1);
    return b > a ? (cum[size_t(b)] - cum[size_t(a)]) / double(b - a) : 0.0;
  }
};

std::vector<double> clean(const std::vector<float> &audio) {
  std::vector<double> v(audio.size());
  for (size_t i = 0; i < audio.size(); ++i) v[i] = std::isfinite(audio[i]) ? std::clamp(double(audio[i]), -1.0, 1.0) : 0.0;
  return v;
}
}  // namespace

std::vector<double> energy_envelope(const std::vector<float> &audio, int rate, double fps, size_t frames) {
  std::vector<double> v = clean(audio);
  Biquad hp(true, 300, rate), lp(false, std::min(3000.0, 0.45 * rate), rate);
  for (double &x : v) x = lp(hp(x));
  const Power pw(v);
  const long half = long(0.02 * rate);
  std::vector<double> e(frames);
  for (size_t n = 0; n < frames; ++n) {
    const long c = std::lround(double(n) / fps * rate);
    e[n] = std::sqrt(pw.mean(c - half, c + half));
  }
  return e;
}

std::vector<bool> pause_frames(const std::vector<float> &audio, int rate, double fps, size_t frames,
                               double margin_s) {
  const Power pw(clean(audio));
  const long hop = rate / 100, win = long(0.025 * rate);
  std::vector<double> level;
  for (long c = 0; c < long(audio.size()); c += hop)
    level.push_back(10 * std::log10(pw.mean(c - win / 2, c + win / 2) + 1e-12));
  std::vector<bool> pause(frames, true);
  if (level.empty()) return pause;
  std::vector<double> sorted = level;
  std::sort(sorted.begin(), sorted.end());
  const double noise = sorted[size_t(0.10 * double(sorted.size() - 1))];
  const double peak = sorted[size_t(0.95 * double(sorted.size() - 1))];
  // A clip whose levels span less than 12 dB (continuous speech over loud
  // music or noise, or heavy compression) has no pause the audio can tell
  // from speech: no frame is called a pause. A clip with no sound at all
  // (below -70 dBFS throughout) is all pause.
  if (peak < -70) return pause;
  if (peak - noise < 12) return std::vector<bool>(frames, false);
  const double thr = std::max(noise + 12, peak - 30);
  for (size_t k = 0; k < level.size(); ++k) {
    if (level[k] <= thr) continue;
    const double t = double(k) * hop / rate;
    const long a = std::max(0L, long(std::ceil((t - margin_s) * fps)));
    const long b = std::min(long(frames) - 1, long(std::floor((t + margin_s) * fps)));
    for (long n = a; n <= b; ++n) pause[size_t(n)] = false;
  }
  return pause;
}

Lag best_lag(const std::vector<double> &a, const std::vector<double> &b, int max_lag) {
  Lag best{0, -2};
  for (int l = -max_lag; l <= max_lag; ++l) {
    const double r = pearson(a, b, l);
    if (r > best.r) best = {l, r};
  }
  return best;
}

double stddev(const std::vector<double> &x) {
  double s = 0, ss = 0;
  long n = 0;
  for (double v : x) if (!std::isnan(v)) { s += v; ss += v * v; ++n; }
  if (n < 2) return 0;
  return std::sqrt(std::max(0.0, ss / n - (s / n) * (s / n)));
}

double bootstrap_se(const std::vector<double> &v, int resamples) {
  if (v.size() < 2) return NAN;
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> pick(0, v.size() - 1);
  double s = 0, ss = 0;
  for (int r = 0; r < resamples; ++r) {
    double m = 0;
    for (size_t i = 0; i < v.size(); ++i) m += v[pick(rng)];
    m /= double(v.size());
    s += m; ss += m * m;
  }
  s /= resamples;
  return std::sqrt(std::max(0.0, ss / resamples - s * s));
}

}  // namespace speechface::lipsync

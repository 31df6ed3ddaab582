#include "speechface/audio/resampler.h"

#include <algorithm>
#include <cmath>

#include "speechface/error.h"

namespace speechface {

namespace {
double bessel_i0(double x) {
  double sum = 1, term = 1;
  for (int k = 1; k < 50; ++k) {
    term *= (x / (2 * k)) * (x / (2 * k));
    sum += term;
    if (term < 1e-12 * sum) break;
  }
  return sum;
}
}  // namespace

Resampler::Resampler(int in_rate, int out_rate, int taps) : in_(in_rate), out_(out_rate), phases_(2048) {
  if (in_rate < 1000 || in_rate > 768000 || out_rate < 1000 || out_rate > 768000)
    throw Error("resampler: rates " + std::to_string(in_rate) + " -> " + std::to_string(out_rate) + " out of range");
  const double ratio = double(out_rate) / in_rate;
  const double fc = 0.5 * std::min(1.0, ratio) * 0.94;  // cut-off, cycles per input sample
  L_ = int(std::ceil(taps / std::min(1.0, ratio)));
  const double beta = 8.0;
  table_.assign(size_t(phases_) * 2 * L_, 0.0f);
  for (int p = 0; p < phases_; ++p) {
    const double frac = double(p) / phases_;
    double sum = 0;
    for (int k = 0; k < 2 * L_; ++k) {
      // Tap k weighs input sample floor(pos) - L + 1 + k; t is its distance from pos.
      const double t = double(k - L_ + 1) - frac;
      const double x = 2 * fc * t;
      const double sinc = std::abs(x) < 1e-12 ? 1.0 : std::sin(M_PI * x) / (M_PI * x);
      const double r = t / L_;
      const double win = std::abs(r) >= 1 ? 0.0 : bessel_i0(beta * std::sqrt(1 - r * r)) / bessel_i0(beta);
      const double v = 2 * fc * sinc * win;
      table_[size_t(p) * 2 * L_ + size_t(k)] = float(v);
      sum += v;
    }
    for (int k = 0; k < 2 * L_; ++k) table_[size_t(p) * 2 * L_ + size_t(k)] /= float(sum);  // unit DC gain
  }
  buf_.reserve(size_t(in_rate) + size_t(4 * L_));
}

void Resampler::emit(std::vector<float> &out, bool final_) {
  const long long limit = final_ ? (total_in_ * out_ + in_ - 1) / in_ : -1;
  for (;;) {
    if (final_ && next_out_ >= limit) break;
    // Position of output next_out_ in input samples: q + r / out_.
    const long long num = next_out_ * in_;
    const long long q = num / out_;
    const long long rem = num % out_;
    if (!final_ && q + L_ >= total_in_) break;
    const int phase = int((rem * phases_ + out_ / 2) / out_);
    long long base = q - L_ + 1;
    int ph = phase;
    if (ph == phases_) { ph = 0; ++base; }
    const float *h = &table_[size_t(ph) * 2 * L_];
    const long long first = base - buf_start_;
    double acc = 0;
    if (first >= 0 && first + 2 * L_ <= (long long)buf_.size()) {
      // The whole window is buffered (every sample but the stream's first and
      // last few): four partial sums, so that the adds do not wait on each other.
      const float *x = &buf_[size_t(first)];
      double a0 = 0, a1 = 0, a2 = 0, a3 = 0;
      int k = 0;
      for (; k + 4 <= 2 * L_; k += 4) {
        a0 += double(h[k]) * x[k];
        a1 += double(h[k + 1]) * x[k + 1];
        a2 += double(h[k + 2]) * x[k + 2];
        a3 += double(h[k + 3]) * x[k + 3];
      }
      for (; k < 2 * L_; ++k) a0 += double(h[k]) * x[k];
      acc = (a0 + a1) + (a2 + a3);
    } else {
      for (int k = 0; k < 2 * L_; ++k) {
        const long long idx = first + k;
        if (idx >= 0 && idx < (long long)buf_.size()) acc += double(h[k]) * buf_[size_t(idx)];
      }
    }
    out.push_back(float(acc));
    ++next_out_;
  }
  // Drop input no later output needs.
  const long long need = (next_out_ * in_) / out_ - L_;
  if (need > buf_start_) {
    const size_t d = size_t(std::min<long long>(need - buf_start_, (long long)buf_.size()));
    buf_.erase(buf_.begin(), buf_.begin() + long(d));
    buf_start_ += (long long)d;
  }
}

void Resampler::push(const float *x, size_t n, std::vector<float> &out) {
  if (identity()) { out.insert(out.end(), x, x + n); total_in_ += (long long)n; next_out_ = total_in_; return; }
  buf_.insert(buf_.end(), x, x + n);
  total_in_ += (long long)n;
  emit(out, false);
}

void Resampler::finish(std::vector<float> &out) {
  if (identity()) return;
  emit(out, true);
}

void Resampler::reset() {
  buf_.clear();
  buf_start_ = total_in_ = next_out_ = 0;
}

}  // namespace speechface

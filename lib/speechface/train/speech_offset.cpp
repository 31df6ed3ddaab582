#include "speechface/train/speech_offset.h"

#include <algorithm>
#include <cmath>

namespace speechface {

namespace {

constexpr double kRidge = 0.05;     // ridge weight per training frame, on standardised features

// Pearson r of a and b (0 when either is constant).
double pearson(Eigen::VectorXd a, Eigen::VectorXd b) {
  a.array() -= a.mean();
  b.array() -= b.mean();
  const double d = std::sqrt(a.squaredNorm() * b.squaredNorm());
  return d > 0 ? a.dot(b) / d : 0.0;
}

}  // namespace

bool SpeechOffset::clear() const {
  return measured && std::abs(offset()) >= kMinLag && r_best >= kMinR && r_best - r_natural >= kMargin;
}

SpeechOffset measure_speech_offset(const std::vector<Eigen::VectorXf> &features, const std::vector<double> &openness,
                                   int max_lag, int natural, int min_frames) {
  SpeechOffset out;
  out.max_lag = std::max(0, max_lag);
  out.natural = std::clamp(natural, -out.max_lag, out.max_lag);
  const int T = int(std::min(features.size(), openness.size()));
  const int K = out.max_lag;
  if (T == 0) return out;
  const int d = int(features[0].size());
  // The frames every lag can use: the same ones for each, so the lags compare.
  std::vector<int> ts;
  for (int t = K; t + K < T; ++t)
    if (std::isfinite(openness[size_t(t)])) ts.push_back(t);
  const int n = int(ts.size());
  if (n < min_frames || d == 0) return out;
  Eigen::VectorXd mu = Eigen::VectorXd::Zero(d), sd = Eigen::VectorXd::Zero(d);
  for (int t = 0; t < T; ++t) mu += features[size_t(t)].cast<double>();
  mu /= double(T);
  for (int t = 0; t < T; ++t) sd += (features[size_t(t)].cast<double>() - mu).array().square().matrix();
  sd = (sd / double(T)).cwiseSqrt().cwiseMax(1e-9);
  const int D = d + 1;  // one frame's features (neighbours too blurred the lags together), and 1
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) y(i) = openness[size_t(ts[size_t(i)])];
  const int half = n / 2;
  Eigen::MatrixXd X(n, D);
  out.r.assign(size_t(2 * K + 1), 0.0);
  out.measured = true;
  for (int lag = -K; lag <= K; ++lag) {
    for (int i = 0; i < n; ++i) {
      const Eigen::VectorXf &f = features[size_t(ts[size_t(i)] + lag)];
      X.row(i).head(d) = ((f.cast<double>() - mu).array() / sd.array()).matrix().transpose();
      X(i, d) = 1.0;
    }
    // Two folds: fitted on one half of the footage, scored on the other.
    double r = 0;
    for (int fold = 0; fold < 2; ++fold) {
      const int a0 = fold == 0 ? 0 : half, a1 = fold == 0 ? half : n;  // training rows
      const int b0 = fold == 0 ? half : 0, b1 = fold == 0 ? n : half;  // scored rows
      const auto Xa = X.middleRows(a0, a1 - a0);
      Eigen::MatrixXd A = Xa.transpose() * Xa;
      A.diagonal().head(D - 1).array() += kRidge * double(a1 - a0);  // the intercept goes free
      const Eigen::VectorXd w = A.ldlt().solve(Xa.transpose() * y.segment(a0, a1 - a0));
      r += 0.5 * pearson(X.middleRows(b0, b1 - b0) * w, y.segment(b0, b1 - b0));
    }
    out.r[size_t(lag + K)] = r;
  }
  int best = K;
  for (int k = 0; k <= 2 * K; ++k)
    if (out.r[size_t(k)] > out.r[size_t(best)]) best = k;
  out.lag = best - K;
  out.r_best = out.r[size_t(best)];
  out.r_natural = out.r[size_t(out.natural + K)];
  return out;
}

SpeechOffset measure_speech_offset(const std::vector<float> &audio, int rate, const MfccOptions &opt, int fps_n,
                                   int fps_d, const std::vector<double> &openness, double natural_s) {
  FrameFeatures ff(opt, rate, fps_n, fps_d);
  ff.push(audio.data(), audio.size());
  ff.finish();
  std::vector<Eigen::VectorXf> f;
  while (ff.frames_ready() > 0 && f.size() < openness.size()) {
    f.emplace_back(ff.dim());
    ff.pull(f.back().data());
  }
  const double fps = double(fps_n) / double(fps_d);
  return measure_speech_offset(f, openness, int(std::lround(SpeechOffset::kMaxLagS * fps)),
                               int(std::lround(natural_s * fps)), speech_offset_min_frames(fps_n, fps_d));
}

int speech_offset_min_frames(int fps_n, int fps_d) {
  return std::max(SpeechOffset::kMinFrames,
                  int(std::lround(SpeechOffset::kMinSeconds * double(fps_n) / double(fps_d))));
}

std::vector<float> shift_speech(const std::vector<float> &audio, long samples) {
  if (samples >= 0) {
    const size_t k = std::min(audio.size(), size_t(samples));
    return std::vector<float>(audio.begin() + long(k), audio.end());
  }
  std::vector<float> out(size_t(-samples), 0.0f);
  out.insert(out.end(), audio.begin(), audio.end());
  return out;
}

}  // namespace speechface

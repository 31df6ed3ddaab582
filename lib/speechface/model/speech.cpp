#include "speechface/model/speech.h"

#include <algorithm>
#include <cmath>

#include "speechface/error.h"

namespace speechface {

SpeechPipeline::SpeechPipeline(const FeatureOptions &f, const VecF &feat_mean, const VecF &feat_sd, double fps,
                               const PcaF *pca)
    : opt_(f), fd_(f.mfcc.n_ceps), k_(f.context), pca_(pca) {
  if (feat_mean.size() != fd_ || feat_sd.size() != fd_) throw Error("speech pipeline: feature statistics size");
  mean0_ = feat_mean;
  var0_ = feat_sd.array().square();
  mean_ = mean0_;
  var_ = var0_;
  alpha_ = float(1.0 - std::exp(-1.0 / (f.cmvn_time_constant_s * fps)));
  ring_.assign(size_t(fd_) * (2 * k_ + 2), 0.0f);
  a_.resize(input_dim());
  if (pca_ && (pca_->mean.size() != input_dim() || pca_->P.rows() != input_dim()))
    throw Error("speech pipeline: PCA dimension differs from the features");
}

void SpeechPipeline::push(const float *f) {
  if (ready() > 0 && !finished_) throw Error("speech pipeline: pull the ready frames before pushing more");
  const size_t slots = size_t(2 * k_ + 2);
  float *dst = &ring_[size_t(pushed_ % long(slots)) * fd_];
  if (opt_.norm == FeatureNorm::Cmvn) {
    // Running cepstral mean and variance normalisation, causal: statistics
    // include the current frame, start from the training statistics.
    for (int i = 0; i < fd_; ++i) {
      const float d = f[i] - mean_(i);
      mean_(i) += alpha_ * d;
      var_(i) += alpha_ * (d * d - var_(i));
      var_(i) = std::max(var_(i), 1e-4f * var0_(i));
      dst[i] = (f[i] - mean_(i)) / std::sqrt(var_(i));
    }
  } else {
    for (int i = 0; i < fd_; ++i) dst[i] = f[i];
  }
  ++pushed_;
}

void SpeechPipeline::finish() { finished_ = true; }

int SpeechPipeline::ready() const {
  const long avail = finished_ ? pushed_ : pushed_ - k_;
  return int(std::max(0L, avail - pulled_));
}

void SpeechPipeline::pull(float *a, float *s) {
  const size_t slots = size_t(2 * k_ + 2);
  const long n = pulled_;
  for (int j = -k_; j <= k_; ++j) {
    long idx = std::min(std::max(n + j, 0L), pushed_ - 1);
    // Frames older than the ring holds cannot be asked for: n - k >= pushed - slots.
    const float *src = &ring_[size_t(idx % long(slots)) * fd_];
    std::copy(src, src + fd_, &a_[size_t(j + k_) * fd_]);
  }
  if (a) std::copy(a_.data(), a_.data() + a_.size(), a);
  if (s && pca_) {
    // eq. (5): s = P_a^T (a - ā)
    Eigen::Map<VecF> sv(s, pca_->P.cols());
    sv.noalias() = pca_->P.transpose() * (a_ - pca_->mean);
  }
  ++pulled_;
}

void SpeechPipeline::reset() {
  mean_ = mean0_;
  var_ = var0_;
  pushed_ = pulled_ = 0;
  finished_ = false;
}

}  // namespace speechface

#include "speechface/model/speech.h"

#include <algorithm>
#include <cmath>

#include "speechface/error.h"

namespace speechface {

// The noise floor is tracked on c0 averaged over this long (seconds).
constexpr double kNoiseSmoothS = 0.2;

SpeechPipeline::SpeechPipeline(const FeatureOptions &f, const VecF &feat_mean, const VecF &feat_sd,
                               float speech_level, double fps, const PcaF *pca)
    : opt_(f), fd_(f.mfcc.n_ceps), k_(f.context), pca_(pca) {
  // Log energies are natural logs of power: 10 dB = ln(10) nats.
  const float nat_per_db = float(std::log(10.0) / 10.0);
  level0_ = level_ = speech_level;
  decay_ = float(f.level_decay_db_s / fps) * nat_per_db;
  gate_ = float(f.gate_db) * nat_per_db;
  silence_c0_ = float(std::log(f.mfcc.energy_floor));
  noise_margin_ = float(f.noise_margin_db) * nat_per_db;
  speech_margin_ = float(f.speech_margin_db) * nat_per_db;
  hold_frames_ = long(std::lround(f.speech_hold_s * fps));
  recent_c0_.assign(size_t(std::max(1.0, std::round(f.noise_window_s * fps))), 0.0f);
  raw_c0_.assign(size_t(std::max(1.0, std::round(kNoiseSmoothS * fps))), 0.0f);
  g_.resize(size_t(fd_));
  if (feat_mean.size() != fd_ || feat_sd.size() != fd_) throw Error("speech pipeline: feature statistics size");
  mean0_ = feat_mean;
  var0_ = feat_sd.array().square();
  mean_ = mean0_;
  var_ = var0_;
  alpha_ = float(1.0 - std::exp(-1.0 / (f.cmvn_time_constant_s * fps)));
  ring_.assign(size_t(fd_) * (2 * k_ + 2), 0.0f);
  gated_.assign(size_t(2 * k_ + 2), 0);
  a_.resize(input_dim());
  if (pca_ && (pca_->mean.size() != input_dim() || pca_->P.rows() != input_dim()))
    throw Error("speech pipeline: PCA dimension differs from the features");
}

void SpeechPipeline::push(const float *f, bool voiced) {
  if (ready() > 0 && !finished_) throw Error("speech pipeline: pull the ready frames before pushing more");
  const size_t slots = size_t(2 * k_ + 2);
  float *dst = &ring_[size_t(pushed_ % long(slots)) * fd_];
  bool quiet = false;
  if (opt_.level_norm || opt_.gate_db > 0) {
    // Running speech peak of c0: follows rises at once, decays slowly.
    level_ = std::max(f[0], level_ - decay_);
    // Noise floor: the minimum of c0 averaged over kNoiseSmoothS. A raw
    // minimum sits at the quietest dip of a fluctuating room noise, so the
    // noise's ordinary frames would read as speech; a stationary floor
    // (white noise) has the same minimum either way.
    raw_c0_[size_t(n_c0_ % long(raw_c0_.size()))] = f[0];
    const long nraw = std::min<long>(n_c0_ + 1, long(raw_c0_.size()));
    float avg = 0;
    for (long i = 0; i < nraw; ++i) avg += raw_c0_[size_t(i)];
    avg /= float(nraw);
    recent_c0_[size_t(n_c0_ % long(recent_c0_.size()))] = avg;
    ++n_c0_;
    float floor_c0 = avg;
    const long have = std::min<long>(n_c0_, long(recent_c0_.size()));
    for (long i = 0; i < have; ++i) floor_c0 = std::min(floor_c0, recent_c0_[size_t(i)]);
    std::copy(f, f + fd_, g_.begin());
    const bool noisy = have >= 3 && floor_c0 > silence_c0_ + 1.0f;  // a floor above digital silence
    if (!noisy || f[0] >= floor_c0 + speech_margin_) since_speech_ = 0;
    else ++since_speech_;
    // Digital silence (c0 within 1 nat of the MFCC energy floor: a muted
    // input sends zeros) is silence however long it lasts; the gate alone
    // would let it through once the decaying peak had come down to it.
    const bool digital = f[0] < silence_c0_ + 1.0f;
    quiet = !voiced || digital || f[0] < level_ - gate_ || (noisy && f[0] < floor_c0 + noise_margin_) ||
            (noisy && hold_frames_ > 0 && since_speech_ > hold_frames_);
    if (opt_.gate_db > 0 && quiet) {
      // Below the gate: the features of digital silence (c0 at the floor, a flat spectrum).
      std::fill(g_.begin(), g_.end(), 0.0f);
      g_[0] = silence_c0_;
    } else if (opt_.level_norm) {
      g_[0] = f[0] - level_ + level0_;
    }
    f = g_.data();
  }
  // Running cepstral mean and variance normalisation, causal: the statistics
  // include the current frame and start from the training statistics.
  auto running_cmvn = [&]() {
    for (int i = 0; i < fd_; ++i) {
      const float d = f[i] - mean_(i);
      mean_(i) += alpha_ * d;
      var_(i) += alpha_ * (d * d - var_(i));
      var_(i) = std::max(var_(i), 1e-4f * var0_(i));
      dst[i] = (f[i] - mean_(i)) / std::sqrt(var_(i));
    }
  };
  if (opt_.norm == FeatureNorm::Cmvn) {
    running_cmvn();
  } else if (opt_.norm == FeatureNorm::SpeechCmvn) {
    // Speech-only: the statistics start from the training speech's and move
    // on speech frames only. A pause keeps them, and is normalised with the
    // training statistics, so every speaker's silence looks like the training
    // silence.
    if (quiet && opt_.gate_db > 0) {
      for (int i = 0; i < fd_; ++i) dst[i] = (f[i] - mean0_(i)) / std::sqrt(var0_(i));
    } else {
      running_cmvn();
    }
  } else {
    for (int i = 0; i < fd_; ++i) dst[i] = f[i];
  }
  gated_[size_t(pushed_ % long(slots))] = char(quiet && opt_.gate_db > 0);
  ++pushed_;
}

void SpeechPipeline::finish() { finished_ = true; }

int SpeechPipeline::ready() const {
  const long avail = finished_ ? pushed_ : pushed_ - k_;
  return int(std::max(0L, avail - pulled_));
}

bool SpeechPipeline::pull(float *a, float *s) {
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
  const bool gated = gated_[size_t(std::min(n, pushed_ - 1) % long(slots))] != 0;
  ++pulled_;
  return gated;
}

void SpeechPipeline::reset() {
  level_ = level0_;
  n_c0_ = 0;
  since_speech_ = 0;
  mean_ = mean0_;
  var_ = var0_;
  pushed_ = pulled_ = 0;
  finished_ = false;
}

}  // namespace speechface

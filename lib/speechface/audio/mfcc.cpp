#include "speechface/audio/mfcc.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>

#include <fftw3.h>

#include "speechface/error.h"

namespace speechface {

namespace {
std::mutex &fftw_planner_mutex() {
  // FFTW's planner is not thread-safe; fftwf_execute* is.
  static std::mutex m;
  return m;
}
double hz_to_mel(double f) { return 2595.0 * std::log10(1.0 + f / 700.0); }  // HTK
}  // namespace

std::string MfccOptions::to_string() const {
  std::ostringstream s;
  s << "analysis_rate=" << analysis_rate << " window_s=" << window_s << " preemphasis=" << preemphasis << " n_mels=" << n_mels
    << " fmin_hz=" << fmin_hz << " fmax_hz=" << fmax_hz << " n_ceps=" << n_ceps
    << " lifter=" << lifter << " use_energy=" << (use_energy ? 1 : 0)
    << " energy_floor=" << energy_floor << " mel=htk window=hamming";
  return s.str();
}

void MfccOptions::validate() const {
  auto bad = [](const char *f, const char *why) {
    throw Error(std::string("MFCC option ") + f + ": " + why);
  };
  if (analysis_rate < 8000 || analysis_rate > 96000) bad("analysis_rate", "must be in [8000, 96000] Hz");
  if (analysis_rate < 2.0 * fmax_hz) bad("fmax_hz", "must be at most half the analysis rate");
  if (!(window_s >= 0.005 && window_s <= 0.2)) bad("window_s", "must be in [0.005, 0.2] s");
  if (!(preemphasis >= 0.0 && preemphasis < 1.0)) bad("preemphasis", "must be in [0, 1)");
  if (n_mels < 4 || n_mels > 128) bad("n_mels", "must be in [4, 128]");
  if (!(fmin_hz >= 0.0 && fmax_hz > fmin_hz + 100.0)) bad("fmin_hz/fmax_hz", "need 0 <= fmin < fmax - 100");
  if (n_ceps < 2 || n_ceps > n_mels) bad("n_ceps", "must be in [2, n_mels]");
  if (!(lifter >= 0.0 && lifter <= 100.0)) bad("lifter", "must be in [0, 100]");
  if (!(energy_floor > 0.0 && energy_floor < 1.0)) bad("energy_floor", "must be in (0, 1)");
}

struct Mfcc::Impl {
  float *in = nullptr;
  fftwf_complex *out = nullptr;
  fftwf_plan plan = nullptr;
  std::vector<float> hamming;
  std::vector<float> frame;
  std::vector<float> power;
  // Filterbank as (first bin, weights) per mel band.
  std::vector<int> fb_first;
  std::vector<std::vector<float>> fb_w;
  std::vector<float> logmel;
  std::vector<float> dct;  // n_ceps x n_mels, row-major
  std::vector<float> lift;
  // A band's power from the spectrum: its first bin, and per bin
  // 1 / |1 - k e^-jw|^2, which undoes the pre-emphasis.
  struct Band {
    int first = 0;
    std::vector<float> w;
    double power = 0;
    // [lo, hi] Hz at this rate and FFT size, pre-emphasis k.
    void set(double lo, double hi, int rate, int nfft, double pk) {
      first = -1;
      w.clear();
      for (int k = 0; k < nfft / 2 + 1; ++k) {
        const double f = double(k) * rate / nfft;
        if (f < lo || f > hi) continue;
        if (first < 0) first = k;
        const double om = 2.0 * M_PI * f / rate;
        w.push_back(float(1.0 / std::max(1e-6, 1.0 + pk * pk - 2.0 * pk * std::cos(om))));
      }
      if (first < 0) first = 0;
    }
    void sum(const std::vector<float> &spectrum) {
      power = 0;
      for (size_t i = 0; i < w.size(); ++i) power += double(w[i]) * spectrum[size_t(first) + i];
    }
  };
  Band band;   // the voice band, kBandLoHz-kBandHiHz (band_power)
  Band drive;  // the drive band, [drive low edge, kBandHiHz] (drive_power)
};

Mfcc::Mfcc(const MfccOptions &opt, int sample_rate) : opt_(opt), rate_(sample_rate) {
  opt_.validate();
  if (sample_rate < 8000 || sample_rate > 384000)
    throw Error("audio rate " + std::to_string(sample_rate) + " Hz is outside [8000, 384000]");
  if (sample_rate < 2.0 * opt_.fmax_hz)
    throw Error("audio rate " + std::to_string(sample_rate) + " Hz cannot carry the model's fmax of " +
                std::to_string(int(opt_.fmax_hz)) + " Hz; resample to at least " +
                std::to_string(int(std::ceil(2 * opt_.fmax_hz))) + " Hz");
  win_len_ = std::max(16, int(std::lround(opt_.window_s * sample_rate)));
  nfft_ = 1;
  while (nfft_ < win_len_) nfft_ *= 2;
  impl_ = std::make_unique<Impl>();
  Impl &m = *impl_;
  {
    std::lock_guard<std::mutex> lock(fftw_planner_mutex());
    m.in = fftwf_alloc_real(nfft_);
    m.out = fftwf_alloc_complex(nfft_ / 2 + 1);
    // No SIMD codelets. The planner picks SSE, AVX or AVX-512 ones by the CPU,
    // and by the buffers' alignment, and each rounds differently: on an
    // AVX-512 machine the same samples gave MFCCs that differed in the last
    // bits from frame to frame (test_synth_parts' held sound drew a frame
    // unlike the one before), and models differed between machines. A
    // 512-point transform a frame costs microseconds either way.
    m.plan = fftwf_plan_dft_r2c_1d(nfft_, m.in, m.out, FFTW_ESTIMATE | FFTW_NO_SIMD);
  }
  if (!m.in || !m.out || !m.plan) throw Error("FFTW could not plan a " + std::to_string(nfft_) + "-point FFT");
  m.hamming.resize(win_len_);
  for (int i = 0; i < win_len_; ++i)
    m.hamming[i] = float(0.54 - 0.46 * std::cos(2.0 * M_PI * i / (win_len_ - 1)));
  m.frame.resize(win_len_);
  const int nbins = nfft_ / 2 + 1;
  m.power.resize(nbins);
  m.band.set(kBandLoHz, kBandHiHz, rate_, nfft_, opt_.preemphasis);
  m.drive.set(kDriveLoHz, kBandHiHz, rate_, nfft_, opt_.preemphasis);
  // Mel filterbank: n_mels triangles equally spaced on the HTK mel scale
  // between fmin and fmax, unit peak, evaluated at each FFT bin's frequency.
  const double mlo = hz_to_mel(opt_.fmin_hz), mhi = hz_to_mel(opt_.fmax_hz);
  const double dm = (mhi - mlo) / (opt_.n_mels + 1);
  m.fb_first.resize(opt_.n_mels);
  m.fb_w.resize(opt_.n_mels);
  for (int b = 0; b < opt_.n_mels; ++b) {
    const double left = mlo + b * dm, centre = left + dm, right = centre + dm;
    int first = -1;
    std::vector<float> w;
    for (int k = 0; k < nbins; ++k) {
      const double mel = hz_to_mel(double(k) * rate_ / nfft_);
      double v = 0.0;
      if (mel > left && mel < right) v = mel <= centre ? (mel - left) / dm : (right - mel) / dm;
      if (v > 0.0) {
        if (first < 0) first = k;
        w.resize(k - first + 1, 0.0f);
        w[k - first] = float(v);
      }
    }
    if (first < 0)
      throw Error("mel band " + std::to_string(b) + " holds no FFT bin at " + std::to_string(rate_) +
                  " Hz; use fewer mel bands or a longer window");
    m.fb_first[b] = first;
    m.fb_w[b] = std::move(w);
  }
  m.logmel.resize(opt_.n_mels);
  m.dct.resize(size_t(opt_.n_ceps) * opt_.n_mels);
  for (int c = 0; c < opt_.n_ceps; ++c) {
    const double scale = c == 0 ? std::sqrt(1.0 / opt_.n_mels) : std::sqrt(2.0 / opt_.n_mels);
    for (int b = 0; b < opt_.n_mels; ++b)
      m.dct[size_t(c) * opt_.n_mels + b] = float(scale * std::cos(M_PI * c * (b + 0.5) / opt_.n_mels));
  }
  m.lift.resize(opt_.n_ceps);
  for (int c = 0; c < opt_.n_ceps; ++c)
    m.lift[c] = opt_.lifter > 0 ? float(1.0 + 0.5 * opt_.lifter * std::sin(M_PI * c / opt_.lifter)) : 1.0f;
}

Mfcc::~Mfcc() {
  if (!impl_) return;
  std::lock_guard<std::mutex> lock(fftw_planner_mutex());
  if (impl_->plan) fftwf_destroy_plan(impl_->plan);
  if (impl_->in) fftwf_free(impl_->in);
  if (impl_->out) fftwf_free(impl_->out);
}

void Mfcc::compute(const float *window, float *out) {
  Impl &m = *impl_;
  // Pre-emphasis inside the window (the first sample is emphasised against itself).
  const float k = float(opt_.preemphasis);
  double energy = 0.0;
  for (int i = win_len_ - 1; i >= 0; --i) {
    const float prev = i > 0 ? window[i - 1] : window[0];
    const float v = window[i] - k * prev;
    m.frame[i] = v;
    energy += double(v) * v;
  }
  for (int i = 0; i < win_len_; ++i) m.in[i] = m.frame[i] * m.hamming[i];
  for (int i = win_len_; i < nfft_; ++i) m.in[i] = 0.0f;
  fftwf_execute(m.plan);
  // Power per sample of the window (|X|^2 / N) and mean-square energy, so that
  // features barely depend on the sample rate.
  const int nbins = nfft_ / 2 + 1;
  const float inv_n = 1.0f / float(win_len_);
  for (int b = 0; b < nbins; ++b) m.power[b] = (m.out[b][0] * m.out[b][0] + m.out[b][1] * m.out[b][1]) * inv_n;
  energy /= win_len_;
  m.band.sum(m.power);
  m.drive.sum(m.power);
  const double floor = opt_.energy_floor;
  for (int b = 0; b < opt_.n_mels; ++b) {
    double e = 0.0;
    const std::vector<float> &w = m.fb_w[b];
    const float *p = &m.power[m.fb_first[b]];
    for (size_t i = 0; i < w.size(); ++i) e += double(w[i]) * p[i];
    m.logmel[b] = float(std::log(std::max(e, floor)));
  }
  for (int c = 0; c < opt_.n_ceps; ++c) {
    double v = 0.0;
    const float *row = &m.dct[size_t(c) * opt_.n_mels];
    for (int b = 0; b < opt_.n_mels; ++b) v += double(row[b]) * m.logmel[b];
    out[c] = float(v * m.lift[c]);
  }
  if (opt_.use_energy) out[0] = float(std::log(std::max(energy, floor)));
}

// ---------------------------------------------------------------------------

static int checked_rate(int r) {
  if (r < 8000 || r > 384000) throw Error("audio rate " + std::to_string(r) + " Hz is outside [8000, 384000]");
  return r;
}

FrameFeatures::FrameFeatures(const MfccOptions &opt, int input_rate, int fps_n, int fps_d)
    : mfcc_(opt, opt.analysis_rate), resampler_(checked_rate(input_rate), opt.analysis_rate), in_rate_(input_rate),
      fps_n_(fps_n), fps_d_(fps_d) {
  if (fps_n <= 0 || fps_d <= 0 || double(fps_n) / fps_d > 1000.0 || double(fps_n) / fps_d < 1.0)
    throw Error("frame rate " + std::to_string(fps_n) + "/" + std::to_string(fps_d) + " is outside [1, 1000] fps");
  half_ = mfcc_.window_length() / 2;
  back_ = half_;
  window_.resize(mfcc_.window_length());
  ring_.reserve(size_t(mfcc_.window_length()) + size_t(opt.analysis_rate));
  resampled_.reserve(size_t(opt.analysis_rate));
}

int FrameFeatures::lookahead_samples() const {
  const int win_end = mfcc_.window_length() - half_;  // analysis samples past the centre
  return int(std::ceil(double(win_end) * in_rate_ / mfcc_.sample_rate())) + resampler_.half_width() + 1;
}

long long FrameFeatures::frame_centre(long n) const {
  // t_n = n * fps_d / fps_n seconds; exact integer arithmetic, rounded to nearest.
  const long long num = (long long)n * fps_d_ * mfcc_.sample_rate();
  return (num + fps_n_ / 2) / fps_n_;
}

size_t FrameFeatures::push(const float *samples, size_t n) {
  size_t fixed = 0;
  // Sanitise in blocks into a scratch buffer, then resample into the ring.
  float block[1024];
  for (size_t i = 0; i < n;) {
    const size_t m = std::min<size_t>(1024, n - i);
    for (size_t k = 0; k < m; ++k) {
      float v = samples[i + k];
      if (!std::isfinite(v)) { v = 0.0f; ++fixed; }
      else if (v > 1.0f) { v = 1.0f; ++fixed; }
      else if (v < -1.0f) { v = -1.0f; ++fixed; }
      block[k] = v;
    }
    resampled_.clear();
    resampler_.push(block, m, resampled_);
    if (vad_) vad_->push(resampled_.data(), resampled_.size());
    ring_.insert(ring_.end(), resampled_.begin(), resampled_.end());
    total_an_ += (long long)resampled_.size();
    i += m;
  }
  total_in_ += (long long)n;
  return fixed;
}

void FrameFeatures::finish() {
  if (finished_) return;
  resampled_.clear();
  resampler_.finish(resampled_);
  if (vad_) vad_->push(resampled_.data(), resampled_.size());
  ring_.insert(ring_.end(), resampled_.begin(), resampled_.end());
  total_an_ += (long long)resampled_.size();
  finished_ = true;
}

long FrameFeatures::frames_ready() const {
  // Frame n is ready when its window end (centre - half + len) is inside the input,
  // or, after finish(), when its time is not past the last sample.
  long ready = 0;
  if (finished_) {
    // frames with t_n < duration  ->  n < total_in * fps / rate
    const long long num = total_in_ * fps_n_;
    const long long den = (long long)fps_d_ * in_rate_;
    const long nframes = long((num + den - 1) / den);
    ready = nframes - next_frame_;
  } else {
    const long long avail = total_an_ - (mfcc_.window_length() - half_);  // last centre we can analyse
    if (avail < 0) return 0;
    // largest n with frame_centre(n) <= avail
    long n = long((long double)avail * fps_n_ / ((long double)fps_d_ * mfcc_.sample_rate())) + 1;
    while (n >= 0 && frame_centre(n) > avail) --n;
    ready = n + 1 - next_frame_;
  }
  return ready > 0 ? ready : 0;
}

double Mfcc::band_power() const { return impl_->band.power; }
double Mfcc::drive_power() const { return impl_->drive.power; }

void Mfcc::set_drive_low_hz(double hz) {
  if (!(hz >= 50 && hz < kBandHiHz))
    throw Error("drive band: the low edge must be in [50, " + std::to_string(int(kBandHiHz)) + ") Hz, got " +
                std::to_string(hz));
  impl_->drive.set(hz, kBandHiHz, rate_, nfft_, opt_.preemphasis);
}

void FrameFeatures::read_ring(long long from, int n, float *dst) const {
  for (int i = 0; i < n; ++i) {
    const long long idx = from + i - ring_start_;
    dst[i] = (idx >= 0 && idx < (long long)ring_.size()) ? ring_[size_t(idx)] : 0.0f;
  }
}

void FrameFeatures::pull(float *out) {
  const int len = mfcc_.window_length();
  const long long start = frame_centre(next_frame_) - half_;
  read_ring(start, len, window_.data());
  mfcc_.compute(window_.data(), out);
  if (pitch_) {  // the span that ends where the MFCC window does
    const int span = pitch_->span();
    read_ring(start + len - span, span, pitch_window_.data());
    pitch_hz_ = pitch_->estimate(pitch_window_.data());
  }
  if (vad_) {
    const long long c = frame_centre(next_frame_), ms = mfcc_.sample_rate() / 1000;
    voiced_ = vad_->voiced(c - 20 * ms, c + 10 * ms, start + len);  // blocks complete when the frame is
    vad_->forget_before(frame_centre(next_frame_ + 1) - 20 * ms);
  }
  ++next_frame_;
  // Drop samples no later frame can need (memmove within reserved capacity).
  const long long keep_from = frame_centre(next_frame_) - back_;
  const long long drop = keep_from - ring_start_;
  if (drop > 0) {
    const size_t d = size_t(std::min<long long>(drop, (long long)ring_.size()));
    ring_.erase(ring_.begin(), ring_.begin() + long(d));
    ring_start_ += (long long)d;
  }
}

void FrameFeatures::set_voice_activity(int level) {
  if (total_in_ > 0) throw Error("voice activity detection must be set before any audio");
  vad_.reset();
  voiced_ = true;
  if (level > 0) vad_ = std::make_unique<VoiceActivity>(level, mfcc_.sample_rate());
}

void FrameFeatures::set_pitch(bool on) {
  if (total_in_ > 0) throw Error("the pitch must be set before any audio");
  pitch_.reset();
  pitch_hz_ = 0;
  back_ = half_;
  if (!on) return;
  pitch_ = std::make_unique<Pitch>(mfcc_.sample_rate());
  pitch_window_.assign(size_t(pitch_->span()), 0.0f);
  back_ = std::max(half_, pitch_->span() - (mfcc_.window_length() - half_));
  ring_.reserve(size_t(back_) + size_t(mfcc_.window_length()) + size_t(mfcc_.sample_rate()));
}

void FrameFeatures::reset() {
  resampler_.reset();
  if (vad_) vad_->reset();
  voiced_ = true;
  pitch_hz_ = 0;
  total_an_ = 0;
  ring_.clear();
  ring_start_ = 0;
  total_in_ = 0;
  next_frame_ = 0;
  finished_ = false;
}

}  // namespace speechface

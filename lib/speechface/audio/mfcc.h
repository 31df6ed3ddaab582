// speechface: frame-synchronous mel-frequency cepstral coefficients.
//
// One feature vector per video frame: frame n of a stream at `fps` frames per
// second is analysed with a window centred on its presentation time t_n = n/fps
// (samples before the start of the stream count as zeros). The hop is
// therefore exactly 1/fps (40 ms at 25 fps, the paper's section 2).
//
// Mel convention: HTK, mel(f) = 2595 log10(1 + f/700); triangular filters with
// unit peak (not area-normalised) on the power spectrum; natural log of the
// filter energies, floored; DCT-II with orthonormal scaling; sinusoidal lifter
// 1 + (L/2) sin(pi n / L). The energy term, when kept, replaces c0 by the
// natural log of the window's mean-square energy (after pre-emphasis, before
// windowing), as HTK does with ENERGY. The power spectrum is |X_k|^2 / N (N =
// window length) and the energy a mean, so features computed at different
// sample rates agree closely: any rate >= 2 fmax is analysed natively. These are the conventions of HTK and of
// kaldi-native-fbank's defaults (except that we keep the Hamming window).
//
// Thread safety: an Mfcc object is used by one thread at a time; creating and
// destroying objects from several threads is safe (FFTW planning is serialised
// internally).
#pragma once

#include <cmath>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "speechface/audio/pitch.h"
#include "speechface/audio/resampler.h"
#include "speechface/audio/vad.h"

namespace speechface {

// The voice band, whose level eases quiet speech toward the rest pose
// (SynthOptions::quiet_rest), and the upper voice band's default low edge
// (SynthOptions::drive_low_hz), whose level drives the mouth's opening
// (SynthOptions::energy_drive); both bands end at kBandHiHz.
constexpr double kBandLoHz = 300.0, kBandHiHz = 3000.0;
constexpr double kDriveLoHz = 1000.0;

struct MfccOptions {
  int analysis_rate = 16000;   // Hz; input at any other rate is resampled to it first
  double window_s = 0.025;     // analysis window length, seconds (Hamming)
  double preemphasis = 0.97;   // y[n] = x[n] - k x[n-1] inside the window; 0 = off
  int n_mels = 26;             // triangular mel filters
  double fmin_hz = 20.0;       // lowest filter edge
  double fmax_hz = 7600.0;     // highest filter edge (needs sample rate >= 2 fmax)
  int n_ceps = 13;             // cepstra kept, c0..c(n_ceps-1)
  double lifter = 22.0;        // sinusoidal lifter L; 0 = off
  bool use_energy = true;      // replace c0 by log frame energy (HTK ENERGY)
  double energy_floor = 1e-10; // floor of energies before the log (full-scale = 1.0 amplitude)

  std::string to_string() const;
  // Throws Error if a value is out of range (names the field).
  void validate() const;
};

class Mfcc {
public:
  // in: options, the input sample rate (Hz). Throws Error when the rate cannot
  // carry fmax (rate < 2 fmax) or is outside [8000, 384000].
  Mfcc(const MfccOptions &opt, int sample_rate);
  ~Mfcc();
  Mfcc(const Mfcc &) = delete;
  Mfcc &operator=(const Mfcc &) = delete;

  int sample_rate() const { return rate_; }
  int window_length() const { return win_len_; }  // samples
  int dim() const { return opt_.n_ceps; }
  const MfccOptions &options() const { return opt_; }

  // in: win_len_ samples of audio (full scale = +-1). out: dim() coefficients.
  // Allocation-free.
  void compute(const float *window, float *out);
  // The last window's power in the voice band (kBandLoHz-kBandHiHz, the
  // Hamming-windowed spectrum with the pre-emphasis undone), in the units of
  // the filter energies.
  double band_power() const;
  // The same for the drive band, [drive low edge, kBandHiHz] (kDriveLoHz
  // unless set_drive_low_hz changed it).
  double drive_power() const;
  // Sets the drive band's low edge, in [50, kBandHiHz). Allocates: call
  // before computing. Throws Error out of range.
  void set_drive_low_hz(double hz);

private:
  MfccOptions opt_;
  int rate_;
  int win_len_;
  int nfft_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Streaming, frame-synchronous feature extractor: push samples (at any rate in
// [8000, 384000] Hz; they are resampled to the analysis rate) in any amounts,
// pull one feature vector per video frame. Frame n needs the samples up to
// t_n + window/2 (+ the resampler's half width), its latency.
class FrameFeatures {
public:
  // fps as a fraction fps_n/fps_d (25/1, 30000/1001, ...).
  FrameFeatures(const MfccOptions &opt, int input_rate, int fps_n, int fps_d);

  int dim() const { return mfcc_.dim(); }
  int input_rate() const { return in_rate_; }
  // Input samples the extractor must see beyond a frame's time before that
  // frame is ready.
  int lookahead_samples() const;

  // Appends samples; non-finite values are replaced by 0 and values are clipped
  // to [-1, 1]. Returns the number of samples that needed sanitising.
  size_t push(const float *samples, size_t n);
  // Marks the end of the input: the remaining frames up to the last sample's
  // time become ready (the window is zero-padded past the end).
  void finish();
  bool finished() const { return finished_; }
  // Number of frames that can be pulled now.
  long frames_ready() const;
  // Computes the next frame's features into out (dim() values). Requires
  // frames_ready() > 0.
  void pull(float *out);
  // The RMS amplitude of the voice band in the frame last pulled.
  double band_rms() const { return std::sqrt(mfcc_.band_power()); }
  // The same for the drive band (Mfcc::drive_power).
  double drive_rms() const { return std::sqrt(mfcc_.drive_power()); }
  void set_drive_low_hz(double hz) { mfcc_.set_drive_low_hz(hz); }
  // Voice activity detection (audio/vad.h) at level 1-4, or 0 for none (the
  // default). Call before pushing audio.
  void set_voice_activity(int level);
  // Whether the detector found voice within [t - 20 ms, t + 10 ms] of the
  // frame last pulled; always true without a detector.
  bool voiced() const { return voiced_; }
  // The voice's pitch (audio/pitch.h) in each frame pulled, over the span
  // that ends where the frame's MFCC window does (no more look-ahead). Off by
  // default; call before pushing audio.
  void set_pitch(bool on);
  // The F0 in Hz of the frame last pulled; 0 when no period is clear or the
  // pitch is off.
  double pitch_hz() const { return pitch_hz_; }
  long next_frame() const { return next_frame_; }
  // Forgets all audio; the next sample pushed is at time 0 of a new stream.
  void reset();
  // Total input samples consumed so far.
  long long samples_in() const { return total_in_; }

private:
  long long frame_centre(long n) const;  // analysis-rate sample index of frame n's time
  // n analysis-rate samples from absolute index `from` into dst; 0 outside what the ring holds.
  void read_ring(long long from, int n, float *dst) const;
  Mfcc mfcc_;
  Resampler resampler_;
  std::unique_ptr<VoiceActivity> vad_;
  bool voiced_ = true;
  std::unique_ptr<Pitch> pitch_;
  std::vector<float> pitch_window_;
  double pitch_hz_ = 0;
  int back_;  // analysis samples before a frame's centre that its analysis reads
  int in_rate_;
  std::vector<float> resampled_;
  int fps_n_, fps_d_;
  int half_;
  std::vector<float> ring_;   // holds the most recent samples
  long long ring_start_ = 0;  // absolute index of ring_[0]
  std::vector<float> window_;
  long long total_in_ = 0;   // input samples
  long long total_an_ = 0;   // analysis-rate samples
  long next_frame_ = 0;
  bool finished_ = false;
};

}  // namespace speechface

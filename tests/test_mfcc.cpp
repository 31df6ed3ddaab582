// MFCC against the independent reference of tests/mfcc_reference.py, and the
// frame-synchronous streaming contract.
#include <fstream>
#include <sstream>

#include "check.h"
#include "speechface/audio/mfcc.h"
#include "speechface/audio/pitch.h"
#include "speechface/error.h"
#include "speechface/stats/cluster.h"

#ifndef TEST_DATA_DIR
#define TEST_DATA_DIR "."
#endif

using namespace speechface;

static std::vector<float> signal(int n, int rate) {
  std::vector<float> out(static_cast<size_t>(n));
  uint64_t state = 12345;
  for (int i = 0; i < n; ++i) {
    const double t = double(i) / rate;
    state = (1103515245ull * state + 12345ull) % 2147483648ull;
    const double noise = (double(state) / 2147483648.0 - 0.5) * 0.05;
    double x = 0.3 * std::sin(2 * M_PI * 220 * t) + 0.2 * std::sin(2 * M_PI * 1375 * t);
    x += 0.1 * std::sin(2 * M_PI * (300 * t + 2000 * t * t)) + noise;
    out[size_t(i)] = float(x * (0.2 + 0.8 * std::min(1.0, t / 0.15)));
  }
  return out;
}

static std::vector<std::vector<float>> features(const std::vector<float> &x, int rate, size_t chunk, bool finish) {
  FrameFeatures ff(MfccOptions{}, rate, 25, 1);
  std::vector<std::vector<float>> out;
  Rng rng(4);
  for (size_t i = 0; i < x.size();) {
    const size_t n = chunk ? chunk : 1 + size_t(rng.uniform() * 3000);
    const size_t m = std::min(n, x.size() - i);
    ff.push(x.data() + i, m);
    i += m;
    while (ff.frames_ready() > 0) { out.emplace_back(size_t(ff.dim())); ff.pull(out.back().data()); }
  }
  if (finish) {
    ff.finish();
    while (ff.frames_ready() > 0) { out.emplace_back(size_t(ff.dim())); ff.pull(out.back().data()); }
  }
  return out;
}

TEST(mfcc_matches_the_independent_reference) {
  std::ifstream f(std::string(TEST_DATA_DIR) + "/mfcc_reference.txt");
  CHECK(bool(f));
  std::string line;
  std::vector<std::vector<double>> ref;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    int frame;
    s >> frame;
    std::vector<double> v;
    double x;
    while (s >> x) v.push_back(x);
    ref.push_back(v);
  }
  CHECK(ref.size() == 8);
  const int rate = 16000;
  const std::vector<float> x = signal(rate * 9 / 25, rate);
  const auto got = features(x, rate, 0, false);
  CHECK(got.size() >= ref.size());
  double worst = 0;
  for (size_t n = 0; n < ref.size() && n < got.size(); ++n)
    for (size_t c = 0; c < ref[n].size(); ++c) {
      const double d = std::abs(got[n][c] - ref[n][c]) / (1.0 + std::abs(ref[n][c]));
      worst = std::max(worst, d);
    }
  std::printf("  worst relative difference from the reference: %.2e\n", worst);
  CHECK(worst < 2e-3);
}

TEST(features_do_not_depend_on_buffer_sizes) {
  const std::vector<float> x = signal(16000, 16000);
  const auto a = features(x, 16000, 1, true), b = features(x, 16000, 4096, true), c = features(x, 16000, 0, true);
  CHECK(a.size() == 25 && b.size() == 25 && c.size() == 25);
  CHECK(a == b);
  CHECK(a == c);
}

TEST(one_frame_per_started_frame_period) {
  for (int n : {16000, 16001, 16640, 15999}) {
    const auto f = features(std::vector<float>(size_t(n), 0.01f), 16000, 0, true);
    CHECK(int(f.size()) == (n * 25 + 15999) / 16000);
  }
}

TEST(window_is_centred_on_the_frame_time) {
  std::vector<float> x(32000, 0.0f);
  for (int i = -40; i <= 40; ++i) x[size_t(16000 + i)] = 0.9f;  // a click at t = 1.0 s
  const auto f = features(x, 16000, 0, true);
  size_t best = 0;
  for (size_t n = 0; n < f.size(); ++n)
    if (f[n][0] > f[best][0]) best = n;
  CHECK(best == 25);
}

// Band-limited content below 7.6 kHz in every mel band, amplitude-modulated.
static std::vector<float> tones(int n, int rate) {
  std::vector<float> out(static_cast<size_t>(n));
  const double f[] = {180, 420, 760, 1250, 1900, 2700, 3600, 4700, 5900, 6800};
  for (int i = 0; i < n; ++i) {
    const double t = double(i) / rate;
    double x = 0;
    for (int k = 0; k < 10; ++k) x += 0.05 * std::sin(2 * M_PI * f[k] * t + k) * (1 + 0.8 * std::sin(2 * M_PI * (1.3 + 0.7 * k) * t));
    out[size_t(i)] = float(x);
  }
  return out;
}

TEST(features_barely_depend_on_the_sample_rate) {
  double diff = 0, spread = 0;
  const auto a = features(tones(16000, 16000), 16000, 0, true);
  const auto b = features(tones(48000, 48000), 48000, 0, true);
  const auto c = features(tones(22050, 22050), 22050, 0, true);
  CHECK(a.size() == b.size());
  for (size_t n = 1; n < std::min(a.size(), b.size()); ++n)
    for (size_t k = 0; k < a[n].size(); ++k) {
      diff += std::abs(a[n][k] - b[n][k]) + std::abs(a[n][k] - c[n][k]);
      spread += std::abs(a[n][k] - a[n - 1][k]) * 2;  // frame-to-frame change, as a scale
    }
  std::printf("  rate difference %.3f vs frame-to-frame change %.3f\n", diff, spread);
  CHECK(diff < 0.01 * spread);
}

TEST(bad_rates_and_options_are_rejected) {
  CHECK_THROWS_WITH(Mfcc(MfccOptions{}, 8000), "resample to at least");
  CHECK_THROWS_WITH(Mfcc(MfccOptions{}, 1000000), "outside");
  MfccOptions o;
  o.n_ceps = 40;
  CHECK_THROWS_WITH(Mfcc(o, 16000), "n_ceps");
  CHECK_THROWS_WITH(FrameFeatures(MfccOptions{}, 16000, 0, 1), "frame rate");
}

TEST(nan_and_clipping_are_sanitised) {
  FrameFeatures ff(MfccOptions{}, 16000, 25, 1);
  std::vector<float> x(16000, 0.1f);
  x[100] = NAN; x[200] = INFINITY; x[300] = 5.0f;
  CHECK(ff.push(x.data(), x.size()) == 3);
  ff.finish();
  std::vector<float> f(size_t(ff.dim()));
  bool finite = true;
  while (ff.frames_ready() > 0) {
    ff.pull(f.data());
    for (float v : f) finite = finite && std::isfinite(v);
  }
  CHECK(finite);
}

// The voice band (300-3000 Hz) and the drive band (1000-3000 Hz by default):
// a tone's power lands in the bands that hold it, with the pre-emphasis undone
// (a tone inside a band gives the same power whatever its frequency).
TEST(voice_and_drive_bands_hold_their_tones) {
  auto powers = [](double hz, double low) {
    Mfcc m(MfccOptions{}, 16000);
    if (low > 0) m.set_drive_low_hz(low);
    std::vector<float> w(size_t(m.window_length()));
    for (size_t i = 0; i < w.size(); ++i) w[i] = float(0.1 * std::sin(2 * M_PI * hz * double(i) / 16000));
    std::vector<float> out(size_t(m.dim()));
    m.compute(w.data(), out.data());
    return std::make_pair(m.band_power(), m.drive_power());
  };
  const auto low = powers(500, 0), high = powers(2000, 0), below = powers(150, 0), moved = powers(500, 300);
  std::printf("  500 Hz: voice %.3g drive %.3g; 2 kHz: %.3g %.3g; 150 Hz: %.3g %.3g; 500 Hz, drive from 300 Hz: %.3g\n",
              low.first, low.second, high.first, high.second, below.first, below.second, moved.second);
  CHECK(low.second < 0.01 * low.first);        // 500 Hz: voice band only
  CHECK(std::abs(high.second - high.first) < 1e-3 * high.first);  // 2 kHz: both, the same
  CHECK(std::abs(high.first - low.first) < 0.1 * low.first);      // flat across the band
  CHECK(below.first < 0.01 * low.first && below.second < 0.01 * low.first);
  CHECK(std::abs(moved.second - low.first) < 1e-3 * low.first);   // the edge moved down takes 500 Hz in
  Mfcc m(MfccOptions{}, 16000);
  CHECK_THROWS_WITH(m.set_drive_low_hz(3000), "drive band");
  CHECK_THROWS_WITH(m.set_drive_low_hz(NAN), "drive band");
}

// A voiced sound: harmonics of f0 falling 6 dB an octave (a glottal source's
// tilt), with a slow vibrato of ±1 %, as a voice holds a vowel.
static std::vector<float> voiced(double f0, double seconds, int rate) {
  std::vector<float> out(size_t(seconds * rate));
  double phase = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    const double t = double(i) / rate, f = f0 * (1 + 0.01 * std::sin(2 * M_PI * 5 * t));
    phase += 2 * M_PI * f / rate;
    double x = 0;
    for (int h = 1; h * f0 < 0.45 * rate && h <= 30; ++h) x += std::sin(h * phase) / h;
    out[i] = float(0.2 * x);
  }
  return out;
}

// YIN's F0 is the voice's within a cent or two across the speaking range; a
// sound with no period (noise, silence) has none.
TEST(pitch_finds_a_voices_f0_and_none_in_noise) {
  Pitch p(16000);
  for (double f0 : {70.0, 100.0, 125.0, 200.0, 310.0, 390.0}) {
    const std::vector<float> x = voiced(f0, 0.5, 16000);
    double worst = 0;
    for (size_t at = 0; at + size_t(p.span()) <= x.size(); at += 160) {
      // The vibrato's F0 at the window's middle.
      const double t = (double(at) + 0.5 * 320) / 16000, f = f0 * (1 + 0.01 * std::sin(2 * M_PI * 5 * t));
      worst = std::max(worst, std::abs(p.estimate(&x[at]) / f - 1));
    }
    std::printf("  %.0f Hz: worst relative error %.4f\n", f0, worst);
    CHECK(worst < 0.01);
  }
  std::vector<float> noise(size_t(p.span())), silence(size_t(p.span()), 0.0f);
  uint64_t state = 7;
  int periodic = 0;
  for (int k = 0; k < 50; ++k) {
    for (float &v : noise) {
      state = (1103515245ull * state + 12345ull) % 2147483648ull;
      v = float(double(state) / 2147483648.0 - 0.5);
    }
    if (p.estimate(noise.data()) > 0) ++periodic;
  }
  std::printf("  white noise: %d of 50 windows given a period\n", periodic);
  CHECK(periodic == 0);
  CHECK(p.estimate(silence.data()) == 0.0);
  CHECK_THROWS_WITH(Pitch(4000), "under 8000");
}

// In the frame-synchronous stream, at any input rate: each frame's pitch,
// the same MFCCs with the pitch on as off, and none when it is off.
TEST(frames_carry_the_pitch_without_changing_their_features) {
  for (int rate : {16000, 44100}) {
    const std::vector<float> x = voiced(150, 1.0, rate);
    FrameFeatures on(MfccOptions{}, rate, 25, 1), off(MfccOptions{}, rate, 25, 1);
    on.set_pitch(true);
    on.push(x.data(), x.size());
    off.push(x.data(), x.size());
    on.finish();
    off.finish();
    std::vector<float> a(size_t(on.dim())), b(size_t(off.dim()));
    int n = 0, near = 0;
    bool same = true;
    while (on.frames_ready() > 0 && off.frames_ready() > 0) {
      on.pull(a.data());
      off.pull(b.data());
      same = same && a == b && off.pitch_hz() == 0.0;
      // Past the first frames (whose span starts before the sound) and before the end's padding.
      if (n >= 2 && n < 23) near += std::abs(on.pitch_hz() / 150 - 1) < 0.015;
      ++n;
    }
    std::printf("  %d Hz: %d frames, %d of frames 2-22 within 1.5 %% of 150 Hz\n", rate, n, near);
    CHECK(same);
    CHECK(near == 21);
  }
  FrameFeatures late(MfccOptions{}, 16000, 25, 1);
  const float one = 0.1f;
  late.push(&one, 1);
  CHECK_THROWS_WITH(late.set_pitch(true), "before any audio");
}

TEST_MAIN

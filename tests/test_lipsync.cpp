// The lip-sync measures of speechface-eval (lib/speechface/eval/lipsync.h).
#include <cmath>
#include <vector>

#include "check.h"
#include "speechface/eval/lipsync.h"

namespace ls = speechface::lipsync;

static std::vector<float> tone_bursts(int rate, double hz, const std::vector<std::pair<double, double>> &on, double len) {
  std::vector<float> a(size_t(len * rate), 0.0f);
  for (size_t i = 0; i < a.size(); ++i) {
    const double t = double(i) / rate;
    for (auto &b : on)
      if (t >= b.first && t < b.second) a[i] = float(0.5 * std::sin(2 * M_PI * hz * t));
    a[i] += float(1e-4 * std::sin(2 * M_PI * 50 * t + 1));  // a faint hum, the noise floor
  }
  return a;
}

TEST(pearson_lag_and_nan) {
  std::vector<double> a = {1, 2, 3, 4, 5, 6}, b = {2, 4, 6, 8, 10, 12}, c = {6, 5, 4, 3, 2, 1};
  CHECK_NEAR(ls::pearson(a, b), 1.0, 1e-12);
  CHECK_NEAR(ls::pearson(a, c), -1.0, 1e-12);
  std::vector<double> d = {0, 1, 2, 3, 4, 5};  // d[i + 1] = a[i]
  CHECK_NEAR(ls::pearson(a, d, 1), 1.0, 1e-12);
  const ls::Lag l = ls::best_lag(std::vector<double>{0, 0, 1, 0, 0, 2, 0, 0, 1, 0},
                                 std::vector<double>{0, 0, 0, 0, 1, 0, 0, 2, 0, 0}, 3);
  CHECK(l.lag == 2);
  CHECK_NEAR(l.r, 1.0, 1e-9);
  std::vector<double> e = a;
  e[2] = NAN;
  CHECK_NEAR(ls::pearson(e, b), 1.0, 1e-12);        // the NaN frame is left out
  CHECK(ls::pearson(a, std::vector<double>(6, 3.0)) == 0.0);  // constant: no correlation
}

TEST(highpass_removes_the_slow_part) {
  std::vector<double> x(100), fast(100);
  for (int i = 0; i < 100; ++i) {
    fast[size_t(i)] = (i % 2 ? 1.0 : -1.0);
    x[size_t(i)] = 0.05 * i + fast[size_t(i)];  // a ramp plus a fast alternation
  }
  const std::vector<double> h = ls::highpass(x, 9);
  double worst = 0;
  // Inside, the centred 9-frame mean of the alternation is 1/9 of it (five
  // frames of one sign, four of the other), and a ramp's is its own value.
  for (int i = 10; i < 90; ++i) worst = std::max(worst, std::abs(h[size_t(i)] - fast[size_t(i)] * 8.0 / 9.0));
  CHECK(worst < 1e-9);
  CHECK(ls::pearson(h, fast) > 0.99);
  const std::vector<double> flat = ls::highpass(std::vector<double>(20, 4.0));
  for (double v : flat) CHECK_NEAR(v, 0.0, 1e-12);
}

TEST(energy_envelope_is_band_passed) {
  const int rate = 16000;
  const auto speechband = tone_bursts(rate, 1000, {{0.0, 1.0}}, 1.0);
  const auto rumble = tone_bursts(rate, 60, {{0.0, 1.0}}, 1.0);
  const auto e1 = ls::energy_envelope(speechband, rate, 25, 25), e2 = ls::energy_envelope(rumble, rate, 25, 25);
  CHECK(e1.size() == 25);
  // 1 kHz passes (RMS of a 0.5 sine: 0.354); 60 Hz is far below the 300 Hz edge.
  CHECK_NEAR(e1[12], 0.354, 0.03);
  CHECK(e2[12] < 0.1 * e1[12]);
}

TEST(pauses_come_from_the_audio) {
  const int rate = 16000;
  // Speech from 1.0 to 2.0 s and 3.0 to 3.5 s in 4 s.
  const auto a = tone_bursts(rate, 500, {{1.0, 2.0}, {3.0, 3.5}}, 4.0);
  const auto p = ls::pause_frames(a, rate, 25, 100, 0.15);
  CHECK(p.size() == 100);
  CHECK(p[10] && p[20] && p[60] && p[95]);         // well inside the silences
  CHECK(!p[25] && !p[40] && !p[49] && !p[80]);     // speech
  CHECK(!p[22] && !p[53]);                         // within 150 ms of speech
  int pauses = 0;
  for (bool b : p) pauses += b;
  // 4 s less (1.0 + 0.5) s of speech less 4 x 0.15 s margins: about 1.9 s, 47 frames.
  CHECK(std::abs(pauses - 47) <= 3);
  // Silence everywhere (digital zero) is all pause; no crash on NaN samples.
  std::vector<float> z(size_t(rate), 0.0f);
  z[100] = NAN;
  const auto pz = ls::pause_frames(z, rate, 25, 25);
  int all = 0;
  for (bool b : pz) all += b;
  CHECK(all == 25);
  // Speech with no pause over a loud, steady floor (levels spanning about
  // 6 dB): nothing can be told apart, so no frame is a pause, rather than
  // every frame, which the noise + 12 dB threshold alone would give.
  std::vector<float> loud = tone_bursts(rate, 500, {{0.0, 4.0}}, 4.0);
  for (size_t i = 0; i < loud.size(); ++i)
    loud[i] *= float(0.75 + 0.25 * std::sin(2 * M_PI * 4.0 * double(i) / rate));
  const auto pl = ls::pause_frames(loud, rate, 25, 100);
  int none = 0;
  for (bool b : pl) none += b;
  CHECK(none == 0);
}

TEST(openness_of_a_shape) {
  // Eye corners 36 and 45 100 px apart; inner lips 61-67, 62-66, 63-65 10 px apart.
  std::vector<float> s(136, 0.0f);
  s[2 * 36] = 100; s[2 * 45] = 0;
  for (int i : {61, 62, 63}) s[size_t(2 * i + 1)] = 50;
  for (int i : {65, 66, 67}) s[size_t(2 * i + 1)] = 60;
  CHECK_NEAR(ls::openness(s.data()), 0.1, 1e-9);
}

TEST(bootstrap_error_of_the_mean) {
  std::vector<double> v;
  for (int i = 0; i < 400; ++i) v.push_back(i % 2 ? 1.0 : -1.0);  // s.d. 1: s.e. of the mean 1/sqrt(400)
  CHECK_NEAR(ls::bootstrap_se(v), 0.05, 0.01);
  CHECK(std::isnan(ls::bootstrap_se({1.0})));
}

TEST_MAIN

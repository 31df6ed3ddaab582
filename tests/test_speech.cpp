// The speech pipeline's normalisations (lib/speechface/model/speech.h): the
// silence gate, and speech-only CMVN, whose statistics pauses must not move.
#include <cmath>
#include <vector>

#include "check.h"
#include "speechface/options.h"
#include "speechface/synth/synthesizer.h"
#include "speechface/error.h"
#include "speechface/model/speech.h"
#include "speechface/train/speech_offset.h"
#include <random>

using namespace speechface;

namespace {
const int kDim = 13;
const double kFps = 25;

FeatureOptions options(FeatureNorm norm) {
  FeatureOptions f;
  f.norm = norm;
  f.gate_db = 35;
  f.level_norm = false;
  // Only the gate below the speech peak: the noise-floor rule would also gate
  // this steady test speech, which has no dips.
  f.noise_margin_db = 0;
  return f;
}

// A speech frame: c0 at the training level, the other coefficients varying.
std::vector<float> speech_frame(int n, float offset) {
  std::vector<float> v(kDim);
  v[0] = -3.0f;
  for (int i = 1; i < kDim; ++i) v[size_t(i)] = offset + float(std::sin(0.3 * n * i));
  return v;
}

// A pause: 60 dB below the speech (far under the 35 dB gate).
std::vector<float> pause_frame() {
  std::vector<float> v(kDim, 0.0f);
  v[0] = -3.0f - float(60 * std::log(10.0) / 10);
  return v;
}

struct Run {
  std::vector<std::vector<float>> out;
};

// Pushes frames through a pipeline; returns the output vectors a.
Run run(FeatureNorm norm, const std::vector<std::vector<float>> &frames) {
  VecF mean = VecF::Zero(kDim), sd = VecF::Ones(kDim);
  mean(0) = -3.0f;
  SpeechPipeline sp(options(norm), mean, sd, -2.7f, kFps, nullptr);
  Run r;
  std::vector<float> a(size_t(sp.input_dim()));
  for (auto &f : frames) {
    sp.push(f.data());
    while (sp.ready() > 0) { sp.pull(a.data(), nullptr); r.out.push_back(a); }
  }
  sp.finish();
  while (sp.ready() > 0) { sp.pull(a.data(), nullptr); r.out.push_back(a); }
  return r;
}
}  // namespace

TEST(speech_cmvn_statistics_ignore_pauses) {
  // A speaker whose coefficients sit 2 units above the training's: 3 s of
  // speech, then either 4 s of pause or none, then the same 1 s of speech.
  std::vector<std::vector<float>> with_pause, without;
  for (int n = 0; n < 75; ++n) { with_pause.push_back(speech_frame(n, 2.0f)); without.push_back(speech_frame(n, 2.0f)); }
  for (int n = 0; n < 100; ++n) with_pause.push_back(pause_frame());
  for (int n = 75; n < 100; ++n) { with_pause.push_back(speech_frame(n, 2.0f)); without.push_back(speech_frame(n, 2.0f)); }
  for (FeatureNorm norm : {FeatureNorm::SpeechCmvn, FeatureNorm::Cmvn}) {
    const Run a = run(norm, with_pause), b = run(norm, without);
    CHECK(a.out.size() == 200 && b.out.size() == 100);
    double diff = 0;
    for (int k = 0; k < 25; ++k)
      for (int i = 1; i < kDim; ++i) diff = std::max(diff, double(std::abs(a.out[size_t(175 + k)][size_t(i)] - b.out[size_t(75 + k)][size_t(i)])));
    if (norm == FeatureNorm::SpeechCmvn) {
      CHECK(diff < 1e-5);  // the pause changed nothing about the speech after it
      // Every pause frame is the training silence, whatever the speaker's statistics.
      double spread = 0;
      for (int k = 75; k < 175; ++k)
        for (int i = 0; i < kDim; ++i) spread = std::max(spread, double(std::abs(a.out[size_t(k)][size_t(i)] - a.out[75][size_t(i)])));
      CHECK(spread < 1e-6);
      // ... and the speaker's offset has been normalised away by the end of the speech.
      double m = 0;
      for (int k = 50; k < 75; ++k) m += a.out[size_t(k)][1];
      CHECK(std::abs(m / 25) < 0.6);
    } else {
      CHECK(diff > 0.1);  // plain running CMVN: the pause dragged the statistics
    }
  }
}

// The speech hold (FeatureOptions::speech_hold_s): over a noise floor, frames
// under speech_margin_db above it are silence once the last louder frame is
// more than the hold ago; the quiet frames right after speech are kept.
TEST(speech_hold_gates_noisy_pauses_but_not_quiet_frames_next_to_speech) {
  const float db = float(std::log(10.0) / 10);
  const float noise = -15.0f;  // a room-noise floor, far above digital silence (ln 1e-10)
  auto frame = [&](float over_db) {
    std::vector<float> v(kDim, 0.0f);
    v[0] = noise + over_db * db;
    return v;
  };
  // 1 s of noise, 1 s of speech (25 dB over it), 3 quiet frames (8 dB: over
  // the 4 dB noise margin, under the 15 dB speech margin), 0.76 s of the same
  // 8 dB breath noise (short enough for the 2 s floor window to keep the
  // room noise as the floor), then speech again.
  std::vector<std::vector<float>> frames;
  for (int n = 0; n < 25; ++n) frames.push_back(frame(0));
  for (int n = 0; n < 25; ++n) frames.push_back(frame(25));
  for (int n = 0; n < 22; ++n) frames.push_back(frame(8));
  for (int n = 0; n < 10; ++n) frames.push_back(frame(25));
  for (double hold : {0.0, 0.24}) {
    FeatureOptions f;
    f.norm = FeatureNorm::None;
    f.gate_db = 35;
    f.level_norm = true;
    f.noise_margin_db = 4;
    f.speech_margin_db = 15;
    f.speech_hold_s = hold;
    VecF mean = VecF::Zero(kDim), sd = VecF::Ones(kDim);
    SpeechPipeline sp(f, mean, sd, noise + 25 * db, kFps, nullptr);
    std::vector<float> a(size_t(sp.input_dim()));
    std::vector<bool> gated;
    for (auto &fr : frames) {
      sp.push(fr.data());
      while (sp.ready() > 0) gated.push_back(sp.pull(a.data(), nullptr));
    }
    CHECK(gated.size() == frames.size());
    int noise_gated = 0, speech_gated = 0, near_gated = 0, breath_gated = 0;
    for (int n = 3; n < 25; ++n) noise_gated += gated[size_t(n)];
    for (int n = 25; n < 50; ++n) speech_gated += gated[size_t(n)];
    for (int n = 50; n < 56; ++n) near_gated += gated[size_t(n)];  // within 0.24 s of the speech
    for (int n = 57; n < 72; ++n) breath_gated += gated[size_t(n)];
    for (int n = 72; n < 82; ++n) speech_gated += gated[size_t(n)];
    CHECK(noise_gated == 22);  // the floor itself is silence either way
    CHECK(speech_gated == 0);
    CHECK(near_gated == 0);
    if (hold > 0) CHECK(breath_gated == 15);
    else CHECK(breath_gated == 0);
  }
}

TEST(normalisation_names_round_trip) {
  for (FeatureNorm n : {FeatureNorm::None, FeatureNorm::Cmvn, FeatureNorm::SpeechCmvn})
    CHECK(FeatureNorm(feature_norm_names().parse(to_string(n))) == n);
  CHECK_THROWS_WITH(feature_norm_names().parse("cepstral"),
                    "feature normalisation must be none, cmvn or speech-cmvn, not 'cepstral'");
}

// Every option table: each name parses to its value and back, the names are
// unique, and the enums' defaults are in them.
TEST(option_tables_round_trip_and_have_unique_names) {
  for (const OptionTable *t : {&mapping_names(), &selection_names(), &eyes_names(), &feature_norm_names(),
                               &photometric_names()}) {
    CHECK(t->names.size() >= 2);
    for (const OptionName &n : t->names) {
      CHECK(t->parse(n.nick) == n.value);
      CHECK(std::string(t->nick(n.value)) == n.nick);
      CHECK(n.description && *n.description);
      int same = 0;
      for (const OptionName &m : t->names) same += std::string(m.nick) == n.nick || m.value == n.value;
      CHECK(same == 1);
    }
    CHECK_THROWS_WITH(t->parse(""), "must be");
    CHECK(std::string(t->nick(99)) == "?");
  }
  const SynthOptions o;
  CHECK(std::string(mapping_names().nick(int(o.mapping))) == "conditional");
  CHECK(std::string(selection_names().nick(int(o.selection))) == "soft");
  CHECK(std::string(eyes_names().nick(int(o.eyes))) == "blink");
  CHECK(mapping_names().choices() == "paper or conditional");
}

// A muted input sends zeros: their frames sit at the MFCC energy floor. They
// are silence however long they last. (Before, the speech peak decayed to
// them after about 6 s, the gate let them through, and the mouth opened.)
TEST(a_minute_of_digital_silence_stays_silent) {
  FeatureOptions f;  // the defaults: gate 35 dB, level normalisation, noise margin
  const float silence = float(std::log(f.mfcc.energy_floor)), speech = -2.0f;
  std::vector<std::vector<float>> frames;
  auto frame = [&](float c0) {
    std::vector<float> v(kDim, 0.0f);
    v[0] = c0;
    return v;
  };
  for (int n = 0; n < 25; ++n) frames.push_back(frame(speech));  // sets the speech peak
  for (int n = 0; n < 60 * 25; ++n) frames.push_back(frame(silence));
  for (int n = 0; n < 25; ++n) frames.push_back(frame(speech - 20 * float(std::log(10.0) / 10)));  // quieter speech
  VecF mean = VecF::Zero(kDim), sd = VecF::Ones(kDim);
  SpeechPipeline sp(f, mean, sd, speech, kFps, nullptr);
  std::vector<float> a(size_t(sp.input_dim()));
  std::vector<bool> gated;
  for (auto &fr : frames) {
    sp.push(fr.data());
    while (sp.ready() > 0) gated.push_back(sp.pull(a.data(), nullptr));
  }
  sp.finish();
  while (sp.ready() > 0) gated.push_back(sp.pull(a.data(), nullptr));
  CHECK(gated.size() == frames.size());
  int silence_gated = 0, after_gated = 0;
  for (int n = 26; n < 25 + 1500; ++n) silence_gated += gated[size_t(n)];
  for (int n = 1526; n < 1550; ++n) after_gated += gated[size_t(n)];
  std::printf("  silence gated in %d of 1499 frames, the speech after it in %d of 24\n", silence_gated, after_gated);
  CHECK(silence_gated == 1499);
  CHECK(after_gated == 0);  // the speech after the minute is speech, 20 dB quieter though it is
}

TEST_MAIN

// The voice activity gate: a frame the detector calls unvoiced is silence
// however loud it is, and a voiced one goes by the level gate as before.
TEST(unvoiced_frames_are_silence_when_the_gate_is_on) {
  const float loud = -5.0f;
  for (double gate : {35.0, 0.0}) {
    FeatureOptions f;
    f.norm = FeatureNorm::None;
    f.gate_db = gate;
    f.noise_margin_db = 0;  // the frames are their own noise floor here: only the detector decides
    VecF mean = VecF::Zero(kDim), sd = VecF::Ones(kDim);
    SpeechPipeline sp(f, mean, sd, loud, kFps, nullptr);
    std::vector<float> a(size_t(sp.input_dim())), v(kDim, 0.0f);
    std::vector<bool> gated;
    for (int n = 0; n < 30; ++n) {
      v[0] = loud;
      sp.push(v.data(), n < 10 || n >= 20);  // frames 10-19 unvoiced
      while (sp.ready() > 0) gated.push_back(sp.pull(a.data(), nullptr));
    }
    int in_unvoiced = 0, in_voiced = 0;
    for (int n = 0; n < 30; ++n) (n >= 10 && n < 20 ? in_unvoiced : in_voiced) += gated[size_t(n)];
    CHECK(in_voiced == 0);
    CHECK(in_unvoiced == (gate > 0 ? 10 : 0));  // no gate (the paper): nothing is silence
  }
}

// train/speech_offset.h on a mouth whose speech is known: features that carry
// the openness `lag` frames late (f(t + lag) = o(t)) with noise, and frames
// of pure noise around them.
namespace {
struct OffsetCase {
  std::vector<Eigen::VectorXf> f;
  std::vector<double> open;
};
OffsetCase offset_case(int frames, int lag, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  OffsetCase c;
  double o = 0, v = 0;
  for (int t = 0; t < frames; ++t) {  // a mouth that opens and closes every few frames
    v = 0.6 * v + z(rng);
    o = 0.5 * o + v;
    c.open.push_back(o);
  }
  for (int t = 0; t < frames; ++t) {
    Eigen::VectorXf f(4);
    const int s = t - lag;
    f(0) = float((s >= 0 && s < frames ? c.open[size_t(s)] : 0.0) + 0.8 * z(rng));
    for (int k = 1; k < 4; ++k) f(k) = float(z(rng));
    c.f.push_back(f);
  }
  return c;
}
}  // namespace

TEST(speech_offset_finds_the_lag_of_a_late_or_early_track) {
  for (int lag : {4, -3, 6}) {
    const OffsetCase c = offset_case(600, lag, 11u + uint32_t(lag + 10));
    const SpeechOffset so = measure_speech_offset(c.f, c.open, 8, 0);
    std::printf("  speech %+d frames: found %+d (r %.2f, %.2f in step)\n", lag, so.lag, so.r_best, so.r_natural);
    CHECK(so.measured);
    CHECK(so.lag == lag && so.offset() == lag);
    CHECK(so.clear());
    // Against a natural lag of one frame, the offset is one less.
    const SpeechOffset one = measure_speech_offset(c.f, c.open, 8, 1);
    CHECK(one.lag == lag && one.offset() == lag - 1 && one.clear());
    CHECK(so.r.size() == 17);
  }
}

TEST(speech_offset_leaves_a_track_in_step_alone) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const OffsetCase c = offset_case(600, 0, seed);
    const SpeechOffset so = measure_speech_offset(c.f, c.open, 8, 0);
    CHECK(so.measured);
    CHECK(so.lag == 0);
    CHECK(!so.clear());
  }
  // One frame from the natural lag either way: found, not an offset.
  const OffsetCase one = offset_case(600, 1, 5u);
  const SpeechOffset so = measure_speech_offset(one.f, one.open, 8, 0);
  CHECK(so.lag == 1 && so.offset() == 1);
  CHECK(!so.clear());
  const SpeechOffset at = measure_speech_offset(one.f, one.open, 8, 1);
  CHECK(at.offset() == 0 && !at.clear());
  const OffsetCase two = offset_case(600, 2, 6u);
  CHECK(!measure_speech_offset(two.f, two.open, 8, 1).clear());
}

TEST(speech_offset_needs_enough_frames_with_a_face) {
  OffsetCase c = offset_case(600, 5, 9u);
  // Faces in only every other frame: 300 frames at most, of which the lags' margins take some.
  for (size_t t = 0; t < c.open.size(); t += 2) c.open[t] = std::nan("");
  const SpeechOffset so = measure_speech_offset(c.f, c.open, 8, 0);
  CHECK(!so.measured);
  CHECK(!so.clear());
  CHECK(!measure_speech_offset({}, {}, 8, 0).measured);
}

TEST(shift_speech_drops_late_speech_and_pads_early_speech) {
  const std::vector<float> a = {1, 2, 3, 4, 5};
  CHECK((shift_speech(a, 2) == std::vector<float>{3, 4, 5}));
  CHECK((shift_speech(a, -2) == std::vector<float>{0, 0, 1, 2, 3, 4, 5}));
  CHECK((shift_speech(a, 0) == a));
  CHECK(shift_speech(a, 9).empty());
  CHECK((shift_speech(shift_speech(a, -3), 3) == a));
}

// Motion from any voice (lib/speechface/synth/motion.h), on the virtual
// speaker with exact truth: the quantile map, the mouth's features as linear
// functions of c and the change of c that moves them, a model that follows
// its stage, the voice match that keeps the speaker's own voice on the own
// mapping, and the stage through the model file.
#include <cmath>
#include <cstring>
#include <vector>

#include "check.h"
#include "speechface/audio/pitch.h"
#include "speechface/corpus/corpus.h"
#include "speechface/eval/lipsync.h"
#include "speechface/synth/motion.h"
#include "speechface/synth/synthesizer.h"
#include "tiny_model.h"

using namespace speechface;

namespace {

const corpus::Corpus &heldout(const std::string &voice) {
  static std::map<std::string, corpus::Corpus> made;
  auto it = made.find(voice);
  if (it == made.end()) {
    corpus::CorpusOptions o;
    o.voice = voice;
    o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]};
    o.width = o.height = 160;
    o.eye_px = 44;
    it = made.emplace(voice, corpus::make_corpus(o)).first;
  }
  return it->second;
}

struct Run {
  std::vector<std::vector<uint8_t>> frames;
  std::vector<float> openness, shared;
};

Run run(std::shared_ptr<const Model> m, const SynthOptions &o, const std::vector<float> &audio, int rate) {
  Synthesizer s(m, o, rate);
  s.push(audio.data(), audio.size());
  s.finish();
  Run r;
  while (s.frames_ready() > 0) {
    std::vector<uint8_t> img(size_t(s.width()) * s.height() * 3);
    FrameInfo info;
    s.render(ImageView{img.data(), s.width(), s.height(), size_t(s.width()) * 3, 3, false}, &info);
    r.frames.push_back(std::move(img));
    r.openness.push_back(info.openness);
    r.shared.push_back(info.shared);
  }
  return r;
}

SynthOptions shared(double w) {
  SynthOptions o;
  o.shared_motion = w;
  return o;
}

}  // namespace

TEST(the_quantile_map_follows_ranks_takes_ties_to_their_middle_and_clamps) {
  constexpr int Q = SharedMotion::kQuantiles;
  std::vector<float> from(Q), to(Q);
  for (int i = 0; i < Q; ++i) { from[size_t(i)] = float(i); to[size_t(i)] = 10.0f + 2.0f * float(i); }
  CHECK(std::abs(map_quantile(from.data(), to.data(), 10.5f) - 31.0f) < 1e-5);
  CHECK(map_quantile(from.data(), to.data(), -5.0f) == 10.0f);
  CHECK(map_quantile(from.data(), to.data(), 1000.0f) == to[Q - 1]);
  CHECK(map_quantile(from.data(), to.data(), NAN) == 10.0f);
  // The stage's rest pose: a tenth of the frames at exactly one value.
  for (int i = 0; i < 7; ++i) from[size_t(i)] = 0.0f;
  double mid = 0;
  for (int i = 0; i < 7; ++i) mid += to[size_t(i)];
  CHECK(std::abs(map_quantile(from.data(), to.data(), 0.0f) - mid / 7) < 1e-5);
  for (int i = 20; i < 30; ++i) from[size_t(i)] = 25.0f;
  for (int i = 30; i < Q; ++i) from[size_t(i)] = float(i);
  double mid2 = 0;
  for (int i = 20; i < 30; ++i) mid2 += to[size_t(i)];
  CHECK(std::abs(map_quantile(from.data(), to.data(), 25.0f) - mid2 / 10) < 1e-4);
  const std::vector<float> q = quantiles({3, 1, 2, NAN, 4, 0});
  CHECK(q.front() == 0.0f && q.back() == 4.0f && std::abs(q[Q / 2] - 2.0f) < 1e-6);
  CHECK_THROWS_WITH(quantiles({NAN}), "no frame with a mouth");
}

// f(c) = f0 + G c is the mouth's openness and width of the shape of eq. (1),
// and c + Dm Δf moves them by Δf: G Dm = I.
TEST(the_mouth_features_are_linear_in_c_and_move_as_asked) {
  const Model &m = *tiny_model();
  const LandmarkScheme &sch = m.scheme();
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const Model::Derived &d = m.derived[ni];
    CHECK(d.motion_D.rows() == m.nodes[ni].n_c() && d.motion_D.cols() == SharedMotion::kFeatures);
    const MatF GD = d.motion_G * d.motion_D;
    CHECK((GD - MatF::Identity(2, 2)).cwiseAbs().maxCoeff() < 1e-4);
    // Along the most open and the most closed of the rest pose's neighbours.
    double worst[2] = {0, 0};
    for (int trial = 0; trial < 20; ++trial) {
      VecF c = VecF::Zero(m.nodes[ni].n_c());
      for (Eigen::Index k = 0; k < c.size(); ++k)
        c(k) = float(std::sin(1.7 * double(trial * 31 + k))) * std::sqrt(m.nodes[ni].combined.lambda(k));
      const VecF x = m.nodes[ni].shape.mean + d.Ax * c;
      // The node's points in the root's mean shape: the eye corners are the root's.
      std::vector<float> full(size_t(2 * sch.n_points), 0.0f);
      const NodeModel &root = m.nodes[0];
      for (size_t k = 0; k < root.points.size(); ++k) {
        full[2 * size_t(root.points[k])] = root.shape.mean(Eigen::Index(2 * k));
        full[2 * size_t(root.points[k]) + 1] = root.shape.mean(Eigen::Index(2 * k + 1));
      }
      for (size_t k = 0; k < m.nodes[ni].points.size(); ++k) {
        const int p = m.nodes[ni].points[k];
        if (p == sch.eye_outer_left || p == sch.eye_outer_right) continue;  // f's eyes are the mean's
        full[2 * size_t(p)] = x(Eigen::Index(2 * k));
        full[2 * size_t(p) + 1] = x(Eigen::Index(2 * k + 1));
      }
      float f[SharedMotion::kFeatures];
      motion_features(full.data(), sch, f);
      const VecF lin = d.motion_f0 + d.motion_G * c;
      for (int k = 0; k < 2; ++k) worst[k] = std::max(worst[k], std::abs(double(lin(k)) - f[k]));
    }
    std::printf("    node %zu: f0 + G c against the shape's own features, worst of 20: openness %.5f, width %.5f\n",
                ni, worst[0], worst[1]);
    // Openness is exactly linear while no gap changes sign; the width's
    // linearisation about the mean shape is second order in the change.
    CHECK(worst[0] < 0.002);
    CHECK(worst[1] < 0.005);
  }
}

// With the whole share (shared_motion = 1) the model's mouth opens as its
// stage's does on the same speech, moved to the speaker's closed mouth
// (motion_range = voice); with none (0) it is the paper's model, bit for bit.
TEST(a_model_follows_its_stage_and_its_own_mapping_stays_reachable) {
  const auto m = tiny_model_with_stage();
  CHECK(!m->shared.empty());
  const corpus::Corpus &other = heldout("en+f2");
  const Run own = run(tiny_model(), SynthOptions{}, other.audio, other.sample_rate);
  const Run none = run(m, shared(0), other.audio, other.sample_rate);
  CHECK(none.frames == own.frames);
  const Run all = run(m, shared(1), other.audio, other.sample_rate);
  const std::vector<float> st =
      stage_features(m->shared.stage, other.audio, other.sample_rate, m->fps_n, m->fps_d, long(all.openness.size()));
  const float shift = m->shared.q_own[3] - m->shared.q_stage[3];
  double err = 0, worst = 0, spread = 0, mean = 0;
  const size_t n = all.openness.size();
  for (size_t k = 0; k < n; ++k) mean += st[2 * k];
  mean /= double(n);
  for (size_t k = 0; k < n; ++k) {
    const double e = double(all.openness[k]) - (st[2 * k] + shift);
    err += e * e;
    worst = std::max(worst, std::abs(e));
    spread += std::pow(st[2 * k] - mean, 2);
    CHECK(all.shared[k] == 1.0f);
  }
  err = std::sqrt(err / double(n));
  spread = std::sqrt(spread / double(n));
  std::printf("    %zu frames: output openness against the stage's + %.4f: RMS %.4f, worst %.4f (the stage's s.d. %.4f)\n",
              n, shift, err, worst, spread);
  CHECK(spread > 0.01);
  // The output's eye-corner distance is the frame's own (the root moves the
  // eyes a little), the features' the mean shape's.
  CHECK(err < 0.05 * spread);
  CHECK(all.frames != own.frames);
}

// By whose voice it is (shared_motion = -1, the default): the speaker's own
// voice keeps the own mapping bit for bit; another voice, once heard for a
// few seconds, moves as the stage says.
TEST(the_speakers_own_voice_keeps_its_mapping_and_another_takes_the_stage) {
  const auto m = tiny_model_with_stage();
  const corpus::Corpus &own = heldout("en-us");
  const Run own_auto = run(m, shared(-1), own.audio, own.sample_rate), own_zero = run(m, shared(0), own.audio, own.sample_rate);
  size_t first = own_auto.frames.size();
  for (size_t k = 0; k < own_auto.frames.size() && k < own_zero.frames.size(); ++k)
    if (own_auto.frames[k] != own_zero.frames[k]) { first = k; break; }
  double own_share = 0, own_most = 0;
  for (float w : own_auto.shared) { own_share += w; own_most = std::max(own_most, double(w)); }
  own_share /= double(own_auto.shared.size());
  std::printf("    own voice: first frame unlike the own mapping's: %zu of %zu; the stage's share: mean %.3f, most %.3f\n",
              first, own_auto.frames.size(), own_share, own_most);
  // The first frames are the own mapping's (nothing heard yet says otherwise).
  // Four training sentences make rough voice statistics: parts of the same
  // voice's new sentences look like another's (0.225 of the motion measured,
  // 2026-12-21; docs/quality.md has the real speakers').
  CHECK(first > 0);
  CHECK(own_share < 0.5);
  const corpus::Corpus &other = heldout("en+f2");
  const Run autom = run(m, shared(-1), other.audio, other.sample_rate);
  const Run zero = run(m, shared(0), other.audio, other.sample_rate);
  const Run one = run(m, shared(1), other.audio, other.sample_rate);
  const size_t n = autom.openness.size(), tail = n - n / 3;
  double to_one = 0, to_zero = 0;
  for (size_t k = tail; k < n; ++k) {
    to_one += std::abs(autom.openness[k] - one.openness[k]);
    to_zero += std::abs(autom.openness[k] - zero.openness[k]);
  }
  std::printf("    another voice's last third (%zu frames): mean |auto - stage's| %.5f, |auto - own| %.5f\n", n - tail,
              to_one / double(n - tail), to_zero / double(n - tail));
  double other_share = 0;
  for (float w : autom.shared) other_share += w;
  other_share /= double(n);
  std::printf("    another voice: the stage's share: mean %.3f over all %zu frames\n", other_share, n);
  CHECK(other_share > own_share + 0.3);
  CHECK(to_one < 1e-4 * double(n - tail));
  CHECK(to_zero > 0.003 * double(n - tail));
  // The voice match itself: 1 up to the reference, 0 from twice it.
  CHECK(VoiceMatch::own_share(0.5, 1.0) == 1.0 && VoiceMatch::own_share(1.5, 1.0) == 0.5 &&
        VoiceMatch::own_share(2.0, 1.0) == 0.0 && VoiceMatch::own_share(INFINITY, 1.0) == 0.0);
}

// The stage, its quantiles and the voice's statistics go through the model
// file and synthesise the same frames; a model from before them has none; a
// stage section of another layout is refused by name.
TEST(a_model_keeps_its_shared_motion_through_the_file) {
  const auto m = tiny_model_with_stage();
  const std::vector<uint8_t> bytes = serialize_model(*m);
  const auto back = load_model_from_memory(bytes, "stage.sfm");
  CHECK(back->shared.q_stage == m->shared.q_stage && back->shared.q_own == m->shared.q_own);
  CHECK(back->shared.voice_mean == m->shared.voice_mean && back->shared.voice_ref == m->shared.voice_ref);
  CHECK(serialize_model(*back->shared.stage) == serialize_model(*m->shared.stage));
  const corpus::Corpus &other = heldout("en+f2");
  std::vector<float> a(other.audio.begin(), other.audio.begin() + 2 * other.sample_rate);
  CHECK(run(back, shared(1), a, other.sample_rate).frames == run(m, shared(1), a, other.sample_rate).frames);
  const size_t plain = serialize_model(*tiny_model()).size();
  std::printf("    the stage adds %zu bytes to a %zu-byte model\n", bytes.size() - plain, plain);
  CHECK(tiny_model()->shared.empty());
  std::vector<uint8_t> bad = bytes;
  size_t at = 0;
  for (size_t k = 0; k + 4 < bad.size(); ++k)
    if (bad[k] == 'M' && bad[k + 1] == 'O' && bad[k + 2] == 'T' && bad[k + 3] == 'N') { at = k; break; }
  CHECK(at > 0);
  bad[at + 12] = 3;  // the feature count, after the tag and the payload length
  const uint32_t crc = crc32(bad.data(), bad.size() - 4);
  for (int i = 0; i < 4; ++i) bad[bad.size() - 4 + size_t(i)] = uint8_t(crc >> (8 * i));
  CHECK_THROWS_WITH(load_model_from_memory(bad, "bad.sfm"), "3 features of 65 quantiles");
  // The voice's pitch, a section of its own ('PTCH'): kept through the file;
  // a model without it (trained before it) loads and tells the voice by its
  // spectrum; a pitch outside the speaking range is refused by name.
  CHECK(back->shared.voice_pitch_hz == m->shared.voice_pitch_hz && back->shared.voice_pitch_frames > 0 &&
        back->shared.voice_pitch_frames == m->shared.voice_pitch_frames);
  Model older = *m;
  older.shared.voice_pitch_hz = 0;
  const std::vector<uint8_t> old_bytes = serialize_model(older);
  CHECK(old_bytes.size() + 4 + 8 + 16 == bytes.size());  // the tag, the length, f64 and u64
  CHECK(load_model_from_memory(old_bytes, "older.sfm")->shared.voice_pitch_hz == 0);
  std::vector<uint8_t> high = bytes;
  size_t pt = 0;
  for (size_t k = 0; k + 4 < high.size(); ++k)
    if (high[k] == 'P' && high[k + 1] == 'T' && high[k + 2] == 'C' && high[k + 3] == 'H') pt = k;
  CHECK(pt > at);
  const double hz = 1000;
  std::memcpy(&high[pt + 12], &hz, 8);
  const uint32_t crc2 = crc32(high.data(), high.size() - 4);
  for (int i = 0; i < 4; ++i) high[high.size() - 4 + size_t(i)] = uint8_t(crc2 >> (8 * i));
  CHECK_THROWS_WITH(load_model_from_memory(high, "high.sfm"), "voice pitch must be 0 or in [60, 400] Hz");
}

// The pitch tells a voice an octave from the speaker's at once, where the
// spectrum of a few seconds may not. The virtual speaker's other voices
// differ in spectrum too (the spectrum alone tells them), so the test hears
// the speaker's own voice against the same model told that its speaker's
// pitch was an octave higher: the stage then takes the motion after the
// first half second of voice. With the pitch it was trained with, the own
// voice keeps its own mapping as much as without the pitch; and the share
// never jumps from one mapping to the other within a frame.
TEST(the_voices_pitch_tells_another_voice_and_the_share_moves_smoothly) {
  const auto m = tiny_model_with_stage();
  std::printf("    the training voice's pitch: %.1f Hz over %llu frames\n", m->shared.voice_pitch_hz,
              (unsigned long long)m->shared.voice_pitch_frames);
  CHECK(m->shared.voice_pitch_hz > 70 && m->shared.voice_pitch_hz < 160);  // espeak-ng's en-us, a man's voice
  auto deaf = std::make_shared<Model>(*m), octave = std::make_shared<Model>(*m);
  deaf->shared.voice_pitch_hz = 0;  // the spectrum alone, as in models from before the pitch
  octave->shared.voice_pitch_hz = 2 * m->shared.voice_pitch_hz;
  auto mean = [](const std::vector<float> &v) {
    double s = 0;
    for (float x : v) s += x;
    return s / double(v.size());
  };
  auto first_whole = [](const std::vector<float> &v) {
    for (size_t k = 0; k < v.size(); ++k)
      if (v[k] == 1.0f) return long(k);
    return long(v.size());
  };
  const corpus::Corpus &own = heldout("en-us"), &other = heldout("en+f2");
  const Run with = run(m, shared(-1), own.audio, own.sample_rate);
  const Run without = run(deaf, shared(-1), own.audio, own.sample_rate);
  const Run off = run(octave, shared(-1), own.audio, own.sample_rate);
  const Run fem = run(m, shared(-1), other.audio, other.sample_rate);
  std::printf("    the own voice, the stage's share: %.3f with the pitch, %.3f without, %.3f against a pitch an octave up "
              "(whole from frame %ld of %zu)\n",
              mean(with.shared), mean(without.shared), mean(off.shared), first_whole(off.shared), off.shared.size());
  CHECK(mean(with.shared) <= mean(without.shared) + 0.02);
  CHECK(mean(off.shared) > mean(without.shared) + 0.4);
  CHECK(first_whole(off.shared) < long(off.shared.size()) / 3);
  CHECK(first_whole(off.shared) < first_whole(without.shared));
  // At most a kShareRampS-th of the way a frame (25 fps).
  const double step = 1.0 / (MotionStage::kShareRampS * 25);
  double jump = 0;
  for (const Run *r : {&with, &without, &off, &fem})
    for (size_t k = 1; k < r->shared.size(); ++k) jump = std::max(jump, double(std::abs(r->shared[k] - r->shared[k - 1])));
  std::printf("    the largest change of the share in a frame: %.4f (bound %.4f)\n", jump, step);
  CHECK(jump <= step + 1e-6);
  CHECK(jump > 0.5 * step);
  // The pitch's verdict: own up to 3 semitones, another's from 5.
  CHECK(VoiceMatch::pitch_own_share(2.0) == 1.0 && VoiceMatch::pitch_own_share(4.0) == 0.5 &&
        VoiceMatch::pitch_own_share(5.0) == 0.0 && VoiceMatch::pitch_own_share(NAN) == 1.0);
  // Only counted frames with a period count; kPitchFrames of them are needed.
  VoiceMatch v(13, 25);
  std::vector<float> f(13, 0.0f);
  CHECK(v.add(f.data(), true, 0.0) && v.pitch_frames() == 0);
  CHECK(!v.add(f.data(), false, 250.0) && v.pitch_frames() == 0);  // not voiced: not counted
  for (int k = 0; k + 1 < VoiceMatch::kPitchFrames; ++k) CHECK(v.add(f.data(), true, 250.0));
  CHECK(std::isnan(v.pitch_semitones(125)));
  CHECK(v.add(f.data(), true, 250.0));
  std::printf("    %d frames at 250 Hz: %.3f semitones from 125 Hz\n", VoiceMatch::kPitchFrames, v.pitch_semitones(125));
  CHECK(std::abs(v.pitch_semitones(125) - 12.0) < 1e-9);
}

// Odd audio through the voice match and its pitch (a footage model is the
// only kind that runs them): silence, samples that are NaN or infinite,
// a clipped square wave, a whistle above any voice, and 8 kHz telephone
// speech give a frame for every frame's time and a share in [0, 1] that
// moves no faster than its bound; silence and NaN are no one's voice, so
// they keep the own mapping.
TEST(odd_audio_keeps_the_voice_match_finite_and_bounded) {
  const auto m = tiny_model_with_stage();
  const int rate = 16000;
  const size_t n = size_t(3 * rate);
  std::vector<float> silence(n, 0.0f), nan(n), square(n), whistle(n);
  for (size_t i = 0; i < n; ++i) {
    nan[i] = i % 7 == 0 ? NAN : (i % 11 == 0 ? INFINITY : 0.3f * float(std::sin(2 * M_PI * 140 * double(i) / rate)));
    square[i] = std::sin(2 * M_PI * 110 * double(i) / rate) > 0 ? 4.0f : -4.0f;  // clipped to ±1
    whistle[i] = 0.5f * float(std::sin(2 * M_PI * 2500 * double(i) / rate));
  }
  const corpus::Corpus &own = heldout("en-us");
  std::vector<float> phone;  // the own voice at 8 kHz (every other sample of 16 kHz after a 2-tap average)
  const std::vector<float> &src = own.audio;
  const int src_rate = own.sample_rate;
  for (double t = 0; t * src_rate + 1 < double(src.size()); t += 1.0 / 8000) {
    const size_t k = size_t(t * src_rate);
    phone.push_back(0.5f * (src[k] + src[k + 1]));
  }
  struct Case { const char *name; const std::vector<float> *audio; int rate; };
  const double step = 1.0 / (MotionStage::kShareRampS * 25);
  for (const Case &c : {Case{"silence", &silence, rate}, Case{"NaN and Inf", &nan, rate},
                        Case{"clipped square", &square, rate}, Case{"2.5 kHz whistle", &whistle, rate},
                        Case{"8 kHz speech", &phone, 8000}}) {
    const Run r = run(m, shared(-1), *c.audio, c.rate);
    const long expect = long(std::ceil(double(c.audio->size()) * 25 / c.rate));
    bool finite = true;
    double most = 0, jump = 0;
    for (size_t k = 0; k < r.shared.size(); ++k) {
      finite = finite && std::isfinite(r.shared[k]) && r.shared[k] >= 0 && r.shared[k] <= 1 && std::isfinite(r.openness[k]);
      most = std::max(most, double(r.shared[k]));
      if (k) jump = std::max(jump, double(std::abs(r.shared[k] - r.shared[k - 1])));
    }
    std::printf("    %-16s %zu frames (%ld expected), the stage's share at most %.3f, largest step %.3f\n", c.name,
                r.shared.size(), expect, most, jump);
    CHECK(long(r.shared.size()) == expect);
    CHECK(finite);
    CHECK(jump <= step + 1e-6);
    if (c.audio == &silence) CHECK(most == 0.0);
  }
}

TEST_MAIN

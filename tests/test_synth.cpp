// The streaming synthesiser: exact frame counts whatever the buffer sizes,
// reset, latency, sanitising, output layouts, sharing one model between
// threads, and no heap allocation per frame.
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <thread>

#include "check.h"
#include "metrics.h"
#include "speechface/options.h"
#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/resync/compositor.h"
#include "speechface/synth/synthesizer.h"
#include "speechface/audio/mfcc.h"
#include "speechface/stats/cluster.h"
#include "tiny_model.h"

using namespace speechface;

static std::atomic<long> g_allocs{0};
void *operator new(size_t n) {
  ++g_allocs;
  if (void *p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// The replacement new takes its memory from malloc, so free is its match;
// GCC 12 inlines these into callers of the standard operator new and warns
// that free meets new's pointer (-Wmismatched-new-delete), which here it
// does not.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void *p) noexcept { std::free(p); }
void operator delete(void *p, size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

static const corpus::Corpus &speech() {
  static const corpus::Corpus c = [] {
    corpus::CorpusOptions o;
    o.voice = "en-us+f3";
    o.sentences = {corpus::heldout_sentences()[0], corpus::heldout_sentences()[1]};
    o.width = o.height = 160;
    o.eye_px = 44;
    return corpus::make_corpus(o);
  }();
  return c;
}

struct Run {
  std::vector<std::vector<float>> landmarks;
  std::vector<std::vector<int>> clusters;
  std::vector<float> eyes, blink;  // FrameInfo::eye_openness, ::blink
  std::vector<bool> rest;          // FrameInfo::rest
};

static Run run(Synthesizer &s, const std::vector<float> &audio, size_t chunk, bool pixels) {
  Run r;
  Rng rng(chunk + 1);
  std::vector<uint8_t> img(size_t(s.width()) * s.height() * size_t(s.options().channels));
  ImageView v{img.data(), s.width(), s.height(), size_t(s.width()) * s.options().channels, s.options().channels,
              s.options().bgr};
  FrameInfo info;
  auto drain = [&] {
    while (s.frames_ready() > 0) {
      if (pixels) s.render(v, &info); else s.skip(&info);
      r.landmarks.push_back(info.landmarks);
      r.clusters.push_back(info.cluster);
      r.eyes.push_back(info.eye_openness);
      r.blink.push_back(info.blink);
      r.rest.push_back(info.rest);
    }
  };
  for (size_t i = 0; i < audio.size();) {
    const size_t n = std::min(audio.size() - i, chunk ? chunk : 1 + size_t(rng.uniform() * 5000));
    s.push(audio.data() + i, n);
    i += n;
    drain();
  }
  s.finish();
  drain();
  return r;
}

TEST(frame_count_and_output_do_not_depend_on_buffer_sizes) {
  const auto &c = speech();
  for (int fps : {25, 30}) {
    Synthesizer ref_s(tiny_model(), SynthOptions{}, c.sample_rate, fps, 1);
    const Run ref = run(ref_s, c.audio, 4096, false);
    const long expect = long((double(c.audio.size()) * fps + c.sample_rate - 1) / c.sample_rate);
    CHECK(long(ref.landmarks.size()) == expect);
    for (size_t chunk : {size_t(1), size_t(160), size_t(640), size_t(1024), size_t(0)}) {
      Synthesizer s(tiny_model(), SynthOptions{}, c.sample_rate, fps, 1);
      const Run r = run(s, c.audio, chunk, false);
      CHECK(r.landmarks == ref.landmarks);
    }
  }
}

TEST(reset_starts_a_new_stream) {
  const auto &c = speech();
  Synthesizer s(tiny_model(), SynthOptions{}, c.sample_rate);
  const Run a = run(s, c.audio, 777, false);
  s.reset();
  const Run b = run(s, c.audio, 777, false);
  CHECK(a.landmarks == b.landmarks);
  // A reset in the middle of a stream forgets the audio before it.
  s.reset();
  s.push(c.audio.data(), c.audio.size() / 2);
  s.reset();
  const Run d = run(s, c.audio, 777, false);
  CHECK(d.landmarks == a.landmarks);
}

TEST(frames_become_ready_at_the_reported_latency) {
  const auto &c = speech();
  Synthesizer s(tiny_model(), SynthOptions{}, c.sample_rate);
  const long long lat = s.latency_samples();
  CHECK(s.latency_seconds() > 0 && s.latency_seconds() < 0.5);
  std::vector<float> x(c.audio.begin(), c.audio.begin() + 40000);
  long pushed = 0;
  bool ok = true;
  for (size_t i = 0; i < x.size(); i += 37) {
    const size_t n = std::min<size_t>(37, x.size() - i);
    s.push(x.data() + i, n);
    pushed += long(n);
    const long ready_total = s.next_frame() + s.frames_ready();
    // Frame k is ready once its time plus the latency has been pushed.
    const long promised = long(std::floor(double(pushed - lat) * 25.0 / c.sample_rate)) + 1;
    if (ready_total < std::max(0L, promised)) ok = false;
    // And not much earlier (the latency is not overstated by more than a frame).
    const long early = long(std::floor(double(pushed - lat) * 25.0 / c.sample_rate + 1.0)) + 1;
    if (ready_total > std::max(0L, early)) ok = false;
    FrameInfo info;
    while (s.frames_ready() > 0) s.skip(&info);
  }
  CHECK(ok);
}

TEST(nan_inf_and_clipping_never_reach_the_picture) {
  std::vector<float> x(16000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = i % 3 == 0 ? NAN : i % 3 == 1 ? INFINITY : 40.0f;
  Synthesizer s(tiny_model(), SynthOptions{}, 16000);
  CHECK(s.push(x.data(), x.size()) == x.size());
  const Run r = run(s, {}, 100, true);
  bool finite = !r.landmarks.empty();
  for (auto &l : r.landmarks)
    for (float v : l) finite = finite && std::isfinite(v);
  CHECK(finite);
}

static int closed_frames(const Run &r) {
  int closed = 0;
  for (auto &l : r.landmarks) closed += metrics::openness(l) < 0.03;
  return closed;
}

TEST(silence_gives_a_closed_mouth) {
  Synthesizer s(tiny_model(), SynthOptions{}, 48000);
  const Run r = run(s, std::vector<float>(48000 * 2, 0.0f), 4800, false);
  CHECK(r.landmarks.size() == 50);
  CHECK(closed_frames(r) == 50);
}

// FrameInfo::rest says which frames show the rest pose: a second of silence
// rests throughout, the speech after it mostly does not, the resting frames
// show one mouth, and without the rest pose nothing rests.
TEST(frame_info_says_when_the_mouth_rests) {
  const corpus::Corpus &c = speech();
  std::vector<float> audio(size_t(c.sample_rate), 0.0f);
  audio.insert(audio.end(), c.audio.begin(), c.audio.end());
  Synthesizer s(tiny_model(), SynthOptions{}, c.sample_rate);
  const Run r = run(s, audio, 4800, false);
  const size_t lead = 25;  // frames in the silence
  int resting = 0, speaking = 0;
  for (size_t n = 0; n < r.rest.size(); ++n) {
    if (n + 2 < lead) CHECK(r.rest[n]);
    if (n >= lead + 2) (r.rest[n] ? resting : speaking) += 1;
  }
  std::printf("    speech: %d frames speak, %d rest\n", speaking, resting);
  CHECK(speaking > 2 * resting);
  // At rest the mouth's landmarks are the rest pose's, frame after frame.
  const LandmarkScheme &sch = tiny_model()->scheme();
  for (size_t n = 1; n + 2 < lead; ++n)
    for (int p : sch.mouth_points)
      CHECK(std::fabs(r.landmarks[n][2 * size_t(p) + 1] - r.landmarks[0][2 * size_t(p) + 1]) < 1e-4f);
  SynthOptions paper;
  paper.rest_pose = false;
  Synthesizer q(tiny_model(), paper, c.sample_rate);
  const Run rq = run(q, audio, 4800, false);
  CHECK(std::count(rq.rest.begin(), rq.rest.end(), true) == 0);
}

// A speaker whose inner lips never touch in the footage (here the lower
// inner lip moved 4 px down in every frame, a tenth of the eye distance)
// still closes the mouth in silence with the rest pose, made from the shape
// model; without it (the paper), silence goes through the clusters, which
// never saw a closed mouth.
TEST(the_rest_pose_closes_a_mouth_that_never_closed_in_training) {
  corpus::CorpusOptions o;
  o.sentences.assign(corpus::training_sentences().begin(), corpus::training_sentences().begin() + 4);
  o.width = o.height = 160;
  o.eye_px = 44;
  const std::vector<corpus::Corpus> corpora{corpus::make_corpus(o)};  // the frame readers read it
  std::vector<TrainingSequence> seqs = corpus::training_sequences(corpora);
  double least = 1e9;
  for (TrainingSequence &q : seqs)
    for (Eigen::VectorXd &shape : q.shapes) {
      if (shape.size() != 136) continue;
      for (int p : {65, 66, 67}) shape(2 * p + 1) += 4.0;
      least = std::min(least, lipsync::openness(shape.data()));
    }
  TrainOptions t;
  t.clusters = 12;
  t.max_texture_modes = 30;
  TrainSummary summary;
  const auto m = std::make_shared<const Model>(train_model(seqs, t, &summary));
  std::printf("    least open training frame %.3f; rest pose: %s\n", least, summary.rest_pose.c_str());
  CHECK(least > 0.05);
  CHECK(summary.rest_pose.find("shape model") != std::string::npos);
  SynthOptions rest, paper;
  paper.rest_pose = false;
  Synthesizer a(m, rest, 48000), b(m, paper, 48000);
  const Run with = run(a, std::vector<float>(48000 * 2, 0.0f), 4800, false);
  const Run without = run(b, std::vector<float>(48000 * 2, 0.0f), 4800, false);
  std::printf("    2 s of silence: closed in %d of %zu frames with the rest pose, %d without\n", closed_frames(with),
              with.landmarks.size(), closed_frames(without));
  CHECK(closed_frames(with) == int(with.landmarks.size()));
  CHECK(closed_frames(without) == 0);
}

TEST(the_silence_gate_can_be_overridden) {
  // Steady noise at -30 dBFS: the model's gate (noise floor test) keeps the
  // mouth closed; with the gate off (gate_db = 0, the paper) the noise drives it.
  std::vector<float> noise(16000 * 4);
  Rng rng(7);
  for (float &v : noise) v = float(0.0316 * 1.732 * (2 * rng.uniform() - 1));
  Synthesizer gated(tiny_model(), SynthOptions{}, 16000);
  SynthOptions off;
  off.gate_db = 0;
  Synthesizer open(tiny_model(), off, 16000);
  const int c_gated = closed_frames(run(gated, noise, 1600, false));
  const int c_open = closed_frames(run(open, noise, 1600, false));
  std::printf("    closed frames in 100 of noise: model's gate %d, gate off %d\n", c_gated, c_open);
  CHECK(c_gated >= 90);
  CHECK(c_open < c_gated);
  SynthOptions bad;
  bad.gate_db = 500;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "gate-db");
}

TEST(other_aspect_ratios_keep_the_face_undistorted) {
  // Twice as wide (plus 2 px) as the model frame: the same face at scale 1,
  // centred, black borders; twice the size: every landmark at twice the distance.
  const auto m = tiny_model();
  const int W = m->frame_width, H = m->frame_height;
  auto landmarks = [&](int w, int h, std::vector<uint8_t> *first_frame) {
    SynthOptions o;
    o.width = w;
    o.height = h;
    Synthesizer s(m, o, 16000);
    s.push(speech().audio.data(), 16000);
    s.finish();
    std::vector<uint8_t> img(size_t(w) * h * 3);
    FrameInfo info;
    s.render(ImageView{img.data(), w, h, size_t(w) * 3, 3, false}, &info);
    if (first_frame) *first_frame = img;
    return info.landmarks;
  };
  std::vector<uint8_t> wide;
  const std::vector<float> base = landmarks(W, H, nullptr), wider = landmarks(2 * W + 2, H, &wide),
                           big = landmarks(2 * W, 2 * H, nullptr);
  double d_wide = 0, d_big = 0;
  for (size_t k = 0; k < base.size(); k += 2) {
    d_wide = std::max({d_wide, std::abs(double(wider[k]) - (base[k] + W / 2 + 1)), std::abs(double(wider[k + 1]) - base[k + 1])});
    d_big = std::max({d_big, std::abs(double(big[k]) - 2 * base[k]), std::abs(double(big[k + 1]) - 2 * base[k + 1])});
  }
  CHECK(d_wide < 1e-3);
  CHECK(d_big < 1e-3);
  // The pillarbox borders are black; the middle is the plate.
  long border = 0, middle = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W / 2; ++x)
      for (int c = 0; c < 3; ++c) {
        border += wide[(size_t(y) * (2 * W + 2) + size_t(x)) * 3 + size_t(c)];
        middle += wide[(size_t(y) * (2 * W + 2) + size_t(x + W / 2 + 1 + W / 4)) * 3 + size_t(c)];
      }
  CHECK(border == 0);
  CHECK(middle > 0);
}

TEST(output_layouts_agree) {
  const auto &c = speech();
  std::vector<float> x(c.audio.begin(), c.audio.begin() + 30000);
  auto frame = [&](int channels, bool bgr, int w, int h) {
    SynthOptions o;
    o.channels = channels; o.bgr = bgr; o.width = w; o.height = h;
    Synthesizer s(tiny_model(), o, c.sample_rate);
    s.push(x.data(), x.size());
    std::vector<uint8_t> img(size_t(s.width()) * s.height() * size_t(channels));
    ImageView v{img.data(), s.width(), s.height(), size_t(s.width()) * channels, channels, bgr};
    for (int k = 0; k < 10; ++k) s.render(v, nullptr);
    return img;
  };
  const auto rgb = frame(3, false, 0, 0), bgrx = frame(4, true, 0, 0);
  bool same = true;
  for (size_t p = 0; p < rgb.size() / 3; ++p)
    same = same && rgb[3 * p] == bgrx[4 * p + 2] && rgb[3 * p + 1] == bgrx[4 * p + 1] && rgb[3 * p + 2] == bgrx[4 * p] &&
           bgrx[4 * p + 3] == 255;
  CHECK(same);
  const auto big = frame(3, false, 320, 240);
  CHECK(big.size() == size_t(320) * 240 * 3);
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), SynthOptions{}, 4000), "outside");
  SynthOptions bad;
  bad.width = 5;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "output size");
}

TEST(threads_share_one_model) {
  const auto &c = speech();
  Synthesizer s0(tiny_model(), SynthOptions{}, c.sample_rate);
  const Run ref = run(s0, c.audio, 1000, true);
  std::vector<Run> out(4);
  std::vector<std::thread> th;
  for (int t = 0; t < 4; ++t)
    th.emplace_back([&, t] {
      Synthesizer s(tiny_model(), SynthOptions{}, c.sample_rate);
      out[size_t(t)] = run(s, c.audio, 1000, true);
    });
  for (auto &t : th) t.join();
  for (const Run &r : out) CHECK(r.landmarks == ref.landmarks);
}

// Frames whose parameters repeat (the rest pose through a pause) are copied
// from a held frame instead of drawn: every frame must be the frame drawn.
TEST(held_frames_are_the_frames_drawn) {
  const auto &c = speech();
  std::vector<float> audio(c.audio);
  audio.insert(audio.end(), size_t(c.sample_rate) * 3 / 2, 0.0f);  // a 1.5 s pause
  audio.insert(audio.end(), c.audio.begin(), c.audio.end());
  SynthOptions drawn;
  drawn.reuse_frames = false;
  drawn.width = drawn.height = 96;
  SynthOptions reused = drawn;
  reused.reuse_frames = true;
  Synthesizer a(tiny_model(), reused, c.sample_rate), b(tiny_model(), drawn, c.sample_rate);
  for (int pass = 0; pass < 2; ++pass) {  // the second after a reset
    std::vector<uint8_t> ib(size_t(b.width()) * b.height() * 3);
    ImageView vb{ib.data(), b.width(), b.height(), size_t(b.width()) * 3, 3, false};
    // A stride wider than the row: held frames are copied row by row, and the
    // padding stays untouched.
    std::vector<uint8_t> wa(size_t(a.width() * 3 + 8) * a.height(), 7);
    ImageView wva{wa.data(), a.width(), a.height(), size_t(a.width() * 3 + 8), 3, false};
    long frames = 0, same = 0;
    const long before = a.repeated_frames();
    for (size_t i = 0; i < audio.size(); i += 1000) {
      const size_t n = std::min<size_t>(1000, audio.size() - i);
      a.push(audio.data() + i, n);
      b.push(audio.data() + i, n);
      while (a.frames_ready() > 0 && b.frames_ready() > 0) {
        a.render(wva, nullptr);
        b.render(vb, nullptr);
        bool eq = true;
        for (int y = 0; y < a.height(); ++y) {
          eq = eq && std::memcmp(&wa[size_t(y) * wva.stride], &ib[size_t(y) * vb.stride], vb.stride) == 0;
          for (size_t k = vb.stride; k < wva.stride; ++k) eq = eq && wa[size_t(y) * wva.stride + k] == 7;
        }
        same += eq;
        ++frames;
      }
    }
    const long held = a.repeated_frames() - before;
    std::printf("  pass %d: %ld frames, %ld copied from a held frame, %ld identical to the drawn ones\n", pass,
                frames, held, same);
    CHECK(frames > 100);
    CHECK(same == frames);
    CHECK(held >= 25);  // most of the pause's 37 frames
    CHECK(b.repeated_frames() == 0);
    a.reset();
    b.reset();
  }
}

// The held-frame key covers every parameter, not only the shape: a model
// whose shapes never move (every node's shape modes zeroed) changes only its
// texture with the speech, so a key compared over the shape alone (or any
// part of it) would copy a held frame over frames that differ.
TEST(a_frame_whose_shape_stands_still_is_drawn_anew_when_its_texture_moves) {
  auto frozen = std::make_shared<Model>(*tiny_model());
  for (NodeModel &n : frozen->nodes) n.shape.P.setZero();
  frozen->prepare();
  const std::shared_ptr<const Model> m = frozen;
  const auto &c = speech();
  SynthOptions drawn;
  drawn.reuse_frames = false;
  drawn.width = drawn.height = 96;
  SynthOptions reused = drawn;
  reused.reuse_frames = true;
  Synthesizer a(m, reused, c.sample_rate), b(m, drawn, c.sample_rate);
  a.push(c.audio.data(), c.audio.size());
  b.push(c.audio.data(), c.audio.size());
  a.finish();
  b.finish();
  std::vector<uint8_t> ia(size_t(96) * 96 * 3), ib(ia.size()), last;
  ImageView va{ia.data(), 96, 96, 96 * 3, 3, false}, vb{ib.data(), 96, 96, 96 * 3, 3, false};
  FrameInfo fa, fb;
  long frames = 0, same = 0, moved = 0, shape_still = 0;
  std::vector<float> first_shape;
  while (a.frames_ready() > 0 && b.frames_ready() > 0) {
    a.render(va, &fa);
    b.render(vb, &fb);
    if (first_shape.empty()) first_shape = fa.landmarks;
    same += ia == ib;
    moved += !last.empty() && ib != last;
    // The lids are placed at the mean aperture; blinks move them: count the frames with the face's shape unchanged.
    shape_still += fa.blink == 0.0f && fa.landmarks == first_shape;
    last = ib;
    ++frames;
  }
  std::printf("    %ld frames, %ld with the first frame's shape, %ld unlike the one before; %ld identical to the "
              "drawn ones, %ld copied\n", frames, shape_still, moved, same, a.repeated_frames());
  CHECK(frames > 100);
  CHECK(shape_still > frames / 2);
  CHECK(moved > frames / 2);
  CHECK(same == frames);
}

TEST(no_heap_allocation_per_frame) {
  const auto &c = speech();
  // The paper's PCA texture, and the speaker's own frames with their correction.
  for (const auto &model : {tiny_model(), tiny_model_with_frames()}) {
    Synthesizer s(model, SynthOptions{}, c.sample_rate);
    std::vector<uint8_t> img(size_t(s.width()) * s.height() * 3);
    ImageView v{img.data(), s.width(), s.height(), size_t(s.width()) * 3, 3, false};
    FrameInfo info;
    size_t i = 0;
    const size_t chunk = 882;  // one frame of 22.05 kHz audio
    auto step = [&] {
      s.push(c.audio.data() + i, chunk);
      i += chunk;
      while (s.frames_ready() > 0) s.render(v, &info);
    };
    for (int k = 0; k < 20; ++k) step();  // warm up: buffers reach their working size
    const long before = g_allocs.load();
    int frames = 0;
    while (i + chunk <= c.audio.size() && frames < 100) { step(); ++frames; }
    const long allocs = g_allocs.load() - before;
    std::printf("  %s: %ld heap allocations over %d frames\n", s.uses_frames(1) ? "texture=frames" : "texture=pca",
                allocs, frames);
    CHECK(frames >= 50);
    CHECK(allocs == 0);
  }
  // The re-sync's compositor (the frames with their correction and shading),
  // drawing into the corpus's own footage at its landmarks.
  {
    const auto model = tiny_model_with_frames();
    Synthesizer s(model, SynthOptions{}, c.sample_rate);
    MouthCompositor comp(*model, SynthOptions{});
    const int W = c.options.width, H = c.options.height;
    std::vector<uint8_t> img(size_t(W) * size_t(H) * 3, 128);
    ImageView v{img.data(), W, H, size_t(W) * 3, 3, false};
    std::vector<std::vector<float>> lm;
    for (const Eigen::VectorXd &sh : c.shapes) lm.emplace_back(sh.data(), sh.data() + sh.size());
    FrameInfo info;
    size_t i = 0;
    const size_t chunk = 882;
    auto step = [&] {
      s.push(c.audio.data() + i, chunk);
      i += chunk;
      while (s.frames_ready() > 0) {
        const size_t n = size_t(s.next_frame()) % lm.size();
        s.skip(&info);
        comp.draw(s, v, lm[n].data(), &info);
      }
    };
    for (int k = 0; k < 20; ++k) step();
    const long before = g_allocs.load();
    int frames = 0;
    while (i + chunk <= c.audio.size() && frames < 100) { step(); ++frames; }
    const long allocs = g_allocs.load() - before;
    std::printf("  re-sync compositor: %ld heap allocations over %d frames\n", allocs, frames);
    CHECK(frames >= 50);
    CHECK(allocs == 0);
  }
}

static double sd_of(const std::vector<float> &v, size_t from = 0) {
  double m = 0, q = 0;
  for (size_t i = from; i < v.size(); ++i) m += v[i];
  m /= double(v.size() - from);
  for (size_t i = from; i < v.size(); ++i) q += (v[i] - m) * (v[i] - m);
  return std::sqrt(q / double(v.size() - from));
}

TEST(speech_does_not_move_the_eyelids) {
  // The tiny model's training face blinks, so its face clusters carry lid
  // shapes that speech then selects (Eyes::Speech with the nearest cluster,
  // the paper; a soft blend averages most of them away). Open eyes keep the
  // mean aperture whatever the speech.
  const auto &c = speech();
  SynthOptions paper, open;
  paper.eyes = Eyes::Speech;
  paper.selection = Selection::Hard;  // eq. (8): whole clusters' lids, not a blend of them
  open.eyes = Eyes::Open;
  Synthesizer sp(tiny_model(), paper, c.sample_rate), so(tiny_model(), open, c.sample_rate);
  const Run a = run(sp, c.audio, 1000, true), b = run(so, c.audio, 1000, true);
  const double sd_speech = sd_of(a.eyes), sd_open = sd_of(b.eyes);
  std::printf("    eye openness s.d. over %zu frames: eyes=speech %.4f, eyes=open %.5f\n", a.eyes.size(), sd_speech,
              sd_open);
  CHECK(a.eyes.size() == b.eyes.size());
  CHECK(sd_speech > 0.002);
  CHECK(sd_open < 0.1 * sd_speech);
  float lo = 1e9f;
  for (float e : b.eyes) lo = std::min(lo, e);
  CHECK(lo > 0.05f);  // never closed
  for (float x : b.blink) CHECK(x == 0.0f);
  CHECK(Eyes(eyes_names().parse("blink")) == Eyes::Blink);
  CHECK_THROWS_WITH(eyes_names().parse("wink"), "eyes must be speech, open or blink, not 'wink'");
}

// Soft selection with distance_weight = 1 weights the clusters by
// exp(-D_i / 2T) of eq. (8)'s distance: as T -> 0 that is the paper's nearest
// cluster (Selection::Hard) frame for frame; at T = 1 it blends, and a weight
// of 0.5 lies between it and the posterior (distance_weight = 0, the soft
// selection before).
TEST(the_distance_weight_reaches_the_nearest_cluster_as_the_temperature_falls) {
  const auto &c = speech();
  SynthOptions hard, cold, warm, half, post;
  hard.selection = Selection::Hard;
  cold.distance_weight = warm.distance_weight = 1;
  cold.soft_temperature = 1e-6;
  half.distance_weight = 0.5;
  Synthesizer sh(tiny_model(), hard, c.sample_rate), sc(tiny_model(), cold, c.sample_rate),
      sw(tiny_model(), warm, c.sample_rate), sf(tiny_model(), half, c.sample_rate),
      sp(tiny_model(), post, c.sample_rate);
  const Run rh = run(sh, c.audio, 4096, false), rc = run(sc, c.audio, 4096, false),
            rw = run(sw, c.audio, 4096, false), rf = run(sf, c.audio, 4096, false),
            rp = run(sp, c.audio, 4096, false);
  auto gap = [](const std::vector<float> &a, const std::vector<float> &b) {
    double m = 0;
    for (size_t k = 0; k < a.size() && k < b.size(); ++k) m = std::max(m, double(std::abs(a[k] - b[k])));
    return m;
  };
  // The mean over frames of the largest landmark difference, in pixels.
  double cold_hard = 0, warm_hard = 0, warm_post = 0, half_post = 0, half_warm = 0;
  size_t cold_same = 0;
  const size_t n = std::min({rh.landmarks.size(), rc.landmarks.size(), rw.landmarks.size(), rf.landmarks.size(),
                             rp.landmarks.size()});
  for (size_t f = 0; f < n; ++f) {
    const double g = gap(rh.landmarks[f], rc.landmarks[f]);
    cold_hard += g / double(n);
    cold_same += g < 1e-3;
    warm_hard += gap(rh.landmarks[f], rw.landmarks[f]) / double(n);
    warm_post += gap(rp.landmarks[f], rw.landmarks[f]) / double(n);
    half_post += gap(rp.landmarks[f], rf.landmarks[f]) / double(n);
    half_warm += gap(rw.landmarks[f], rf.landmarks[f]) / double(n);
  }
  std::printf("    %zu frames; mean largest landmark gap, weight 1: T = 1e-6 to the nearest cluster's %.4f px (the "
              "same in %zu frames; the rest are exact ties of D), T = 1 to it %.3f px, to the posterior's %.3f px; "
              "weight 0.5 to the posterior's %.3f px, to weight 1's %.3f px\n",
              n, cold_hard, cold_same, warm_hard, warm_post, half_post, half_warm);
  CHECK(n > 100);
  CHECK(rh.landmarks.size() == rc.landmarks.size() && rh.landmarks.size() == rp.landmarks.size());
  CHECK(cold_same >= n * 9 / 10);
  CHECK(cold_hard < 0.05 * warm_hard);
  CHECK(warm_post > 0.05);
  CHECK(half_post > 0.01 && half_warm > 0.01);
  CHECK(half_post < warm_post && half_warm < warm_post);
  SynthOptions bad;
  bad.distance_weight = 1.5;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "distance-weight must be in [0, 1]");
}

TEST(blinks_are_natural_seeded_and_independent_of_the_speech) {
  // A minute of speech (the clip looped) and a minute of silence.
  const auto &c = speech();
  std::vector<float> talk;
  while (talk.size() < size_t(c.sample_rate) * 60) talk.insert(talk.end(), c.audio.begin(), c.audio.end());
  talk.resize(size_t(c.sample_rate) * 60);
  const std::vector<float> quiet(talk.size(), 0.0f);
  SynthOptions o;  // the default: Eyes::Blink, seed 1
  Synthesizer s1(tiny_model(), o, c.sample_rate), s2(tiny_model(), o, c.sample_rate);
  const Run a = run(s1, talk, 2205, false), b = run(s2, quiet, 4410, false);
  SynthOptions o7 = o;
  o7.blink_seed = 7;
  Synthesizer s3(tiny_model(), o7, c.sample_rate);
  const Run d = run(s3, talk, 2205, false);
  CHECK(a.blink == b.blink);   // blinks follow time and the seed, not the speech
  CHECK(a.blink != d.blink);   // another seed, other blinks
  float open_ap = 0;
  for (size_t i = 0; i < a.eyes.size(); ++i) if (a.blink[i] == 0) open_ap = std::max(open_ap, a.eyes[i]);
  int blinks = 0, longest = 0, run_len = 0, shut = 0;
  float deepest = 1;
  for (size_t i = 0; i <= a.blink.size(); ++i) {
    if (i < a.blink.size() && a.blink[i] > 0) {
      ++run_len;
      deepest = std::min(deepest, a.eyes[i]);
      continue;
    }
    if (run_len > 0) {
      ++blinks;
      longest = std::max(longest, run_len);
      if (deepest < 0.1f * open_ap) ++shut;
    }
    run_len = 0;
    deepest = 1;
  }
  const double minutes = double(a.blink.size()) / 25.0 / 60.0;
  std::printf("    %d blinks in %.2f min (%.1f a minute), %d of them shut, the longest %d frames; open aperture %.3f\n",
              blinks, minutes, blinks / minutes, shut, longest, open_ap);
  CHECK(blinks / minutes >= 10 && blinks / minutes <= 30);  // people blink 10-30 times a minute when talking
  CHECK(shut == blinks);                                   // each blink shuts the eyes
  CHECK(longest * 40 <= 400);                              // and lasts at most 0.4 s
  // A reset stream repeats its blinks.
  s1.reset();
  const Run again = run(s1, talk, 1000, false);
  CHECK(again.blink == a.blink);
}

// The mouth's opening direction (Model::Derived::open_dir): c moved by e along
// it opens the mouth by e in openness, to first order (eq. (1) is linear).
TEST(opening_direction_opens_the_mouth_by_one_unit_per_unit) {
  const Model &m = *tiny_model();
  const LandmarkScheme &sch = m.scheme();
  int with_dir = 0;
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const VecF &dir = m.derived[ni].open_dir;
    if (dir.size() == 0) continue;
    ++with_dir;
    CHECK(dir.size() == m.nodes[ni].n_c());
    // The whole face at its mean, this node's points from x = x̄ + A_x c.
    auto openness_at = [&](float e) {
      std::vector<float> full(2 * size_t(sch.n_points), 0.0f);
      const NodeModel &root = m.nodes[0];
      for (size_t k = 0; k < root.points.size(); ++k) {
        full[2 * size_t(root.points[k])] = root.shape.mean(Eigen::Index(2 * k));
        full[2 * size_t(root.points[k]) + 1] = root.shape.mean(Eigen::Index(2 * k + 1));
      }
      const VecF x = m.nodes[ni].shape.mean + m.derived[ni].Ax * (e * dir);
      for (size_t k = 0; k < m.nodes[ni].points.size(); ++k) {
        full[2 * size_t(m.nodes[ni].points[k])] = x(Eigen::Index(2 * k));
        full[2 * size_t(m.nodes[ni].points[k]) + 1] = x(Eigen::Index(2 * k + 1));
      }
      return lipsync::openness(full.data(), sch);
    };
    const double o0 = openness_at(0), o1 = openness_at(0.01f);
    std::printf("  node %zu: openness %.4f at the mean, %.4f moved 0.01 along the direction\n", ni, o0, o1);
    CHECK_NEAR(o1 - o0, 0.01, 0.002);
  }
  CHECK(with_dir >= 1);  // the mouth node has the inner lips
}

// energy_drive opens the mouth on speech frames only, and 0 is the paper's.
TEST(energy_drive_opens_the_mouth_with_the_voice_and_leaves_silence_alone) {
  const corpus::Corpus &c = speech();
  SynthOptions off, on;
  off.energy_drive = 0;
  on.energy_drive = 0.1;
  Synthesizer a(tiny_model(), off, c.sample_rate), b(tiny_model(), on, c.sample_rate);
  const Run ra = run(a, c.audio, 4096, false), rb = run(b, c.audio, 4096, false);
  CHECK(ra.landmarks.size() == rb.landmarks.size());
  double sum_a = 0, sum_b = 0;
  int same = 0, opened = 0;
  for (size_t n = 0; n < ra.landmarks.size() && n < rb.landmarks.size(); ++n) {
    const double oa = metrics::openness(ra.landmarks[n]), ob = metrics::openness(rb.landmarks[n]);
    sum_a += oa;
    sum_b += ob;
    same += std::abs(oa - ob) < 1e-6;
    opened += ob > oa + 1e-4;
  }
  std::printf("  mean openness %.4f without, %.4f with; %d frames the same, %d wider\n",
              sum_a / double(ra.landmarks.size()), sum_b / double(rb.landmarks.size()), same, opened);
  CHECK(sum_b > sum_a);
  CHECK(opened > int(ra.landmarks.size()) / 4);  // the speech
  CHECK(same > 10);                              // the pauses (the rest pose), untouched
  SynthOptions bad;
  bad.energy_drive = 2;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "energy-drive");
}

// The drive band: a hum with the lips shut (a nasal murmur, the voice bar of
// a b: harmonics of 150 Hz up to 600 Hz) after an open vowel (harmonics up to
// 3 kHz) gets little drive from 1000-3000 Hz, the default, and nearly a
// vowel's from 300-3000 Hz, the earlier band.
TEST(the_drive_band_leaves_out_a_murmur_below_it) {
  const int rate = 16000;
  std::vector<float> audio(size_t(3.2 * rate), 0.0f);
  for (size_t i = size_t(0.8 * rate); i < size_t(2.6 * rate); ++i) {
    const double t = double(i) / rate;
    const int top = t < 1.6 ? 20 : 4;  // 3 kHz, then 600 Hz
    double x = 0;
    for (int h = 1; h <= top; ++h) x += std::sin(2 * M_PI * 150 * h * t + h);
    audio[i] = float(0.03 * x);
  }
  auto opening = [&](double w, double low, double t0, double t1) {
    SynthOptions o;
    o.energy_drive = w;
    o.drive_low_hz = low;
    o.quiet_rest = 0;
    Synthesizer s(tiny_model(), o, rate);
    const Run r = run(s, audio, 4096, false);
    double sum = 0;
    int n = 0;
    for (size_t k = 0; k < r.landmarks.size(); ++k)
      if (double(k) / 25 > t0 && double(k) / 25 < t1) { sum += metrics::openness(r.landmarks[k]); ++n; }
    return n ? sum / n : 0.0;
  };
  const double hum0 = opening(0, 1000, 1.8, 2.5), vowel0 = opening(0, 1000, 1.0, 1.5);
  const double hum_hi = opening(0.1, 1000, 1.8, 2.5) - hum0, hum_lo = opening(0.1, 300, 1.8, 2.5) - hum0;
  const double vowel_hi = opening(0.1, 1000, 1.0, 1.5) - vowel0, vowel_lo = opening(0.1, 300, 1.0, 1.5) - vowel0;
  std::printf("  opened by the drive: vowel %.4f (1000-3000 Hz) / %.4f (300-3000 Hz), murmur %.4f / %.4f\n",
              vowel_hi, vowel_lo, hum_hi, hum_lo);
  CHECK(vowel_hi > 0.05 && vowel_lo > 0.05);  // a vowel fills both bands
  CHECK(hum_lo > 0.02);                       // the whole voice band hears the murmur
  CHECK(hum_hi < 0.2 * hum_lo);               // the drive band does not
  SynthOptions bad;
  bad.drive_low_hz = 3000;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "drive-low-hz");
}

// quiet_rest: a stretch of quiet speech (the clip's own speech at -26 dB, as
// the murmur in a continuous speaker's pauses can be) relaxes toward the rest
// pose; the loud speech before it is untouched, and 0 is the paper's.
TEST(quiet_rest_relaxes_quiet_speech_and_leaves_loud_speech_alone) {
  const corpus::Corpus &c = speech();
  const int rate = c.sample_rate;
  std::vector<float> audio = c.audio;
  const size_t q0 = size_t(1.6 * rate), q1 = std::min(audio.size(), size_t(3.2 * rate));
  for (size_t i = q0; i < q1; ++i) audio[i] *= 0.05f;
  SynthOptions off, on;
  off.quiet_rest = 0;
  on.quiet_rest = 0.25;
  Synthesizer a(tiny_model(), off, rate), b(tiny_model(), on, rate);
  const Run ra = run(a, audio, 4096, false), rb = run(b, audio, 4096, false);
  CHECK(ra.landmarks.size() == rb.landmarks.size() && ra.landmarks.size() > 90);
  if (ra.landmarks.size() != rb.landmarks.size() || ra.landmarks.size() <= 90) return;
  const double rest = metrics::openness(ra.landmarks[0]);  // the leading silence: the rest pose
  // Frames well inside the quiet stretch (past the 0.12 s hold and the
  // smoothing), and loud frames well before it. A loud frame is untouched
  // when no frame within the smoothing window of it is quiet: the largest
  // 40 ms RMS over its last 0.12 s (the hold) under quiet_rest (0.25) of the
  // largest so far. The sentence's own dips (a stop's closure, -41 and -50 dB
  // at 1.04-1.12 s) are quiet too, and eased, as they should be.
  const auto rms = [&](double t) {
    const long i0 = long(t * rate), m = long(0.02 * rate);
    double e = 0;
    long n = 0;
    for (long i = std::max(0L, i0 - m); i < std::min(long(audio.size()), i0 + m); ++i, ++n) e += double(audio[size_t(i)]) * audio[size_t(i)];
    return n ? std::sqrt(e / double(n)) : 0.0;
  };
  std::vector<char> quiet_frame(ra.landmarks.size(), 0);
  double peak = 0;
  const int hold = int(std::ceil(0.12 * 25));
  for (size_t n = 0; n < ra.landmarks.size(); ++n) {
    double held = 0;
    for (int k = 0; k <= hold && k <= int(n); ++k) held = std::max(held, rms(double(n - size_t(k)) / 25));
    peak = std::max(peak, rms(double(n) / 25));
    quiet_frame[n] = held < 0.25 * peak;
  }
  const int reach = 1;  // the smoothing's half window (3 frames)
  double dep_a = 0, dep_b = 0;
  int quiet = 0, loud_same = 0, loud = 0, loud_all = 0;
  for (size_t n = 0; n < ra.landmarks.size(); ++n) {
    const double t = double(n) / 25;
    const double oa = metrics::openness(ra.landmarks[n]), ob = metrics::openness(rb.landmarks[n]);
    if (t > 1.6 + 0.4 && t < 3.2 - 0.2) {
      dep_a += std::abs(oa - rest);
      dep_b += std::abs(ob - rest);
      ++quiet;
    } else if (t < 1.6 - 0.4) {
      ++loud_all;
      bool near_quiet = false;
      for (long k = long(n) - reach; k <= long(n) + reach; ++k)
        near_quiet = near_quiet || (k >= 0 && k < long(quiet_frame.size()) && quiet_frame[size_t(k)]);
      if (near_quiet) continue;
      ++loud;
      loud_same += ra.landmarks[n] == rb.landmarks[n];
    }
  }
  std::printf("  quiet stretch (%d frames): mean departure from the rest pose %.4f without, %.4f with; "
              "%d of %d loud frames far from any quiet one, %d of them the same to the bit\n", quiet, dep_a / quiet,
              dep_b / quiet, loud, loud_all, loud_same);
  CHECK(dep_a / quiet > 0.005);       // the quiet speech moves the mouth without quiet_rest
  CHECK(dep_b < 0.5 * dep_a);         // and much less with it
  CHECK(loud >= loud_all / 2);        // most of the loud speech is far from a quiet frame
  CHECK(loud_same == loud);           // and keeps its motion exactly
  SynthOptions bad;
  bad.quiet_rest = 2;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, 16000), "quiet-rest");
}

TEST(a_smaller_texture_gives_a_smaller_model_of_the_same_face) {
  // TrainOptions::texture_scale: half the resolution, a quarter of the
  // texture samples, and the same face on the screen.
  const auto half = std::make_shared<Model>(make_tiny_model("en-us", 0.5));
  const auto &full = tiny_model();
  for (size_t ni = 0; ni < half->nodes.size(); ++ni) {
    const double ratio = double(half->nodes[ni].frame.samples()) / double(full->nodes[ni].frame.samples());
    std::printf("  node %zu: %d texture samples, %.3f of the full model's\n", ni, half->nodes[ni].frame.samples(), ratio);
    CHECK(ratio > 0.2 && ratio < 0.32);
  }
  const corpus::Corpus &c = speech();
  SynthOptions o;
  Synthesizer a(full, o, c.sample_rate), b(half, o, c.sample_rate);
  std::vector<uint8_t> ia(size_t(a.width()) * a.height() * 3), ib(ia.size());
  const ImageView va{ia.data(), a.width(), a.height(), size_t(a.width()) * 3, 3, false};
  const ImageView vb{ib.data(), b.width(), b.height(), size_t(b.width()) * 3, 3, false};
  a.push(c.audio.data(), c.audio.size());
  b.push(c.audio.data(), c.audio.size());
  double se = 0;
  size_t count = 0;
  int frames = 0;
  while (a.frames_ready() > 0 && b.frames_ready() > 0 && frames < 50) {
    a.render(va, nullptr);
    b.render(vb, nullptr);
    for (size_t i = 0; i < ia.size(); ++i) se += (double(ia[i]) - ib[i]) * (double(ia[i]) - ib[i]);
    count += ia.size();
    ++frames;
  }
  const double psnr = 10 * std::log10(255.0 * 255.0 / (se / double(count)));
  std::printf("  %d frames: PSNR %.1f dB against the full-resolution model\n", frames, psnr);
  CHECK(frames == 50);
  // The same face, softer: 51.1 dB measured (the AVX2 and the generic kernels
  // alike). 45 leaves 6 dB for other machines' rounding; a texture sampled
  // wrongly (another node's, shifted, or at the wrong scale) falls below 30.
  CHECK(psnr > 45);
}

TEST_MAIN

// The voice activity detector (audio/vad.h) keeps the speech and calls
// digital silence silence; as a gate it leaves the mouth of clean speech as it
// was.
TEST(voice_activity_keeps_the_speech) {
  const auto &c = speech();
  std::vector<float> a = c.audio;
  a.insert(a.end(), size_t(c.sample_rate), 0.0f);
  a.insert(a.end(), c.audio.begin(), c.audio.end());
  FrameFeatures ff(MfccOptions{}, c.sample_rate, 25, 1);
  ff.set_voice_activity(2);
  ff.push(a.data(), a.size());
  CHECK_THROWS_WITH(ff.set_voice_activity(2), "before any audio");
  ff.finish();
  std::vector<float> f(size_t(ff.dim())), c0;
  std::vector<bool> voiced;
  while (ff.frames_ready() > 0) {
    ff.pull(f.data());
    c0.push_back(f[0]);
    voiced.push_back(ff.voiced());
  }
  const float peak = *std::max_element(c0.begin(), c0.end());
  const double first = double(c.audio.size()) / c.sample_rate;
  int loud = 0, loud_voiced = 0, zeros = 0, zeros_voiced = 0;
  for (size_t n = 0; n < c0.size(); ++n) {
    const double t = double(n) / 25.0;
    if (t > first + 0.1 && t < first + 0.9) { ++zeros; zeros_voiced += voiced[n]; }
    else if (c0[n] > peak - float(2 * std::log(10.0))) { ++loud; loud_voiced += voiced[n]; }  // within 20 dB
  }
  std::printf("    voiced: %d of %d frames within 20 dB of the peak, %d of %d frames of digital silence\n",
              loud_voiced, loud, zeros_voiced, zeros);
  CHECK(loud > 50 && loud_voiced >= 0.95 * loud);
  CHECK(zeros >= 19 && zeros_voiced == 0);
  // The same decisions however the audio is split (frames pulled as soon as ready).
  {
    FrameFeatures g(MfccOptions{}, c.sample_rate, 25, 1);
    g.set_voice_activity(2);
    std::vector<bool> v2;
    for (size_t i = 0; i < a.size(); i += 37) {
      g.push(a.data() + i, std::min<size_t>(37, a.size() - i));
      while (g.frames_ready() > 0) { g.pull(f.data()); v2.push_back(g.voiced()); }
    }
    g.finish();
    while (g.frames_ready() > 0) { g.pull(f.data()); v2.push_back(g.voiced()); }
    CHECK(v2 == voiced);
  }
  CHECK_THROWS_WITH(VoiceActivity(5, 16000), "level must be 1-4");
  CHECK_THROWS_WITH(VoiceActivity(2, 44100), "8, 16, 32 or 48 kHz");
  // As a gate on the clip: open mouths it closes are few.
  SynthOptions on, off, bad;
  on.vad = 2;
  off.vad = 0;
  bad.vad = 7;
  CHECK_THROWS_WITH(Synthesizer(tiny_model(), bad, c.sample_rate), "vad must be");
  Synthesizer s_on(tiny_model(), on, c.sample_rate), s_off(tiny_model(), off, c.sample_rate);
  const Run r_on = run(s_on, c.audio, 1000, false), r_off = run(s_off, c.audio, 1000, false);
  CHECK(r_on.landmarks.size() == r_off.landmarks.size());
  int open_off = 0, closed_by_vad = 0;
  for (size_t n = 0; n < r_off.landmarks.size(); ++n) {
    if (metrics::openness(r_off.landmarks[n]) < 0.03) continue;
    ++open_off;
    closed_by_vad += metrics::openness(r_on.landmarks[n]) < 0.03;
  }
  std::printf("    mouth open in %d frames without the gate, %d of them closed by it\n", open_off, closed_by_vad);
  CHECK(open_off > 30 && closed_by_vad <= 0.05 * open_off);
}

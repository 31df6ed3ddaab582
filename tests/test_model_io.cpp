// The *.sfm file: bit-exact round trips, and clear errors for truncated,
// corrupted and mislabelled files.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "speechface/error.h"
#include "speechface/model/model.h"
#include "speechface/stats/cluster.h"
#include "speechface/train/speech_offset.h"
#include "tiny_model.h"

using namespace speechface;

static void set_crc(std::vector<uint8_t> &b) {
  const uint32_t c = crc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + size_t(i)] = uint8_t(c >> (8 * i));
}

TEST(save_load_is_bit_exact) {
  const auto m = tiny_model();
  const std::vector<uint8_t> a = serialize_model(*m);
  const auto loaded = load_model_from_memory(a, "tiny.sfm");
  const std::vector<uint8_t> b = serialize_model(*loaded);
  CHECK(a == b);
  CHECK(loaded->nodes.size() == 2);
  CHECK(loaded->nodes[1].clusters.size() == m->nodes[1].clusters.size());
  CHECK((loaded->derived[0].Ag - m->derived[0].Ag).cwiseAbs().maxCoeff() == 0.0f);
  const std::string path = "test-model-io.sfm";
  save_model(*m, path);
  const auto from_file = load_model(path);
  CHECK(serialize_model(*from_file) == a);
  std::remove(path.c_str());
}

// The file without one section: count, total length and CRC made consistent.
static std::vector<uint8_t> without_section(const std::vector<uint8_t> &in, const char *tag) {
  auto u32 = [&](size_t at) { uint32_t v = 0; for (int i = 0; i < 4; ++i) v |= uint32_t(in[at + size_t(i)]) << (8 * i); return v; };
  auto u64 = [&](size_t at) { uint64_t v = 0; for (int i = 0; i < 8; ++i) v |= uint64_t(in[at + size_t(i)]) << (8 * i); return v; };
  std::vector<uint8_t> out(in.begin(), in.begin() + 24);
  const uint32_t n = u32(20);
  size_t at = 24;
  uint32_t kept = 0;
  for (uint32_t k = 0; k < n; ++k) {
    const uint64_t len = u64(at + 4);
    if (std::string(in.begin() + long(at), in.begin() + long(at) + 4) != tag) {
      out.insert(out.end(), in.begin() + long(at), in.begin() + long(at + 12 + len));
      ++kept;
    }
    at += 12 + size_t(len);
  }
  out.resize(out.size() + 4);
  for (int i = 0; i < 4; ++i) out[20 + size_t(i)] = uint8_t(kept >> (8 * i));
  for (int i = 0; i < 8; ++i) out[12 + size_t(i)] = uint8_t(uint64_t(out.size()) >> (8 * i));
  set_crc(out);
  return out;
}

TEST(the_speech_hold_is_kept_and_older_models_have_none) {
  Model m = make_tiny_model();
  m.speech.features.speech_margin_db = 12.5;
  m.speech.features.speech_hold_s = 0.4;
  const std::vector<uint8_t> a = serialize_model(m);
  const auto loaded = load_model_from_memory(a, "hold.sfm");
  CHECK(loaded->speech.features.speech_margin_db == 12.5);
  CHECK(loaded->speech.features.speech_hold_s == 0.4);
  // A model written before the GATE section: the hold is off.
  const std::vector<uint8_t> old = without_section(a, "GATE");
  CHECK(old.size() + 12 + 16 == a.size());
  const auto older = load_model_from_memory(old, "old.sfm");
  CHECK(older->speech.features.speech_hold_s == 0.0);
  // Out-of-range values are refused by name.
  m.speech.features.speech_hold_s = 11;
  CHECK_THROWS_WITH(load_model_from_memory(serialize_model(m), "bad.sfm"), "speech_hold_s");
}

TEST(the_voice_activity_level_is_kept_and_older_models_have_none) {
  Model m = make_tiny_model();
  CHECK(m.speech.features.vad == 2);  // the training default
  m.speech.features.vad = 3;
  const std::vector<uint8_t> a = serialize_model(m);
  CHECK(load_model_from_memory(a, "vad.sfm")->speech.features.vad == 3);
  // A model written before the VAD section: no detector.
  const std::vector<uint8_t> old = without_section(a, "VAD ");
  CHECK(old.size() + 12 + 4 == a.size());
  CHECK(load_model_from_memory(old, "old.sfm")->speech.features.vad == 0);
  // Out-of-range levels are refused by name.
  m.speech.features.vad = 5;
  CHECK_THROWS_WITH(load_model_from_memory(serialize_model(m), "bad.sfm"), "voice activity level 5");
}

TEST(training_is_deterministic) {
  const Model again = make_tiny_model();
  CHECK(serialize_model(again) == serialize_model(*tiny_model()));
}

TEST(truncated_files_are_rejected) {
  const std::vector<uint8_t> a = serialize_model(*tiny_model());
  for (size_t cut : {size_t(0), size_t(7), size_t(27), size_t(28), size_t(100), a.size() / 3, a.size() / 2, a.size() - 5,
                     a.size() - 1}) {
    std::vector<uint8_t> t(a.begin(), a.begin() + long(cut));
    CHECK_THROWS_WITH(load_model_from_memory(t, "cut.sfm"), "cut.sfm: ");
    bool named = false;
    try { load_model_from_memory(t, "cut.sfm"); } catch (const Error &e) {
      const std::string w = e.what();
      named = w.find("truncated") != std::string::npos || w.find("too short") != std::string::npos ||
              w.find("bad magic") != std::string::npos;
    }
    CHECK(named);
  }
}

TEST(bit_flips_are_rejected) {
  const std::vector<uint8_t> a = serialize_model(*tiny_model());
  Rng rng(99);
  int rejected = 0;
  const int trials = 200;
  for (int i = 0; i < trials; ++i) {
    std::vector<uint8_t> b = a;
    const size_t pos = size_t(rng.uniform() * double(b.size()));
    b[pos] ^= uint8_t(1u << (rng.next() % 8));
    try { load_model_from_memory(b, "flip.sfm"); } catch (const Error &) { ++rejected; }
  }
  CHECK(rejected == trials);
}

// The texture bases are kept in half precision (format version 2): every
// finite half comes back as itself, and a float goes to its nearest half,
// ties to the even one.
TEST(half_precision_rounds_to_nearest_even_and_round_trips) {
  int finite = 0;
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const float f = half_to_float(uint16_t(h));
    if (!std::isfinite(f)) continue;
    ++finite;
    CHECK(float_to_half(f) == uint16_t(h));
  }
  CHECK(finite == 63488);  // 2 x 31 exponents x 1024
  CHECK(half_to_float(0x3C00) == 1.0f && half_to_float(0x0001) == std::ldexp(1.0f, -24) &&
        half_to_float(0x7BFF) == 65504.0f && half_to_float(0xC000) == -2.0f);
  CHECK(float_to_half(1.0f + std::ldexp(1.0f, -11)) == 0x3C00);      // a tie: to the even 1.0
  CHECK(float_to_half(1.0f + 3 * std::ldexp(1.0f, -11)) == 0x3C02);  // a tie: to the even one above
  CHECK(float_to_half(std::ldexp(1.0f, -25)) == 0x0000);             // half the least subnormal: to 0
  CHECK(float_to_half(std::ldexp(1.5f, -25)) == 0x0001);
  CHECK(float_to_half(65519.0f) == 0x7BFF && float_to_half(65520.0f) == 0x7C00);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  for (int t = 0; t < 200000; ++t) {
    const float x = t % 2 ? u(rng) : u(rng) * 1e-5f;  // normals and subnormals
    const uint16_t h = float_to_half(x);
    const float e = std::fabs(x - half_to_float(h));
    for (int d : {-1, 1}) {  // no neighbour of the same sign is nearer
      const uint16_t n = uint16_t((h & 0x7FFF) + d) | (h & 0x8000);
      if ((h & 0x7FFF) == 0 && d < 0) continue;
      CHECK(e <= std::fabs(x - half_to_float(n)));
    }
  }
}

// Models written before 2026-12-25 (format version 1, the texture bases as
// f32) load, and load to the model a version 2 file holds; the trained model
// is already at the file's precision, so neither file changes it.
TEST(a_version_1_model_still_loads) {
  const auto m = tiny_model();
  const std::vector<uint8_t> v1 = serialize_model(*m, 1), v2 = serialize_model(*m);
  CHECK(v1[8] == 1 && v2[8] == 2);
  const auto a = load_model_from_memory(v1, "v1.sfm"), b = load_model_from_memory(v2, "v2.sfm");
  for (size_t ni = 0; ni < m->nodes.size(); ++ni) {
    CHECK((a->nodes[ni].texture.P - m->nodes[ni].texture.P).cwiseAbs().maxCoeff() == 0.0f);
    CHECK((b->nodes[ni].texture.P - m->nodes[ni].texture.P).cwiseAbs().maxCoeff() == 0.0f);
  }
  CHECK(serialize_model(*a) == v2);
  // Half the bytes of every texture basis entry.
  size_t entries = 0;
  for (const NodeModel &n : m->nodes) entries += size_t(n.texture.P.size());
  CHECK(v1.size() - v2.size() == 2 * entries);
  std::printf("  tiny model: %zu bytes as version 1, %zu as version 2\n", v1.size(), v2.size());
}

TEST(wrong_version_and_magic_are_named) {
  std::vector<uint8_t> a = serialize_model(*tiny_model());
  std::vector<uint8_t> v = a;
  v[8] = 7;
  set_crc(v);
  CHECK_THROWS_WITH(load_model_from_memory(v, "v.sfm"), "model format version 7, this build reads versions 1 to 2");
  std::vector<uint8_t> m = a;
  m[0] = 'X';
  CHECK_THROWS_WITH(load_model_from_memory(m, "m.sfm"), "not a speechface model");
}

TEST(huge_claimed_sizes_fail_before_allocating) {
  // Forge files whose checksum is right but whose sizes lie.
  const std::vector<uint8_t> a = serialize_model(*tiny_model());
  // The first section is META; its entry count follows the tag and length.
  std::vector<uint8_t> b = a;
  for (int i = 0; i < 4; ++i) b[24 + 12 + size_t(i)] = 0xFF;
  set_crc(b);
  CHECK_THROWS_WITH(load_model_from_memory(b, "forged.sfm"), "forged.sfm: section 'META'");
  // A section length beyond the file.
  std::vector<uint8_t> c = a;
  for (int i = 0; i < 7; ++i) c[24 + 4 + size_t(i)] = 0xFF;
  set_crc(c);
  CHECK_THROWS_WITH(load_model_from_memory(c, "forged.sfm"), "claims");
  // A count whose byte size wraps: 2^62 floats are 2^64 bytes, 0 in 64 bits.
  // The first vec of SPCH (the feature mean) follows 120 bytes of scalars
  // (docs/model-format.md). Found by the libFuzzer run; it reached Eigen's
  // allocator and threw std::bad_alloc.
  std::vector<uint8_t> d = a;
  size_t at = 24;
  while (at + 12 <= d.size() && std::string(d.begin() + long(at), d.begin() + long(at) + 4) != "SPCH") {
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= uint64_t(d[at + 4 + size_t(i)]) << (8 * i);
    at += 12 + len;
  }
  CHECK(at + 12 + 128 <= d.size());
  for (int i = 0; i < 8; ++i) d[at + 12 + 120 + size_t(i)] = uint8_t((uint64_t(1) << 62) >> (8 * i));
  set_crc(d);
  CHECK_THROWS_WITH(load_model_from_memory(d, "wrap.sfm"), "wrap.sfm: section 'SPCH': feature mean claims 4611686018427387904");
}

// An empty matrix takes no bytes, so the byte check cannot bound its other
// side: a 0 x (2^32 - 1) matrix made the reader loop 4e9 times (found by the
// libFuzzer run as a 262-byte model that took 13 s to load). Forged here as
// the speech PCA's basis P, after the scalars and the feature mean, s.d. and
// PCA mean vecs of SPCH.
TEST(an_empty_matrix_with_a_huge_side_is_refused) {
  std::vector<uint8_t> d = serialize_model(*tiny_model());
  size_t at = 24;
  while (at + 12 <= d.size() && std::string(d.begin() + long(at), d.begin() + long(at) + 4) != "SPCH") {
    uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= uint64_t(d[at + 4 + size_t(i)]) << (8 * i);
    at += 12 + len;
  }
  size_t p = at + 12 + 120;
  for (int v = 0; v < 3; ++v) {  // feature mean, feature s.d., the PCA's mean
    CHECK(p + 8 <= d.size());
    uint64_t n = 0;
    for (int i = 0; i < 8; ++i) n |= uint64_t(d[p + size_t(i)]) << (8 * i);
    p += 8 + 4 * n;
  }
  CHECK(p + 8 <= d.size());
  for (int i = 0; i < 4; ++i) d[p + size_t(i)] = 0;                 // rows 0
  for (int i = 0; i < 4; ++i) d[p + 4 + size_t(i)] = 0xFF;          // columns 2^32 - 1
  set_crc(d);
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH(load_model_from_memory(d, "empty.sfm"), "empty.sfm: section 'SPCH': ");
  CHECK_THROWS_WITH(load_model_from_memory(d, "empty.sfm"), "claims a 0 x 4294967295 matrix");
  const double refused_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("    refused in %.3f s\n", refused_s);
  // The bug this guards took 13 s to refuse (a loop over 2^32 columns); the
  // two refusals take 0.04 s here. 2 s leaves room for a loaded machine and
  // the sanitisers, and none for the loop.
  CHECK(refused_s < 2.0);
}

TEST(kill_9_while_saving_leaves_a_whole_model) {
  // A child saves model B over model A in a loop, telling the parent after
  // each save, and is killed with SIGKILL at a random moment: before its
  // first save is done, or during a later one. Every time, the file is a
  // whole model, A or B, never a part of one.
  const std::string path = "test-kill9.sfm";
  const Model &a = *tiny_model();
  Model b = a;
  b.smoothing = a.smoothing + 2;
  const std::vector<uint8_t> ba = serialize_model(a), bb = serialize_model(b);
  CHECK(ba != bb);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 3; ++i) save_model(b, path);
  const double save_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 3;
  std::mt19937 rng(3);
  const int kills = 24;
  int old_model = 0, new_model = 0, bad = 0;
  for (int k = 0; k < kills; ++k) {
    save_model(a, path);
    int fds[2];
    CHECK(pipe(fds) == 0);
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
      close(fds[0]);
      for (;;) {
        save_model(b, path);
        const char done = 1;
        if (write(fds[1], &done, 1) != 1) _exit(1);
      }
    }
    close(fds[1]);
    CHECK(pid > 0);
    // After 0, 1 or 2 whole saves, then anywhere in the next one.
    const int after = int(rng() % 3);
    for (int i = 0; i < after; ++i) {
      char c;
      CHECK(read(fds[0], &c, 1) == 1);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(std::uniform_real_distribution<double>(0, 1.2 * save_s)(rng)));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    close(fds[0]);
    CHECK(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    std::vector<uint8_t> got(size_t(std::max<std::streamoff>(0, f.tellg())));
    f.seekg(0);
    f.read(reinterpret_cast<char *>(got.data()), std::streamsize(got.size()));
    if (got == ba) ++old_model;  // byte for byte one of the two whole models
    else if (got == bb) ++new_model;
    else {
      ++bad;
      try { load_model(path); } catch (const Error &e) { std::printf("  kill %d: %s\n", k, e.what()); }
    }
  }
  std::printf("  a save of %.1f MB takes %.1f ms; after %d kills: %d times the old model, %d the new, %d broken\n",
              double(ba.size()) / 1e6, save_s * 1e3, kills, old_model, new_model, bad);
  CHECK(bad == 0);
  CHECK(old_model > 0 && new_model > 0);  // kills fell both before and after a rename
  // A save after a kill (which may leave PATH.tmp behind) still works.
  save_model(a, path);
  CHECK(serialize_model(*load_model(path)) == ba);
  std::remove(path.c_str());
  std::remove((path + ".tmp").c_str());
}

TEST(unreadable_paths_are_named) {
  CHECK_THROWS_WITH(load_model("/nonexistent/x.sfm"), "/nonexistent/x.sfm: cannot open");
  CHECK_THROWS_WITH(load_model("/"), "/: ");
  const std::string empty = "test-empty.sfm";
  { std::ofstream f(empty); }
  CHECK_THROWS_WITH(load_model(empty), "too short");
  std::remove(empty.c_str());
}

TEST(long_footage_is_streamed_to_the_same_model) {
  // TrainOptions::keep_textures_mb: past it the textures are not all kept;
  // the texture PCA is fitted on its frames in a first pass and every frame
  // projected onto it in a second. The model must be the one the in-memory
  // path makes, to float rounding.
  corpus::CorpusOptions o;
  o.sentences.assign(corpus::training_sentences().begin(), corpus::training_sentences().begin() + 2);
  o.width = o.height = 160;
  o.eye_px = 44;
  std::vector<corpus::Corpus> cs;  // the sequences' frame readers refer to it
  cs.push_back(corpus::make_corpus(o));
  TrainOptions t;
  t.clusters = 6;
  t.max_texture_modes = 20;
  t.max_pca_frames = 60;  // fewer than the corpus's frames, so both paths subsample
  int reads = 0;
  std::vector<TrainingSequence> seqs = corpus::training_sequences(cs);
  CHECK(seqs.size() == 1 && int(seqs[0].shapes.size()) > 2 * t.max_pca_frames);
  const FrameReader inner = seqs[0].read_frame;
  seqs[0].read_frame = [&](int n, std::vector<uint8_t> &rgb) { ++reads; return inner(n, rgb); };
  const Model kept = train_model(seqs, t, nullptr);
  const int reads_kept = reads;
  reads = 0;
  t.keep_textures_mb = 0;
  TrainSummary sum;
  const Model streamed = train_model(seqs, t, &sum);
  std::printf("  %zu frames: %d frame reads kept, %d streamed\n", seqs[0].shapes.size(), reads_kept, reads);
  CHECK(reads == reads_kept + t.max_pca_frames);  // the second pass reads the PCA's frames again
  double worst = 0;
  for (size_t ni = 0; ni < kept.nodes.size(); ++ni) {
    const NodeModel &a = kept.nodes[ni], &b = streamed.nodes[ni];
    CHECK(a.texture.P.cols() == b.texture.P.cols() && a.combined.P.cols() == b.combined.P.cols());
    CHECK(a.clusters.size() == b.clusters.size());
    CHECK(a.texture.P.isApprox(b.texture.P));  // the same frames, the same PCA
    for (size_t k = 0; k < a.clusters.size() && k < b.clusters.size(); ++k) {
      const float scale = std::max(1e-6f, a.clusters[k].mean.cwiseAbs().maxCoeff());
      worst = std::max(worst, double((a.clusters[k].mean - b.clusters[k].mean).cwiseAbs().maxCoeff() / scale));
    }
  }
  std::printf("  cluster means differ by at most %.2g of their largest entry\n", worst);
  CHECK(worst < 1e-3);
}

TEST(training_report_holds_what_the_plots_need) {
  // The report's reconstructions come from the appearance parameters alone:
  // close to the original frame (on the virtual speaker, whose texture fits
  // to ~1 grey level), and different from it (so they are not a copy).
  corpus::CorpusOptions o;
  o.sentences.assign(corpus::training_sentences().begin(), corpus::training_sentences().begin() + 2);
  o.width = o.height = 160;
  o.eye_px = 44;
  const corpus::Corpus c = corpus::make_corpus(o);
  TrainOptions t;
  t.clusters = 6;
  t.max_texture_modes = 20;
  TrainSummary sum;
  TrainReport rep;
  train_model(corpus::training_sequences({c}), t, &sum, &rep);
  CHECK(rep.nodes.size() == 2 && rep.frames.size() == 4);
  CHECK(rep.width == 160 && rep.height == 160);
  for (const auto &n : rep.nodes) {
    CHECK(n.c2.rows() == sum.frames_used && n.c2.cols() == 2);
    CHECK(int(n.labels.size()) == sum.frames_used);
    CHECK(!n.appearance_lambda.empty() && n.appearance_total > 0);
  }
  double worst = 0, changed = 0;
  for (const auto &f : rep.frames) {
    CHECK(f.original.size() == size_t(160 * 160 * 3) && f.reconstruction.size() == f.original.size());
    double d = 0;
    for (size_t i = 0; i < f.original.size(); ++i) d += std::abs(int(f.original[i]) - int(f.reconstruction[i]));
    d /= double(f.original.size());
    worst = std::max(worst, d);
    changed += d > 0;
  }
  std::printf("  reconstructions: mean |difference| at most %.2f grey levels per pixel\n", worst);
  CHECK(worst < 4.0);
  CHECK(changed == 4);
}

TEST(training_puts_a_late_or_early_speech_track_in_step) {
  // The virtual speaker's speech is in step with its picture by construction.
  // Moved 4 frames late (silence put before it) or 3 early (its start cut),
  // training must find the offset, take it out, and so make the very model
  // the speech in step makes; with --speech-offset 0 it trains as recorded.
  corpus::CorpusOptions o;
  o.sentences.assign(corpus::training_sentences().begin(), corpus::training_sentences().begin() + 6);
  o.width = o.height = 160;
  o.eye_px = 44;
  std::vector<corpus::Corpus> cs;
  cs.push_back(corpus::make_corpus(o));
  TrainOptions t;
  t.clusters = 6;
  t.max_texture_modes = 20;
  t.speech_natural_lag_s = 0;  // the virtual speaker's mouth moves with its sound, a real one's before it
  const std::vector<TrainingSequence> seqs = corpus::training_sequences(cs);
  const long frame = long(seqs[0].sample_rate) * t.fps_d / t.fps_n;
  CHECK(long(seqs[0].sample_rate) * t.fps_d % t.fps_n == 0);  // a whole number of samples a frame
  CHECK(seqs[0].shapes.size() >= size_t(SpeechOffset::kMinFrames) + 40);
  TrainSummary in_step;
  const std::vector<uint8_t> want = serialize_model(train_model(seqs, t, &in_step));
  CHECK(in_step.speech_shift_s.size() == 1 && in_step.speech_shift_s[0] == 0.0);
  CHECK(in_step.speech_offset.size() == 1 && in_step.speech_offset[0].rfind("in step", 0) == 0);
  // With a real mouth's natural lag it is in step too: one frame from it.
  t.speech_natural_lag_s = 0.04;
  TrainSummary real;
  const Model in_step_real = train_model(seqs, t, &real);
  CHECK(serialize_model(in_step_real) == want && real.speech_shift_s[0] == 0.0);
  CHECK(in_step_real.meta.count("speech_offset") == 0);
  t.speech_natural_lag_s = 0;
  std::printf("  in step: %s\n", in_step.speech_offset[0].c_str());
  // Late: silence before the speech, and its last 4 frames' worth cut so that the length stays.
  std::vector<TrainingSequence> late = seqs;
  late[0].audio = shift_speech(seqs[0].audio, -4 * frame);
  late[0].audio.resize(seqs[0].audio.size());
  TrainSummary sl;
  const Model ml = train_model(late, t, &sl);
  std::printf("  4 frames late: %s\n", sl.speech_offset[0].c_str());
  CHECK(std::abs(sl.speech_shift_s[0] - 0.16) < 1e-9);
  CHECK(!sl.warnings.empty() && sl.warnings[0].find("160 ms late") != std::string::npos);
  // The speech after the correction is the speech in step, but for its last 4 frames, now silent.
  std::vector<TrainingSequence> cut = seqs;
  std::fill(cut[0].audio.end() - 4 * frame, cut[0].audio.end(), 0.0f);
  cut[0].audio.resize(cut[0].audio.size() - 4 * frame);
  // The model says what was taken out (speechface-info shows it); apart from that, the same bytes.
  CHECK(ml.meta.count("speech_offset") == 1 && ml.meta.at("speech_offset") == "0.160");
  Model ml_bare = ml;
  ml_bare.meta.erase("speech_offset");
  CHECK(serialize_model(ml_bare) == serialize_model(train_model(cut, t, nullptr)));
  // Early: the first 3 frames of speech cut, and 3 frames of silence after it.
  std::vector<TrainingSequence> early = seqs;
  early[0].audio = shift_speech(seqs[0].audio, 3 * frame);
  early[0].audio.resize(seqs[0].audio.size(), 0.0f);
  TrainSummary se;
  const Model me = train_model(early, t, &se);
  std::printf("  3 frames early: %s\n", se.speech_offset[0].c_str());
  CHECK(std::abs(se.speech_shift_s[0] + 0.12) < 1e-9);
  std::vector<TrainingSequence> blank = seqs;
  std::fill(blank[0].audio.begin(), blank[0].audio.begin() + 3 * frame, 0.0f);
  CHECK(me.meta.count("speech_offset") == 1 && me.meta.at("speech_offset") == "-0.120");
  Model me_bare = me;
  me_bare.meta.erase("speech_offset");
  CHECK(serialize_model(me_bare) == serialize_model(train_model(blank, t, nullptr)));
  // As recorded, when asked.
  t.speech_offset_auto = false;
  TrainSummary sr;
  const std::vector<uint8_t> raw = serialize_model(train_model(late, t, &sr));
  CHECK(sr.speech_shift_s[0] == 0.0 && sr.speech_offset.empty());
  CHECK(raw != serialize_model(ml));
}

TEST_MAIN

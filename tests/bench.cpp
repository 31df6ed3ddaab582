// speechface-bench: speed figures (prints, asserts nothing about time).
//
//   speechface-bench --model M.sfm [--repeats N] [--train] [synthesis options]
//
// Synthesis frames per second at the model's size, 512x512 and 1280x720, on
// one core and on all cores (one synthesiser per thread), the real-time
// factor, the algorithmic latency, model load time, and (with --train) the
// time to build the default model from the virtual speaker. --size WxH: that
// output size only. Where the CPU runs the AVX2 kernels (simd.h) the generic
// ones are timed too, alternating in each repeat, with their ratio and the
// PSNR between the two levels' frames; --fast-only skips that. Medians of
// --repeats runs; compare figures from one run, the machine is shared. The
// synthesis options are the tools' (--distance-weight 1, --paper, ...): the
// speed of a setting, against a run without them.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "../tools/cli.h"
#include "../tools/synth_args.h"
#include "speechface/corpus/corpus.h"
#include "speechface/corpus/recipe.h"
#include "speechface/error.h"
#include "speechface/simd/simd.h"
#include "speechface/synth/synthesizer.h"

using namespace speechface;
using Clock = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

static SynthOptions g_options;  // the command line's synthesis options

static SynthOptions bench_options(int w, int h) {
  SynthOptions o = g_options;
  o.width = w; o.height = h;
  return o;
}

// The frames of the two kernel levels (simd.h) side by side, on the same
// audio: PSNR over all frames (the MSE of every pixel) and the worst frame's.
static void kernel_psnr(std::shared_ptr<const Model> m, const std::vector<float> &audio, int rate, int w, int h,
                        double *psnr_all, double *psnr_min) {
  Synthesizer a(m, bench_options(w, h), rate), b(m, bench_options(w, h), rate);
  const size_t bytes = size_t(a.width()) * a.height() * 3;
  std::vector<uint8_t> ia(bytes), ib(bytes);
  ImageView va{ia.data(), a.width(), a.height(), size_t(a.width()) * 3, 3, false}, vb = va;
  vb.data = ib.data();
  double sse = 0, worst = 1e300;
  long frames = 0;
  auto drain = [&] {
    while (a.frames_ready() > 0 && b.frames_ready() > 0) {
      simd::set_active(simd::Level::Generic);
      a.render(va, nullptr);
      simd::set_active(simd::Level::Avx2);
      b.render(vb, nullptr);
      double f = 0;
      for (size_t i = 0; i < bytes; ++i) f += double(int(ia[i]) - int(ib[i])) * (int(ia[i]) - int(ib[i]));
      sse += f;
      worst = std::min(worst, f > 0 ? 10 * std::log10(255.0 * 255.0 * double(bytes) / f) : 1e300);
      ++frames;
    }
  };
  for (size_t i = 0; i < audio.size(); i += 1024) {
    a.push(audio.data() + i, std::min<size_t>(1024, audio.size() - i));
    b.push(audio.data() + i, std::min<size_t>(1024, audio.size() - i));
    drain();
  }
  a.finish(); b.finish();
  drain();
  *psnr_all = sse > 0 ? 10 * std::log10(255.0 * 255.0 * double(bytes) * double(frames) / sse) : 1e300;
  *psnr_min = worst;
}

// Frames per second of one synthesiser over the whole audio.
static double synth_fps(std::shared_ptr<const Model> m, const std::vector<float> &audio, int rate, int w, int h,
                        long *frames_out, long *held_out = nullptr) {
  Synthesizer s(m, bench_options(w, h), rate);
  std::vector<uint8_t> img(size_t(s.width()) * s.height() * 3);
  ImageView v{img.data(), s.width(), s.height(), size_t(s.width()) * 3, 3, false};
  long frames = 0;
  const auto t0 = Clock::now();
  for (size_t i = 0; i < audio.size(); i += 1024) {
    s.push(audio.data() + i, std::min<size_t>(1024, audio.size() - i));
    while (s.frames_ready() > 0) { s.render(v, nullptr); ++frames; }
  }
  s.finish();
  while (s.frames_ready() > 0) { s.render(v, nullptr); ++frames; }
  const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
  if (frames_out) *frames_out = frames;
  if (held_out) *held_out = s.repeated_frames();
  return frames / sec;
}

int main(int argc, char **argv) {
  std::set<std::string> opts = {"--model", "--repeats", "--size"}, flags = {"--train", "--fast-only"};
  opts.insert(kSynthOptions.begin(), kSynthOptions.end());
  flags.insert(kSynthFlags.begin(), kSynthFlags.end());
  const std::string usage =
      std::string("usage: speechface-bench --model M.sfm [--repeats N] [--size WxH] [--train] [--fast-only] "
                  "[options]\n\n") + synth_usage();
  cli::Args args(argc, argv, opts, flags, usage.c_str());
  try {
    g_options = synth_options(args);
    const std::string path = args.require("--model");
    const int reps = args.get_int("--repeats", 5, 1, 100);
    std::vector<double> load;
    std::shared_ptr<const Model> m;
    for (int r = 0; r < reps; ++r) {
      const auto t0 = Clock::now();
      m = load_model(path);
      load.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
    corpus::CorpusOptions co;
    co.voice = "en-us+f3";
    co.sentences = corpus::heldout_sentences();
    const corpus::Corpus c = corpus::make_corpus(co);
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    std::printf("model %s: %dx%d at %g fps, load %.1f ms (median of %d)\n", path.c_str(), m->frame_width,
                m->frame_height, m->fps(), 1e3 * median(load), reps);
    {
      Synthesizer s(m, g_options, c.sample_rate);
      std::printf("synthesis: %s\n", g_options.to_string().c_str());
      std::printf("algorithmic latency: %.1f ms\n", 1e3 * s.latency_seconds());
    }
    std::printf("audio: %.1f s of speech; %d cores\n", c.duration(), cores);
    // Both kernel levels are timed in the same run unless --fast-only (for profiling).
    const bool two = simd::detected() == simd::Level::Avx2 && !args.flag("--fast-only");
    const simd::Level best = simd::active();
    std::printf("kernels: %s (this CPU: %s)\n", simd::to_string(best), simd::to_string(simd::detected()));
    std::printf("%-12s %14s %14s %16s %16s", "output", "fps (1 core)", "x real time", "fps (all cores)", "x real time");
    if (two && best == simd::Level::Avx2) std::printf(" %14s %8s %12s %12s", "generic fps", "ratio", "PSNR dB", "worst frame");
    std::printf(" %8s\n", "held");
    std::vector<std::pair<int, int>> sizes = {{0, 0}, {512, 512}, {1280, 720}};
    if (args.has("--size")) {
      int w = 0, h = 0;
      if (std::sscanf(args.get("--size", "").c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 8192 ||
          h > 8192)
        args.fail("--size must be WxH, 16..8192");
      sizes = {{w, h}};
    }
    for (auto sz : sizes) {
      std::vector<double> one, all, gen;
      long frames1 = 0, held1 = 0;
      for (int r = 0; r < reps; ++r) {
        // The two levels alternate in each repeat, so that both see the same machine.
        simd::set_active(best);
        one.push_back(synth_fps(m, c.audio, c.sample_rate, sz.first, sz.second, &frames1, &held1));
        if (two && best == simd::Level::Avx2) {
          simd::set_active(simd::Level::Generic);
          gen.push_back(synth_fps(m, c.audio, c.sample_rate, sz.first, sz.second, nullptr));
          simd::set_active(best);
        }
        std::vector<double> per(static_cast<size_t>(cores));
        std::vector<std::thread> th;
        const auto t0 = Clock::now();
        std::vector<long> frames(static_cast<size_t>(cores));
        for (int t = 0; t < cores; ++t)
          th.emplace_back([&, t] { per[size_t(t)] = synth_fps(m, c.audio, c.sample_rate, sz.first, sz.second, &frames[size_t(t)]); });
        for (auto &t : th) t.join();
        const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
        long total = 0;
        for (long f : frames) total += f;
        all.push_back(total / sec);
      }
      char label[32];
      std::snprintf(label, sizeof label, "%dx%d", sz.first ? sz.first : m->frame_width, sz.second ? sz.second : m->frame_height);
      std::printf("%-12s %14.0f %14.1f %16.0f %16.1f", label, median(one), median(one) / m->fps(), median(all),
                  median(all) / m->fps());
      if (!gen.empty()) {
        double pa = 0, pm = 0;
        kernel_psnr(m, c.audio, c.sample_rate, sz.first, sz.second, &pa, &pm);
        simd::set_active(best);
        std::printf(" %14.0f %8.2f %12.1f %12.1f", median(gen), median(one) / median(gen), pa, pm);
      }
      // The share of frames copied from a held frame (the rest pose through a pause).
      std::printf(" %7.1f%%\n", frames1 ? 100.0 * double(held1) / double(frames1) : 0.0);
    }
    if (args.flag("--train")) {
      corpus::Recipe r;
      r.corpus.sentences = corpus::training_sentences();
      const auto t0 = Clock::now();
      std::vector<corpus::Corpus> cs = {corpus::make_corpus(r.corpus)};
      const auto t1 = Clock::now();
      TrainSummary sum;
      train_model(corpus::training_sequences(cs), r.train, &sum);
      const auto t2 = Clock::now();
      std::printf("training the default model: corpus %.1f s, training %.1f s (%d frames, rendering included)\n",
                  std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
                  sum.frames_used);
    }
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

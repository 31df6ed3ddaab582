// speechface-bench: speed figures (prints, asserts nothing about time).
//
//   speechface-bench --model M.sfm [--repeats N] [--train]
//
// Synthesis frames per second at the model's size, 512x512 and 1280x720, on
// one core and on all cores (one synthesiser per thread), the real-time
// factor, the algorithmic latency, model load time, and (with --train) the
// time to build the default model from the virtual speaker. --size WxH: that
// output size only. Medians of
// --repeats runs; compare figures from one run, the machine is shared.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include "../tools/cli.h"
#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"

using namespace speechface;
using Clock = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Frames per second of one synthesiser over the whole audio.
static double synth_fps(std::shared_ptr<const Model> m, const std::vector<float> &audio, int rate, int w, int h,
                        long *frames_out) {
  SynthOptions o;
  o.mapping = Mapping::LeastSquares;
  o.selection = Selection::Soft;
  o.width = w; o.height = h;
  Synthesizer s(m, o, rate);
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
  return frames / sec;
}

int main(int argc, char **argv) {
  cli::Args args(argc, argv, {"--model", "--repeats", "--size"}, {"--train"},
                 "usage: speechface-bench --model M.sfm [--repeats N] [--size WxH] [--train]\n");
  try {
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
      Synthesizer s(m, SynthOptions{}, c.sample_rate);
      std::printf("algorithmic latency: %.1f ms\n", 1e3 * s.latency_seconds());
    }
    std::printf("audio: %.1f s of speech; %d cores\n", c.duration(), cores);
    std::printf("%-12s %14s %14s %16s %16s\n", "output", "fps (1 core)", "x real time", "fps (all cores)", "x real time");
    std::vector<std::pair<int, int>> sizes = {{0, 0}, {512, 512}, {1280, 720}};
    if (args.has("--size")) {
      int w = 0, h = 0;
      if (std::sscanf(args.get("--size", "").c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 8192 ||
          h > 8192)
        args.fail("--size must be WxH, 16..8192");
      sizes = {{w, h}};
    }
    for (auto sz : sizes) {
      std::vector<double> one, all;
      for (int r = 0; r < reps; ++r) {
        one.push_back(synth_fps(m, c.audio, c.sample_rate, sz.first, sz.second, nullptr));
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
      std::printf("%-12s %14.0f %14.1f %16.0f %16.1f\n", label, median(one), median(one) / m->fps(), median(all),
                  median(all) / m->fps());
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

// speechface-corpus: writes the virtual speaker's data (video, WAV, landmarks,
// phone times) for training and testing.
#include <cstdio>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/numerics.h"

static const char *kUsage =
    "usage: speechface-corpus -o DIR [--voice V] [--set train|heldout] [--sentences FILE]\n"
    "                         [--size WxH] [--fps N] [--seed N] [--png-frames]\n"
    "\n"
    "Writes the virtual speaker speaking a set of sentences: DIR/video.avi (MJPG),\n"
    "DIR/audio.wav, DIR/landmarks.csv (68 iBUG points per frame, exact) and\n"
    "DIR/phones.csv (phone times, in espeak-ng's phone names).\n"
    "\n"
    "  -o DIR            output directory (created)\n"
    "  --voice V         espeak-ng voice (default en-us, the training voice; --list-voices shows the test\n"
    "                    voices), a flite voice: flite:slt, flite:rms, flite:awb, flite:kal16, or a\n"
    "                    festival US English voice: festival:NAME (festival:ked_diphone)\n"
    "  --set S           train (the viseme-rich training script, default) or heldout\n"
    "  --sentences FILE  one sentence per line instead of a built-in set\n"
    "  --size WxH        frame size, sides 64-4096 (default 320x320; a model renders at any size\n"
    "                    from 16 to 8192 whatever its corpus's)\n"
    "  --fps N           frame rate (default 25)\n"
    "  --seed N          pauses, blinks and head motion (default 7)\n"
    "  --png-frames      also write DIR/frames/NNNNNN.png\n"
    "  --list-voices     print the built-in voices and exit\n";

int main(int argc, char **argv) {
  speechface::portable_numerics();  // the same model bytes on every machine
  cli::Args args(argc, argv, {"-o", "--voice", "--set", "--sentences", "--size", "--fps", "--seed"},
                 {"--png-frames", "--list-voices"}, kUsage);
  using namespace speechface;
  if (args.flag("--list-voices")) {
    for (const auto &v : corpus::voices()) std::printf("%-12s %s\n", v.name.c_str(), v.label.c_str());
    return 0;
  }
  const std::string dir = args.require("-o");
  try {
    corpus::CorpusOptions o;
    o.voice = args.get("--voice", "en-us");
    const std::string set = args.get("--set", "train");
    if (args.has("--sentences")) {
      std::ifstream f(args.get("--sentences"));
      if (!f) throw Error(args.get("--sentences") + ": cannot open");
      std::string line;
      while (std::getline(f, line))
        if (!line.empty()) o.sentences.push_back(line);
      if (o.sentences.empty()) throw Error(args.get("--sentences") + ": no sentences");
    } else if (set == "train") {
      o.sentences = corpus::training_sentences();
    } else if (set == "heldout") {
      o.sentences = corpus::heldout_sentences();
    } else {
      args.fail("--set must be train or heldout");
    }
    if (args.has("--size")) {
      int w = 0, h = 0;
      const int lo = corpus::kMinCorpusSide, hi = corpus::kMaxCorpusSide;
      if (std::sscanf(args.get("--size").c_str(), "%dx%d", &w, &h) != 2 || w < lo || h < lo || w > hi || h > hi)
        args.fail("--size must be WxH with sides in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                  "] (the virtual speaker's camera: below " + std::to_string(lo) +
                  " px its face is too small to train on)");
      o.width = w; o.height = h;
      o.eye_px = 88.0 * std::min(w, h) / 320.0;
    }
    o.fps_n = args.get_int("--fps", 25, 1, 120);
    o.seed = uint64_t(args.get_int("--seed", 7, 0, 1 << 30));
    corpus::Corpus c = corpus::make_corpus(o);
    corpus::write_corpus(c, dir);
    if (args.flag("--png-frames")) {
      const std::string fd = dir + "/frames";
      if (system(("mkdir -p '" + fd + "'").c_str()) != 0) throw Error(fd + ": cannot create");
      corpus::FaceRenderer r(o.width, o.height, o.eye_px, o.seed);
      std::vector<uint8_t> rgb;
      cv::Mat bgr;
      for (int n = 0; n < c.frames(); ++n) {
        r.render(c.states[size_t(n)], c.shapes[size_t(n)], rgb);
        cv::cvtColor(cv::Mat(o.height, o.width, CV_8UC3, rgb.data()), bgr, cv::COLOR_RGB2BGR);
        char name[32];
        std::snprintf(name, sizeof name, "/%06d.png", n);
        if (!cv::imwrite(fd + name, bgr)) throw Error(fd + name + ": cannot write");
      }
    }
    std::printf("%s: %d frames, %.1f s of speech by '%s', %zu phones\n", dir.c_str(), c.frames(), c.duration(),
                o.voice.c_str(), c.phones.size());
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

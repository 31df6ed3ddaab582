#include <fstream>
#include <sstream>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "speechface/corpus/corpus.h"
#include "speechface/corpus/recipe.h"
#include "speechface/error.h"
#include "speechface/options.h"

namespace speechface {
namespace corpus {

std::vector<TrainingSequence> training_sequences(const std::vector<Corpus> &corpora) {
  std::vector<TrainingSequence> seqs;
  for (const Corpus &c : corpora) {
    TrainingSequence s;
    s.name = "virtual speaker, voice " + c.options.voice;
    s.width = c.options.width;
    s.height = c.options.height;
    s.shapes = c.shapes;
    s.audio = c.audio;
    s.sample_rate = c.sample_rate;
    auto renderer = std::make_shared<FaceRenderer>(c.options.width, c.options.height, c.options.eye_px, c.options.seed);
    const Corpus *cp = &c;
    s.read_frame = [renderer, cp](int n, std::vector<uint8_t> &rgb) {
      if (n < 0 || n >= cp->frames()) return false;
      renderer->render(cp->states[size_t(n)], cp->shapes[size_t(n)], rgb);
      return true;
    };
    seqs.push_back(std::move(s));
  }
  return seqs;
}

Recipe read_recipe(const std::string &path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open recipe");
  Recipe r;
  std::string line;
  int no = 0;
  auto num = [&](const std::string &v, double lo, double hi) {
    char *end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (!end || *end || !(x >= lo && x <= hi))
      throw Error(path + ":" + std::to_string(no) + ": '" + v + "' is not a number in [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "]");
    return x;
  };
  auto named = [&](const OptionTable &t, const std::string &v) {
    try {
      return t.parse(v);
    } catch (const Error &e) {
      throw Error(path + ":" + std::to_string(no) + ": " + e.what());
    }
  };
  while (std::getline(f, line)) {
    ++no;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    const size_t eq = line.find('=');
    auto trim = [](std::string s) {
      const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
      return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
    };
    if (trim(line).empty()) continue;
    if (eq == std::string::npos) throw Error(path + ":" + std::to_string(no) + ": expected key = value");
    const std::string k = trim(line.substr(0, eq)), v = trim(line.substr(eq + 1));
    if (k == "voices") {
      r.voices.clear();
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ',')) if (!trim(item).empty()) r.voices.push_back(trim(item));
      if (r.voices.empty()) throw Error(path + ":" + std::to_string(no) + ": no voices");
    } else if (k == "sentences") {
      r.sentences = v;
    } else if (k == "size") {
      int w = 0, h = 0;
      if (std::sscanf(v.c_str(), "%dx%d", &w, &h) != 2 || w < kMinCorpusSide || h < kMinCorpusSide ||
          w > kMaxCorpusSide || h > kMaxCorpusSide)
        throw Error(path + ":" + std::to_string(no) + ": size must be WxH with sides in [" +
                    std::to_string(kMinCorpusSide) + ", " + std::to_string(kMaxCorpusSide) + "]");
      r.corpus.width = w; r.corpus.height = h;
      r.corpus.eye_px = 88.0 * std::min(w, h) / 320.0;
    } else if (k == "fps") {
      r.corpus.fps_n = r.train.fps_n = int(num(v, 1, 120)); r.corpus.fps_d = r.train.fps_d = 1;
    } else if (k == "seed") {
      r.corpus.seed = uint64_t(num(v, 0, 1e9));
    } else if (k == "clusters") {
      r.train.clusters = int(num(v, 1, 1000));
    } else if (k == "norm") {
      r.train.features.norm = FeatureNorm(named(feature_norm_names(), v));
    } else if (k == "cmvn_time_constant") {
      r.train.features.cmvn_time_constant_s = num(v, 0.1, 600);
    } else if (k == "ceps") {
      r.train.features.mfcc.n_ceps = int(num(v, 1, 26));
    } else if (k == "context") {
      r.train.features.context = int(num(v, 0, 10));
    } else if (k == "smoothing") {
      r.train.smoothing = int(num(v, 1, 25));
    } else if (k == "photometric") {
      r.train.photometric = Photometric(named(photometric_names(), v));
    } else if (k == "gate_db") {
      r.train.features.gate_db = num(v, 0, 120);
    } else if (k == "noise_margin_db") {
      r.train.features.noise_margin_db = num(v, 0, 40);
    } else if (k == "speech_margin_db") {
      r.train.features.speech_margin_db = num(v, 0, 60);
    } else if (k == "speech_hold_s") {
      r.train.features.speech_hold_s = num(v, 0, 10);
    } else if (k == "vad") {
      r.train.features.vad = int(num(v, 0, 4));
    } else if (k == "level_norm") {
      r.train.features.level_norm = num(v, 0, 1) != 0;
    } else if (k == "texture_keep") {
      r.train.texture_keep = num(v, 0.5, 1.0);
    } else if (k == "texture_scale") {
      r.train.texture_scale = num(v, 0.1, 4.0);
    } else if (k == "max_texture_modes") {
      r.train.max_texture_modes = int(num(v, 1, 1000));
    } else {
      throw Error(path + ":" + std::to_string(no) + ": unknown key '" + k + "'");
    }
  }
  if (r.sentences == "train") r.corpus.sentences = training_sentences();
  else if (r.sentences == "heldout") r.corpus.sentences = heldout_sentences();
  else {
    std::ifstream sf(r.sentences);
    if (!sf) throw Error(path + ": sentences file '" + r.sentences + "' cannot be opened");
    std::string s;
    while (std::getline(sf, s)) if (!s.empty()) r.corpus.sentences.push_back(s);
  }
  return r;
}

}  // namespace corpus
}  // namespace speechface

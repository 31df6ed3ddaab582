// A small model of the virtual speaker for unit tests: four sentences at
// 160x160, trained in a couple of seconds.
#pragma once

#include <memory>

#include "speechface/corpus/corpus.h"
#include "speechface/corpus/recipe.h"
#include "speechface/synth/motion.h"

inline speechface::Model make_tiny_model(const std::string &voice = "en-us", double texture_scale = 1.0,
                                         int mouth_frames = 0,
                                         std::shared_ptr<const speechface::Model> motion_stage = nullptr) {
  using namespace speechface;
  corpus::CorpusOptions o;
  o.voice = voice;
  o.sentences.assign(corpus::training_sentences().begin(), corpus::training_sentences().begin() + 4);
  o.width = o.height = 160;
  o.eye_px = 44;
  static std::vector<corpus::Corpus> keep;  // the sequences' frame readers refer to it
  keep.push_back(corpus::make_corpus(o));
  TrainOptions t;
  t.clusters = 12;
  t.max_texture_modes = 30;
  t.texture_scale = texture_scale;
  t.mouth_frames = mouth_frames;
  t.motion_stage = std::move(motion_stage);
  return train_model(corpus::training_sequences({keep.back()}), t, nullptr);
}

// The same, keeping its mouth frames (texture=frames), as a footage model does.
inline std::shared_ptr<const speechface::Model> tiny_model_with_frames() {
  static std::shared_ptr<const speechface::Model> m =
      std::make_shared<speechface::Model>(make_tiny_model("en-us", 1.0, 100000));
  return m;
}

// The same with a shared motion stage (synth/motion.h) made from the same
// face trained on another voice (en+f2): on that voice the stage's mapping
// is the better one.
inline std::shared_ptr<const speechface::Model> tiny_model_with_stage();

inline std::shared_ptr<const speechface::Model> tiny_model() {
  static std::shared_ptr<const speechface::Model> m = std::make_shared<speechface::Model>(make_tiny_model());
  return m;
}

inline std::shared_ptr<const speechface::Model> tiny_model_with_stage() {
  static std::shared_ptr<const speechface::Model> m = std::make_shared<speechface::Model>(make_tiny_model(
      "en-us", 1.0, 0,
      std::make_shared<const speechface::Model>(speechface::motion_stage(make_tiny_model("en+f2")))));
  return m;
}

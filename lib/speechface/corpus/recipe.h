// speechface: models of the virtual speaker, made from recipes.
//
// A recipe names the corpus (voices, sentences, size, seed) and the training
// options; make-model and the tests build the default model from
// models/default.recipe this way.
#pragma once

#include <string>
#include <vector>

#include "speechface/corpus/corpus.h"
#include "speechface/train/trainer.h"

namespace speechface {
namespace corpus {

// Training sequences that render the corpora's frames on demand (exact
// landmarks, no video codec in between). The corpora must outlive the
// sequences.
std::vector<TrainingSequence> training_sequences(const std::vector<Corpus> &corpora);

// A recipe: key = value lines, '#' comments. Keys: voices (comma separated),
// sentences (train | heldout | a file), size (WxH), fps, seed, clusters,
// norm (none | cmvn | speech-cmvn), cmvn_time_constant (s), context, smoothing, photometric (meanvar | none),
// gate_db, noise_margin_db, speech_margin_db, speech_hold_s, vad (0-4), level_norm (0 | 1), texture_keep, max_texture_modes. Unknown keys are an error.
struct Recipe {
  std::vector<std::string> voices = {"en-us"};
  std::string sentences = "train";
  CorpusOptions corpus;
  TrainOptions train;
};
Recipe read_recipe(const std::string &path);

}  // namespace corpus
}  // namespace speechface

// make-model: builds a model from a recipe over the virtual speaker
// (models/*.recipe), deterministically: same recipe, same bytes.
#include <cstdio>
#include <cstring>
#include <string>

#include "speechface/corpus/corpus.h"
#include "speechface/corpus/recipe.h"
#include "speechface/error.h"
#include "speechface/numerics.h"

int main(int argc, char **argv) {
  speechface::portable_numerics();  // the same model bytes on every machine
  if (argc != 4 || std::strcmp(argv[2], "-o") != 0) {
    std::fprintf(stderr, "usage: make-model RECIPE -o OUT.sfm\n");
    return 2;
  }
  using namespace speechface;
  try {
    corpus::Recipe r = corpus::read_recipe(argv[1]);
    std::vector<corpus::Corpus> corpora;
    for (const std::string &v : r.voices) {
      corpus::CorpusOptions o = r.corpus;
      o.voice = v;
      corpora.push_back(corpus::make_corpus(o));
    }
    TrainSummary summary;
    Model m = train_model(corpus::training_sequences(corpora), r.train, &summary);
    m.meta["recipe"] = argv[1] ? std::string(std::strrchr(argv[1], '/') ? std::strrchr(argv[1], '/') + 1 : argv[1]) : "";
    save_model(m, argv[3]);
    std::printf("%s", summary.to_string().c_str());
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

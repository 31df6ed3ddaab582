// speechface-eval's report writers: the text table on the terminal, the
// JSON of every figure (json-glib), and the HTML page with a plot per clip.
// The figures themselves are the library's (speechface/eval/clip_eval.h).
#pragma once

#include <string>
#include <vector>

#include "media.h"
#include "speechface/eval/clip_eval.h"
#include "speechface/eval/lipsync.h"

namespace eval_report {

namespace ev = speechface::eval;

// One clip measured.
struct ClipResult {
  ev::Clip clip;
  ev::Series s;
  ev::Figures px, lm, energy, truth_self;
  speechface::lipsync::Lag px_vs_lm;  // the rendered mouth against the model's own: what is meant against shown
  int frames = 0, pauses = 0, truth_found = 0, px_found = 0;
  double shared = -1;  // motion from any voice: the stage's mean share over the frames; -1: the model has no stage
  media::AudioTiming timing;  // where the container starts the speech, its gaps (media::decode_audio)
};

// A whole run: the clips, and how they were measured.
struct Run {
  std::string model_path, options;  // options: SynthOptions::to_string()
  bool pixels = true;
  int reads = 0, fits = 0;
  double closed_below = 0.03;
  std::vector<ClipResult> clips;
  ev::Chance chance;  // per clip
};

// A figure's mean over speakers.
struct MeanRow {
  std::string name;
  ev::Mean m;
};

// The means the table and the JSON report, in order.
std::vector<MeanRow> speaker_means(const Run &run);

// One line a clip, with its notes and warnings; then the means.
void print_clips(const Run &run);
void print_means(const Run &run, const std::vector<MeanRow> &means);
// Model B against the run's model, paired by clip (other: B's results, in the run's clip order).
void print_against(const Run &run, const std::vector<ClipResult> &other, const std::string &other_path);

// out: a file, or "-" for stdout. Throws speechface::Error when it cannot be written.
void write_json(const Run &run, const std::vector<MeanRow> &means, const std::string &out);
// dir/index.html. Throws speechface::Error when it cannot be written.
void write_html(const Run &run, const std::string &dir);

}  // namespace eval_report

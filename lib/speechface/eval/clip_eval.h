// speechface: the figures of a lip-sync evaluation on real clips
// (speechface-eval; docs/quality.md defines each one): the clips, the
// figures of one synthesised openness series against the true one, means
// over speakers with their bootstrap error, the chance level, and the cache
// of true mouths. The measuring itself (decoding, tracking, synthesising)
// is the tool's.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace speechface::eval {

// A clip: a video of a real person talking, with their own audio.
struct Clip {
  std::string path, speaker;
};

std::string base_name(const std::string &path);  // "a/b/c.mp4" -> "c.mp4"
// "VIDEO[@SPEAKER]"; the speaker is the file's name when not given.
Clip parse_clip(const std::string &arg);
// A file of clips, one "VIDEO [SPEAKER]" a line, '#' comments. Throws Error
// naming the file and line of a bad line, or a list with no clip.
std::vector<Clip> read_clip_list(const std::string &file);

// One clip's series, per video frame; NaN where no face was found.
struct Series {
  double fps = 25;
  std::vector<double> truth, px, lm, energy;  // the true mouth, the rendered, the model's landmarks, the peer
  std::vector<std::vector<double>> px_reads;   // each read's openness when there were several (px is their mean)
  std::vector<bool> pause;
};

struct Figures {
  double r0 = NAN, r0_hp = NAN, lag_r = NAN, closed = NAN, sd_ratio = NAN;
  int lag = 0;
  // Whether the r figures (and the lag) are defined: see correlatable.
  bool correlated() const { return r0 == r0; }
};

// Whether a correlation of a and b means anything: at least 10 frames where
// both are known, over which both vary. A clip whose face was never found
// has none; its r is undefined (NaN), not 0, and it is left out of the means.
bool correlatable(const std::vector<double> &a, const std::vector<double> &b);

// syn against truth: r0, r0_hp (after a 9-frame moving average is taken
// out), the best lag within +-3 frames, the share of pause frames with syn
// below closed_below, and syn's s.d. over truth's.
Figures figures(const std::vector<double> &syn, const std::vector<double> &truth, const std::vector<bool> &pause,
                double closed_below);

// A mean over speakers, each speaker's clips averaged first, with the
// bootstrap standard error over speakers; NaN values are left out.
struct Mean {
  double mean = NAN, se = NAN;
  int n = 0;  // speakers
};
Mean speaker_mean(const std::vector<std::pair<std::string, double>> &speaker_values);

// Chance: for each clip i, the mean r0 and r0_hp of every other clip's
// synthesised series against clip i's true mouth (NaN when none correlates).
struct Chance {
  std::vector<double> r0, r0_hp;
};
Chance chance(const std::vector<const std::vector<double> *> &syn,
              const std::vector<const std::vector<double> *> &truth);

// The cache of true mouths: the clip's frame rate, then one openness a line
// ("nan" where no face was found). read returns false for a missing or
// empty file.
bool read_truth_cache(const std::string &file, double *fps, std::vector<double> *openness);
void write_truth_cache(const std::string &file, double fps, const std::vector<double> &openness);

}  // namespace speechface::eval

// Fuzzing the text parsers (issue 8): landmark CSV, iBUG .pts and model
// recipes. A token-aware mutator starts from a valid file and replaces
// numbers with hostile ones (NaN, infinities, overflow, hex, empty), deletes,
// duplicates and swaps lines and tokens, truncates, and inserts control
// bytes. Each parser must either return a well-formed result or throw
// speechface::Error: any other exception or a crash is a bug, and so is an
// accepted result with a non-finite coordinate or time, or frame times that
// go backwards.
//
// Usage: fuzz-text N [seed]  (the suite runs a few thousand cases)
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "speechface/corpus/corpus.h"
#include "speechface/corpus/recipe.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"

using namespace speechface;

namespace {

std::string seed_csv() {
  std::string s = "frame,time_s";
  for (int i = 0; i < 68; ++i) s += ",x" + std::to_string(i) + ",y" + std::to_string(i);
  s += "\n";
  for (int f = 0; f < 4; ++f) {
    s += std::to_string(f) + "," + std::to_string(0.04 * f);
    for (int i = 0; i < 68; ++i) s += "," + std::to_string(100 + i + f) + "," + std::to_string(200 + 0.5 * i);
    s += "\n";
  }
  s += "4,0.16";
  for (int i = 0; i < 136; ++i) s += ",";  // a frame without a face
  return s + "\n";
}

std::string seed_pts() {
  std::string s = "version: 1\nn_points: 68\n{\n";
  for (int i = 0; i < 68; ++i) s += std::to_string(100.5 + i) + " " + std::to_string(200.25 + i) + "\n";
  return s + "}\n";
}

std::string seed_recipe() {
  return "# a recipe\nvoices = en-us, en+f2\nsentences = train\nsize = 160x160\nfps = 25\nseed = 7\n"
         "clusters = 12\nnorm = speech-cmvn\ncontext = 0\nceps = 13\nsmoothing = 3\nphotometric = meanvar\n"
         "gate_db = 35\nnoise_margin_db = 4\nlevel_norm = 1\ntexture_keep = 0.98\nmax_texture_modes = 40\n";
}

const char *kHostile[] = {"nan", "NaN", "inf", "-inf", "1e309", "-1e309", "-0", "", "99999999999999999999999",
                          "0x1p3", "1e-400", " ", "+", "-", ".", "1.2.3", "12abc", "\t7", "2147483648",
                          "-2147483649", "1e9", "4294967296x4294967296", "0x0", "65537x3"};

bool delim(char c) { return c == ',' || c == '\n' || c == ' ' || c == '=' || c == ':' || c == 'x'; }

std::string mutate(std::string s, std::mt19937_64 &rng) {
  const int rounds = 1 + int(rng() % 4);
  for (int r = 0; r < rounds && !s.empty(); ++r) {
    const size_t at = rng() % s.size();
    switch (rng() % 8) {
      case 0:
      case 1: {  // a token (between delimiters) becomes a hostile one
        size_t a = at, b = at;
        while (a > 0 && !delim(s[a - 1])) --a;
        while (b < s.size() && !delim(s[b])) ++b;
        s.replace(a, b - a, kHostile[rng() % (sizeof kHostile / sizeof *kHostile)]);
        break;
      }
      case 2: {  // a line duplicated
        size_t a = s.rfind('\n', at), b = s.find('\n', at);
        a = a == std::string::npos ? 0 : a + 1;
        b = b == std::string::npos ? s.size() : b + 1;
        s.insert(b, s.substr(a, b - a));
        break;
      }
      case 3: {  // a line deleted
        size_t a = s.rfind('\n', at), b = s.find('\n', at);
        a = a == std::string::npos ? 0 : a + 1;
        b = b == std::string::npos ? s.size() : b + 1;
        s.erase(a, b - a);
        break;
      }
      case 4: s.resize(at); break;  // truncated
      case 5: s.insert(at, 1, char(rng() % 256)); break;  // any byte, NUL and CR included
      case 6: s.erase(at, 1 + rng() % 8); break;
      default: {  // a delimiter changed
        const char d[] = {',', '\n', ' ', '=', ';', '\r', '\0'};
        s[at] = d[rng() % sizeof d];
        break;
      }
    }
  }
  return s;
}

bool finite(const Eigen::VectorXd &v) { return v.allFinite(); }

}  // namespace

int main(int argc, char **argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 1000;
  std::mt19937_64 rng(argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1);
  char dir[] = "/tmp/speechface-fuzz-XXXXXX";
  if (!mkdtemp(dir)) { std::perror("mkdtemp"); return 2; }
  const std::string path = std::string(dir) + "/case";
  const std::string seeds[3] = {seed_csv(), seed_pts(), seed_recipe()};
  long accepted[3] = {0, 0, 0}, rejected[3] = {0, 0, 0}, bugs = 0;
  for (long i = 0; i < n; ++i) {
    const int kind = int(i % 3);
    const std::string text = i < 3 ? seeds[kind] : mutate(seeds[kind], rng);
    {
      std::ofstream f(path, std::ios::binary | std::ios::trunc);
      f.write(text.data(), std::streamsize(text.size()));
    }
    std::string bug;
    try {
      if (kind == 0) {
        const LandmarkTrack t = read_landmarks_csv(path);
        for (size_t k = 0; k < t.shapes.size(); ++k) {
          if (t.shapes[k].size() && (t.shapes[k].size() != 2 * t.n_points || !finite(t.shapes[k])))
            bug = "a shape with a wrong size or a non-finite coordinate was accepted";
          if (!std::isfinite(t.times[k]) || (k && t.times[k] < t.times[k - 1])) bug = "bad frame times were accepted";
        }
        if (t.times.size() != t.shapes.size()) bug = "times and shapes differ in count";
      } else if (kind == 1) {
        const Eigen::VectorXd p = read_pts(path);
        if (p.size() != 136 || !finite(p)) bug = "a .pts with a wrong size or a non-finite coordinate was accepted";
      } else {
        const corpus::Recipe r = corpus::read_recipe(path);
        if (r.voices.empty()) bug = "a recipe without voices was accepted";
      }
      ++accepted[kind];
    } catch (const Error &) {
      ++rejected[kind];
    } catch (const std::exception &e) {
      bug = std::string("not a speechface::Error: ") + e.what();
    }
    if (!bug.empty()) {
      ++bugs;
      if (bugs <= 5) {
        const std::string keep = std::string(dir) + "/bug-" + std::to_string(i);
        std::rename(path.c_str(), keep.c_str());
        std::printf("BUG case %ld (%s): %s (kept as %s)\n", i, kind == 0 ? "csv" : kind == 1 ? "pts" : "recipe",
                    bug.c_str(), keep.c_str());
      }
    }
  }
  std::printf("%ld cases: csv %ld accepted / %ld rejected, pts %ld / %ld, recipe %ld / %ld; %ld bugs\n", n,
              accepted[0], rejected[0], accepted[1], rejected[1], accepted[2], rejected[2], bugs);
  if (!bugs) {
    std::remove(path.c_str());
    rmdir(dir);
  }
  std::printf("%d passed, %d failed\n", bugs ? 0 : 1, bugs ? 1 : 0);
  return bugs ? 1 : 0;
}

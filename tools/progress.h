// speechface tools: a progress bar on stderr (only when stderr is a terminal
// or SPEECHFACE_PROGRESS=1), silent otherwise so logs stay clean.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include <unistd.h>

class Progress {
public:
  explicit Progress(bool quiet) {
    const char *e = std::getenv("SPEECHFACE_PROGRESS");
    on_ = !quiet && (isatty(2) || (e && std::string(e) == "1"));
  }
  void operator()(const std::string &stage, double f) {
    if (!on_) return;
    const int pct = int(f * 100 + 0.5);
    if (stage == last_ && pct == last_pct_) return;
    last_ = stage; last_pct_ = pct;
    const int n = pct / 4;
    std::fprintf(stderr, "\r%-14s [%-25s] %3d%%", stage.c_str(), std::string(size_t(n), '#').c_str(), pct);
    if (pct >= 100) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

private:
  bool on_;
  std::string last_;
  int last_pct_ = -1;
};

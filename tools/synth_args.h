// speechface tools: synthesis options from the command line, shared by
// speechface-render and the evaluation programs.
#pragma once

#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>

#include "cli.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"
#include "speechface/synth/synth_options.h"

// The synthesis options' part of a tool's --help, from the library's table
// (speechface/synth/synth_options.h): every option, its range, default and
// paper value. Without eyes: the re-sync's, which keeps the footage's eyes.
inline std::string synth_usage(bool eyes = true) {
  using speechface::OptionType;
  std::string u;
  for (const speechface::SynthOptionSpec &s : speechface::synth_option_table()) {
    if (s.eyes && !eyes) continue;
    const char *metavar = s.type == OptionType::Bool ? "BOOL" : s.type == OptionType::Enum ? "NAME" : "N";
    char head[64];
    std::snprintf(head, sizeof head, "  --%s %s", s.name, metavar);
    std::string text = s.blurb;
    text += " [" + s.range_text(false);
    if (s.word) text += " or " + std::string(s.word);
    text += "; default " + s.format(s.default_value());
    if (s.in_paper) text += "; paper " + s.format(s.paper);
    text += "]";
    // The text from column 21, wrapped at 79.
    std::string line = head;
    line += std::string(line.size() < 21 ? 21 - line.size() : 1, ' ');
    size_t at = 0;
    while (at < text.size()) {
      size_t word_end = text.find(' ', at);
      if (word_end == std::string::npos) word_end = text.size();
      const std::string word = text.substr(at, word_end - at);
      if (line.size() + word.size() > 79 && line.find_first_not_of(' ') < line.size() &&
          line.size() > 21 && line.back() == ' ') {
        line.pop_back();
        u += line + "\n";
        line = std::string(21, ' ');
      }
      line += word + ' ';
      at = word_end + 1;
    }
    line.pop_back();
    u += line;
    u += "\n";
  }
  u += "  --paper            every option at its paper value above, except those given\n";
  return u;
}

// The synthesis options: --NAME VALUE (or --NAME=VALUE) for every option in
// the table, and the switch --paper.
inline std::set<std::string> synth_option_flags() {
  std::set<std::string> out;
  for (const speechface::SynthOptionSpec &s : speechface::synth_option_table()) out.insert(std::string("--") + s.name);
  return out;
}
inline const std::set<std::string> kSynthOptions = synth_option_flags();
inline const std::set<std::string> kSynthFlags = {"--paper"};

inline speechface::SynthOptions synth_options(const cli::Args &a) {
  speechface::SynthOptions o;  // the product's defaults
  if (a.flag("--paper")) speechface::apply_paper(o);
  for (const speechface::SynthOptionSpec &s : speechface::synth_option_table()) {
    const std::string flag = std::string("--") + s.name;
    if (!a.has(flag)) continue;
    try {
      s.set(o, s.parse(a.get(flag)));
    } catch (const speechface::Error &e) {
      a.fail("--" + std::string(e.what()));
    }
  }
  try {
    o.validate();
  } catch (const speechface::Error &e) {
    const std::string what = e.what();  // "smoothing must be odd ...": the option's name first
    a.fail(speechface::find_synth_option(what.substr(0, what.find(' '))) ? "--" + what : what);
  }
  return o;
}

// --size WxH into o.width/height, sides in [kMinFrameSide, kMaxFrameSide];
// absent: the model's size.
inline void size_option(const cli::Args &a, speechface::SynthOptions &o) {
  const int lo = speechface::kMinFrameSide, hi = speechface::kMaxFrameSide;
  if (!a.has("--size")) return;
  int w = 0, h = 0;
  if (std::sscanf(a.get("--size").c_str(), "%dx%d", &w, &h) != 2 || w < lo || h < lo || w > hi || h > hi)
    a.fail("--size must be WxH with sides in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  o.width = w;
  o.height = h;
}

using speechface::default_model_path;  // $SPEECHFACE_MODEL, the build tree's, or the installed one

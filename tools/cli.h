// speechface tools: a tiny, strict command-line parser shared by the programs.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "speechface/error.h"
#include "speechface/options.h"

namespace cli {

class Args {
public:
  // flags: options without a value; options: with a value.
  // bare_ok: the program runs with no arguments at all (a subcommand whose
  // operand came before them); otherwise no arguments print the usage.
  Args(int argc, char **argv, const std::set<std::string> &options, const std::set<std::string> &flags,
       const char *usage, bool bare_ok = false)
      : usage_(usage) {
    if (argc <= 1 && !bare_ok) {  // nothing asked: what the program takes
      std::fputs(usage, stderr);
      std::exit(2);
    }
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "-h" || a == "--help") { std::fputs(usage, stdout); std::exit(0); }
      if (a == "--version") { std::printf("%s (speechface) %s\n", program().c_str(), SPEECHFACE_VERSION); std::exit(0); }
      if (flags.count(a)) { flags_.insert(a); continue; }
      // --name=value is --name value.
      const size_t eq = a.rfind("--", 0) == 0 ? a.find('=') : std::string::npos;
      if (eq != std::string::npos && options.count(a.substr(0, eq))) {
        values_[a.substr(0, eq)] = a.substr(eq + 1);
        all_[a.substr(0, eq)].push_back(a.substr(eq + 1));
        continue;
      }
      if (options.count(a)) {
        if (i + 1 >= argc) fail("option " + a + " needs a value");
        values_[a] = argv[++i];
        all_[a].push_back(values_[a]);
        continue;
      }
      for (const auto &r : renamed())
        if (a == r.first) fail(a + " is now " + r.second + " (one name per option, the elements' own)");
      fail("unknown argument '" + a + "'");
    }
  }
  // Options of earlier versions and what they are now.
  static const std::map<std::string, std::string> &renamed() {
    static const std::map<std::string, std::string> r = {
        {"--clamp", "--clamp-sd"},
        {"--no-feather", "--feather=false"},
        {"--no-match", "--intensity-match=false"},
        {"--no-rest", "--rest-pose=false"},
        {"--root-only", "--mouth-node=false"}};
    return r;
  }
  // The one-line error and where the options are; the usage itself would
  // scroll the error away.
  [[noreturn]] void fail(const std::string &msg) const {
    std::fprintf(stderr, "error: %s\nsee '%s --help' for the options\n", msg.c_str(), program().c_str());
    std::exit(2);
  }
  // The program's name: the word after "usage: " in its usage text.
  std::string program() const {
    const std::string u = usage_;
    const size_t a = u.rfind("usage: ", 0) == 0 ? 7 : std::string::npos;
    if (a == std::string::npos) return "this program";
    return u.substr(a, u.find_first_of(" \n", a) - a);
  }
  bool has(const std::string &k) const { return values_.count(k) > 0; }
  bool flag(const std::string &k) const { return flags_.count(k) > 0; }
  std::string get(const std::string &k, const std::string &def = "") const {
    auto it = values_.find(k);
    return it == values_.end() ? def : it->second;
  }
  std::string require(const std::string &k) const {
    if (!has(k)) fail("missing " + k);
    return get(k);
  }
  int get_int(const std::string &k, int def, int lo, int hi) const {
    if (!has(k)) return def;
    const std::string text = get(k);  // strtol's end points into it: it must outlive the check
    char *end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (!end || *end || v < lo || v > hi)
      fail(k + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
    return int(v);
  }
  // A bound as a user would write it: 0.25, 100, not 0.250000.
  static std::string num(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return b;
  }
  double get_double(const std::string &k, double def, double lo, double hi) const {
    if (!has(k)) return def;
    const std::string text = get(k);
    char *end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (!end || *end || !(v >= lo && v <= hi))
      fail(k + " must be a number in [" + num(lo) + ", " + num(hi) + "], got '" + text + "'");
    return v;
  }

private:
  const char *usage_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> all_;

public:
  std::vector<std::string> get_all(const std::string &k) const {
    auto it = all_.find(k);
    return it == all_.end() ? std::vector<std::string>{} : it->second;
  }

private:
  std::set<std::string> flags_;
};

// The value a named option (speechface/options.h) gives, or `keep` when the
// flag is absent; an unknown name fails with the table's choices.
template <class E>
E named(const Args &a, const char *flag, const speechface::OptionTable &t, E keep) {
  const std::string v = a.get(flag, "");
  if (v.empty()) return keep;
  try {
    return E(t.parse(v));
  } catch (const speechface::Error &) {
    a.fail(std::string(flag) + " must be " + t.choices() + ", not '" + v + "'");
  }
}

}  // namespace cli

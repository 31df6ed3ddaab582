#include "speechface/eval/clip_eval.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "speechface/error.h"
#include "speechface/eval/lipsync.h"

namespace speechface::eval {

namespace ls = speechface::lipsync;

std::string base_name(const std::string &p) {
  const size_t k = p.find_last_of('/');
  return k == std::string::npos ? p : p.substr(k + 1);
}

Clip parse_clip(const std::string &arg) {
  const size_t at = arg.rfind('@');
  return at == std::string::npos ? Clip{arg, base_name(arg)} : Clip{arg.substr(0, at), arg.substr(at + 1)};
}

std::vector<Clip> read_clip_list(const std::string &file) {
  std::ifstream in(file);
  if (!in) throw Error(file + ": cannot open clip list");
  std::vector<Clip> out;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    const size_t h = line.find('#');
    if (h != std::string::npos) line.resize(h);
    std::istringstream ss(line);
    Clip c;
    if (!(ss >> c.path)) continue;
    if (!(ss >> c.speaker)) c.speaker = base_name(c.path);
    std::string extra;
    if (ss >> extra) throw Error(file + ":" + std::to_string(no) + ": expected 'VIDEO [SPEAKER]', got more");
    out.push_back(c);
  }
  if (out.empty()) throw Error(file + ": no clips listed");
  return out;
}

bool correlatable(const std::vector<double> &a, const std::vector<double> &b) {
  long n = 0;
  double alo = INFINITY, ahi = -INFINITY, blo = INFINITY, bhi = -INFINITY;
  for (size_t k = 0; k < a.size() && k < b.size(); ++k) {
    if (std::isnan(a[k]) || std::isnan(b[k])) continue;
    ++n;
    alo = std::min(alo, a[k]); ahi = std::max(ahi, a[k]);
    blo = std::min(blo, b[k]); bhi = std::max(bhi, b[k]);
  }
  return n >= 10 && ahi - alo > 1e-9 && bhi - blo > 1e-9;
}

Figures figures(const std::vector<double> &syn, const std::vector<double> &truth, const std::vector<bool> &pause,
                double closed_below) {
  Figures f;
  if (correlatable(syn, truth)) {
    f.r0 = ls::pearson(syn, truth);
    f.r0_hp = ls::pearson(ls::highpass(syn), ls::highpass(truth));
    const ls::Lag l = ls::best_lag(syn, truth);
    f.lag = l.lag;
    f.lag_r = l.r;
  }
  int p = 0, c = 0;
  for (size_t n = 0; n < syn.size() && n < pause.size(); ++n)
    if (pause[n] && !std::isnan(syn[n])) { ++p; c += syn[n] < closed_below; }
  f.closed = p ? double(c) / p : NAN;
  const double st = ls::stddev(truth);
  f.sd_ratio = st > 0 ? ls::stddev(syn) / st : NAN;
  return f;
}

Mean speaker_mean(const std::vector<std::pair<std::string, double>> &speaker_values) {
  std::map<std::string, std::pair<double, int>> by;
  for (const auto &[speaker, v] : speaker_values) {
    if (std::isnan(v)) continue;
    by[speaker].first += v;
    by[speaker].second += 1;
  }
  std::vector<double> v;
  for (auto &[k, p] : by) v.push_back(p.first / p.second);
  Mean m;
  m.n = int(v.size());
  if (v.empty()) return m;
  double s = 0;
  for (double x : v) s += x;
  m.mean = s / double(v.size());
  m.se = ls::bootstrap_se(v);
  return m;
}

Chance chance(const std::vector<const std::vector<double> *> &syn,
              const std::vector<const std::vector<double> *> &truth) {
  Chance c;
  for (size_t i = 0; i < truth.size(); ++i) {
    double a = 0, b = 0;
    int k = 0;
    for (size_t j = 0; j < syn.size(); ++j) {
      if (i == j || !correlatable(*syn[j], *truth[i])) continue;
      a += ls::pearson(*syn[j], *truth[i]);
      b += ls::pearson(ls::highpass(*syn[j]), ls::highpass(*truth[i]));
      ++k;
    }
    c.r0.push_back(k ? a / k : NAN);
    c.r0_hp.push_back(k ? b / k : NAN);
  }
  return c;
}

bool read_truth_cache(const std::string &file, double *fps, std::vector<double> *v) {
  std::ifstream in(file);
  v->clear();
  if (!(in >> *fps)) return false;
  std::string tok;
  while (in >> tok) v->push_back(tok == "nan" ? NAN : std::strtod(tok.c_str(), nullptr));
  return !v->empty();
}

void write_truth_cache(const std::string &file, double fps, const std::vector<double> &v) {
  std::ofstream out(file);
  out.precision(9);
  out << fps << "\n";
  for (double x : v) out << (std::isnan(x) ? std::string("nan") : std::to_string(x)) << "\n";
}

}  // namespace speechface::eval

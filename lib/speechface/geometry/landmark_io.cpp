#include "speechface/geometry/landmark_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <dirent.h>
#include <fstream>
#include <sstream>

#include "speechface/error.h"

namespace speechface {

namespace {
std::vector<std::string> split(const std::string &line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') { out.push_back(cur); cur.clear(); }
    else if (c != '\r' && c != '\n') cur += c;
  }
  out.push_back(cur);
  return out;
}

bool parse_double(const std::string &s, double &v) {
  if (s.empty()) return false;
  char *end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end && *end == '\0';
}
}  // namespace

LandmarkTrack read_landmarks_csv(const std::string &path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open landmark file");
  std::string line;
  if (!std::getline(f, line)) throw Error(path + ": empty landmark file");
  const std::vector<std::string> head = split(line);
  if (head.size() < 8 || head[0] != "frame" || head[1] != "time_s" || (head.size() - 2) % 2 != 0)
    throw Error(path + ": line 1: expected header 'frame,time_s,x0,y0,...'");
  LandmarkTrack t;
  t.n_points = int(head.size() - 2) / 2;
  for (int i = 0; i < t.n_points; ++i)
    if (head[size_t(2 + 2 * i)] != "x" + std::to_string(i) || head[size_t(3 + 2 * i)] != "y" + std::to_string(i))
      throw Error(path + ": line 1: column " + std::to_string(3 + 2 * i) + " should be x" + std::to_string(i));
  int lineno = 1;
  while (std::getline(f, line)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> c = split(line);
    if (c.size() != head.size())
      throw Error(path + ": line " + std::to_string(lineno) + ": " + std::to_string(c.size()) + " columns, header has " +
                  std::to_string(head.size()));
    double frame, time;
    if (!parse_double(c[0], frame) || !parse_double(c[1], time) || !std::isfinite(time))
      throw Error(path + ": line " + std::to_string(lineno) + ": bad frame number or time");
    // (frame is compared as a double: a huge one must not be converted to int)
    if (!(frame == double(t.shapes.size())))
      throw Error(path + ": line " + std::to_string(lineno) + ": frame " + c[0] + " out of order (expected " +
                  std::to_string(t.shapes.size()) + ")");
    Eigen::VectorXd s(2 * t.n_points);
    bool face = true;
    for (int i = 0; i < 2 * t.n_points; ++i) {
      double v;
      const std::string &cell = c[size_t(2 + i)];
      if (cell.empty() || cell == "nan" || cell == "NaN") { face = false; break; }
      if (!parse_double(cell, v) || !std::isfinite(v) || std::abs(v) > 1e6)
        throw Error(path + ": line " + std::to_string(lineno) + ": bad coordinate '" + cell + "'");
      s(i) = v;
    }
    if (!t.times.empty() && time < t.times.back())
      throw Error(path + ": line " + std::to_string(lineno) + ": time " + c[1] + " s is before the previous frame's");
    t.times.push_back(time);
    t.shapes.push_back(face ? s : Eigen::VectorXd());
  }
  if (t.shapes.empty()) throw Error(path + ": no frames");
  return t;
}

void write_landmarks_csv(const std::string &path, const LandmarkTrack &t) {
  FILE *f = std::fopen(path.c_str(), "w");
  if (!f) throw Error(path + ": cannot open for writing");
  std::fprintf(f, "frame,time_s");
  for (int i = 0; i < t.n_points; ++i) std::fprintf(f, ",x%d,y%d", i, i);
  std::fprintf(f, "\n");
  for (size_t n = 0; n < t.shapes.size(); ++n) {
    std::fprintf(f, "%zu,%.6f", n, n < t.times.size() ? t.times[n] : 0.0);
    const Eigen::VectorXd &s = t.shapes[n];
    for (int i = 0; i < 2 * t.n_points; ++i) {
      if (s.size() == 2 * t.n_points) std::fprintf(f, ",%.3f", s(i));
      else std::fprintf(f, ",");
    }
    std::fprintf(f, "\n");
  }
  const bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad) throw Error(path + ": write failed");
}

Eigen::VectorXd read_pts(const std::string &path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open .pts file");
  std::string tok;
  int n = -1;
  while (f >> tok) {
    if (tok == "n_points:") { if (!(f >> n)) break; }
    if (tok == "{") break;
  }
  if (n <= 0 || n > 10000) throw Error(path + ": missing or bad 'n_points:'");
  Eigen::VectorXd s(2 * n);
  for (int i = 0; i < 2 * n; ++i)
    if (!(f >> s(i)) || !std::isfinite(s(i))) throw Error(path + ": point " + std::to_string(i / 2) + " unreadable");
  if (!(f >> tok) || tok != "}") throw Error(path + ": expected '}' after " + std::to_string(n) + " points");
  return s;
}

LandmarkTrack read_pts_dir(const std::string &dir, double fps) {
  DIR *d = opendir(dir.c_str());
  if (!d) throw Error(dir + ": cannot open directory");
  std::vector<std::string> names;
  while (dirent *e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 4 && n.substr(n.size() - 4) == ".pts") names.push_back(n);
  }
  closedir(d);
  std::sort(names.begin(), names.end());
  if (names.empty()) throw Error(dir + ": no .pts files");
  LandmarkTrack t;
  for (size_t i = 0; i < names.size(); ++i) {
    Eigen::VectorXd s = read_pts(dir + "/" + names[i]);
    if (t.n_points == 0) t.n_points = int(s.size() / 2);
    if (s.size() != 2 * t.n_points) throw Error(dir + "/" + names[i] + ": point count differs from the first file");
    t.times.push_back(double(i) / fps);
    t.shapes.push_back(s);
  }
  return t;
}

}  // namespace speechface

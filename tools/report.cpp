#include "report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <glib.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "speechface/error.h"

namespace report {

using speechface::Error;

Verdict assess(const speechface::TrainSummary &s, int landmarked, int frames, int frozen, double fps) {
  Verdict v;
  const int n = s.frames_used;
  const double sec = fps > 0 ? n / fps : 0;
  char buf[400];
  if (n < 400) {
    v.good = false;
    std::snprintf(buf, sizeof buf,
                  "Too short: %d usable frames (%.0f s). The paper found models unstable below about 400 frames "
                  "and good from about 700; expect few mouth shapes (%zu clusters for the face). Record about 30 s "
                  "of varied speech.",
                  n, sec, s.nodes.empty() ? size_t(0) : s.nodes[0].cluster_sizes.size());
  } else if (n < 700) {
    std::snprintf(buf, sizeof buf,
                  "Usable but short: %d frames (%.0f s). More footage, up to about 700 frames (30 s), gives a "
                  "better model.",
                  n, sec);
  } else {
    std::snprintf(buf, sizeof buf, "Long enough: %d usable frames (%.0f s).", n, sec);
  }
  v.lines.push_back(buf);
  if (frozen > 0) {
    v.good = false;
    std::snprintf(buf, sizeof buf,
                  "%d frames (%.1f s) were one picture repeated and were left out: the video froze, or its "
                  "frame size changes mid-stream, which the reader cannot follow (re-encode it at one size).",
                  frozen, frozen / fps);
    v.lines.push_back(buf);
    frames -= frozen;
  }
  if (frames > 0) {
    const double rate = double(landmarked) / frames;
    if (rate < 0.9) {
      v.good = false;
      std::snprintf(buf, sizeof buf,
                    "The face was found in only %.0f %% of the frames: keep the whole face in view, facing the "
                    "camera, well lit.",
                    100 * rate);
    } else {
      std::snprintf(buf, sizeof buf, "The face was found in %.0f %% of the frames.", 100 * rate);
    }
    v.lines.push_back(buf);
  }
  if (!s.nodes.empty()) {
    const double tf = s.nodes[0].texture_fit;
    if (tf > 6.0) {
      v.good = false;
      std::snprintf(buf, sizeof buf,
                    "The face's appearance varies a lot between frames (texture fit %.1f grey levels RMS): "
                    "changing light, strong head turns or motion blur. Even light and a steadier head help.",
                    tf);
    } else {
      std::snprintf(buf, sizeof buf, "The appearance model fits the footage well (texture %.1f grey levels RMS).",
                    tf);
    }
    v.lines.push_back(buf);
  }
  v.lines.push_back(v.good ? "Verdict: the footage is good enough for a model."
                           : "Verdict: the footage is not good enough for a good model; see above.");
  return v;
}

namespace {

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kWhite(255, 255, 255);

cv::Scalar cluster_colour(int k, int n) {
  // Distinct hues around the colour wheel, alternating lightness.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(int(180.0 * k / std::max(1, n)) % 180, 200, k % 2 ? 170 : 230));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

void text(cv::Mat &img, const std::string &s, cv::Point p, double scale = 0.45, int thick = 1) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, thick, cv::LINE_AA);
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::abs(v) >= 100 || v == std::floor(v) ? "%.0f" : "%.2g", v);
  return b;
}

// A plot frame: returns the pixel rectangle of the data area, draws the axes
// with 5 ticks per axis labelled in data units.
struct Axes {
  cv::Rect area;
  double x0, x1, y0, y1;
  cv::Point to_px(double x, double y) const {
    return cv::Point(area.x + int((x - x0) / (x1 - x0) * area.width),
                     area.y + area.height - int((y - y0) / (y1 - y0) * area.height));
  }
};

Axes axes(cv::Mat &img, cv::Rect area, double x0, double x1, double y0, double y1, const std::string &title,
          const std::string &xl, const std::string &yl) {
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  Axes a{area, x0, x1, y0, y1};
  for (int i = 0; i <= 4; ++i) {
    const double fx = x0 + (x1 - x0) * i / 4, fy = y0 + (y1 - y0) * i / 4;
    const cv::Point px = a.to_px(fx, y0), py = a.to_px(x0, fy);
    cv::line(img, cv::Point(px.x, area.y), cv::Point(px.x, area.y + area.height), kGrid, 1);
    cv::line(img, cv::Point(area.x, py.y), cv::Point(area.x + area.width, py.y), kGrid, 1);
    text(img, fmt(fx), cv::Point(px.x - 10, area.y + area.height + 16), 0.38);
    text(img, fmt(fy), cv::Point(area.x - 42, py.y + 4), 0.38);
  }
  cv::rectangle(img, area, kInk, 1);
  text(img, title, cv::Point(area.x, area.y - 10), 0.5, 1);
  text(img, xl, cv::Point(area.x + area.width / 2 - 40, area.y + area.height + 34), 0.42);
  cv::Mat lbl(20, int(yl.size()) * 9 + 10, CV_8UC3, kWhite);
  cv::putText(lbl, yl, cv::Point(2, 14), cv::FONT_HERSHEY_SIMPLEX, 0.42, kInk, 1, cv::LINE_AA);
  cv::Mat rot;
  cv::rotate(lbl, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int yx = std::max(0, area.x - 64), yy = std::max(0, area.y + area.height / 2 - rot.rows / 2);
  if (yy + rot.rows <= img.rows && yx + rot.cols <= img.cols) rot.copyTo(img(cv::Rect(yx, yy, rot.cols, rot.rows)));
  return a;
}

void save(const std::string &path, const cv::Mat &bgr) {
  if (!cv::imwrite(path, bgr)) throw Error(path + ": cannot write the image");
}

cv::Mat from_rgb(const std::vector<uint8_t> &rgb, int w, int h) {
  cv::Mat m(h, w, CV_8UC3, const_cast<uint8_t *>(rgb.data())), bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

// The paper's Figure 3: frames in the space of the two main appearance modes,
// coloured by cluster.
cv::Mat modes_plot(const speechface::TrainReport &r) {
  const int pw = 460, ph = 420;
  cv::Mat img(ph, pw * int(r.nodes.size()), CV_8UC3, kWhite);
  for (size_t ni = 0; ni < r.nodes.size(); ++ni) {
    const auto &n = r.nodes[ni];
    if (n.c2.cols() < 2 || n.c2.rows() == 0) continue;
    const double sx = std::sqrt(std::max(1e-12, n.appearance_lambda[0])),
                 sy = std::sqrt(std::max(1e-12, n.appearance_lambda[1]));
    double lim = 3.5;
    for (Eigen::Index j = 0; j < n.c2.rows(); ++j)
      lim = std::max({lim, std::abs(n.c2(j, 0) / sx) * 1.05, std::abs(n.c2(j, 1) / sy) * 1.05});
    const Axes a = axes(img, cv::Rect(int(ni) * pw + 80, 40, pw - 110, ph - 100), -lim, lim, -lim, lim,
                        "node '" + n.name + "': frames by cluster", "mode 1 (s.d.)", "mode 2 (s.d.)");
    int k = 0;
    for (int l : n.labels) k = std::max(k, l + 1);
    for (Eigen::Index j = 0; j < n.c2.rows(); ++j)
      cv::circle(img, a.to_px(n.c2(j, 0) / sx, n.c2(j, 1) / sy), 3,
                 cluster_colour(j < Eigen::Index(n.labels.size()) ? n.labels[size_t(j)] : 0, k), cv::FILLED,
                 cv::LINE_AA);
  }
  return img;
}

cv::Mat variance_plot(const speechface::TrainReport &r) {
  const int pw = 460, ph = 400;
  cv::Mat img(ph, pw * int(r.nodes.size()), CV_8UC3, kWhite);
  for (size_t ni = 0; ni < r.nodes.size(); ++ni) {
    const auto &n = r.nodes[ni];
    const size_t most = std::max({n.shape_lambda.size(), n.texture_lambda.size(), n.appearance_lambda.size(), size_t(1)});
    const Axes a = axes(img, cv::Rect(int(ni) * pw + 80, 40, pw - 110, ph - 110), 0, double(most), 0, 100,
                        "node '" + n.name + "': variance kept", "modes", "% of variance");
    const struct { const std::vector<double> *l; double total; cv::Scalar c; const char *name; } curves[] = {
        {&n.shape_lambda, n.shape_total, cv::Scalar(200, 90, 30), "shape"},
        {&n.texture_lambda, n.texture_total, cv::Scalar(40, 140, 40), "texture"},
        {&n.appearance_lambda, n.appearance_total, cv::Scalar(40, 40, 200), "appearance"}};
    int legend = 0;
    for (const auto &cv_ : curves) {
      double cum = 0;
      cv::Point last = a.to_px(0, 0);
      for (size_t i = 0; i < cv_.l->size(); ++i) {
        cum += (*cv_.l)[i];
        const cv::Point p = a.to_px(double(i + 1), 100.0 * cum / std::max(1e-12, cv_.total));
        cv::line(img, last, p, cv_.c, 2, cv::LINE_AA);
        last = p;
      }
      cv::line(img, cv::Point(a.area.x + a.area.width - 120, a.area.y + a.area.height - 60 + 16 * legend),
               cv::Point(a.area.x + a.area.width - 100, a.area.y + a.area.height - 60 + 16 * legend), cv_.c, 2);
      text(img, cv_.name, cv::Point(a.area.x + a.area.width - 95, a.area.y + a.area.height - 56 + 16 * legend), 0.4);
      ++legend;
    }
  }
  return img;
}

cv::Mat clusters_plot(const speechface::TrainSummary &s) {
  const int pw = 460, ph = 300;
  cv::Mat img(ph, pw * int(s.nodes.size()), CV_8UC3, kWhite);
  for (size_t ni = 0; ni < s.nodes.size(); ++ni) {
    std::vector<int> sz = s.nodes[ni].cluster_sizes;
    std::sort(sz.rbegin(), sz.rend());
    const int top = sz.empty() ? 1 : sz[0];
    const Axes a = axes(img, cv::Rect(int(ni) * pw + 80, 40, pw - 110, ph - 100), 0, double(sz.size()), 0, top,
                        "node '" + s.nodes[ni].name + "': cluster sizes", "clusters (largest first)", "frames");
    for (size_t i = 0; i < sz.size(); ++i)
      cv::rectangle(img, a.to_px(double(i) + 0.1, sz[i]), a.to_px(double(i) + 0.9, 0), cluster_colour(int(i), int(sz.size())),
                    cv::FILLED);
  }
  return img;
}

cv::Mat strip(const speechface::TrainReport &r, bool recon) {
  const int th = 220;
  std::vector<cv::Mat> row1, row2;
  for (const auto &f : r.frames) {
    const double sc = double(th) / r.height;
    cv::Mat o = from_rgb(f.original, r.width, r.height), a, b;
    cv::resize(o, a, cv::Size(), sc, sc, cv::INTER_AREA);
    if (recon) {
      cv::resize(from_rgb(f.reconstruction, r.width, r.height), b, cv::Size(), sc, sc, cv::INTER_AREA);
    } else {
      b = a.clone();
      for (Eigen::Index k = 0; k + 1 < f.landmarks.size(); k += 2)
        cv::circle(b, cv::Point2d(f.landmarks(k) * sc, f.landmarks(k + 1) * sc), 2, cv::Scalar(0, 255, 255),
                   cv::FILLED, cv::LINE_AA);
    }
    row1.push_back(a);
    row2.push_back(b);
  }
  if (row1.empty()) return cv::Mat(10, 10, CV_8UC3, kWhite);
  cv::Mat top, bottom, all;
  cv::hconcat(row1, top);
  cv::hconcat(row2, bottom);
  if (recon) cv::vconcat(top, bottom, all);
  else all = bottom;
  return all;
}

std::string escape(const std::string &s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

}  // namespace

void write(const std::string &dir, const speechface::TrainReport &r, const speechface::TrainSummary &s,
           const Verdict &v, const std::vector<std::string> &notes) {
  if (g_mkdir_with_parents(dir.c_str(), 0755) != 0) throw Error(dir + ": cannot create the report directory");
  save(dir + "/modes.png", modes_plot(r));
  save(dir + "/variance.png", variance_plot(r));
  save(dir + "/clusters.png", clusters_plot(s));
  save(dir + "/reconstructions.png", strip(r, true));
  save(dir + "/landmarks.png", strip(r, false));
  const std::string path = dir + "/index.html";
  std::ofstream h(path);
  if (!h) throw Error(path + ": cannot write the report");
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>speechface training report</title>\n"
       "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}"
       "img{max-width:100%;border:1px solid #ddd}pre{background:#f6f6f6;padding:1em;overflow-x:auto}"
       ".bad{color:#a00}.good{color:#060}</style></head><body>\n";
  h << "<h1>speechface training report</h1>\n";
  h << "<h2 class=\"" << (v.good ? "good" : "bad") << "\">Was the footage good enough?</h2>\n<ul>\n";
  for (const auto &l : v.lines) h << "<li>" << escape(l) << "</li>\n";
  h << "</ul>\n";
  for (const auto &n : notes) h << "<p>" << escape(n) << "</p>\n";
  h << "<h2>Frames in appearance space</h2>\n<p>Each dot is a training frame, placed by its first two "
       "appearance parameters (in standard deviations) and coloured by the mixture cluster it belongs to, as in "
       "Figure 3 of the paper. Well separated, similarly sized clusters cover the speaker's mouth shapes.</p>\n"
       "<img src=\"modes.png\" alt=\"appearance modes\">\n";
  h << "<h2>Variance kept</h2>\n<p>How much of the shape, texture and combined appearance variation the first "
       "modes explain; training keeps modes up to 98 %.</p>\n<img src=\"variance.png\" alt=\"variance kept\">\n";
  h << "<h2>Cluster sizes</h2>\n<img src=\"clusters.png\" alt=\"cluster sizes\">\n";
  h << "<h2>Reconstructions</h2>\n<p>Top: training frames. Bottom: the same frames rebuilt by the face "
       "node's appearance model from its parameters alone (the mouth node is not drawn here). A good model "
       "looks like the original.</p>\n<img src=\"reconstructions.png\" alt=\"reconstructions\">\n";
  h << "<h2>Landmarks</h2>\n<img src=\"landmarks.png\" alt=\"landmarks\">\n";
  h << "<h2>Summary</h2>\n<pre>" << escape(s.to_string()) << "</pre>\n</body></html>\n";
  if (!h) throw Error(path + ": write failed");
}

}  // namespace report

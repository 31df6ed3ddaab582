// The virtual speaker's face renderer: a shaded, layered 2D face drawn from
// its 68 landmarks at 2x supersampling, then area-downsampled. Everything that
// moves is placed by the landmarks, so they are the exact ground truth.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/stats/cluster.h"

namespace speechface {
namespace corpus {

namespace {
constexpr int SS = 2;  // supersampling factor

cv::Vec3f rgb(double r, double g, double b) { return cv::Vec3f(float(r), float(g), float(b)); }

// Face-local frame: origin between the outer eye corners, unit = eye-corner distance.
struct Frame {
  cv::Point2d o, ex, ey;  // image = o + u ex + v ey (supersampled pixels)
  cv::Point2d img(double u, double v) const { return o + u * ex + v * ey; }
  cv::Point2d local(cv::Point2d p) const {
    const cv::Point2d d = p - o;
    const double s2 = ex.dot(ex);
    return cv::Point2d(d.dot(ex) / s2, d.dot(ey) / s2);
  }
};

cv::Rect bounds(const std::vector<cv::Point2d> &pts, int margin, const cv::Size &sz) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (auto &p : pts) { x0 = std::min(x0, p.x); y0 = std::min(y0, p.y); x1 = std::max(x1, p.x); y1 = std::max(y1, p.y); }
  cv::Rect r(int(std::floor(x0)) - margin, int(std::floor(y0)) - margin, int(std::ceil(x1 - x0)) + 2 * margin + 1,
             int(std::ceil(y1 - y0)) + 2 * margin + 1);
  return r & cv::Rect(0, 0, sz.width, sz.height);
}

// Anti-aliased polygon mask (float 0..1) over roi.
cv::Mat poly_mask(const std::vector<std::vector<cv::Point2d>> &polys, const cv::Rect &roi, double blur = 0) {
  cv::Mat m(roi.size(), CV_8U, cv::Scalar(0));
  std::vector<std::vector<cv::Point>> ip;
  for (auto &poly : polys) {
    std::vector<cv::Point> q;
    for (auto &p : poly) q.emplace_back(int(std::lround((p.x - roi.x) * 16)), int(std::lround((p.y - roi.y) * 16)));
    ip.push_back(q);
  }
  cv::fillPoly(m, ip, cv::Scalar(255), cv::LINE_AA, 4);
  cv::Mat f;
  m.convertTo(f, CV_32F, 1.0 / 255);
  if (blur > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  return f;
}

cv::Mat line_mask(const std::vector<cv::Point2d> &pts, const cv::Rect &roi, double thick, double blur) {
  cv::Mat m(roi.size(), CV_8U, cv::Scalar(0));
  std::vector<cv::Point> q;
  for (auto &p : pts) q.emplace_back(int(std::lround((p.x - roi.x) * 16)), int(std::lround((p.y - roi.y) * 16)));
  cv::polylines(m, std::vector<std::vector<cv::Point>>{q}, false, cv::Scalar(255), std::max(1, int(std::lround(thick))),
                cv::LINE_AA, 4);
  cv::Mat f;
  m.convertTo(f, CV_32F, 1.0 / 255);
  if (blur > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  return f;
}

void blend(cv::Mat &img, const cv::Rect &roi, const cv::Mat &mask, const cv::Vec3f &col, float alpha = 1.0f) {
  cv::Mat sub = img(roi);
  for (int y = 0; y < roi.height; ++y) {
    cv::Vec3f *d = sub.ptr<cv::Vec3f>(y);
    const float *m = mask.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const float a = m[x] * alpha;
      if (a > 0) d[x] += a * (col - d[x]);
    }
  }
}

void blend_img(cv::Mat &img, const cv::Rect &roi, const cv::Mat &mask, const cv::Mat &col, float alpha = 1.0f) {
  cv::Mat sub = img(roi);
  for (int y = 0; y < roi.height; ++y) {
    cv::Vec3f *d = sub.ptr<cv::Vec3f>(y);
    const cv::Vec3f *c = col.ptr<cv::Vec3f>(y);
    const float *m = mask.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const float a = m[x] * alpha;
      if (a > 0) d[x] += a * (c[x] - d[x]);
    }
  }
}

double gauss(double x, double s) { return std::exp(-0.5 * x * x / (s * s)); }

}  // namespace

// Textures precomputed in face-local coordinates: grid pixel (i, j) is the
// local point (U0 + i / PPU, V0 + j / PPU).
constexpr double U0 = -1.25, V0 = -1.6, U1 = 1.25, V1 = 2.1;

struct FaceRenderer::Impl {
  int w, h;
  double eye_px;
  double ppu;          // grid pixels per local unit (= supersampled eye_px)
  cv::Mat background;  // supersampled, CV_32FC3, RGB
  cv::Mat noise;       // 256x256 CV_32F, zero mean, face-local skin texture
  cv::Mat hair_noise;  // 256x256 CV_32F, streaks
  cv::Mat skin_tex;    // shaded skin, local grid
  cv::Mat hair_tex;    // hair, local grid
  // Warps a local-grid texture into roi of the image for face frame F.
  cv::Mat warp(const cv::Mat &tex, const struct Frame &F, const cv::Rect &roi) const;
};

cv::Mat FaceRenderer::Impl::warp(const cv::Mat &tex, const Frame &F, const cv::Rect &roi) const {
  // grid -> image: p = o + (U0 + i/ppu) ex + (V0 + j/ppu) ey, shifted by -roi.tl().
  const cv::Point2d t = F.o + U0 * F.ex + V0 * F.ey - cv::Point2d(roi.x, roi.y);
  cv::Mat A = (cv::Mat_<double>(2, 3) << F.ex.x / ppu, F.ey.x / ppu, t.x, F.ex.y / ppu, F.ey.y / ppu, t.y);
  cv::Mat out;
  cv::warpAffine(tex, out, A, roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

FaceRenderer::FaceRenderer(int width, int height, double eye_px, uint64_t seed) : impl_(new Impl) {
  Impl &m = *impl_;
  m.w = width; m.h = height; m.eye_px = eye_px;
  Rng rng(seed ^ 0x5eedface);
  const int W = width * SS, H = height * SS;
  m.background.create(H, W, CV_32FC3);
  // A softly lit studio wall: vertical gradient, vignette, low-frequency mottling.
  cv::Mat mottle(16, 16, CV_32F);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) mottle.at<float>(y, x) = float(rng.uniform() - 0.5);
  cv::resize(mottle, mottle, cv::Size(W, H), 0, 0, cv::INTER_CUBIC);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double fy = double(y) / H, fx = double(x) / W;
      const double vig = 1.0 - 0.35 * ((fx - 0.45) * (fx - 0.45) + (fy - 0.35) * (fy - 0.35));
      const double k = (0.95 - 0.35 * fy) * vig + 0.04 * mottle.at<float>(y, x);
      m.background.at<cv::Vec3f>(y, x) = rgb(0.42 * k, 0.47 * k, 0.55 * k);
    }
  m.noise.create(256, 256, CV_32F);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) m.noise.at<float>(y, x) = float(rng.uniform() - 0.5);
  cv::Mat n1, n2;
  cv::GaussianBlur(m.noise, n1, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(m.noise, n2, cv::Size(0, 0), 6.0);
  m.noise = 0.6 * n1 + 3.0 * n2;
  m.hair_noise.create(256, 256, CV_32F);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) m.hair_noise.at<float>(y, x) = float(rng.uniform() - 0.5);
  cv::GaussianBlur(m.hair_noise, m.hair_noise, cv::Size(0, 0), 0.7, 6.0);  // vertical streaks
  m.ppu = eye_px * SS;
  const int gw = int(std::ceil((U1 - U0) * m.ppu)), gh = int(std::ceil((V1 - V0) * m.ppu));
  m.skin_tex.create(gh, gw, CV_32FC3);
  m.hair_tex.create(gh, gw, CV_32FC3);
  const cv::Vec3f skin = rgb(0.86, 0.64, 0.53), hair = rgb(0.17, 0.11, 0.08);
  const double Lx = -0.38, Ly = -0.45, Lz = 0.81;
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) {
      const cv::Point2d l(U0 + i / m.ppu, V0 + j / m.ppu);
      const double nx = l.x / 1.0, ny = (l.y - 0.25) / (l.y > 0.25 ? 1.25 : 1.45);
      const double nz = std::sqrt(std::max(0.02, 1.0 - nx * nx - ny * ny));
      double shade = 0.50 + 0.55 * std::max(0.0, (nx * Lx + ny * Ly + nz * Lz));
      // Nose: bridge highlight, shadowed far side, tip highlight, wings.
      const double nose_v = std::min(1.0, std::max(0.0, (l.y - 0.05) / 0.55));
      if (l.y > -0.05 && l.y < 0.72) {
        shade += 0.07 * gauss(l.x + 0.01, 0.035) * nose_v;
        shade -= 0.09 * gauss(l.x - 0.12, 0.05) * gauss(l.y - 0.40, 0.22);
        shade -= 0.035 * gauss(l.x + 0.12, 0.05) * gauss(l.y - 0.40, 0.22);
      }
      shade += 0.08 * gauss(l.x + 0.015, 0.05) * gauss(l.y - 0.54, 0.05);
      shade -= 0.10 * (gauss(std::abs(l.x) - 0.15, 0.035) * gauss(l.y - 0.62, 0.05));
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        // Eye sockets and the crease above them.
        shade -= 0.10 * gauss(l.x - sgn * 0.34, 0.17) * gauss(l.y + 0.02, 0.10);
        shade -= 0.06 * gauss(l.x - sgn * 0.34, 0.13) * gauss(l.y + 0.12, 0.025);
        // Nasolabial folds, soft.
        const double fx = sgn * (0.22 + 0.16 * std::min(1.0, std::max(0.0, (l.y - 0.62) / 0.35)));
        if (l.y > 0.58 && l.y < 1.05) shade -= 0.025 * gauss(l.x - fx, 0.04) * gauss(l.y - 0.8, 0.15);
      }
      // Philtrum groove.
      shade -= 0.04 * gauss(std::abs(l.x) - 0.035, 0.012) * gauss(l.y - 0.77, 0.05);
      const int tx = (int(std::floor((l.x + 2) * 110)) % 256 + 256) % 256;
      const int ty = (int(std::floor((l.y + 2) * 110)) % 256 + 256) % 256;
      const double tex = 1.0 + 0.05 * m.noise.at<float>(ty, tx);
      cv::Vec3f c = skin * float(shade * tex);
      const double blush = 0.05 * (gauss(std::abs(l.x) - 0.47, 0.14) * gauss(l.y - 0.50, 0.14));
      c[0] += float(blush); c[1] -= float(0.3 * blush); c[2] -= float(0.3 * blush);
      m.skin_tex.at<cv::Vec3f>(j, i) = c;
      const int hx = (int(std::floor((l.x + 2) * 90)) % 256 + 256) % 256, hy = (int(std::floor((l.y + 2) * 60)) % 256 + 256) % 256;
      const double k = 0.9 + 0.9 * m.hair_noise.at<float>(hy, hx) - 0.12 * l.y - 0.1 * l.x;
      m.hair_tex.at<cv::Vec3f>(j, i) = hair * float(std::max(0.3, k));
    }
}

FaceRenderer::~FaceRenderer() { delete impl_; }

void FaceRenderer::render(const FaceState &st, const Eigen::VectorXd &shape, std::vector<uint8_t> &out) const {
  const Impl &m = *impl_;
  const int W = m.w * SS, H = m.h * SS;
  const cv::Size size(W, H);
  cv::Mat img = m.background.clone();
  std::vector<cv::Point2d> P(68);
  for (int i = 0; i < 68; ++i) P[size_t(i)] = cv::Point2d(shape(2 * i) * SS, shape(2 * i + 1) * SS);
  Frame F;
  F.o = 0.5 * (P[36] + P[45]);
  F.ex = P[45] - P[36];
  F.ey = cv::Point2d(-F.ex.y, F.ex.x);
  const double unit = std::sqrt(F.ex.dot(F.ex));
  auto pts = [&](std::initializer_list<int> idx) {
    std::vector<cv::Point2d> v;
    for (int i : idx) v.push_back(P[size_t(i)]);
    return v;
  };
  auto ellipse_pts = [&](double cu, double cv_, double ru, double rv, double a0, double a1, int n) {
    std::vector<cv::Point2d> v;
    for (int i = 0; i <= n; ++i) {
      const double a = a0 + (a1 - a0) * i / n;
      v.push_back(F.img(cu + ru * std::cos(a), cv_ + rv * std::sin(a)));
    }
    return v;
  };
  const cv::Vec3f skin = rgb(0.86, 0.64, 0.53), hair = rgb(0.17, 0.11, 0.08);

  // Torso and neck.
  {
    auto torso = ellipse_pts(0, 2.35, 1.55, 0.95, 0, 2 * M_PI, 48);
    const cv::Rect r = bounds(torso, 2, size);
    if (r.area() > 0) blend(img, r, poly_mask({torso}, r, 1.0), rgb(0.18, 0.21, 0.28));
    std::vector<cv::Point2d> neck = {F.img(-0.40, 0.6), F.img(0.40, 0.6), F.img(0.46, 1.75), F.img(0.0, 1.95),
                                     F.img(-0.46, 1.75)};
    const cv::Rect rn = bounds(neck, 2, size);
    cv::Mat col(rn.size(), CV_32FC3);
    for (int y = 0; y < rn.height; ++y)
      for (int x = 0; x < rn.width; ++x) {
        const cv::Point2d l = F.local(cv::Point2d(rn.x + x, rn.y + y));
        const double k = 0.62 + 0.12 * std::cos(l.x * 2.6) + 0.05 * (l.y - 1.2);
        col.at<cv::Vec3f>(y, x) = skin * float(k);
      }
    blend_img(img, rn, poly_mask({neck}, rn, 1.0), col);
  }
  // Hair behind the head, ears.
  {
    auto back = ellipse_pts(0, -0.30, 1.0, 1.12, 0, 2 * M_PI, 64);
    const cv::Rect r = bounds(back, 2, size);
    blend_img(img, r, poly_mask({back}, r, 1.0), m.warp(m.hair_tex, F, r) * 0.85);
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      auto ear = ellipse_pts(sgn * 0.84, 0.28, 0.11, 0.21, 0, 2 * M_PI, 24);
      const cv::Rect re = bounds(ear, 2, size);
      blend(img, re, poly_mask({ear}, re, 1.0), skin * 0.78f);
      auto inner = ellipse_pts(sgn * 0.85, 0.29, 0.05, 0.13, 0, 2 * M_PI, 16);
      const cv::Rect ri = bounds(inner, 2, size);
      blend(img, ri, poly_mask({inner}, ri, 2.0), skin * 0.55f, 0.8f);
    }
  }
  // Face: the jaw line and a forehead arc, shaded as an ellipsoid lit from the upper left.
  {
    std::vector<cv::Point2d> face;
    // The jaw line through the 17 jaw points, Catmull-Rom interpolated so the chin is smooth.
    for (int i = 0; i < 16; ++i) {
      const cv::Point2d p0 = P[size_t(std::max(0, i - 1))], p1 = P[size_t(i)], p2 = P[size_t(i + 1)],
                        p3 = P[size_t(std::min(16, i + 2))];
      for (int k = 0; k < 4; ++k) {
        const double t = k / 4.0, t2 = t * t, t3 = t2 * t;
        face.push_back(0.5 * (2 * p1 + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (3 * p1 - p0 - 3 * p2 + p3) * t3));
      }
    }
    face.push_back(P[16]);
    const cv::Point2d l16 = F.local(P[16]), l0 = F.local(P[0]);
    const double top = -1.02;
    for (int i = 1; i < 24; ++i) {
      const double a = M_PI * i / 24.0;  // from the right temple over the top to the left
      const double ru = 0.5 * (l16.x - l0.x);
      face.push_back(F.img(ru * std::cos(a), l16.y + (top - l16.y) * std::sin(a)));
    }
    const cv::Rect r = bounds(face, 3, size);
    cv::Mat col = m.warp(m.skin_tex, F, r);
    // Jaw-dependent shading: the shadow under the lower lip and the chin's highlight move with the jaw.
    const cv::Point2d lip_lo = F.local(P[57]), chin = F.local(P[8]);
    {
      const cv::Rect rc = bounds({F.img(-0.35, lip_lo.y - 0.05), F.img(0.35, chin.y)}, 2, size) & r;
      for (int y = rc.y; y < rc.y + rc.height; ++y)
        for (int x = rc.x; x < rc.x + rc.width; ++x) {
          const cv::Point2d l = F.local(cv::Point2d(x, y));
          const double k = 1.0 - 0.12 * gauss(l.x, 0.12) * gauss(l.y - (lip_lo.y + 0.055), 0.03) +
                           0.05 * gauss(l.x, 0.12) * gauss(l.y - (chin.y - 0.16), 0.06);
          col.at<cv::Vec3f>(y - r.y, x - r.x) *= float(k);
        }
    }
    blend_img(img, r, poly_mask({face}, r, 1.2), col);
    // Nostrils.
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      const cv::Point2d c = F.local(P[33]) + cv::Point2d(sgn * 0.07, -0.03);
      auto nostril = ellipse_pts(c.x, c.y, 0.045, 0.022, 0, 2 * M_PI, 16);
      const cv::Rect rn = bounds(nostril, 4, size);
      blend(img, rn, poly_mask({nostril}, rn, 2.0), rgb(0.30, 0.16, 0.13), 0.75f);
    }
    // Hairline over the forehead.
    std::vector<cv::Point2d> fringe;
    for (int i = 0; i <= 24; ++i) {
      const double u = -0.98 + 1.96 * i / 24.0;
      fringe.push_back(F.img(u, -0.60 + 0.30 * u * u - 0.05 * std::cos(u * 9)));
    }
    for (int i = 0; i <= 24; ++i) {
      const double a = -M_PI * i / 24.0;  // from the right side over the top to the left
      fringe.push_back(F.img(1.0 * std::cos(a), -0.30 + 1.12 * std::sin(a)));
    }
    const cv::Rect rf = bounds(fringe, 3, size);
    blend_img(img, rf, poly_mask({fringe}, rf, 1.5), m.warp(m.hair_tex, F, rf));
  }
  // Eyebrows.
  for (int side = 0; side < 2; ++side) {
    std::vector<cv::Point2d> b = side == 0 ? pts({17, 18, 19, 20, 21}) : pts({26, 25, 24, 23, 22});
    std::vector<cv::Point2d> poly;
    for (size_t k = 0; k < b.size(); ++k) poly.push_back(b[k] - F.ey * (0.018 + 0.012 * k / 4.0));
    for (size_t k = b.size(); k-- > 0;) poly.push_back(b[k] + F.ey * (0.016 + 0.02 * k / 4.0));
    const cv::Rect r = bounds(poly, 4, size);
    blend(img, r, poly_mask({poly}, r, 1.2), hair * 1.1f, 0.9f);
  }
  // Eyes.
  for (int side = 0; side < 2; ++side) {
    const int b0 = side == 0 ? 36 : 42;
    std::vector<cv::Point2d> eye = pts({b0, b0 + 1, b0 + 2, b0 + 3, b0 + 4, b0 + 5});
    const cv::Rect r = bounds(eye, 6, size);
    if (r.area() <= 0) continue;
    const cv::Point2d c = 0.5 * (P[size_t(b0)] + P[size_t(b0 + 3)]);
    const cv::Point2d lc = F.local(c);
    const cv::Point2d lid = F.local(0.5 * (P[size_t(b0 + 1)] + P[size_t(b0 + 2)]));
    cv::Mat col(r.size(), CV_32FC3);
    for (int y = 0; y < r.height; ++y)
      for (int x = 0; x < r.width; ++x) {
        const cv::Point2d l = F.local(cv::Point2d(r.x + x, r.y + y));
        const double du = (l.x - lc.x) / 0.16, dv = l.y - lc.y;
        cv::Vec3f s = rgb(0.92, 0.89, 0.87) * float(1.0 - 0.30 * du * du);
        s *= float(1.0 - 0.35 * gauss(l.y - lid.y, 0.03));  // the upper lid's shadow
        const double ri = std::hypot(l.x - lc.x, dv - 0.004);
        if (ri < 0.088) {
          const double t = ri / 0.088;
          cv::Vec3f iris = rgb(0.36, 0.23, 0.13) * float(1.0 - 0.45 * t * t);
          if (t > 0.85) iris *= 0.55f;
          if (ri < 0.036) iris = rgb(0.03, 0.02, 0.02);
          s = iris * float(1.0 - 0.3 * gauss(l.y - lid.y, 0.035));
        }
        if (std::hypot(l.x - lc.x + 0.025, dv + 0.025) < 0.016) s = rgb(0.97, 0.97, 0.97);
        col.at<cv::Vec3f>(y, x) = s;
      }
    blend_img(img, r, poly_mask({eye}, r, 0.8), col);
    // Lash line along the upper lid and a faint lower lid.
    blend(img, r, line_mask(pts({b0, b0 + 1, b0 + 2, b0 + 3}), r, 0.022 * unit, 0.8), rgb(0.08, 0.05, 0.05), 0.95f);
    blend(img, r, line_mask(pts({b0 + 3, b0 + 4, b0 + 5, b0}), r, 0.008 * unit, 0.8), skin * 0.6f, 0.5f);
  }
  // Mouth: interior, tongue, teeth, then the lips over them.
  {
    std::vector<cv::Point2d> outer = pts({48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59});
    std::vector<cv::Point2d> inner = pts({60, 61, 62, 63, 64, 65, 66, 67});
    const cv::Rect r = bounds(outer, 6, size);
    const cv::Mat inner_m = poly_mask({inner}, r, 0.6);
    const cv::Point2d ui = F.local(P[62]), li = F.local(P[66]);
    const cv::Point2d lc = F.local(0.5 * (P[48] + P[54]));
    const double hw = 0.5 * std::abs(F.local(P[54]).x - F.local(P[48]).x);
    const double gap = li.y - ui.y;
    cv::Mat col(r.size(), CV_32FC3);
    const double upper_teeth_edge = 0.93 + 0.015;  // fixed to the skull, just below the rest lip line
    const double lower_teeth_top = li.y - 0.012 - 0.04 * st.teeth;
    for (int y = 0; y < r.height; ++y)
      for (int x = 0; x < r.width; ++x) {
        const cv::Point2d l = F.local(cv::Point2d(r.x + x, r.y + y));
        const double du = (l.x - lc.x) / std::max(0.05, hw);
        cv::Vec3f c = rgb(0.20, 0.06, 0.07) * float(0.55 + 0.45 * std::min(1.0, std::abs(du)));
        // Tongue.
        const double tv = (l.y - (li.y - 0.01)) / (0.03 + 0.45 * gap + 0.04 * st.tongue);
        if (du * du / 0.45 + tv * tv < 1.0) c = rgb(0.70, 0.32, 0.35) * float(0.8 + 0.2 * (1 - std::abs(du)));
        // Upper teeth (hidden behind the lip when it is low), individual teeth.
        if (l.y < upper_teeth_edge + 0.03 * st.teeth && std::abs(du) < 0.72) {
          const double k = 0.35 + 0.65 * std::min(1.0, st.teeth + 0.4);
          const double sep = 0.85 + 0.15 * std::abs(std::cos(l.x / 0.042 * M_PI));
          c = rgb(0.93, 0.91, 0.85) * float(k * sep * (1.0 - 0.35 * du * du));
        } else if (l.y > lower_teeth_top && std::abs(du) < 0.6) {
          c = rgb(0.85, 0.83, 0.78) * float(0.7 * (1.0 - 0.4 * du * du));
        }
        col.at<cv::Vec3f>(y, x) = c;
      }
    blend_img(img, r, inner_m, col);
    // Lips: outer minus inner, upper darker, lower with a highlight.
    cv::Mat lips = poly_mask({outer}, r, 0.8) - inner_m;
    cv::max(lips, 0, lips);
    cv::Mat lcol(r.size(), CV_32FC3);
    const cv::Point2d lo = F.local(P[57]);
    for (int y = 0; y < r.height; ++y)
      for (int x = 0; x < r.width; ++x) {
        const cv::Point2d l = F.local(cv::Point2d(r.x + x, r.y + y));
        const bool upper = l.y < 0.5 * (ui.y + li.y);
        double k = upper ? 0.78 - 0.6 * (ui.y - l.y) : 0.95 + 0.25 * gauss(l.x, 0.10) * gauss(l.y - (0.5 * (li.y + lo.y) - 0.01), 0.02);
        if (!upper) k -= 0.35 * std::max(0.0, l.y - (0.5 * (li.y + lo.y)));
        k -= 0.15 * std::pow(std::abs(l.x - lc.x) / std::max(0.05, hw), 4);
        lcol.at<cv::Vec3f>(y, x) = rgb(0.74, 0.38, 0.38) * float(std::max(0.3, k));
      }
    blend_img(img, r, lips, lcol);
    // The slit where the lips part: as the gap opens from 0.012 to 0.035
    // eye-corner distances, a dark shadow fades in along both inner lip edges.
    // Without it a barely parted mouth shows pink lip against pink tongue and
    // reads as closed to a face tracker (and to a viewer at 320x320); closed
    // lips keep no line, so a closed mouth still reads as closed
    // (docs/quality.md, "The lips' slit").
    const double slit = 0.6 * std::clamp((gap - 0.012) / 0.023, 0.0, 1.0);
    if (slit > 0) {
      const cv::Vec3f shadow = rgb(0.30, 0.10, 0.10);
      blend(img, r, line_mask(pts({60, 61, 62, 63, 64}), r, 0.02 * unit, 0.6), shadow, float(slit));
      blend(img, r, line_mask(pts({64, 65, 66, 67, 60}), r, 0.02 * unit, 0.6), shadow, float(slit));
    }
  }
  cv::Mat small;
  cv::resize(img, small, cv::Size(m.w, m.h), 0, 0, cv::INTER_AREA);
  out.resize(size_t(m.w) * m.h * 3);
  cv::Mat o8(m.h, m.w, CV_8UC3, out.data());
  small.convertTo(o8, CV_8UC3, 255.0);
}

}  // namespace corpus
}  // namespace speechface

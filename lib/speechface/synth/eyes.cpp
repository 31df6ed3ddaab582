#include "speechface/synth/eyes.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "speechface/synth/synthesizer.h"

namespace speechface {

namespace {
// Blinks (Eyes::Blink). Spontaneous blinks come every 3-4 s while talking
// (about 17 a minute, Bentivoglio et al. 1997) and last 0.25-0.3 s: a quick
// closing, a brief closure and a slower opening.
constexpr double kBlinkClose = 0.08, kBlinkHold = 0.04, kBlinkOpen = 0.17;
constexpr double kBlinkMinGap = 0.8, kBlinkMeanExtra = 2.7, kBlinkMaxGap = 10.0;
constexpr double kFirstBlinkS = 0.5;  // the first blink comes this long after the start, plus a random share of kBlinkMeanExtra
// Where the lids meet: a quarter of the way from the lower lid to the upper.
constexpr float kLidMeet = 0.25f;
// An eye outline's lid pairs (positions in its 6 points): upper 1 over lower 5, upper 2 over lower 4.
constexpr std::pair<int, int> kLidPairs[2] = {{1, 5}, {2, 4}};
// The warp closes the lids only this far; the rest of the closure is painted
// into the eye's texture (lid skin and a lash line), so the skin between lid
// and brow is not stretched over the brow.
constexpr float kWarpClose = 0.35f;
// The mean texture's weight around an eye, in eye widths (half the corner
// distance): 1 over the eye and kEyeMargin beyond, then a ramp to 0 over kEyeRamp.
constexpr double kEyeMargin = 0.1, kEyeRamp = 0.2;
// The lid's skin is sampled in a band above the upper lid, kSkinBandNear to
// kSkinBandFar of the eye's width above it, leaving out kSkinBandSide of the
// width at either corner.
constexpr float kSkinBandNear = 0.06f, kSkinBandFar = 0.2f, kSkinBandSide = 0.2f;
// The lash line: its half-width, a share of the eye's width but at least
// kLashMinPx texture pixels; at its centre it darkens the skin kLashDark of
// the way to kLashFloor (the normalised texture's low end, not 0).
constexpr float kLashWidth = 0.03f, kLashMinPx = 0.8f, kLashFloor = -1.5f;
constexpr double kLashDark = 0.5;
// The painted closure leads the blink: fully painted when the blink is 1/kPaintLead shut.
constexpr float kPaintLead = 1.25f;

uint64_t splitmix(uint64_t &x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
double uniform01(uint64_t &x) { return double(splitmix(x) >> 11) * (1.0 / 9007199254740992.0); }
double blink_gap(uint64_t &x) {
  return std::min(kBlinkMaxGap, kBlinkMinGap - kBlinkMeanExtra * std::log(1.0 - uniform01(x)));
}
}  // namespace

EyeAnimator::EyeAnimator(const Model &m, const SynthOptions &opt, const std::vector<int> &rl, int fps_n, int fps_d)
    : blink_on_(opt.eyes == Eyes::Blink), seed_(opt.blink_seed), fps_n_(fps_n), fps_d_(fps_d) {
  // The lids' mean placement relative to the corners, from the root's mean
  // shape, and the root texture samples around the eyes.
  const LandmarkScheme &sch = m.scheme();
  if (opt.eyes == Eyes::Speech || sch.left_eye.size() != 6 || sch.right_eye.size() != 6) return;
  const NodeModel &root = m.nodes[0];
  const VecF &mean = root.shape.mean;
  for (const auto *e : {&sch.left_eye, &sch.right_eye})
    for (int p : *e)
      if (rl[size_t(p)] < 0) return;
  cv::Mat inside(root.frame.height, root.frame.width, CV_8U, cv::Scalar(255));
  double eye_px = 0;
  for (const auto *e : {&sch.left_eye, &sch.right_eye}) {
    EyeRef ref;
    ref.pts = *e;
    auto at = [&](const VecF &v, int p) { return cv::Point2f(v(2 * rl[size_t(p)]), v(2 * rl[size_t(p)] + 1)); };
    const cv::Point2f a = at(mean, ref.pts[0]), b = at(mean, ref.pts[3]), ax = b - a, pp(-ax.y, ax.x);
    const float n2 = ax.dot(ax);
    for (int p : ref.pts) {
      const cv::Point2f d = at(mean, p) - a;
      ref.uv.push_back(d.dot(ax) / n2);
      ref.uv.push_back(d.dot(pp) / n2);
    }
    eyes_.push_back(ref);
    std::vector<cv::Point> poly;
    for (int p : ref.pts)
      poly.emplace_back(int(std::lround(root.frame.vertices[2 * size_t(rl[size_t(p)])])),
                        int(std::lround(root.frame.vertices[2 * size_t(rl[size_t(p)]) + 1])));
    cv::fillPoly(inside, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(0));
    eye_px += cv::norm(poly[3] - poly[0]) / 2;
  }
  cv::Mat dist;
  cv::distanceTransform(inside, dist, cv::DIST_L2, 3);
  const float margin = float(kEyeMargin * eye_px), ramp = float(std::max(1.0, kEyeRamp * eye_px));
  for (size_t i = 0; i < root.frame.pixels.size(); ++i) {
    const int px = root.frame.pixels[i];
    const float d = dist.at<float>(px / root.frame.width, px % root.frame.width);
    const float w = d <= margin ? 1.0f : 1.0f - (d - margin) / ramp;
    if (w > 0) eye_tex_.emplace_back(int(i), w);
  }
  for (const EyeRef &e : eyes_) paint_closed_eye(root, rl, e);
}

// The closed eye, in the texture frame: lid skin (the mean texture just
// above the upper lid) over the eye, and a lash line where the lids meet.
void EyeAnimator::paint_closed_eye(const NodeModel &r, const std::vector<int> &rl, const EyeRef &e) {
  std::vector<cv::Point2f> v;
  for (int p : e.pts)
    v.emplace_back(r.frame.vertices[2 * size_t(rl[size_t(p)])], r.frame.vertices[2 * size_t(rl[size_t(p)]) + 1]);
  // y of a polyline at x (the upper lid 0-1-2-3, the lower 0-5-4-3).
  auto at_x = [](const cv::Point2f *q, float x) {
    for (int k = 0; k < 3; ++k) {
      const float x0 = q[k].x, x1 = q[k + 1].x;
      if ((x >= std::min(x0, x1) && x <= std::max(x0, x1)) || k == 2) {
        const float t = std::abs(x1 - x0) > 1e-6f ? std::clamp((x - x0) / (x1 - x0), 0.0f, 1.0f) : 0.5f;
        return q[k].y + t * (q[k + 1].y - q[k].y);
      }
    }
    return q[0].y;
  };
  const cv::Point2f upper[4] = {v[0], v[1], v[2], v[3]}, lower[4] = {v[0], v[5], v[4], v[3]};
  const float width = float(cv::norm(v[3] - v[0]));
  const float x_lo = std::min(v[0].x, v[3].x), x_hi = std::max(v[0].x, v[3].x);
  double skin[3] = {0, 0, 0};
  int n_skin = 0;
  std::vector<std::pair<int, float>> inner;  // (sample, y - meet line)
  std::vector<int> band;                     // samples above the upper lid
  for (size_t i = 0; i < r.frame.pixels.size(); ++i) {
    const int px = r.frame.pixels[i];
    const float x = float(px % r.frame.width), y = float(px / r.frame.width);
    if (x < x_lo || x > x_hi) continue;
    const float yu = at_x(upper, x), yl = at_x(lower, x);
    if (y >= yu && y <= yl) {
      inner.emplace_back(int(i), y - (yl + kLidMeet * (yu - yl)));
    } else if (y < yu - kSkinBandNear * width && y >= yu - kSkinBandFar * width && x > x_lo + kSkinBandSide * width &&
               x < x_hi - kSkinBandSide * width) {
      band.push_back(int(i));
    }
  }
  // The lid's skin: the brighter half of that band (lashes, crease and
  // brow hairs are darker than skin).
  std::vector<std::pair<float, int>> lum;
  for (int i : band) {
    float y = 0;
    for (int k = 0; k < 3; ++k) y += r.texture.mean(3 * Eigen::Index(i) + k);
    lum.emplace_back(y, i);
  }
  std::sort(lum.begin(), lum.end());
  for (size_t q = lum.size() / 2; q < lum.size(); ++q, ++n_skin)
    for (int k = 0; k < 3; ++k) skin[k] += r.texture.mean(3 * Eigen::Index(lum[q].second) + k);
  if (n_skin == 0) return;
  for (auto &k : skin) k /= n_skin;
  const float lash = std::max(kLashMinPx, kLashWidth * width);  // lash line half-width, texture pixels
  for (const auto &pr : inner) {
    const float dark = std::max(0.0f, 1.0f - std::abs(pr.second) / lash);
    for (int k = 0; k < 3; ++k) lid_tex_.push_back(float(skin[k] + kLashDark * dark * (kLashFloor - skin[k])));
    lid_at_.push_back(pr.first);
  }
}

float EyeAnimator::blink_at(long n) {
  const double t = double(n) * fps_d_ / fps_n_;
  if (n == 0 || t < last_t_) {  // a new stream (or a reset): the first blink comes after a gap
    rng_ = seed_;
    start_ = kFirstBlinkS + uniform01(rng_) * kBlinkMeanExtra;
  }
  last_t_ = t;
  const double total = kBlinkClose + kBlinkHold + kBlinkOpen;
  while (t >= start_ + total) start_ += total + blink_gap(rng_);
  const double d = t - start_;
  if (d < 0) return 0.0f;
  if (d < kBlinkClose) return float(d / kBlinkClose);
  if (d < kBlinkClose + kBlinkHold) return 1.0f;
  return float(1.0 - (d - kBlinkClose - kBlinkHold) / kBlinkOpen);
}

float EyeAnimator::place(long n, float *s) {
  if (eyes_.empty()) return 0;
  const float blink = blink_on_ ? blink_at(n) : 0.0f;
  for (const EyeRef &e : eyes_) {
    // The corners stay where the face puts them; the lids go to the mean
    // aperture in the corners' frame.
    const float ax = s[2 * e.pts[3]] - s[2 * e.pts[0]], ay = s[2 * e.pts[3] + 1] - s[2 * e.pts[0] + 1];
    const float x0 = s[2 * e.pts[0]], y0 = s[2 * e.pts[0] + 1];
    for (int k : {1, 2, 4, 5}) {
      const float u = e.uv[2 * size_t(k)], v = e.uv[2 * size_t(k) + 1];
      s[2 * e.pts[size_t(k)]] = x0 + u * ax - v * ay;
      s[2 * e.pts[size_t(k)] + 1] = y0 + u * ay + v * ax;
    }
    if (blink > 0)
      for (auto pr : kLidPairs) {
        float *up = &s[2 * e.pts[size_t(pr.first)]], *lo = &s[2 * e.pts[size_t(pr.second)]];
        for (int c = 0; c < 2; ++c) {
          const float meet = lo[c] + kLidMeet * (up[c] - lo[c]);
          up[c] += kWarpClose * blink * (meet - up[c]);
          lo[c] += kWarpClose * blink * (meet - lo[c]);
        }
      }
  }
  return blink;
}

void EyeAnimator::paint(const VecF &mean, VecF &g, float blink) const {
  for (const auto &pr : eye_tex_)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Index j = 3 * Eigen::Index(pr.first) + k;
      g(j) = mean(j) + (1.0f - pr.second) * (g(j) - mean(j));
    }
  if (blink > 0) {  // the painted part of a blink: lid skin grows over the eye
    const float w = std::min(1.0f, blink * kPaintLead);
    for (size_t q = 0; q < lid_at_.size(); ++q)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Index j = 3 * Eigen::Index(lid_at_[q]) + k;
        g(j) += w * (lid_tex_[3 * q + size_t(k)] - g(j));
      }
  }
}

void EyeAnimator::shut(float blink, std::vector<float> &landmarks) const {
  if (!(blink > 0)) return;
  // The warp closes kWarpClose of the way; the texture the rest.
  const float f = (1.0f - blink) / (1.0f - kWarpClose * blink);
  for (const EyeRef &e : eyes_)
    for (auto pr : kLidPairs) {
      float *up = &landmarks[2 * size_t(e.pts[size_t(pr.first)])];
      float *lo = &landmarks[2 * size_t(e.pts[size_t(pr.second)])];
      for (int c = 0; c < 2; ++c) {
        const float meet = lo[c] + kLidMeet * (up[c] - lo[c]);
        up[c] = meet + f * (up[c] - meet);
        lo[c] = meet + f * (lo[c] - meet);
      }
    }
}

float EyeAnimator::openness(const LandmarkScheme &sch, const float *q, float eye) {
  float lids = 0;
  int pairs = 0;
  for (const auto *e : {&sch.left_eye, &sch.right_eye}) {
    if (e->size() != 6) continue;
    for (auto pr : kLidPairs) {
      const int u = (*e)[size_t(pr.first)], l = (*e)[size_t(pr.second)];
      lids += std::hypot(q[2 * size_t(u)] - q[2 * size_t(l)], q[2 * size_t(u) + 1] - q[2 * size_t(l) + 1]);
      ++pairs;
    }
  }
  return pairs ? lids / float(pairs) / eye : 0.0f;
}

}  // namespace speechface

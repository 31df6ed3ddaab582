#include "speechface/geometry/warp.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "speechface/error.h"
#include "speechface/simd/simd.h"

namespace speechface {

std::vector<std::array<int, 3>> delaunay(const std::vector<float> &pts) {
  const int n = int(pts.size() / 2);
  float minx = 1e30f, miny = 1e30f, maxx = -1e30f, maxy = -1e30f;
  for (int i = 0; i < n; ++i) {
    minx = std::min(minx, pts[2 * i]); maxx = std::max(maxx, pts[2 * i]);
    miny = std::min(miny, pts[2 * i + 1]); maxy = std::max(maxy, pts[2 * i + 1]);
  }
  cv::Subdiv2D sub(cv::Rect(int(std::floor(minx)) - 10, int(std::floor(miny)) - 10,
                            int(std::ceil(maxx - minx)) + 21, int(std::ceil(maxy - miny)) + 21));
  std::vector<int> vid_to_pt;
  for (int i = 0; i < n; ++i) {
    const int v = sub.insert(cv::Point2f(pts[2 * i], pts[2 * i + 1]));
    if (v >= int(vid_to_pt.size())) vid_to_pt.resize(size_t(v) + 1, -1);
    if (vid_to_pt[size_t(v)] < 0) vid_to_pt[size_t(v)] = i;  // duplicate points share a vertex
  }
  std::vector<cv::Vec6f> tris;
  sub.getTriangleList(tris);
  std::vector<std::array<int, 3>> out;
  for (const cv::Vec6f &t : tris) {
    std::array<int, 3> idx{};
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      int vertex = 0, edge = 0;
      (void)edge;
      const int loc = sub.locate(cv::Point2f(t[2 * k], t[2 * k + 1]), edge, vertex);
      if (loc != cv::Subdiv2D::PTLOC_VERTEX || vertex >= int(vid_to_pt.size()) || vid_to_pt[size_t(vertex)] < 0)
        ok = false;
      else
        idx[size_t(k)] = vid_to_pt[size_t(vertex)];
    }
    if (!ok) continue;
    // Orient counter-clockwise in image coordinates (y down): positive signed area.
    const float ax = pts[2 * idx[0]], ay = pts[2 * idx[0] + 1];
    const float area = (pts[2 * idx[1]] - ax) * (pts[2 * idx[2] + 1] - ay) -
                       (pts[2 * idx[2]] - ax) * (pts[2 * idx[1] + 1] - ay);
    if (std::abs(area) < 1e-6f) continue;
    if (area < 0) std::swap(idx[1], idx[2]);
    std::sort(idx.begin(), idx.end());
    out.push_back(idx);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

TextureFrame make_texture_frame(const Eigen::VectorXd &mean_shape, double px_per_unit, int margin_px,
                                float feather_px) {
  const int n = int(mean_shape.size() / 2);
  double minx = 1e30, miny = 1e30, maxx = -1e30, maxy = -1e30;
  for (int i = 0; i < n; ++i) {
    minx = std::min(minx, mean_shape(2 * i)); maxx = std::max(maxx, mean_shape(2 * i));
    miny = std::min(miny, mean_shape(2 * i + 1)); maxy = std::max(maxy, mean_shape(2 * i + 1));
  }
  TextureFrame f;
  f.vertices.resize(size_t(2 * n));
  for (int i = 0; i < n; ++i) {
    f.vertices[size_t(2 * i)] = float((mean_shape(2 * i) - minx) * px_per_unit + margin_px);
    f.vertices[size_t(2 * i + 1)] = float((mean_shape(2 * i + 1) - miny) * px_per_unit + margin_px);
  }
  f.width = int(std::ceil((maxx - minx) * px_per_unit)) + 2 * margin_px + 1;
  f.height = int(std::ceil((maxy - miny) * px_per_unit)) + 2 * margin_px + 1;
  f.triangles = delaunay(f.vertices);
  f.feather_px = feather_px;
  f.prepare();
  return f;
}

void TextureFrame::prepare() {
  const int nv = int(vertices.size() / 2);
  if (width < 2 || height < 2 || width > 8192 || height > 8192)
    throw Error("texture frame size " + std::to_string(width) + "x" + std::to_string(height) + " is out of range");
  for (const auto &t : triangles)
    for (int k : t)
      if (k < 0 || k >= nv) throw Error("texture frame: triangle refers to vertex " + std::to_string(k) +
                                        " of " + std::to_string(nv));
  pixels.clear(); pixel_tri.clear(); bary.clear(); alpha.clear(); pad.clear();
  std::vector<int> owner(size_t(width) * height, -1);
  std::vector<float> ob(size_t(width) * height * 3, 0.0f);
  for (size_t ti = 0; ti < triangles.size(); ++ti) {
    const auto &t = triangles[ti];
    const float x0 = vertices[2 * t[0]], y0 = vertices[2 * t[0] + 1];
    const float x1 = vertices[2 * t[1]], y1 = vertices[2 * t[1] + 1];
    const float x2 = vertices[2 * t[2]], y2 = vertices[2 * t[2] + 1];
    const float det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2);
    if (std::abs(det) < 1e-9f) continue;
    // The bounding box, clamped to the frame as floats: a vertex far outside
    // it (a corrupted model) must not overflow the conversion to int.
    auto inside = [](float v, int hi) { return v <= 0.0f ? 0 : v >= float(hi) ? hi : int(v); };
    const int bx0 = inside(std::floor(std::min({x0, x1, x2})), width - 1), bx1 = inside(std::ceil(std::max({x0, x1, x2})), width - 1);
    const int by0 = inside(std::floor(std::min({y0, y1, y2})), height - 1), by1 = inside(std::ceil(std::max({y0, y1, y2})), height - 1);
    for (int y = by0; y <= by1; ++y)
      for (int x = bx0; x <= bx1; ++x) {
        const float l0 = ((y1 - y2) * (x - x2) + (x2 - x1) * (y - y2)) / det;
        const float l1 = ((y2 - y0) * (x - x2) + (x0 - x2) * (y - y2)) / det;
        const float l2 = 1.0f - l0 - l1;
        const float eps = -1e-5f;
        if (l0 < eps || l1 < eps || l2 < eps) continue;
        const size_t p = size_t(y) * width + x;
        if (owner[p] >= 0) continue;
        owner[p] = int(ti);
        ob[3 * p] = l0; ob[3 * p + 1] = l1; ob[3 * p + 2] = l2;
      }
  }
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      if (owner[p] < 0) continue;
      pixels.push_back(int(p));
      pixel_tri.push_back(owner[p]);
      bary.insert(bary.end(), {ob[3 * p], ob[3 * p + 1], ob[3 * p + 2]});
    }
  if (pixels.empty()) throw Error("texture frame: the mesh covers no pixel");
  // Feather weight: distance to the nearest pixel outside the mesh.
  cv::Mat inside(height, width, CV_8U, cv::Scalar(0));
  for (int p : pixels) inside.data[p] = 255;
  cv::Mat dist;
  cv::Mat padded;
  cv::copyMakeBorder(inside, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::distanceTransform(padded, dist, cv::DIST_L2, 3);
  alpha.resize(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const int x = pixels[i] % width, y = pixels[i] / width;
    const float d = dist.at<float>(y + 1, x + 1);
    alpha[i] = feather_px > 0 ? std::min(1.0f, d / (feather_px + 1.0f)) : 1.0f;
  }
  // Two-pixel ring outside the mesh, each copied from its nearest inside pixel.
  cv::Mat grown;
  cv::dilate(inside, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      if (inside.data[p] || !grown.data[p]) continue;
      int best = -1, bd = std::numeric_limits<int>::max();
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
          const size_t q = size_t(yy) * width + xx;
          if (!inside.data[q]) continue;
          const int dd = dx * dx + dy * dy;
          if (dd < bd) { bd = dd; best = int(q); }
        }
      if (best >= 0) pad.emplace_back(int(p), best);
    }
}

static inline void bilinear_rgb8(const ConstImageView &img, float x, float y, float *out) {
  x = std::min(std::max(x, 0.0f), float(img.width - 1));
  y = std::min(std::max(y, 0.0f), float(img.height - 1));
  const int x0 = std::min(int(x), img.width - 2 < 0 ? 0 : img.width - 2);
  const int y0 = std::min(int(y), img.height - 2 < 0 ? 0 : img.height - 2);
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const float fx = x - x0, fy = y - y0;
  const uint8_t *r0 = img.data + size_t(y0) * img.stride, *r1 = img.data + size_t(y1) * img.stride;
  const int c = img.channels;
  for (int k = 0; k < 3; ++k) {
    const float a = r0[x0 * c + k] + fx * (r0[x1 * c + k] - r0[x0 * c + k]);
    const float b = r1[x0 * c + k] + fx * (r1[x1 * c + k] - r1[x0 * c + k]);
    out[k] = a + fy * (b - a);
  }
}

// Catmull-Rom read of an RGB8 image, the taps clamped at its border.
static inline void cubic_rgb8(const ConstImageView &img, float x, float y, float *out) {
  x = std::min(std::max(x, 0.0f), float(img.width - 1));
  y = std::min(std::max(y, 0.0f), float(img.height - 1));
  const int ix = int(x), iy = int(y);
  const float tx = x - float(ix), ty = y - float(iy), tx2 = tx * tx, ty2 = ty * ty;
  const float wx[4] = {0.5f * (-tx2 * tx + 2 * tx2 - tx), 0.5f * (3 * tx2 * tx - 5 * tx2 + 2),
                       0.5f * (-3 * tx2 * tx + 4 * tx2 + tx), 0.5f * (tx2 * tx - tx2)};
  const float wy[4] = {0.5f * (-ty2 * ty + 2 * ty2 - ty), 0.5f * (3 * ty2 * ty - 5 * ty2 + 2),
                       0.5f * (-3 * ty2 * ty + 4 * ty2 + ty), 0.5f * (ty2 * ty - ty2)};
  const int c = img.channels;
  float acc[3] = {0, 0, 0};
  for (int j = 0; j < 4; ++j) {
    const int yy = std::min(std::max(iy - 1 + j, 0), img.height - 1);
    const uint8_t *r = img.data + size_t(yy) * img.stride;
    for (int i = 0; i < 4; ++i) {
      const int xx = std::min(std::max(ix - 1 + i, 0), img.width - 1);
      const float w = wx[i] * wy[j];
      for (int k = 0; k < 3; ++k) acc[k] += w * r[xx * c + k];
    }
  }
  for (int k = 0; k < 3; ++k) out[k] = std::min(255.0f, std::max(0.0f, acc[k]));
}

void sample_texture(const TextureFrame &f, const ConstImageView &img, const float *shape, float *g, bool cubic) {
  for (size_t i = 0; i < f.pixels.size(); ++i) {
    const auto &t = f.triangles[size_t(f.pixel_tri[i])];
    const float *b = &f.bary[3 * i];
    const float x = b[0] * shape[2 * t[0]] + b[1] * shape[2 * t[1]] + b[2] * shape[2 * t[2]];
    const float y = b[0] * shape[2 * t[0] + 1] + b[1] * shape[2 * t[1] + 1] + b[2] * shape[2 * t[2] + 1];
    if (cubic) cubic_rgb8(img, x, y, g + 3 * i);
    else bilinear_rgb8(img, x, y, g + 3 * i);
  }
}

void fill_canvas(const TextureFrame &f, const float *g, const float *gain, const float *offset, TextureCanvas &cv,
                 bool feather) {
  float *c = cv.rgba.data();
  const size_t n = f.pixels.size();
  if (!feather) {
    const float one[3] = {1, 1, 1}, zero[3] = {0, 0, 0};
    if (!gain) gain = one;
    if (!offset) offset = zero;
    for (size_t i = 0; i < n; ++i) {
      float *p = c + 4 * size_t(f.pixels[i]);
      p[0] = gain[0] * g[3 * i] + offset[0];
      p[1] = gain[1] * g[3 * i + 1] + offset[1];
      p[2] = gain[2] * g[3 * i + 2] + offset[2];
      p[3] = 1.0f;
    }
  } else if (gain && offset) {
    for (size_t i = 0; i < n; ++i) {
      float *p = c + 4 * size_t(f.pixels[i]);
      p[0] = gain[0] * g[3 * i] + offset[0];
      p[1] = gain[1] * g[3 * i + 1] + offset[1];
      p[2] = gain[2] * g[3 * i + 2] + offset[2];
      p[3] = f.alpha[i];
    }
  } else {
    for (size_t i = 0; i < n; ++i) {
      float *p = c + 4 * size_t(f.pixels[i]);
      p[0] = g[3 * i]; p[1] = g[3 * i + 1]; p[2] = g[3 * i + 2];
      p[3] = f.alpha[i];
    }
  }
  for (const auto &pr : f.pad) {
    float *d = c + 4 * size_t(pr.first);
    const float *s = c + 4 * size_t(pr.second);
    d[0] = s[0]; d[1] = s[1]; d[2] = s[2]; d[3] = 0.0f;
  }
}

namespace {

// Bilinear RGBA read from the canvas at (su, sv) (already clamped to the
// interior), premultiplied by nothing: returns colour in c[0..2] and alpha in c[3].
inline void bilinear_rgba(const float *tex, int tw, float su, float sv, float *c) {
  const int iu = int(su), iv = int(sv);
  const float fu = su - float(iu), fv = sv - float(iv);
  const float *p00 = tex + 4 * (size_t(iv) * size_t(tw) + size_t(iu));
  const float *p01 = p00 + 4 * size_t(tw);
  const float w00 = (1 - fu) * (1 - fv), w10 = fu * (1 - fv), w01 = (1 - fu) * fv, w11 = fu * fv;
#if defined(__SSE2__)
  __m128 acc = _mm_mul_ps(_mm_loadu_ps(p00), _mm_set1_ps(w00));
  acc = _mm_add_ps(acc, _mm_mul_ps(_mm_loadu_ps(p00 + 4), _mm_set1_ps(w10)));
  acc = _mm_add_ps(acc, _mm_mul_ps(_mm_loadu_ps(p01), _mm_set1_ps(w01)));
  acc = _mm_add_ps(acc, _mm_mul_ps(_mm_loadu_ps(p01 + 4), _mm_set1_ps(w11)));
  _mm_storeu_ps(c, acc);
#else
  for (int k = 0; k < 4; ++k) c[k] = w00 * p00[k] + w10 * p00[4 + k] + w01 * p01[k] + w11 * p01[4 + k];
#endif
}

inline uint8_t to_u8(float v) { return uint8_t(v <= 0.0f ? 0.0f : v >= 255.0f ? 255.0f : v + 0.5f); }

// Colour c over the pixel with alpha al, without SIMD.
inline void blend_scalar(uint8_t *px, int ri, int bi, const float *c, float al) {
  if (al >= 1.0f) {
    px[ri] = to_u8(c[0]); px[1] = to_u8(c[1]); px[bi] = to_u8(c[2]);
  } else {
    px[ri] = to_u8(px[ri] + al * (c[0] - px[ri]));
    px[1] = to_u8(px[1] + al * (c[1] - px[1]));
    px[bi] = to_u8(px[bi] + al * (c[2] - px[bi]));
  }
}

// One span of render_texture (simd.h's warp_span_avx2 is the same with AVX2).
void warp_span(const float *tex, int tw, float su, float sv, float du, float dv, float umax, float vmax, int n,
               uint8_t *px, int ch, int ri, int bi, float opacity) {
  for (int x = 0; x < n; ++x, px += ch, su += du, sv += dv) {
    float c[4];
    // Clamped so that NaN goes to 0 (std::max(NaN, 0) is NaN, and int(NaN) reads anywhere).
    bilinear_rgba(tex, tw, su > 0.0f ? (su < umax ? su : umax) : 0.0f, sv > 0.0f ? (sv < vmax ? sv : vmax) : 0.0f, c);
    const float al = c[3] * opacity;
    if (al <= 0.0f) continue;
#if defined(__SSE2__)
    // Blend and convert the three channels at once; packus saturates to 0..255.
    __m128 v = _mm_loadu_ps(c);
    if (al < 1.0f) {
      const __m128 d = _mm_setr_ps(float(px[ri]), float(px[1]), float(px[bi]), 0.0f);
      v = _mm_add_ps(d, _mm_mul_ps(_mm_set1_ps(al), _mm_sub_ps(v, d)));
    }
    const __m128i i32 = _mm_cvtps_epi32(v);
    const uint32_t rgb = uint32_t(_mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(i32, i32), i32)));
    px[ri] = uint8_t(rgb); px[1] = uint8_t(rgb >> 8); px[bi] = uint8_t(rgb >> 16);
#else
    blend_scalar(px, ri, bi, c, al);
#endif
    if (ch == 4) px[3] = 255;
  }
}

// Catmull-Rom weights (Keys' cubic, a = -1/2) for a tap at fraction t.
inline void cubic_weights(float t, float w[4]) {
  const float t2 = t * t, t3 = t2 * t;
  w[0] = 0.5f * (-t3 + 2 * t2 - t);
  w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
  w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
  w[3] = 0.5f * (t3 - t2);
}

// One span as warp_span, with Catmull-Rom reads of the colour where the
// bilinear alpha says the whole neighbourhood is inside the patch (the feathered
// border and the padding keep bilinear reads): a single interpolation keeps
// more of the texture's detail than bilinear's low-pass.
void warp_span_cubic(const float *tex, int tw, int th, float su, float sv, float du, float dv, float umax, float vmax,
                     int n, uint8_t *px, int ch, int ri, int bi, float opacity) {
  for (int x = 0; x < n; ++x, px += ch, su += du, sv += dv) {
    float c[4];
    const float cu = su > 0.0f ? (su < umax ? su : umax) : 0.0f, cv = sv > 0.0f ? (sv < vmax ? sv : vmax) : 0.0f;
    bilinear_rgba(tex, tw, cu, cv, c);
    const float al = c[3] * opacity;
    if (al <= 0.0f) continue;
    const int iu = int(cu), iv = int(cv);
    if (c[3] >= 0.999f && iu >= 1 && iv >= 1 && iu + 2 < tw && iv + 2 < th) {
      float wu[4], wv[4];
      cubic_weights(cu - float(iu), wu);
      cubic_weights(cv - float(iv), wv);
      float acc[3] = {0, 0, 0};
      for (int j = 0; j < 4; ++j) {
        const float *row = tex + 4 * (size_t(iv - 1 + j) * size_t(tw) + size_t(iu - 1));
        float r[3] = {0, 0, 0};
        for (int i = 0; i < 4; ++i)
          for (int k = 0; k < 3; ++k) r[k] += wu[i] * row[4 * i + k];
        for (int k = 0; k < 3; ++k) acc[k] += wv[j] * r[k];
      }
      c[0] = acc[0]; c[1] = acc[1]; c[2] = acc[2];
    }
    blend_scalar(px, ri, bi, c, al);
    if (ch == 4) px[3] = 255;
  }
}

}  // namespace

void render_texture(const TextureFrame &f, const TextureCanvas &canvas, const float *dst, const ImageView &out,
                    float opacity, bool cubic) {
  const float *tex = canvas.rgba.data();
  const int tw = f.width, th = f.height;
  const float umax = float(tw - 1) - 1e-3f, vmax = float(th - 1) - 1e-3f;
  const int ri = out.bgr ? 2 : 0, bi = out.bgr ? 0 : 2;
  const int ch = out.channels;
  const bool avx2 = simd::active() == simd::Level::Avx2;
  for (const auto &t : f.triangles) {
    const float x0 = dst[2 * t[0]], y0 = dst[2 * t[0] + 1];
    const float x1 = dst[2 * t[1]], y1 = dst[2 * t[1] + 1];
    const float x2 = dst[2 * t[2]], y2 = dst[2 * t[2] + 1];
    const float det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2);
    if (std::abs(det) < 1e-6f) continue;
    const float inv = 1.0f / det;
    const float u0 = f.vertices[2 * t[0]], v0 = f.vertices[2 * t[0] + 1];
    const float u1 = f.vertices[2 * t[1]], v1 = f.vertices[2 * t[1] + 1];
    const float u2 = f.vertices[2 * t[2]], v2 = f.vertices[2 * t[2] + 1];
    // Pixel centres at integer coordinates, as in sample_texture.
    // The rows and columns it covers, clamped as floats before any conversion
    // to int; a NaN corner fails the ordered comparisons and skips the triangle.
    const float fy0 = std::min({y0, y1, y2}), fy1 = std::max({y0, y1, y2});
    const float fx0 = std::min({x0, x1, x2}), fx1 = std::max({x0, x1, x2});
    if (!(fy0 <= fy1 && fx0 <= fx1 && fy1 >= 0 && fx1 >= 0 && fy0 <= float(out.height - 1) &&
          fx0 <= float(out.width - 1)))
      continue;
    const int by0 = fy0 <= 0 ? 0 : int(std::ceil(fy0));
    const int by1 = fy1 >= float(out.height - 1) ? out.height - 1 : int(std::floor(fy1));
    if (by0 > by1) continue;
    // Barycentric coordinates are affine in (x, y): l_i = a_i x + b_i y + c_i,
    // and so is the source position: (su, sv) = (du x + eu y + gu, dv x + ev y + gv).
    const float a0 = (y1 - y2) * inv, b0 = (x2 - x1) * inv, c0 = -(a0 * x2 + b0 * y2);
    const float a1 = (y2 - y0) * inv, b1 = (x0 - x2) * inv, c1 = -(a1 * x2 + b1 * y2);
    const float a2 = -a0 - a1, b2 = -b0 - b1, c2 = 1.0f - c0 - c1;
    const float du = a0 * u0 + a1 * u1 + a2 * u2, eu = b0 * u0 + b1 * u1 + b2 * u2, gu = c0 * u0 + c1 * u1 + c2 * u2;
    const float dv = a0 * v0 + a1 * v1 + a2 * v2, ev = b0 * v0 + b1 * v1 + b2 * v2, gv = c0 * v0 + c1 * v1 + c2 * v2;
    const float eps = -1e-4f;
    const float A[3] = {a0, a1, a2}, B[3] = {b0, b1, b2}, C[3] = {c0, c1, c2};
    for (int y = by0; y <= by1; ++y) {
      // The span of x where every l_i(x, y) >= eps.
      float lo = std::max(0.0f, std::ceil(fx0)), hi = std::min(float(out.width - 1), std::floor(fx1));
      for (int i = 0; i < 3 && lo <= hi; ++i) {
        const float k = B[i] * y + C[i] - eps;  // l_i - eps = A_i x + k >= 0
        if (A[i] > 1e-12f) lo = std::max(lo, std::ceil(-k / A[i]));
        else if (A[i] < -1e-12f) hi = std::min(hi, std::floor(-k / A[i]));
        else if (k < 0) hi = lo - 1;
      }
      if (lo > hi) continue;
      const int xs = int(lo), xe = int(hi);
      uint8_t *px = out.data + size_t(y) * out.stride + size_t(xs) * size_t(ch);
      const float su = du * float(xs) + eu * float(y) + gu, sv = dv * float(xs) + ev * float(y) + gv;
      if (cubic)
        warp_span_cubic(tex, tw, th, su, sv, du, dv, umax, vmax, xe - xs + 1, px, ch, ri, bi, opacity);
      else if (avx2)
        simd::warp_span_avx2(tex, tw, su, sv, du, dv, umax, vmax, xe - xs + 1, px, ch, ri, bi, opacity);
      else
        warp_span(tex, tw, su, sv, du, dv, umax, vmax, xe - xs + 1, px, ch, ri, bi, opacity);
    }
  }
}

}  // namespace speechface

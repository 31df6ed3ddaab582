// The AVX2 + FMA + F16C kernels (simd.h). This file alone is compiled with
// -mavx2 -mfma -mf16c; nothing here runs unless simd::active() is Avx2.
#include <immintrin.h>

#include <algorithm>
#include <cstring>

#include "speechface/simd/simd.h"

namespace speechface::simd {

namespace {
constexpr int kBlock = 32;  // rows per block: one 64-byte cache line of float16 per column
}

BasisF16 pack_f16(const float *a, int rows, int cols) {
  BasisF16 b;
  b.rows = rows;
  b.cols = cols;
  const int nb = (rows + kBlock - 1) / kBlock;
  b.blocks.assign(size_t(nb) * size_t(cols) * kBlock, 0);
  alignas(32) float tmp[kBlock];
  for (int bi = 0; bi < nb; ++bi)
    for (int j = 0; j < cols; ++j) {
      const int r0 = bi * kBlock, n = std::min(kBlock, rows - r0);
      std::fill(tmp, tmp + kBlock, 0.0f);
      std::memcpy(tmp, a + size_t(j) * size_t(rows) + size_t(r0), sizeof(float) * size_t(n));
      uint16_t *dst = &b.blocks[(size_t(bi) * size_t(cols) + size_t(j)) * kBlock];
      for (int k = 0; k < kBlock; k += 8)
        _mm_storeu_si128(reinterpret_cast<__m128i *>(dst + k),
                         _mm256_cvtps_ph(_mm256_load_ps(tmp + k), _MM_FROUND_TO_NEAREST_INT));
    }
  return b;
}

void apply_f16(const BasisF16 &b, const float *mean, const float *c, float *out) {
  const int nb = (b.rows + kBlock - 1) / kBlock;
  const uint16_t *p = b.blocks.data();
  alignas(32) float tail[kBlock];
  for (int bi = 0; bi < nb; ++bi) {
    const int r0 = bi * kBlock, n = std::min(kBlock, b.rows - r0);
    __m256 a0, a1, a2, a3;
    if (n == kBlock) {
      a0 = _mm256_loadu_ps(mean + r0); a1 = _mm256_loadu_ps(mean + r0 + 8);
      a2 = _mm256_loadu_ps(mean + r0 + 16); a3 = _mm256_loadu_ps(mean + r0 + 24);
    } else {
      std::fill(tail, tail + kBlock, 0.0f);
      std::memcpy(tail, mean + r0, sizeof(float) * size_t(n));
      a0 = _mm256_load_ps(tail); a1 = _mm256_load_ps(tail + 8);
      a2 = _mm256_load_ps(tail + 16); a3 = _mm256_load_ps(tail + 24);
    }
    for (int j = 0; j < b.cols; ++j, p += kBlock) {
      const __m256 cj = _mm256_broadcast_ss(c + j);
      a0 = _mm256_fmadd_ps(cj, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i *>(p))), a0);
      a1 = _mm256_fmadd_ps(cj, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i *>(p + 8))), a1);
      a2 = _mm256_fmadd_ps(cj, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i *>(p + 16))), a2);
      a3 = _mm256_fmadd_ps(cj, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i *>(p + 24))), a3);
    }
    if (n == kBlock) {
      _mm256_storeu_ps(out + r0, a0); _mm256_storeu_ps(out + r0 + 8, a1);
      _mm256_storeu_ps(out + r0 + 16, a2); _mm256_storeu_ps(out + r0 + 24, a3);
    } else {
      _mm256_store_ps(tail, a0); _mm256_store_ps(tail + 8, a1);
      _mm256_store_ps(tail + 16, a2); _mm256_store_ps(tail + 24, a3);
      std::memcpy(out + r0, tail, sizeof(float) * size_t(n));
    }
  }
}

namespace {
// One pixel of a span: the bilinear read (both texels of a canvas row in one
// 256-bit load) and the blend by alpha.
inline __m128 texel(const float *tex, size_t row, int tw, float u, float v) {
  const int iu = int(u), iv = int(v);
  const float fu = u - float(iu), fv = v - float(iv);
  const float *p = tex + 4 * (size_t(iv) * size_t(tw) + size_t(iu));
  const __m256 top = _mm256_loadu_ps(p), bot = _mm256_loadu_ps(p + row);
  const __m256 t = _mm256_fmadd_ps(_mm256_set1_ps(fv), _mm256_sub_ps(bot, top), top);
  const __m128 l = _mm256_castps256_ps128(t), r = _mm256_extractf128_ps(t, 1);
  return _mm_fmadd_ps(_mm_set1_ps(fu), _mm_sub_ps(r, l), l);
}

inline void blend_pixel(__m128 col, uint8_t *px, int ch, int ri, int bi, float opacity) {
  const float al = _mm_cvtss_f32(_mm_shuffle_ps(col, col, 0xff)) * opacity;
  if (al <= 0.0f) return;
  if (al < 1.0f) {
    const __m128 d = _mm_setr_ps(float(px[ri]), float(px[1]), float(px[bi]), 0.0f);
    col = _mm_fmadd_ps(_mm_set1_ps(al), _mm_sub_ps(col, d), d);
  }
  const __m128i i32 = _mm_cvtps_epi32(col);
  const uint32_t rgb = uint32_t(_mm_cvtsi128_si32(_mm_packus_epi16(_mm_packs_epi32(i32, i32), i32)));
  px[ri] = uint8_t(rgb); px[1] = uint8_t(rgb >> 8); px[bi] = uint8_t(rgb >> 16);
  if (ch == 4) px[3] = 255;
}
}  // namespace

void warp_span_avx2(const float *tex, int tw, float su, float sv, float du, float dv, float umax, float vmax,
                    int n, uint8_t *px, int ch, int ri, int bi, float opacity) {
  if (!(opacity > 0.0f)) return;
  const size_t row = 4 * size_t(tw);
  const bool bgr = ri == 2;
  // Eight pixels at a time: positions, texel offsets and fractions in vectors;
  // the reads per pixel; where all eight are opaque (the face's interior) the
  // conversion to bytes and the store are vector too.
  const __m256 step = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 vdu = _mm256_set1_ps(du), vdv = _mm256_set1_ps(dv), zero = _mm256_setzero_ps();
  const __m256 vum = _mm256_set1_ps(umax), vvm = _mm256_set1_ps(vmax);
  const __m256i vtw = _mm256_set1_epi32(tw);
  const float inf = __builtin_inff(), opaque = 1.0f / opacity;
  const __m256 thr = _mm256_setr_ps(-inf, -inf, -inf, opaque, -inf, -inf, -inf, opaque);
  // RGBA bytes of 4 pixels -> their 12 colour bytes, in the output's order.
  const __m128i to3 = bgr ? _mm_setr_epi8(2, 1, 0, 6, 5, 4, 10, 9, 8, 14, 13, 12, -1, -1, -1, -1)
                          : _mm_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  const __m256i to4 = bgr ? _mm256_setr_epi8(2, 1, 0, 3, 6, 5, 4, 7, 10, 9, 8, 11, 14, 13, 12, 15,
                                             2, 1, 0, 3, 6, 5, 4, 7, 10, 9, 8, 11, 14, 13, 12, 15)
                          : _mm256_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
                                             0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m256i alpha255 = _mm256_set1_epi32(int(0xff000000u));
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256 fi = _mm256_add_ps(_mm256_set1_ps(float(i)), step);
    const __m256 u = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(fi, vdu, _mm256_set1_ps(su)), zero), vum);
    const __m256 v = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(fi, vdv, _mm256_set1_ps(sv)), zero), vvm);
    const __m256i iu = _mm256_cvttps_epi32(u), iv = _mm256_cvttps_epi32(v);
    alignas(32) int off[8];
    alignas(32) float fu[8], fv[8];
    _mm256_store_si256(reinterpret_cast<__m256i *>(off),
                       _mm256_slli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(iv, vtw), iu), 2));
    _mm256_store_ps(fu, _mm256_sub_ps(u, _mm256_cvtepi32_ps(iu)));
    _mm256_store_ps(fv, _mm256_sub_ps(v, _mm256_cvtepi32_ps(iv)));
    __m128 c[8];
    for (int k = 0; k < 8; ++k) {
      const float *p = tex + off[k];
      const __m256 top = _mm256_loadu_ps(p), bot = _mm256_loadu_ps(p + row);
      const __m256 t = _mm256_fmadd_ps(_mm256_broadcast_ss(fv + k), _mm256_sub_ps(bot, top), top);
      const __m128 l = _mm256_castps256_ps128(t), r = _mm256_extractf128_ps(t, 1);
      c[k] = _mm_fmadd_ps(_mm_broadcast_ss(fu + k), _mm_sub_ps(r, l), l);
    }
    const __m256 c01 = _mm256_set_m128(c[1], c[0]), c23 = _mm256_set_m128(c[3], c[2]);
    const __m256 c45 = _mm256_set_m128(c[5], c[4]), c67 = _mm256_set_m128(c[7], c[6]);
    const __m256 lt = _mm256_or_ps(_mm256_or_ps(_mm256_cmp_ps(c01, thr, _CMP_LT_OQ), _mm256_cmp_ps(c23, thr, _CMP_LT_OQ)),
                                   _mm256_or_ps(_mm256_cmp_ps(c45, thr, _CMP_LT_OQ), _mm256_cmp_ps(c67, thr, _CMP_LT_OQ)));
    uint8_t *q = px + size_t(i) * size_t(ch);
    if (_mm256_movemask_ps(lt)) {  // a border pixel among them: blend one by one
      for (int k = 0; k < 8; ++k) blend_pixel(c[k], q + size_t(k) * size_t(ch), ch, ri, bi, opacity);
      continue;
    }
    // packs/packus work within 128-bit lanes: dwords come out as pixels 0 2 4 6 | 1 3 5 7.
    const __m256i w0 = _mm256_packs_epi32(_mm256_cvtps_epi32(c01), _mm256_cvtps_epi32(c23));
    const __m256i w1 = _mm256_packs_epi32(_mm256_cvtps_epi32(c45), _mm256_cvtps_epi32(c67));
    const __m256i b = _mm256_permutevar8x32_epi32(_mm256_packus_epi16(w0, w1), order);
    if (ch == 4) {
      _mm256_storeu_si256(reinterpret_cast<__m256i *>(q), _mm256_or_si256(_mm256_shuffle_epi8(b, to4), alpha255));
    } else {
      const __m128i lo = _mm_shuffle_epi8(_mm256_castsi256_si128(b), to3);
      const __m128i hi = _mm_shuffle_epi8(_mm256_extracti128_si256(b, 1), to3);
      _mm_storel_epi64(reinterpret_cast<__m128i *>(q), lo);
      const uint32_t l4 = uint32_t(_mm_extract_epi32(lo, 2));
      std::memcpy(q + 8, &l4, 4);
      _mm_storel_epi64(reinterpret_cast<__m128i *>(q + 12), hi);
      const uint32_t h4 = uint32_t(_mm_extract_epi32(hi, 2));
      std::memcpy(q + 20, &h4, 4);
    }
  }
  // The last few pixels.
  for (; i < n; ++i) {
    // Clamped so that NaN goes to 0 (std::max(NaN, 0) is NaN), as max_ps does above.
    const float pu = su + float(i) * du, pv = sv + float(i) * dv;
    const float u = pu > 0.0f ? (pu < umax ? pu : umax) : 0.0f;
    const float v = pv > 0.0f ? (pv < vmax ? pv : vmax) : 0.0f;
    blend_pixel(texel(tex, row, tw, u, v), px + size_t(i) * size_t(ch), ch, ri, bi, opacity);
  }
}

}  // namespace speechface::simd

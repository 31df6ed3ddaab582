// speechface: the CPU kernels of the synthesis hot path, chosen at run time.
//
// Two implementations of the same arithmetic: Generic (portable C++, the
// reference; the only one on CPUs without AVX2) and Avx2 (AVX2 + FMA + F16C,
// compiled in its own translation unit so the rest of the library stays
// baseline x86-64). active() is what the CPU supports, unless the
// environment says SPEECHFACE_SIMD=generic or set_active() asked for less;
// the benchmark uses that to time both in one run. The kernels agree to
// within rounding (docs/benchmarks.md gives the PSNR between their frames).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace speechface::simd {

enum class Level { Generic, Avx2 };

Level detected();           // the best level this CPU runs
Level active();             // what the library uses now
void set_active(Level l);   // capped at detected(); thread-safe, takes effect on the next call
const char *to_string(Level l);

// A linear basis y = mean + A c stored as float16 for the AVX2 kernel: rows
// in blocks of 8, each block holding its 8 rows of column 0, then column 1, ...
// (one sequential stream per frame, half the bytes of float).
struct BasisF16 {
  int rows = 0, cols = 0;
  std::vector<uint16_t> blocks;  // ceil(rows / 8) * cols * 8
  bool empty() const { return blocks.empty(); }
};
// a: column-major rows x cols floats. Needs detected() == Avx2 (F16C).
BasisF16 pack_f16(const float *a, int rows, int cols);
// out[r] = mean[r] + sum_j c[j] A(r, j), for the AVX2 level.
void apply_f16(const BasisF16 &b, const float *mean, const float *c, float *out);

// One span of the piecewise-affine warp (render_texture): n output pixels at
// px (ch bytes apart, colour bytes ri, 1, bi), the source position starting at
// (su, sv) and stepping (du, dv) per pixel, clamped to [0, umax] x [0, vmax];
// bilinear reads of the RGBA float canvas tex (tw texels a row), blended by
// its alpha times opacity.
void warp_span_avx2(const float *tex, int tw, float su, float sv, float du, float dv, float umax, float vmax,
                    int n, uint8_t *px, int ch, int ri, int bi, float opacity);

}  // namespace speechface::simd

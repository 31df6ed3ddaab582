#include "speechface/simd/simd.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

#if defined(__x86_64__)
#include <cpuid.h>
#endif

namespace speechface::simd {

namespace {
Level probe() {
#if defined(__x86_64__) && defined(SPEECHFACE_HAVE_AVX2_KERNELS)
  // CPUID directly: clang's __builtin_cpu_supports does not know "f16c".
  unsigned a, b, c, d;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return Level::Generic;
  const bool fma = c & (1u << 12), osxsave = c & (1u << 27), avx = c & (1u << 28), f16c = c & (1u << 29);
  if (!(fma && osxsave && avx && f16c)) return Level::Generic;
  unsigned lo, hi;
  __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  if ((lo & 6u) != 6u) return Level::Generic;  // the OS saves the XMM and YMM registers
  if (!__get_cpuid_count(7, 0, &a, &b, &c, &d) || !(b & (1u << 5))) return Level::Generic;  // AVX2
  return Level::Avx2;
#endif
  return Level::Generic;
}

Level initial() {
  const char *e = std::getenv("SPEECHFACE_SIMD");
  if (e && std::strcmp(e, "generic") == 0) return Level::Generic;
  return detected();
}

std::atomic<int> &current() {
  static std::atomic<int> level{int(initial())};
  return level;
}
}  // namespace

Level detected() {
  static const Level l = probe();
  return l;
}

Level active() { return Level(current().load(std::memory_order_relaxed)); }

void set_active(Level l) {
  if (int(l) > int(detected())) l = detected();
  current().store(int(l), std::memory_order_relaxed);
}

const char *to_string(Level l) { return l == Level::Avx2 ? "avx2" : "generic"; }

#if !defined(SPEECHFACE_HAVE_AVX2_KERNELS)
// Never called: detected() is Generic without the AVX2 translation unit.
BasisF16 pack_f16(const float *, int, int) { return {}; }
void apply_f16(const BasisF16 &, const float *, const float *, float *) {}
void warp_span_avx2(const float *, int, float, float, float, float, float, float, int, uint8_t *, int, int, int,
                    float) {}
#endif

}  // namespace speechface::simd

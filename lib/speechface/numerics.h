// Floating point that gives the same bits on every x86-64 machine, for the
// programs that train models (issue 29 item 10: the default model's bytes
// differed between machines built from the same sources).
#pragma once

namespace speechface {

// Pins what otherwise follows the CPU the process runs on:
//  - OpenCV's run-time dispatch (its SSE4/AVX2/AVX-512 variants of
//    GaussianBlur, resize, cvtColor... round differently): off, so that every
//    machine runs the baseline code. OPENCV_CPU_DISABLE changed the default
//    model's bytes before this;
//  - Eigen's matrix-product blocking, sized from the CPU's caches (another
//    blocking sums in another order): fixed sizes.
// The MFCC's FFT is planned without SIMD codelets everywhere (mfcc.cpp), so
// it needs nothing here. Process-wide: call it first thing in a program
// that trains; synthesis does not need it (and runs faster without it).
void portable_numerics();

}  // namespace speechface

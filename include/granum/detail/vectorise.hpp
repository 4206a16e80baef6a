#pragma once
// The switches of granum's vectorised pair loops (the system's contact kernel and the energy
// landscape's), in one place so that every loop is built the same way.

// GRANUM_VECTOR_PAIRS: the pair loop is written for the vectoriser, which needs a square root that
// sets no errno (compilers define __NO_MATH_ERRNO__ under -fno-math-errno or -ffast-math; the
// project's own builds pass -fno-math-errno). A build may define it to 0 or 1 itself.
#ifndef GRANUM_VECTOR_PAIRS
#if defined(__NO_MATH_ERRNO__)
#define GRANUM_VECTOR_PAIRS 1
#else
#define GRANUM_VECTOR_PAIRS 0
#endif
#endif
#if defined(__clang__)
#define GRANUM_IVDEP _Pragma("clang loop vectorize(assume_safety)")
#elif defined(__GNUC__)
#define GRANUM_IVDEP _Pragma("GCC ivdep")
#else
#define GRANUM_IVDEP
#endif
// GRANUM_ALIGNED_LOOPS: a function whose short hot loops start on a 64-byte boundary (GCC). The
// scatter of the pair forces is a loop of a dozen instructions; where a build happened to place it
// across a 64-byte boundary it ran at half speed (measured: a step of 9 000 disks 133 µs against
// 111 µs, the same code at another address), and GCC aligns loops to 16 bytes only.
#if defined(__GNUC__) && !defined(__clang__)
#define GRANUM_ALIGNED_LOOPS __attribute__((optimize("align-loops=64")))
#else
#define GRANUM_ALIGNED_LOOPS
#endif
// GRANUM_PAIR_SIMD: the vector pair loops sum in the loop, in vector lanes (an OpenMP simd
// reduction: one order of summation per binary, whatever the thread count). Without OpenMP the
// kernel's loop writes each pair's flows and sums them after it, in pair order; the landscape's
// loop keeps its sums in the loop, which the compiler then leaves unvectorised (ordered
// floating-point sums), with the same results.
#if defined(_OPENMP)
#define GRANUM_PAIR_SIMD 1
#else
#define GRANUM_PAIR_SIMD 0
#endif

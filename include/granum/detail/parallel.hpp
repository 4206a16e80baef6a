#pragma once
// Worksharing helpers over OpenMP that also run serially (without OpenMP, or outside a parallel
// region, every helper runs its whole range on the calling thread).
//
// granum's hot loops are "collective": every thread of a parallel region calls them, and they
// share their work out in fixed blocks. A block is always computed by one thread with the same
// code, and block results are combined in block order, so a result does not depend on the number
// of threads.

#include <cmath>
#include <cstddef>
#include <exception>
#ifdef _OPENMP
#include <omp.h>
#endif

namespace granum::detail {

#ifdef _OPENMP
#define GRANUM_PRAGMA(x) _Pragma(#x)
#else
#define GRANUM_PRAGMA(x)
#endif

inline bool in_parallel() noexcept {
#ifdef _OPENMP
  return omp_in_parallel() != 0;
#else
  return false;
#endif
}

/// v, rounded to its type before it is used: keeps the compiler from fusing the product that
/// made v into a later addition (FMA contraction), so that a sum formed from v in registers and one
/// formed from v stored in memory give the same bits.
template <class T>
inline T rounded(T v) noexcept {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  asm("" : "+x"(v));
#elif defined(__GNUC__) && defined(__aarch64__)
  asm("" : "+w"(v));
#endif
  return v;
}

/// a b + c with one rounding where the hardware fuses (x86 FMA, AArch64), else with two: the same
/// bits wherever it is inlined, whatever the compiler's contraction choices.
template <class T>
inline T multiply_add(T a, T b, T c) noexcept {
#if defined(__FMA__) || defined(__aarch64__)
  return std::fma(a, b, c);
#else
  return rounded(a * b) + c;
#endif
}

/// Threads of the current team (1 outside a parallel region).
inline int team_size() noexcept {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

/// Runs body on a team of `threads` threads, or on the calling thread when threads is 1 or a
/// region is already running (then body is collective over the enclosing team).
template <class Body>
void parallel_region([[maybe_unused]] int threads, Body&& body) {
#ifdef _OPENMP
  if (threads > 1 && !omp_in_parallel()) {
#pragma omp parallel num_threads(threads)
    body();
    return;
  }
#endif
  body();
}

/// Calls fn(b) for b in [0, blocks), shared out among the team (static schedule); ends with a
/// barrier.
template <class Fn>
void for_blocks(std::size_t blocks, Fn&& fn) {
  GRANUM_PRAGMA(omp for schedule(static))
  for (std::size_t b = 0; b < blocks; ++b) fn(b);
}

/// for_blocks without the barrier at its end: for the last loop of a region, whose end waits.
template <class Fn>
void for_blocks_nowait(std::size_t blocks, Fn&& fn) {
  GRANUM_PRAGMA(omp for schedule(static) nowait)
  for (std::size_t b = 0; b < blocks; ++b) fn(b);
}

/// Number of blocks of `block` items that cover n items.
constexpr std::size_t block_count(std::size_t n, std::size_t block) noexcept {
  return (n + block - 1) / block;
}

/// Runs fn on one thread of the team while the others wait (a barrier follows). An exception
/// thrown by fn is kept, not propagated through the region: collective code checks failed() after
/// the call and the caller rethrows once the region has ended.
class collective_error {
 public:
  template <class Fn>
  void single(Fn&& fn) {
    GRANUM_PRAGMA(omp single) {
      if (!error_) {
        try {
          fn();
        } catch (...) {
          error_ = std::current_exception();
        }
      }
    }
  }
  bool failed() const noexcept { return bool(error_); }
  /// Rethrows (and clears) a kept exception; call outside the region.
  void rethrow() {
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      std::rethrow_exception(e);
    }
  }

 private:
  std::exception_ptr error_;
};

}  // namespace granum::detail

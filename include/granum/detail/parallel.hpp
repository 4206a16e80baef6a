#pragma once
// Worksharing helpers over granum's thread teams (thread_team.hpp) that also run serially
// (outside a parallel region every helper runs its whole range on the calling thread).
//
// granum's hot loops are "collective": every thread of a parallel region calls them, and they
// share their work out in fixed blocks. A block is always computed by one thread with the same
// code, and block results are combined in block order, so a result does not depend on the number
// of threads.

#include <cmath>
#include <cstddef>
#include <exception>

#include "granum/detail/thread_team.hpp"

namespace granum::detail {

#ifdef _OPENMP
#define GRANUM_PRAGMA(x) _Pragma(#x)
#else
#define GRANUM_PRAGMA(x)
#endif

/// Whether the calling thread is a member of a running region of two or more threads.
inline bool in_parallel() noexcept {
  return current_member.size > 1;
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
  return current_member.size;
}

/// Waits for every member of the current team (nothing outside a region).
inline void team_barrier() noexcept {
  if (current_member.size > 1) current_member.barrier->wait(current_member.size);
}

/// Runs body on a team of `threads` threads (the caller's team, thread_team.hpp), or on the
/// calling thread when threads is 1 or a region is already running (then body is collective
/// over the enclosing team).
template <class Body>
void parallel_region(int threads, Body&& body) {
  if (threads > 1 && !in_parallel()) {
    own_team().run(threads, body);
    return;
  }
  body();
}

/// The blocks [k·blocks/T, (k+1)·blocks/T) of member k of a team of T: a static schedule.
struct block_range {
  std::size_t begin, end;
};
inline block_range own_blocks(std::size_t blocks) noexcept {
  const auto k = std::size_t(current_member.index), t = std::size_t(current_member.size);
  return {k * blocks / t, (k + 1) * blocks / t};
}

/// Calls fn(b) for b in [0, blocks), shared out among the team (own_blocks); ends with a barrier.
template <class Fn>
void for_blocks(std::size_t blocks, Fn&& fn) {
  const block_range r = own_blocks(blocks);
  for (std::size_t b = r.begin; b < r.end; ++b) fn(b);
  team_barrier();
}

/// for_blocks without the barrier at its end: for the last loop of a region, whose end waits.
template <class Fn>
void for_blocks_nowait(std::size_t blocks, Fn&& fn) {
  const block_range r = own_blocks(blocks);
  for (std::size_t b = r.begin; b < r.end; ++b) fn(b);
}

/// A value on a cache line of its own: per-block results that the threads write at once.
template <class T>
struct alignas(64) own_line {
  T value{};
};

/// Number of blocks of `block` items that cover n items.
constexpr std::size_t block_count(std::size_t n, std::size_t block) noexcept {
  return (n + block - 1) / block;
}

/// Runs fn on member 0 of the team while the others wait (a barrier follows). An exception
/// thrown by fn is kept, not propagated through the region: collective code checks failed() after
/// the call and the caller rethrows once the region has ended.
class collective_error {
 public:
  template <class Fn>
  void single(Fn&& fn) {
    if (current_member.index == 0 && !error_) {
      try {
        fn();
      } catch (...) {
        error_ = std::current_exception();
      }
    }
    team_barrier();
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

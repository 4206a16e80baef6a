#pragma once
// The threads behind granum's parallel regions: a team of persistent workers per calling thread,
// woken for each region and synchronised by spinning barriers.
//
// A region of granum is short (a time step of 10⁴ disks takes tens of microseconds), so the cost
// of starting a team and of each barrier is part of the step. The workers of a team stay alive
// between regions: each waits on its own cache line for the next region (spinning for a while,
// then yielding, then asleep on a futex), and a barrier is one shared counter and one phase
// word. The calling thread is member 0 of its team; a thread that opens a region while another
// of its regions runs (nesting) runs the body itself, as a team of one would.
//
// Every member runs the same body; what it computes is shared out by member index
// (parallel.hpp), so the results depend on the blocks, never on the team. An exception that
// leaves a member's body is kept and rethrown by the caller once the region has ended; a member
// must still reach every barrier the others wait at, so collective code keeps its errors
// (collective_error) and lets every member run to the end.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <thread>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace granum::detail {

/// One pause in a spin loop (lets the core's other work run, saves power).
inline void spin_pause() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

/// Waits until word differs from seen: spins, then yields, then sleeps on the word (a futex).
/// spin_for: how long to spin before yielding; the sleep starts after a further millisecond.
/// sleepers counts the waiters asleep, so that the writer wakes them only when there are some.
inline void wait_for_change(const std::atomic<unsigned>& word, unsigned seen,
                            std::chrono::microseconds spin_for, std::atomic<int>& sleepers) {
  using clock = std::chrono::steady_clock;
  if (word.load(std::memory_order_acquire) != seen) return;
  const auto start = clock::now();
  for (;;) {
    for (int k = 0; k < 256; ++k) {
      if (word.load(std::memory_order_acquire) != seen) return;
      spin_pause();
    }
    const auto waited = clock::now() - start;
    if (waited > spin_for + std::chrono::milliseconds(1)) break;
    if (waited > spin_for) std::this_thread::yield();
  }
  sleepers.fetch_add(1, std::memory_order_seq_cst);
  while (word.load(std::memory_order_seq_cst) == seen) word.wait(seen, std::memory_order_seq_cst);
  sleepers.fetch_sub(1, std::memory_order_relaxed);
}

/// Waits until word holds at least value (acquire): spins for 200 µs, as a barrier does, then
/// yields. For waits within a region, where the awaited member is working, not asleep.
inline void wait_until(const std::atomic<std::uint64_t>& word, std::uint64_t value) noexcept {
  if (word.load(std::memory_order_acquire) >= value) return;
  const auto start = std::chrono::steady_clock::now();
  bool spinning = true;
  for (;;) {
    for (int k = 0; k < 256; ++k) {
      if (word.load(std::memory_order_acquire) >= value) return;
      if (spinning) spin_pause();
    }
    if (spinning) {
      spinning = std::chrono::steady_clock::now() - start < std::chrono::microseconds(200);
    } else {
      std::this_thread::yield();
    }
  }
}

/// Stores value into word (release) and wakes the waiters asleep on it.
inline void publish(std::atomic<unsigned>& word, unsigned value, std::atomic<int>& sleepers) {
  word.store(value, std::memory_order_seq_cst);
  if (sleepers.load(std::memory_order_seq_cst) > 0) word.notify_all();
}

/// A barrier for a fixed number of threads: the last to arrive advances the phase.
class spin_barrier {
 public:
  void wait(int members) noexcept {
    const unsigned phase = phase_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == members) {
      arrived_.store(0, std::memory_order_relaxed);
      publish(phase_, phase + 1, sleepers_);
    } else {
      wait_for_change(phase_, phase, std::chrono::microseconds(200), sleepers_);
    }
  }

 private:
  alignas(64) std::atomic<int> arrived_{0};
  alignas(64) std::atomic<unsigned> phase_{0};
  std::atomic<int> sleepers_{0};
};

/// The member index and team size of the calling thread, and its team's barrier.
struct team_member {
  int index = 0;
  int size = 1;
  spin_barrier* barrier = nullptr;
};
inline thread_local team_member current_member{};

/// A team of workers owned by one calling thread (see the header).
class thread_team {
 public:
  thread_team() = default;
  thread_team(const thread_team&) = delete;
  thread_team& operator=(const thread_team&) = delete;
  ~thread_team() {
    for (auto& w : workers_) {
      w->stop.store(true, std::memory_order_relaxed);
      publish(w->go, w->go.load(std::memory_order_relaxed) + 1, w->sleepers);
    }
    for (auto& w : workers_) w->thread.join();
  }

  /// Runs body() on `members` threads (the caller is member 0) and returns when all have; the
  /// first exception a member threw (by member index) is rethrown.
  template <class Body>
  void run(int members, Body& body) {
    while (int(workers_.size()) < members - 1) add_worker();
    job_ = [](void* b) { (*static_cast<Body*>(b))(); };
    body_ = &body;
    members_ = members;
    errors_.assign(std::size_t(members), nullptr);
    for (int k = 0; k < members - 1; ++k) {
      worker& w = *workers_[std::size_t(k)];
      publish(w.go, w.go.load(std::memory_order_relaxed) + 1, w.sleepers);
    }
    member(0);
    for (const auto& e : errors_)
      if (e) std::rethrow_exception(e);
  }

 private:
  struct worker {
    alignas(64) std::atomic<unsigned> go{0};
    std::atomic<int> sleepers{0};
    std::atomic<bool> stop{false};
    std::thread thread;
  };

  void add_worker() {
    auto w = std::make_unique<worker>();
    const int index = int(workers_.size()) + 1;
    worker* self = w.get();
    w->thread = std::thread([this, self, index] {
      unsigned seen = 0;
      for (;;) {
        wait_for_change(self->go, seen, std::chrono::microseconds(2000), self->sleepers);
        seen = self->go.load(std::memory_order_acquire);
        if (self->stop.load(std::memory_order_relaxed)) return;
        member(index);
      }
    });
    workers_.push_back(std::move(w));
  }

  /// Member `index`'s part of a region: the body, then the closing barrier.
  void member(int index) noexcept {
    current_member = {index, members_, &barrier_};
    try {
      job_(body_);
    } catch (...) {
      errors_[std::size_t(index)] = std::current_exception();
    }
    current_member = {};
    barrier_.wait(members_);
  }

  std::vector<std::unique_ptr<worker>> workers_;
  void (*job_)(void*) = nullptr;
  void* body_ = nullptr;
  int members_ = 1;
  std::vector<std::exception_ptr> errors_;
  spin_barrier barrier_;
};

/// The calling thread's team (created with its first region, ended with the thread).
inline thread_team& own_team() {
  static thread_local thread_team team;
  return team;
}

}  // namespace granum::detail

#pragma once
// Fork-join loops on oneTBB: the one way core runs a loop (or two jobs) in parallel.
//
// They are tbb::parallel_for, plus what ThreadSanitizer needs to see them
// (CI's TSan stage, docs/architecture.md): Debian's oneTBB is not built with
// TSan, so the order its scheduler guarantees (what the caller wrote before
// the loop, every body sees; what the bodies wrote, the caller sees after it)
// is invisible to TSan, and every loop read as a race. Under TSan these loops
// state that order with TSan's own annotations; elsewhere they are exactly
// tbb::parallel_for. TBB's headers are not instrumented in the TSan build
// (tests/tsan-ignore.txt), so TBB's own bookkeeping is as invisible as its
// library, while a race in a loop's body is still reported.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <cstddef>
#include <utility>

#if defined(__SANITIZE_THREAD__)
#define DELAYLAB_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DELAYLAB_TSAN 1
#endif
#endif

#ifdef DELAYLAB_TSAN
extern "C" void __tsan_acquire(void* addr);
extern "C" void __tsan_release(void* addr);
#endif

namespace delaylab {

namespace detail {
// The order of one fork-join loop, told to TSan (nothing elsewhere). The
// fork is one address for every loop: a body must acquire it before it
// reads its own captures (TBB's copy of the lambda, on the caller's stack).
#ifdef DELAYLAB_TSAN
inline char fork_point = 0;
#endif
struct ForkJoin {
#ifdef DELAYLAB_TSAN
  char join = 0;
  ForkJoin() { __tsan_release(&fork_point); }
  static void enter() { __tsan_acquire(&fork_point); }
  void leave() { __tsan_release(&join); }
  ~ForkJoin() { __tsan_acquire(&join); }
#else
  static void enter() {}
  void leave() {}
#endif
};
}  // namespace detail

// body(i) for every i in [begin, end), in parallel.
template <class Body>
void parallel_for_each(std::size_t begin, std::size_t end, const Body& body) {
  detail::ForkJoin order;
  tbb::parallel_for(begin, end, [&](std::size_t i) {
    detail::ForkJoin::enter();
    body(i);
    order.leave();
  });
}

// body(range) over sub-ranges of `range`, in parallel (for bodies that keep
// per-range state, or a grain size of their own).
template <class Body>
void parallel_for_ranges(const tbb::blocked_range<std::size_t>& range, const Body& body) {
  detail::ForkJoin order;
  tbb::parallel_for(range, [&](const tbb::blocked_range<std::size_t>& r) {
    detail::ForkJoin::enter();
    body(r);
    order.leave();
  });
}

// first() and second() at once (two jobs of different kinds, such as two
// outputs written from the same results).
template <class First, class Second>
void parallel_invoke(const First& first, const Second& second) {
  detail::ForkJoin order;
  const auto joined = [&order](const auto& job) {
    return [&order, &job] {
      detail::ForkJoin::enter();
      job();
      order.leave();
    };
  };
  tbb::parallel_invoke(joined(first), joined(second));
}

}  // namespace delaylab

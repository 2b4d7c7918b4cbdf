// Worker arenas shared by every parallel pass of the library (extraction, smoothing, the
// min-max octree build), borrowed for one call and given back.
//
// Why not a tbb::task_arena per call: oneTBB (Debian 12's 2021.8) keeps a few kilobytes for
// every arena that worker threads joined, even after the arena is destroyed, so a process that
// extracts many small meshes on several threads (a Python session, a server) grew by ~7 KB per
// call. A borrowed arena is used by one call at a time, so the calling thread always takes its
// reserved slot and runs its part of the work itself (progress callbacks stay on the calling
// thread), and concurrent callers never wait for each other: each borrows its own arena. The
// pool holds, per worker count, as many arenas as calls ever ran at once with that count.
#pragma once

#include <tbb/task_arena.h>

#include <utility>

namespace saddle {

class ArenaLease {
 public:
  // An arena of `workers` threads (the calling thread's slot included; at least 1).
  explicit ArenaLease(int workers);
  ~ArenaLease();
  ArenaLease(const ArenaLease&) = delete;
  ArenaLease& operator=(const ArenaLease&) = delete;

  template <class F>
  void execute(F&& f) {
    arena_->execute(std::forward<F>(f));
  }
  int workers() const noexcept { return workers_; }
  const tbb::task_arena& arena() const noexcept { return *arena_; }  // which one (tests)

 private:
  int workers_;
  tbb::task_arena* arena_;
};

}  // namespace saddle

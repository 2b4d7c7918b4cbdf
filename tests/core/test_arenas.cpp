// The pool of worker arenas (src/core/arenas.hpp): leases are reused, never shared while held,
// and the calling thread runs its own work.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "core/arenas.hpp"

namespace saddle {
namespace {

TEST(ArenaLease, AnArenaGivenBackIsLentToTheNextCallWithTheSameWorkerCount) {
  const tbb::task_arena* first = nullptr;
  {
    ArenaLease lease(2);
    lease.execute([] {});
    first = &lease.arena();
  }
  for (int i = 0; i < 100; ++i) {
    ArenaLease lease(2);
    EXPECT_EQ(&lease.arena(), first);
    EXPECT_EQ(lease.arena().max_concurrency(), 2);
  }
  ArenaLease other(1);
  EXPECT_NE(&other.arena(), first);
  EXPECT_EQ(other.arena().max_concurrency(), 1);
}

TEST(ArenaLease, LeasesHeldAtOnceAreDifferentArenas) {
  ArenaLease a(2), b(2);
  EXPECT_NE(&a.arena(), &b.arena());
}

TEST(ArenaLease, TheCallingThreadRunsItsWork) {
  const auto caller = std::this_thread::get_id();
  ArenaLease lease(2);
  std::thread::id ran;
  lease.execute([&] { ran = std::this_thread::get_id(); });
  EXPECT_EQ(ran, caller);
}

TEST(ArenaLease, ConcurrentCallersRunAtTheSameTimeEachOnItsOwnThread) {
  // Both bodies wait for each other: were the two calls queued in one arena, one would time out.
  std::mutex m;
  std::condition_variable cv;
  int inside = 0;
  std::atomic<int> met{0}, own_thread{0};
  auto call = [&] {
    const auto caller = std::this_thread::get_id();
    ArenaLease lease(2);
    lease.execute([&] {
      own_thread += std::this_thread::get_id() == caller;
      std::unique_lock lock(m);
      ++inside;
      cv.notify_all();
      met += cv.wait_for(lock, std::chrono::seconds(20), [&] { return inside == 2; });
    });
  };
  std::thread t1(call), t2(call);
  t1.join();
  t2.join();
  EXPECT_EQ(met.load(), 2);
  EXPECT_EQ(own_thread.load(), 2);
}

TEST(ArenaLease, AWorkerCountBelowOneIsOne) {
  ArenaLease lease(0);
  EXPECT_EQ(lease.workers(), 1);
  EXPECT_EQ(lease.arena().max_concurrency(), 1);
}

}  // namespace
}  // namespace saddle

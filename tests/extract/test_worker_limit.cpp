// The extraction's worker count under an address-space limit: TBB ends the process when it
// cannot create a worker, so pipeline::worker_count keeps to what the space left can hold. And
// a one-worker extraction, which runs on the calling thread outside any task arena.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <string>
#include <thread>

#include <tbb/info.h>
#include <tbb/task_arena.h>

#include "extract/pipeline.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"

namespace saddle::pipeline {
namespace {

// This process's address space in bytes (VmSize in /proc/self/status).
std::uint64_t address_space_bytes() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmSize:") {
      std::uint64_t kb = 0;
      status >> kb;
      return kb * 1024;
    }
  }
  return 0;
}

// worker_count(requested) in a child whose address space may grow by `headroom` bytes more.
int workers_in_child(int requested, std::uint64_t headroom) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const rlim_t cap = address_space_bytes() + headroom;
    const rlimit limit{cap, cap};
    if (::setrlimit(RLIMIT_AS, &limit) != 0) ::_exit(100);
    ::_exit(worker_count(requested));
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(WorkerCount, WithoutALimitIsTheRequestCappedAtTheHardware) {
  const int hw = tbb::info::default_concurrency();
  EXPECT_EQ(worker_count(0), hw);
  EXPECT_EQ(worker_count(1), 1);
  EXPECT_EQ(worker_count(1000), hw);
}

TEST(WorkerCount, UnderAnAddressSpaceLimitKeepsToTheWorkersThatFit) {
  if (tbb::info::default_concurrency() < 2) GTEST_SKIP() << "one hardware thread: there is nothing to cap";
  // 32 MB left cannot hold one more worker's stack and malloc arena (68 MB): the caller alone.
  EXPECT_EQ(workers_in_child(2, std::uint64_t{32} << 20), 1);
  // 1 GB left holds one more.
  EXPECT_EQ(workers_in_child(2, std::uint64_t{1} << 30), 2);
}

// With one thread both passes run on the calling thread itself, not in a task arena of one slot
// (whose start in a fresh process costs more than meshing a small volume): every progress
// report, made between cell layers of both passes, comes from the caller and sees the
// concurrency of the thread's own default arena. The mesh is the one two workers make.
TEST(WorkerCount, OneThreadMeshesOnTheCallingThreadOutsideAnyTaskArena) {
  if (tbb::info::default_concurrency() < 2) GTEST_SKIP() << "one hardware thread: an arena of one slot looks the same";
  const Volume v = testing::gyroid(24, 2.0);
  ExtractOptions o;
  o.threads = 1;
  const auto caller = std::this_thread::get_id();
  int reports = 0, in_one_slot = 0, elsewhere = 0;
  o.progress = [&](double) {
    ++reports;
    in_one_slot += tbb::this_task_arena::max_concurrency() == 1;
    elsewhere += std::this_thread::get_id() != caller;
    // Past the 10 ms between reports: every poll after this one reports, in both passes.
    std::this_thread::sleep_for(std::chrono::milliseconds(11));
    return true;
  };
  const Mesh one = extract(v, 0.0, o);
  EXPECT_GT(reports, 23);  // more than the fill pass's 23 cell layers alone
  EXPECT_EQ(in_one_slot, 0);
  EXPECT_EQ(elsewhere, 0);
  o.progress = {};
  o.threads = 2;
  const Mesh two = extract(v, 0.0, o);
  ASSERT_GT(one.triangle_count(), 0u);
  ASSERT_EQ(one.vertex_count(), two.vertex_count());
  ASSERT_EQ(one.triangle_count(), two.triangle_count());
  EXPECT_TRUE(std::equal(one.positions.begin(), one.positions.end(), two.positions.begin()));
  EXPECT_TRUE(std::equal(one.triangles.begin(), one.triangles.end(), two.triangles.begin()));
}

}  // namespace
}  // namespace saddle::pipeline

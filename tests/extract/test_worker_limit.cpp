// The extraction's worker count under an address-space limit: TBB ends the process when it
// cannot create a worker, so pipeline::worker_count keeps to what the space left can hold.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <string>

#include <tbb/info.h>

#include "extract/pipeline.hpp"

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

}  // namespace
}  // namespace saddle::pipeline

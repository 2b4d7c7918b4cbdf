// verify's parallel loop: a failure in any worker reaches the caller as the same exception,
// once every thread has stopped, instead of std::terminate.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <new>
#include <string>
#include <vector>

#include "saddle/error.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

TEST(ParallelChunks, ABadAllocInAWorkerIsRethrownInTheCaller) {
  for (int threads : {1, 2, 8}) {
    std::atomic<int> calls{0};
    EXPECT_THROW(parallel_chunks(1000, 1, threads,
                                 [&](std::size_t chunk, std::size_t, std::size_t) {
                                   ++calls;
                                   if (chunk == 17) throw std::bad_alloc();
                                 }),
                 std::bad_alloc)
        << threads << " threads";
    // Every worker has been joined when the exception arrives: no chunk runs afterwards. (How
    // many chunks the others finished before they saw the failure depends on scheduling.)
    const int at_return = calls.load();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(calls.load(), at_return) << threads << " threads";
    // On one thread the chunks run in order, and none after the failing one.
    if (threads == 1) {
      EXPECT_EQ(at_return, 18);
    }
  }
}

TEST(ParallelChunks, AnErrorInAWorkerKeepsItsCodeAndMessage) {
  try {
    parallel_chunks(64, 4, 4, [](std::size_t chunk, std::size_t, std::size_t) {
      if (chunk == 9) throw Error(ErrorCode::bad_input, "mesh", "vertex 36 has a non-finite coordinate");
    });
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(std::string(e.what()), "mesh: vertex 36 has a non-finite coordinate");
  }
}

TEST(ParallelChunks, EveryChunkRunsOnceWhenNothingFails) {
  std::vector<std::atomic<int>> runs(257);
  parallel_chunks(257 * 3, 3, 5, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    EXPECT_EQ(begin, chunk * 3);
    EXPECT_EQ(end, begin + 3);
    ++runs[chunk];
  });
  for (const auto& r : runs) EXPECT_EQ(r.load(), 1);
}

}  // namespace
}  // namespace saddle::verify_detail

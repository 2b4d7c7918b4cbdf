// Progress callbacks that ask to stop: extraction, the Extractor's octree build and its
// extract() throw Error(cancelled) soon after the request, call the callback no more, and
// leave nothing behind (an Extractor still extracts afterwards); a callback that never stops
// sees non-decreasing fractions ending at 1.
#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "extract/pipeline.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/progress.hpp"

namespace saddle {
namespace {

using Clock = std::chrono::steady_clock;

// A callback that answers "stop" at call number `stop_at` (1-based) and records when.
struct Stopper {
  int stop_at;
  int calls = 0;
  int calls_after_stop = 0;
  Clock::time_point stopped{};
  bool operator()(double) {
    if (calls >= stop_at) ++calls_after_stop;
    if (++calls < stop_at) return true;
    if (calls == stop_at) stopped = Clock::now();
    return false;
  }
};

void expect_cancelled(const std::function<void()>& run, const std::string& what) {
  try {
    run();
    ADD_FAILURE() << what << ": no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::cancelled) << what << ": " << e.what();
    EXPECT_EQ(e.problem(), "cancelled: the progress callback asked to stop") << what;
  }
}

const Volume& large() {
  // Long enough that the callback is called several times on any machine (and far longer
  // under the sanitizers): about 0.1 s in Release on one thread.
  static const Volume v = testing::white_noise(64);
  return v;
}

TEST(Cancel, StopAtTheFirstCallThrowsCancelledForEveryEntryPoint) {
  const std::size_t full = extract(large(), 0.0).triangle_count();
  for (int threads : {1, 2}) {
    Stopper s{1};
    ExtractOptions options;
    options.threads = threads;
    options.progress = std::ref(s);
    expect_cancelled([&] { extract(large(), 0.0, options); }, "extract");
    EXPECT_EQ(s.calls, 1);
    Stopper b{1};
    expect_cancelled([&] { Extractor ex(large(), threads, std::ref(b)); }, "Extractor build");
    EXPECT_EQ(b.calls, 1);
    const Extractor ex(large(), threads);
    Stopper e{1};
    options.progress = std::ref(e);
    expect_cancelled([&] { ex.extract(0.0, options); }, "Extractor::extract");
    EXPECT_EQ(e.calls, 1);
    // Nothing half-built: the same Extractor gives the full mesh afterwards.
    options.progress = {};
    const Mesh again = ex.extract(0.0, options);
    EXPECT_GT(again.triangle_count(), 0u);
    EXPECT_EQ(again.triangle_count(), full);
  }
}

TEST(Cancel, StopMidwayEndsWithinTwoSecondsAndCallsNoMore) {
  for (int threads : {1, 2}) {
    Stopper s{3};
    ExtractOptions options;
    options.threads = threads;
    options.normals = true;
    options.progress = std::ref(s);
    expect_cancelled([&] { extract(large(), 0.0, options); }, "extract");
    const auto latency = Clock::now() - s.stopped;
    EXPECT_EQ(s.calls, 3) << threads;
    EXPECT_EQ(s.calls_after_stop, 0);
    EXPECT_LT(std::chrono::duration<double>(latency).count(), 2.0) << threads;
  }
}

TEST(Cancel, ForcedSlabsStopToo) {
  // One slab per worker: workers check the stop flag per layer, not per slab.
  Stopper s{2};
  ExtractOptions options;
  options.progress = std::ref(s);
  expect_cancelled([&] { pipeline::run(large(), 0.0, options, nullptr, nullptr, pipeline::Partition{2}); }, "slabs");
  EXPECT_EQ(s.calls, 2);
}

TEST(Cancel, CallbackThatNeverStopsSeesMonotoneFractionsEndingAtOne) {
  for (int threads : {1, 2}) {
    std::vector<double> calls;
    ExtractOptions options;
    options.threads = threads;
    options.progress = [&](double f) {
      calls.push_back(f);
      return true;
    };
    const Mesh mesh = extract(large(), 0.0, options);
    EXPECT_GT(mesh.triangle_count(), 0u);
    // The run lasts far longer than the 10 ms between reports: calls within the passes.
    ASSERT_GE(calls.size(), 4u) << threads;
    EXPECT_EQ(calls.back(), 1.0);
    for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GE(calls[i], calls[i - 1]) << i;
    EXPECT_EQ(std::count(calls.begin(), calls.end(), 1.0), 1) << "1 only once, at the end";
  }
}

TEST(Cancel, ExtractorBuildReportsFromZeroToOne) {
  std::vector<double> calls;
  const Extractor ex(large(), 1, [&](double f) { calls.push_back(f); });
  ASSERT_GE(calls.size(), 2u);
  EXPECT_EQ(calls.back(), 1.0);
  for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GE(calls[i], calls[i - 1]) << i;
}

TEST(Progress, WrapsVoidAndBoolCallablesAndStaysEmptyForEmptyOnes) {
  int seen = 0;
  const Progress watch = [&](double) { ++seen; };
  EXPECT_TRUE(static_cast<bool>(watch));
  EXPECT_TRUE(watch(0.5));
  EXPECT_EQ(seen, 1);
  const Progress stop = [](double f) { return f < 0.5; };
  EXPECT_TRUE(stop(0.25));
  EXPECT_FALSE(stop(0.75));
  EXPECT_FALSE(static_cast<bool>(Progress(std::function<void(double)>{})));
  EXPECT_FALSE(static_cast<bool>(Progress(static_cast<bool (*)(double)>(nullptr))));
  EXPECT_FALSE(static_cast<bool>(Progress{}));
  EXPECT_TRUE(Progress{}(0.5)) << "an empty Progress never stops the work";
  const std::function<void(double)> from_cli = [&](double) { ++seen; };
  ExtractOptions options;
  options.progress = from_cli;  // the command-line tool's callbacks are std::function<void(double)>
  EXPECT_TRUE(options.progress(1.0));
  EXPECT_EQ(seen, 2);
}

}  // namespace
}  // namespace saddle

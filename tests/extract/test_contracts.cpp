// What the extraction API promises a caller beyond the mesh itself: an Extractor cannot be
// built on a temporary volume, an empty volume is a saddle::Error, concurrent extract() calls
// on one Extractor give the meshes a single call gives, and progress runs from 0 to 1.
#include <cstring>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

// The Extractor keeps a reference to its volume: a temporary would dangle.
static_assert(!std::is_constructible_v<Extractor, Volume&&>);
static_assert(!std::is_constructible_v<Extractor, const Volume&&>);
static_assert(!std::is_constructible_v<Extractor, Volume>);
static_assert(!std::is_constructible_v<Extractor, Volume&&, int>);
static_assert(std::is_constructible_v<Extractor, Volume&>);
static_assert(std::is_constructible_v<Extractor, const Volume&, int>);

template <class Array>
bool same_bytes(const Array& a, const Array& b) {
  return a.size() == b.size() && (a.size() == 0 || std::memcmp(a.data(), b.data(), a.size() * sizeof(*a.data())) == 0);
}

bool identical(const Mesh& a, const Mesh& b) {
  return same_bytes(a.positions, b.positions) && same_bytes(a.triangles, b.triangles) &&
         same_bytes(a.normals, b.normals) && same_bytes(a.values, b.values);
}

void expect_empty_volume_error(const std::function<void()>& call) {
  try {
    call();
    ADD_FAILURE() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), "volume");
    EXPECT_EQ(e.problem(), "the volume has 0 x 0 x 0 samples; extraction needs at least 2 along each axis");
    EXPECT_NE(e.hint().find("default-constructed"), std::string::npos) << e.hint();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a saddle::Error: " << e.what();
  }
}

TEST(ExtractContracts, DefaultConstructedVolumeIsBadInputForExtract) {
  const Volume empty;
  expect_empty_volume_error([&] { extract(empty, 0.0); });
}

TEST(ExtractContracts, DefaultConstructedVolumeIsBadInputForExtractor) {
  const Volume empty;
  expect_empty_volume_error([&] { Extractor ex(empty); });
}

TEST(ExtractContracts, ConcurrentExtractOnOneExtractorGivesTheSingleCallMeshes) {
  const Volume volume = testing::smoothed_noise(48);
  const Extractor extractor(volume);
  ExtractOptions options;
  options.normals = true;
  options.values = true;
  const std::vector<double> isos = {-0.05, 0.0, 0.03};
  std::vector<Mesh> expected;
  for (double iso : isos) expected.push_back(extractor.extract(iso, options));
  for (const Mesh& m : expected) ASSERT_GT(m.triangle_count(), 1000u);

  constexpr int kThreads = 6, kRounds = 3;
  std::vector<std::vector<Mesh>> got(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      ExtractOptions mine = options;
      mine.threads = 1 + t % 3;  // a mix of arena sizes running at once
      for (int round = 0; round < kRounds; ++round)
        got[static_cast<std::size_t>(t)].push_back(
            extractor.extract(isos[static_cast<std::size_t>(t + round) % isos.size()], mine));
    });
  }
  for (std::thread& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t)
    for (int round = 0; round < kRounds; ++round)
      EXPECT_TRUE(identical(got[static_cast<std::size_t>(t)][static_cast<std::size_t>(round)],
                            expected[static_cast<std::size_t>(t + round) % isos.size()]))
          << "thread " << t << " round " << round;
}

TEST(ExtractContracts, ProgressRunsFromZeroToOneMonotonicallyOnTheCallingThread) {
  const Volume volume = testing::smoothed_noise(64);
  for (int threads : {1, 2, 0}) {
    std::vector<double> calls;
    const auto caller = std::this_thread::get_id();
    bool other_thread = false;
    ExtractOptions options;
    options.threads = threads;
    options.progress = [&](double f) {
      other_thread |= std::this_thread::get_id() != caller;
      calls.push_back(f);
    };
    extract(volume, 0.0, options);
    ASSERT_GE(calls.size(), 2u) << threads;
    EXPECT_EQ(calls.back(), 1.0);
    EXPECT_FALSE(other_thread);
    EXPECT_GE(calls.front(), 0.0);
    EXPECT_LT(calls.front(), 1.0);
    for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GE(calls[i], calls[i - 1]) << threads << " call " << i;
  }
}

}  // namespace
}  // namespace saddle

// VerifyOptions::memory_limit: a limit at the estimate changes nothing in the report; one below
// it is Error(too_large) before any check, naming the minimum; a mesh whose cells disagree with
// the truth has its global partitions compared a cell layer at a time when the comparison's 16
// bytes per sample point do not fit, with the same report.
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

std::string without_time(const VerifyReport& r) {
  const std::string text = r.text();
  return text.substr(0, text.find("verdict:"));
}

Volume noise_volume(const Index3& dims) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  return make_volume(dims, [&](std::int64_t, std::int64_t, std::int64_t) { return noise(rng); });
}

TEST(VerifyMemoryLimit, TheEstimateGrowsWithTheMeshAndTheGrid) {
  const std::uint64_t base = verify_memory_estimate({64, 64, 64}, 1000, 2000);
  EXPECT_GT(verify_memory_estimate({64, 64, 64}, 2000, 2000), base);
  EXPECT_GT(verify_memory_estimate({64, 64, 64}, 1000, 4000), base);
  EXPECT_GT(verify_memory_estimate({128, 128, 64}, 1000, 2000), base);
  EXPECT_GT(verify_memory_estimate({64, 64, 64}, 1000, 2000, true), base) << "a closed solid needs more";
  // Working memory beyond the mesh itself: at least the 24 bytes per triangle of its welded copy.
  EXPECT_GE(verify_memory_estimate({1024, 1024, 1024}, 30'000'000, 60'000'000), 60'000'000ull * 24);
}

TEST(VerifyMemoryLimit, ALimitAtTheEstimateGivesTheSameReport) {
  const Volume v = noise_volume({12, 11, 10});
  const Mesh mesh = extract(v, 0.1);
  VerifyOptions options;
  const VerifyReport plain = verify_mesh(v, 0.1, mesh, options);
  options.memory_limit = verify_memory_estimate(v.dims(), mesh.positions.size(), mesh.triangles.size());
  const VerifyReport limited = verify_mesh(v, 0.1, mesh, options);
  EXPECT_TRUE(limited.passed()) << limited.text();
  EXPECT_EQ(without_time(limited), without_time(plain));
}

TEST(VerifyMemoryLimit, ALimitBelowTheEstimateIsTooLargeNamingTheMinimum) {
  const Volume v = noise_volume({12, 11, 10});
  const Mesh mesh = extract(v, 0.1);
  VerifyOptions options;
  options.memory_limit = 1 << 20;
  try {
    verify_mesh(v, 0.1, mesh, options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    EXPECT_EQ(e.context(), "verify");
    EXPECT_EQ(e.problem(), "checking " + std::to_string(mesh.triangles.size()) +
                               " triangles against a 12 x 11 x 10 volume needs about 65M of working memory, over "
                               "the limit of 1M");
    EXPECT_EQ(e.hint(), "a limit of at least 65M would do");
  }
}

TEST(VerifyMemoryLimit, TheGlobalComparisonOfAFailingMeshFitsTheEstimate) {
  const Volume v = noise_volume({24, 24, 24});
  Mesh mesh = extract(v, 0.1);
  mesh.triangles.erase(mesh.triangles.begin() + static_cast<std::ptrdiff_t>(mesh.triangles.size() / 2));
  VerifyOptions options;
  const VerifyReport plain = verify_mesh(v, 0.1, mesh, options);
  ASSERT_FALSE(plain.find("partition")->passed) << plain.text();
  // Without room for the 16 bytes per sample point of two whole union-finds, the partitions are
  // compared a cell layer at a time: the same report.
  options.memory_limit = verify_memory_estimate(v.dims(), mesh.positions.size(), mesh.triangles.size());
  EXPECT_EQ(without_time(verify_mesh(v, 0.1, mesh, options)), without_time(plain));
  options.memory_limit += 16 * 13'824;
  EXPECT_EQ(without_time(verify_mesh(v, 0.1, mesh, options)), without_time(plain));
}

}  // namespace
}  // namespace saddle::test

// The global partition (criterion (b) over every sample point) counted a z-layer at a time,
// when every cell's mesh partition matches the truth, gives the report the two full-grid
// union-finds give: the same region counts on volumes with many regions, thin and flat grids.
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "verify/internal.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

// The report without its timing (the verdict line carries the seconds).
std::string without_time(const VerifyReport& r) {
  std::string text = r.text();
  return text.substr(0, text.find("verdict:"));
}

std::string partition_line(const VerifyReport& r) {
  const VerifyCheck* c = r.find("partition");
  return c ? c->summary : std::string("(none)");
}

struct FullUnionFind {
  FullUnionFind() { verify_detail::always_full_partition_union_find() = true; }
  ~FullUnionFind() { verify_detail::always_full_partition_union_find() = false; }
  FullUnionFind(const FullUnionFind&) = delete;
  FullUnionFind& operator=(const FullUnionFind&) = delete;
};

TEST(GlobalPartition, LayerByLayerCountEqualsTheFullUnionFind) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  for (const Index3 dims : {Index3{9, 8, 7}, Index3{2, 5, 6}, Index3{6, 2, 5}, Index3{7, 6, 2}, Index3{2, 2, 2},
                            Index3{12, 11, 10}}) {
    for (double iso : {0.0, 0.6, -0.7}) {
      const Volume v = make_volume(dims, [&](std::int64_t, std::int64_t, std::int64_t) { return noise(rng); });
      const Mesh mesh = extract(v, iso);
      VerifyOptions options;
      options.threads = 1;
      const VerifyReport layered = verify_mesh(v, iso, mesh, options);
      VerifyReport full;
      {
        const FullUnionFind force;
        full = verify_mesh(v, iso, mesh, options);
      }
      const std::string where = std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                                std::to_string(dims[2]) + " iso " + std::to_string(iso);
      EXPECT_TRUE(layered.passed()) << where << "\n" << layered.text();
      EXPECT_EQ(partition_line(layered), partition_line(full)) << where;
      EXPECT_EQ(without_time(layered), without_time(full)) << where;
    }
  }
}

TEST(GlobalPartition, NoiseHasManyRegionsCountedAlike) {
  // High thresholds on noise leave many separate black islands: the count must not merge them.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  const Volume v = make_volume({16, 15, 14}, [&](std::int64_t, std::int64_t, std::int64_t) { return noise(rng); });
  const Mesh mesh = extract(v, 0.8);
  const VerifyReport layered = verify_mesh(v, 0.8, mesh);
  VerifyReport full;
  {
    const FullUnionFind force;
    full = verify_mesh(v, 0.8, mesh);
  }
  EXPECT_EQ(partition_line(layered), partition_line(full));
  EXPECT_NE(partition_line(layered).find("globally "), std::string::npos);
  EXPECT_EQ(partition_line(layered).find("globally 1 true regions"), std::string::npos) << partition_line(layered);
}

}  // namespace
}  // namespace saddle::test

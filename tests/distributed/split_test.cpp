// The cut of a distributed run (src/distributed/split.hpp): z-slabs of equal estimated work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "distributed/split.hpp"

namespace saddle::distributed {
namespace {

double range_work(const std::vector<double>& work, std::int64_t a, std::int64_t b) {
  return std::accumulate(work.begin() + a, work.begin() + b, 0.0);
}

void expect_tiling(const std::vector<std::int64_t>& bounds, std::int64_t layers, int ranks) {
  ASSERT_EQ(bounds.size(), static_cast<std::size_t>(ranks) + 1);
  EXPECT_EQ(bounds.front(), 0);
  EXPECT_EQ(bounds.back(), layers);
  EXPECT_TRUE(std::is_sorted(bounds.begin(), bounds.end()));
}

TEST(DistributedSplit, UniformWorkGivesEqualLayerCounts) {
  const std::vector<double> work(12, 1.0);
  EXPECT_EQ(split_layers(work, 4), (std::vector<std::int64_t>{0, 3, 6, 9, 12}));
  EXPECT_EQ(split_layers(work, 1), (std::vector<std::int64_t>{0, 12}));
}

TEST(DistributedSplit, WorkConcentratedInFewLayersIsCutThereNotByLayerCount) {
  // 90 light layers and 10 heavy ones (a surface crossing only the top of the volume).
  std::vector<double> work(100, 1.0);
  for (std::size_t k = 90; k < 100; ++k) work[k] = 100.0;
  const std::vector<std::int64_t> b = split_layers(work, 2);
  expect_tiling(b, 100, 2);
  EXPECT_EQ(b[1], 95);  // 90 + 5 * 100 = 590 before it, nearest half of 1090
  const double total = range_work(work, 0, 100);
  const double slowest = std::max(range_work(work, 0, b[1]), range_work(work, b[1], 100));
  EXPECT_LE(slowest / (total / 2), 1.1);
}

TEST(DistributedSplit, EveryRankIsWithinOneLayerOfItsShare) {
  std::vector<double> work(1000);
  for (std::size_t k = 0; k < work.size(); ++k) work[k] = 1.0 + static_cast<double>((k * 7919) % 97);
  const double total = range_work(work, 0, 1000);
  const double heaviest = *std::max_element(work.begin(), work.end());
  for (int ranks : {2, 3, 7, 16}) {
    const std::vector<std::int64_t> b = split_layers(work, ranks);
    expect_tiling(b, 1000, ranks);
    for (int r = 0; r < ranks; ++r)
      EXPECT_LE(std::abs(range_work(work, b[static_cast<std::size_t>(r)], b[static_cast<std::size_t>(r) + 1]) - total / ranks),
                heaviest)
          << "rank " << r << " of " << ranks;
  }
}

TEST(DistributedSplit, MoreRanksThanLayersLeavesRanksEmpty) {
  const std::vector<double> work(2, 1.0);
  const std::vector<std::int64_t> b = split_layers(work, 5);
  expect_tiling(b, 2, 5);
  int nonempty = 0;
  for (int r = 0; r < 5; ++r) nonempty += b[static_cast<std::size_t>(r) + 1] > b[static_cast<std::size_t>(r)];
  EXPECT_EQ(nonempty, 2);
}

TEST(DistributedSplit, EqualSharesCoverTheLayersOnce) {
  EXPECT_EQ(equal_shares(10, 3), (std::vector<std::int64_t>{0, 3, 6, 10}));
  EXPECT_EQ(equal_shares(1, 3), (std::vector<std::int64_t>{0, 0, 0, 1}));
}

TEST(DistributedSplit, LayerWorkIsCrossedCellsPlusAWeightPerCell) {
  const std::vector<double> work = layer_work({0, 10, 3}, 32);
  EXPECT_EQ(work, (std::vector<double>{32 * kPlainCellWeight, 10 + 32 * kPlainCellWeight, 3 + 32 * kPlainCellWeight}));
}

}  // namespace
}  // namespace saddle::distributed

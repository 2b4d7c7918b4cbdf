// The cut of a distributed run (src/distributed/split.hpp): z-slabs of equal estimated work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "distributed/split.hpp"
#include "extract/pipeline.hpp"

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

// The cut of a split into parts, which every rank computes from the gathered layer counts
// (pipeline::cut_parts, the predicate run_slabs cuts one process's split with): a part takes
// the next layer while its vertices, with the next layer's edge vertices it would keep, and its
// triangles fit.
TEST(DistributedSplit, PartsTakeLayersWhileTheirVerticesAndSharedOnesFit) {
  pipeline::SlabPlan plan;
  plan.part_vertices = 10;
  // {vertices, edge vertices, triangles} per layer.
  const std::vector<pipeline::LayerTally> layers{{4, 2, 5}, {3, 2, 5}, {4, 3, 5}, {2, 1, 5}, {6, 6, 5}};
  // [0, 2): 4 + 3 + 3 shared = 10; with layer 2: 11 + 1. [2, 4): 4 + 2 + 6 shared = 12 > 10, so
  // [2, 3), [3, 4) (2 + 6 = 8; with layer 4: 8 + 0 = 8 fits).
  EXPECT_EQ(pipeline::cut_parts(plan, layers, 1.0), (std::vector<std::int64_t>{0, 2, 3}));
  plan.part_triangles = 10;  // at most two layers of 5 triangles
  EXPECT_EQ(pipeline::cut_parts(plan, layers, 1.0), (std::vector<std::int64_t>{0, 2, 3}));
  plan.part_triangles = 5;
  EXPECT_EQ(pipeline::cut_parts(plan, layers, 1.0), (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  plan.part_triangles = 0;
  plan.part_vertices = 100;
  EXPECT_EQ(pipeline::cut_parts(plan, layers, 1.0), (std::vector<std::int64_t>{0}));
}

TEST(DistributedSplit, ALayerLargerThanAPartIsTheSerialError) {
  pipeline::SlabPlan plan;
  plan.part_vertices = 7;
  const std::vector<pipeline::LayerTally> layers{{4, 2, 5}, {5, 3, 5}, {4, 3, 5}};
  try {
    (void)pipeline::cut_parts(plan, layers, 1150.0);
    FAIL() << "layer 1 (5 + 3 shared) does not fit 7";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    EXPECT_EQ(std::string(e.problem()),
              "the surface at iso 1150 has 8 vertices in cell layer 1 alone (with the 3 it shares with the next "
              "layer), more than the 7 a part may hold");
    EXPECT_EQ(std::string(e.hint()), "give --split-vertices a larger count");
  }
}

}  // namespace
}  // namespace saddle::distributed

// The min-max octree on its own (docs/algorithms.md, "The min–max octree"): a query marks
// exactly the bricks that hold a crossed cell — a cell with a corner >= t and one < t —
// found here by brute force over every cell, whatever the thread count used to build it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "accel/minmax_octree.hpp"
#include "saddle/volume.hpp"

namespace saddle {
namespace {

using accel::kBrick;
using accel::MinMaxOctree;

// Bricks (x fastest) holding at least one cell with both colours, by looking at every cell.
std::vector<std::uint8_t> crossed_bricks(const Volume& v, double t) {
  const Index3 d = v.dims();
  const Index3 b = MinMaxOctree::brick_grid(d);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(b[0] * b[1] * b[2]), 0);
  for (std::int64_t z = 0; z + 1 < d[2]; ++z)
    for (std::int64_t y = 0; y + 1 < d[1]; ++y)
      for (std::int64_t x = 0; x + 1 < d[0]; ++x) {
        bool black = false, white = false;
        for (int n = 0; n < 8; ++n) {
          const double f = v.value(v.linear_index(x + (n & 1), y + ((n >> 1) & 1), z + ((n >> 2) & 1)));
          (f >= t ? black : white) = true;
        }
        if (black && white)
          out[static_cast<std::size_t>(x / kBrick + b[0] * (y / kBrick + b[1] * (z / kBrick)))] = 1;
      }
  return out;
}

// Integer-valued noise (many ties at integer t) on a grid whose sides are not multiples of a
// brick, so partial bricks on the upper faces are covered too.
Volume tied_noise(Index3 dims, std::uint32_t seed) {
  Volume v(dims, ScalarType::i16);
  std::mt19937 rng(seed);
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) v.set_value(i, double(rng() % 7));
  return v;
}

TEST(MinMaxOctree, BrickGridCoversEveryCellWithBricksOfEightCells) {
  EXPECT_EQ(MinMaxOctree::brick_grid({2, 2, 2}), (Index3{1, 1, 1}));
  EXPECT_EQ(MinMaxOctree::brick_grid({9, 9, 9}), (Index3{1, 1, 1}));
  EXPECT_EQ(MinMaxOctree::brick_grid({10, 17, 18}), (Index3{2, 2, 3}));
  EXPECT_EQ(kBrick, 8);
}

TEST(MinMaxOctree, QueryMarksExactlyTheBricksHoldingACrossedCell) {
  const Volume v = tied_noise({37, 20, 26}, 5);
  for (int threads : {1, 2, 0}) {
    const MinMaxOctree octree(v, threads);
    ASSERT_EQ(octree.bricks(), MinMaxOctree::brick_grid(v.dims()));
    for (double t : {-1.0, 0.0, 0.5, 3.0, 6.0, 6.5}) {
      std::vector<std::uint8_t> active;
      const std::uint64_t marked = octree.query(t, active);
      const std::vector<std::uint8_t> truth = crossed_bricks(v, t);
      EXPECT_EQ(active, truth) << "t " << t << ", threads " << threads;
      EXPECT_EQ(marked, static_cast<std::uint64_t>(std::count(truth.begin(), truth.end(), 1))) << "t " << t;
    }
  }
}

TEST(MinMaxOctree, SmoothFieldMarksOnlyBricksNearTheSurface) {
  // A plane z = 20.5: only the bricks of the cell layer z = 20 hold crossed cells.
  Volume v({33, 33, 41}, ScalarType::f32);
  for (std::int64_t z = 0; z < 41; ++z)
    for (std::int64_t y = 0; y < 33; ++y)
      for (std::int64_t x = 0; x < 33; ++x) v.set_value(v.linear_index(x, y, z), 20.5 - double(z));
  const MinMaxOctree octree(v, 1);
  std::vector<std::uint8_t> active;
  EXPECT_EQ(octree.query(0.0, active), 4u * 4u);
  EXPECT_EQ(active, crossed_bricks(v, 0.0));
}

}  // namespace
}  // namespace saddle

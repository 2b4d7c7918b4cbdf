// The brick lists of an octree query (accel::CellRows from MinMaxOctree::cell_rows) are built
// anew for every threshold; their large arrays come from the store of freed blocks
// (saddle/mesh.hpp), so that a further threshold writes them into memory the previous query
// already touched instead of fresh pages (one page fault each, dear on virtual machines).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "accel/minmax_octree.hpp"
#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"
#include "sanitized.hpp"

namespace saddle {
namespace {

using test::kSanitizedBuild;

// 3 x 2050 x 1026 samples: 257 x 129 brick rows, whose list offsets (8 bytes each) are 259 KiB,
// above detail::kReusedBlockBytes, and nearly every brick of them marked (16 bytes each).
Volume waves() {
  Volume v(Index3{3, 2050, 1026}, ScalarType::u8);
  std::uint8_t* p = v.data<std::uint8_t>();
  for (std::int64_t k = 0; k < 1026; ++k)
    for (std::int64_t j = 0; j < 2050; ++j)
      for (std::int64_t i = 0; i < 3; ++i)
        *p++ = static_cast<std::uint8_t>(100.0 + 40.0 * (std::sin(0.7 * static_cast<double>(i)) +
                                                          std::cos(0.05 * static_cast<double>(j)) +
                                                          std::sin(0.3 * static_cast<double>(k))) / 3.0);
  return v;
}

bool same_rows(const accel::CellRows& a, const accel::CellRows& b, const Index3& dims) {
  const Index3 grid = accel::CellRows::brick_grid(dims);
  for (std::int64_t k = 0; k + 1 < dims[2]; ++k)
    for (std::int64_t j = 0; j + 1 < dims[1]; ++j)
      for (std::int64_t bx = 0; bx < grid[0]; ++bx)
        if (a.visits(bx, j, k) != b.visits(bx, j, k)) return false;
  return true;
}

TEST(OctreeQueryRows, AFurtherThresholdTakesTheBlocksThePreviousQueryFreed) {
  if (kSanitizedBuild) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  const Volume v = waves();
  const accel::MinMaxOctree octree(v, 1);
  detail::release_stored_blocks();
  const accel::CellRows first = octree.cell_rows(100.25);
  {
    const accel::CellRows query = octree.cell_rows(100.25);
    EXPECT_TRUE(same_rows(first, query, v.dims()));
  }
  const std::size_t freed = detail::stored_blocks();
  EXPECT_GE(freed, 1u);  // at least the brick rows' offsets went back to the store
  const accel::CellRows again = octree.cell_rows(100.25);
  EXPECT_EQ(detail::stored_blocks(), 0u);  // and the next query took them back: no fresh pages
  EXPECT_TRUE(same_rows(first, again, v.dims()));
  EXPECT_EQ(first.visited_cells(), again.visited_cells());
  EXPECT_GT(first.visited_cells(), 0u);
}

}  // namespace
}  // namespace saddle

// The row lists of an octree query (accel::CellRows from MinMaxOctree::cell_rows) are built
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

// 10 x 1024 x 80 samples: the per-row offsets of a query (one 32-bit entry per cell row,
// 79 x 1024) are 316 KiB, above detail::kReusedBlockBytes.
Volume waves() {
  Volume v(Index3{10, 1024, 80}, ScalarType::f32);
  float* p = v.data<float>();
  for (std::int64_t k = 0; k < 80; ++k)
    for (std::int64_t j = 0; j < 1024; ++j)
      for (std::int64_t i = 0; i < 10; ++i)
        *p++ = static_cast<float>(std::sin(0.7 * static_cast<double>(i)) + std::cos(0.05 * static_cast<double>(j)) +
                                  std::sin(0.3 * static_cast<double>(k)));
  return v;
}

bool same_rows(const accel::CellRows& a, const accel::CellRows& b, const Index3& dims) {
  for (std::int64_t k = 0; k + 1 < dims[2]; ++k)
    for (std::int64_t j = 0; j + 1 < dims[1]; ++j) {
      if (a.last(j, k) - a.first(j, k) != b.last(j, k) - b.first(j, k)) return false;
      for (std::int64_t s = 0; s < a.last(j, k) - a.first(j, k); ++s)
        if (!(a.first(j, k)[s] == b.first(j, k)[s])) return false;
    }
  return true;
}

TEST(OctreeQueryRows, AFurtherThresholdTakesTheBlocksThePreviousQueryFreed) {
  if (kSanitizedBuild) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  const Volume v = waves();
  const accel::MinMaxOctree octree(v, 1);
  detail::release_stored_blocks();
  const accel::CellRows first = octree.cell_rows(0.25);
  {
    const accel::CellRows query = octree.cell_rows(0.25);
    EXPECT_TRUE(same_rows(first, query, v.dims()));
  }
  const std::size_t freed = detail::stored_blocks();
  EXPECT_GE(freed, 1u);  // at least the per-row offsets went back to the store
  const accel::CellRows again = octree.cell_rows(0.25);
  EXPECT_EQ(detail::stored_blocks(), 0u);  // and the next query took them back: no fresh pages
  EXPECT_TRUE(same_rows(first, again, v.dims()));
  EXPECT_EQ(first.visited_cells(), again.visited_cells());
  EXPECT_GT(first.visited_cells(), 0u);
}

}  // namespace
}  // namespace saddle

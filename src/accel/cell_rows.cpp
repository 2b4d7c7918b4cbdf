#include "accel/cell_rows.hpp"

#include <algorithm>

namespace saddle::accel {

namespace {
// Brick rows: kBrick = 2^3 cell rows each.
constexpr int kBrickShift = 3;
static_assert(kBrick == 1 << kBrickShift);
// Every cell row of a brick.
constexpr std::uint64_t kAllRows = ~std::uint64_t{0};
static_assert(kBrick * kBrick == 64);
}  // namespace

Index3 CellRows::brick_grid(const Index3& dims) {
  Index3 b{};
  for (std::size_t a = 0; a < 3; ++a) b[a] = (dims[a] - 1 + kBrick - 1) / kBrick;
  return b;
}

CellRows::CellRows(const Index3& dims, bool whole) : dims_(dims), grid_y_(brick_grid(dims)[1]), whole_(whole) {
  if (whole) return;  // no lists
  const Index3 b = brick_grid(dims);
  first_.reserve(static_cast<std::size_t>(std::max<std::int64_t>(b[1] * b[2], 0)) + 1);
  first_.push_back(0);
}

CellRows CellRows::all(const Index3& dims) {
  CellRows rows(dims, true);
  const Index3 b = brick_grid(dims);
  rows.visited_bricks_ = static_cast<std::uint64_t>(b[0] * b[1] * b[2]);
  return rows;
}

CellRows CellRows::bricks(const Index3& dims, const std::vector<std::uint8_t>& active) {
  CellRows rows(dims);
  const Index3 b = brick_grid(dims);
  std::uint64_t visited = 0;
  for (std::int64_t g = 0; g < b[1] * b[2]; ++g) {
    const auto base = static_cast<std::size_t>(b[0] * g);
    for (std::int64_t bx = 0; bx < b[0]; ++bx)
      if (active[base + static_cast<std::size_t>(bx)]) {
        rows.add(static_cast<std::int32_t>(bx), kAllRows);
        ++visited;
      }
    rows.close_brick_row();
  }
  rows.visited_bricks_ = visited;
  return rows;
}

bool CellRows::visits(std::int64_t bx, std::int64_t j, std::int64_t k) const noexcept {
  if (whole_) return true;
  const int bit = row_bit(j, k);
  for (const MarkedBrick* m = begin(j, k); m != end(j, k); ++m)
    if (m->bx == bx) return (m->rows >> bit & 1) != 0;
  return false;
}

std::uint64_t CellRows::visited_cells() const {
  const std::int64_t cells_x = dims_[0] - 1;
  if (whole_) return static_cast<std::uint64_t>(cells_x * (dims_[1] - 1) * (dims_[2] - 1));
  std::uint64_t n = 0;
  for (std::int64_t k = 0; k + 1 < dims_[2]; ++k)
    for (std::int64_t j = 0; j + 1 < dims_[1]; ++j) {
      const int bit = row_bit(j, k);
      for (const MarkedBrick* m = begin(j, k); m != end(j, k); ++m)
        if (m->rows >> bit & 1)
          n += static_cast<std::uint64_t>(std::min<std::int64_t>(kBrick, cells_x - m->bx * kBrick));
    }
  return n;
}

}  // namespace saddle::accel

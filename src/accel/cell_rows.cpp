#include "accel/cell_rows.hpp"

#include <algorithm>

namespace saddle::accel {

namespace {
// Shift that sends every row and layer to group 0 (indices stay below 2^62).
constexpr int kOneGroup = 62;
// Brick rows: kBrick = 2^3 cell rows each.
constexpr int kBrickShift = 3;
static_assert(kBrick == 1 << kBrickShift);
}  // namespace

Index3 CellRows::brick_grid(const Index3& dims) {
  Index3 b{};
  for (std::size_t a = 0; a < 3; ++a) b[a] = (dims[a] - 1 + kBrick - 1) / kBrick;
  return b;
}

CellRows::CellRows(const Index3& dims, int shift)
    : dims_(dims), shift_(shift), groups_y_(static_cast<std::size_t>(((dims[1] - 2) >> shift) + 1)) {
  const auto layers = static_cast<std::size_t>(((dims[2] - 2) >> shift) + 1);
  bases_.reserve(layers);
  offsets_.reserve(layers * (groups_y_ + 1));
}

CellRows CellRows::all(const Index3& dims) {
  CellRows rows(dims, kOneGroup);
  const Index3 b = brick_grid(dims);
  rows.open_layer();
  rows.open_row();
  rows.spans_.push_back({0, static_cast<std::int32_t>(b[0])});
  rows.close_layer();
  rows.visited_bricks_ = static_cast<std::uint64_t>(b[0] * b[1] * b[2]);
  return rows;
}

CellRows CellRows::bricks(const Index3& dims, const std::vector<std::uint8_t>& active) {
  CellRows rows(dims, kBrickShift);
  const Index3 b = brick_grid(dims);
  std::uint64_t visited = 0;
  for (std::int64_t bz = 0; bz < b[2]; ++bz) {
    rows.open_layer();
    for (std::int64_t by = 0; by < b[1]; ++by) {
      rows.open_row();
      const auto base = static_cast<std::size_t>(b[0] * (by + b[1] * bz));
      for (std::int64_t bx = 0; bx < b[0]; ++bx)
        if (active[base + static_cast<std::size_t>(bx)]) {
          rows.add(static_cast<std::int32_t>(bx));
          ++visited;
        }
    }
    rows.close_layer();
  }
  rows.visited_bricks_ = visited;
  return rows;
}

std::uint64_t CellRows::visited_cells() const {
  std::uint64_t n = 0;
  const std::int64_t cells_x = dims_[0] - 1;
  for (std::int64_t k = 0; k + 1 < dims_[2]; ++k)
    for (std::int64_t j = 0; j + 1 < dims_[1]; ++j)
      for (const BrickSpan* s = first(j, k); s != last(j, k); ++s)
        n += static_cast<std::uint64_t>(std::min<std::int64_t>(s->end * kBrick, cells_x) - s->begin * kBrick);
  return n;
}

}  // namespace saddle::accel

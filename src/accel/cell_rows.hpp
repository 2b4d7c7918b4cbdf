// Which cells an extraction pass visits: for every cell row (the cells (i, j, k) of one j and
// k), the bricks along x to scan, in increasing x. A plain scan gives every row every brick
// (whole()); otherwise each brick row (the kBrick x kBrick cell rows of one brick in y and z)
// lists its marked bricks, each with a mask of the cell rows of it to visit: bit
// jj + kBrick kk for cell row (kBrick by + jj, kBrick bz + kk). The octree's row summary gives
// those masks (only the rows whose codes bracket the threshold's); a list of bricks alone
// gives every row of each. The lists cost 16 bytes per marked brick, whatever the rows kept,
// and building them is one pass over the marked bricks (no per-row lists to transpose).
#pragma once

#include <cstdint>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle::accel {

constexpr std::int64_t kBrick = 8;

// A marked brick of a brick row: its x index and the cell rows of it to visit.
struct MarkedBrick {
  std::int32_t bx;
  std::uint64_t rows;
};

class CellRows {
 public:
  // Brick grid for a volume, without building anything: enough bricks of kBrick cells per
  // axis to cover its cells.
  static Index3 brick_grid(const Index3& dims);

  // Every cell (a plain scan).
  static CellRows all(const Index3& dims);
  // The bricks marked in `active` (size brick count, x fastest), every cell row of each.
  static CellRows bricks(const Index3& dims, const std::vector<std::uint8_t>& active);

  // Every cell row visits every brick (no lists).
  bool whole() const noexcept { return whole_; }
  // The marked bricks of the brick row holding cell row (j, k), in increasing x: [begin, end).
  // Only when !whole().
  const MarkedBrick* begin(std::int64_t j, std::int64_t k) const noexcept {
    return bricks_.data() + first_[group(j, k)];
  }
  const MarkedBrick* end(std::int64_t j, std::int64_t k) const noexcept {
    return bricks_.data() + first_[group(j, k) + 1];
  }
  // The bit of cell row (j, k) in MarkedBrick::rows.
  static int row_bit(std::int64_t j, std::int64_t k) noexcept {
    return static_cast<int>((j & (kBrick - 1)) + kBrick * (k & (kBrick - 1)));
  }
  // Whether cell row (j, k) visits brick bx.
  bool visits(std::int64_t bx, std::int64_t j, std::int64_t k) const noexcept;

  // Bricks with at least one visited cell row.
  std::uint64_t visited_bricks() const noexcept { return visited_bricks_; }
  // Cells the rows visit (cells past the volume's upper faces not counted).
  std::uint64_t visited_cells() const;
  const Index3& dims() const noexcept { return dims_; }
  std::uint64_t bytes() const noexcept {
    return bricks_.size() * sizeof(MarkedBrick) + first_.size() * sizeof(std::uint64_t);
  }

  // Construction, brick row by brick row in (bz, by) order: add its marked bricks in
  // increasing x, then close it.
  explicit CellRows(const Index3& dims, bool whole = false);
  // Room for `n` marked bricks, so that adding them never copies the ones already added.
  void reserve(std::size_t n) { bricks_.reserve(n); }
  void add(std::int32_t bx, std::uint64_t rows) { bricks_.push_back({bx, rows}); }
  void close_brick_row() { first_.push_back(bricks_.size()); }
  void set_visited_bricks(std::uint64_t n) noexcept { visited_bricks_ = n; }

 private:
  std::size_t group(std::int64_t j, std::int64_t k) const noexcept {
    return static_cast<std::size_t>((j >> 3) + grid_y_ * (k >> 3));
  }
  Index3 dims_;
  std::int64_t grid_y_;  // brick rows along y
  bool whole_ = false;
  // Per brick row g, its marked bricks are bricks_[first_[g] .. first_[g + 1]). Both arrays
  // are built anew for every threshold; in Buffers, their large blocks come from the store
  // of freed blocks (detail::allocate_block) instead of fresh pages, which cost a page fault
  // each (about 14 us on a virtual machine).
  Buffer<std::uint64_t> first_;
  Buffer<MarkedBrick> bricks_;
  std::uint64_t visited_bricks_ = 0;
};

}  // namespace saddle::accel

// Which cells an extraction pass visits: for every cell row (the cells (i, j, k) of one j and
// k), the ranges of bricks along x to scan, in increasing x. A plain scan gives every row the
// whole width; the min-max octree gives the bricks it lets through (one list per brick row,
// which all eight cell rows of it share) or, with its row summary, the bricks whose cell row
// may hold a crossed cell (one list per cell row). The lists are stored once per group of
// rows: cell row (j, k) reads group (j >> shift, k >> shift), so the three cases cost what
// they need (one list, one per brick row, one per cell row).
#pragma once

#include <cstdint>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle::accel {

constexpr std::int64_t kBrick = 8;

// Brick x range [begin, end) of one cell row.
struct BrickSpan {
  std::int32_t begin, end;
  bool operator==(const BrickSpan&) const = default;
};

class CellRows {
 public:
  // Brick grid for a volume, without building anything: enough bricks of kBrick cells per
  // axis to cover its cells.
  static Index3 brick_grid(const Index3& dims);

  // Every cell (a plain scan).
  static CellRows all(const Index3& dims);
  // The bricks marked in `active` (size brick count, x fastest).
  static CellRows bricks(const Index3& dims, const std::vector<std::uint8_t>& active);

  // The spans of cell row (j, k): [first, last).
  const BrickSpan* first(std::int64_t j, std::int64_t k) const noexcept {
    const auto layer = static_cast<std::size_t>(k >> shift_);
    const auto at = layer * (groups_y_ + 1) + static_cast<std::size_t>(j >> shift_);
    return spans_.data() + bases_[layer] + offsets_[at];
  }
  const BrickSpan* last(std::int64_t j, std::int64_t k) const noexcept {
    const auto layer = static_cast<std::size_t>(k >> shift_);
    const auto at = layer * (groups_y_ + 1) + static_cast<std::size_t>(j >> shift_) + 1;
    return spans_.data() + bases_[layer] + offsets_[at];
  }

  // Bricks with at least one visited cell row.
  std::uint64_t visited_bricks() const noexcept { return visited_bricks_; }
  // Cells the spans cover (cells past the volume's upper faces not counted).
  std::uint64_t visited_cells() const;
  const Index3& dims() const noexcept { return dims_; }
  std::uint64_t bytes() const noexcept {
    return spans_.size() * sizeof(BrickSpan) + offsets_.size() * sizeof(std::uint32_t) +
           bases_.size() * sizeof(std::uint64_t);
  }

  // Construction, group by group in (k, j) order: open a layer of groups, then a row, then
  // add its bricks in increasing x (adjacent ones merge into one span).
  CellRows(const Index3& dims, int shift);
  // Room for `n` spans, so that adding them never copies the ones already added.
  void reserve_spans(std::size_t n) { spans_.reserve(n); }
  void open_layer() { bases_.push_back(spans_.size()); }
  void open_row() { offsets_.push_back(static_cast<std::uint32_t>(spans_.size() - bases_.back())); }
  void open_rows(std::int64_t n) {  // n rows without spans
    offsets_.insert(offsets_.end(), static_cast<std::size_t>(n), static_cast<std::uint32_t>(spans_.size() - bases_.back()));
  }
  void add(std::int32_t bx) {
    if (spans_.size() - bases_.back() > offsets_.back() && spans_.back().end == bx) ++spans_.back().end;
    else spans_.push_back({bx, bx + 1});
  }
  void close_layer() { open_row(); }
  void set_visited_bricks(std::uint64_t n) noexcept { visited_bricks_ = n; }

 private:
  Index3 dims_;
  int shift_;
  std::size_t groups_y_;
  // Per layer of groups, the first span; per group, its first span relative to that (a
  // layer's spans fit 32 bits: a layer has at most 2^32 cells), and one end per layer. The
  // per-row arrays of an octree query are megabytes at 512³ and built anew for every
  // threshold: in Buffers their blocks come from the store of freed blocks
  // (detail::allocate_block) instead of fresh pages, which cost a page fault each (1,100 per
  // query at sphere 512³ with glibc's defaults, about 14 us each on a virtual machine).
  std::vector<std::uint64_t> bases_;
  Buffer<std::uint32_t> offsets_;
  Buffer<BrickSpan> spans_;
  std::uint64_t visited_bricks_ = 0;
};

}  // namespace saddle::accel

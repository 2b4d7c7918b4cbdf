// Min-max octree over bricks of cells (Wilhelms & Van Gelder, "Octrees for faster isosurface
// generation", 1990; docs/algorithms.md, "The min–max octree"), with a row summary inside
// each brick.
//
// Level 0 holds, for each brick of kBrick^3 cells, the minimum and maximum of the samples at
// its corners (kBrick+1 per axis, so bricks overlap by one sample). Each level above halves
// the brick grid. A query for t descends only into nodes whose range can contain a crossed
// cell (min < t <= max), so its cost follows the number of crossed bricks, not the volume.
//
// Inside a brick, each of its kBrick^2 cell rows (kBrick cells along x: the unit the
// pipeline's row loops colour) keeps the range of the samples at its cells' corners, as two
// 8-bit codes on the brick's range (code(v) = floor(255 (v - min) / (max - min)), monotone
// in v). A row with a crossed cell has a corner < t and one >= t, so its codes bracket
// code(t); a row whose codes do not is skipped. The codes only ever keep a row that could be
// skipped (never the other way round), so the mesh stays the plain scan's; they cost 2 bytes
// per 8 cells.
#pragma once

#include <cstdint>
#include <vector>

#include "accel/cell_rows.hpp"
#include "saddle/mesh.hpp"
#include "saddle/progress.hpp"
#include "saddle/volume.hpp"

namespace saddle::accel {

class MinMaxOctree {
 public:
  MinMaxOctree() = default;
  // One pass over the samples (parallel over brick layers with `threads`, 0 = all), read
  // through the view's strides, each sample row once per brick layer it borders. With `poll`, reports fractions from `begin` to `end` between
  // brick layers and throws Error(cancelled) when it asks to stop.
  MinMaxOctree(const VolumeView& volume, int threads, ProgressPoll* poll = nullptr, double begin = 0.0,
               double end = 1.0);
  MinMaxOctree(const Volume& volume, int threads) : MinMaxOctree(volume.view(), threads) {}

  const Index3& bricks() const noexcept { return bricks_; }  // brick grid size per axis
  std::uint64_t brick_count() const noexcept;
  std::uint64_t bytes() const noexcept;

  // Marks in `active` (size brick_count(), x fastest) the bricks that may hold a cell with
  // corners on both sides of t; returns how many.
  std::uint64_t query(double t, std::vector<std::uint8_t>& active) const;

  // The cells the pipeline visits for t: in the bricks query() marks, the cell rows whose
  // codes bracket t's.
  CellRows cell_rows(double t) const;

  // Brick grid for a volume, without building anything (a plain scan marks all bricks).
  static Index3 brick_grid(const Index3& dims) { return CellRows::brick_grid(dims); }

  // Bytes per brick of the row summary: two codes for each of its kBrick^2 cell rows.
  static constexpr std::size_t kRowBytes = 2 * kBrick * kBrick;

 private:
  struct Level {
    Index3 size{0, 0, 0};
    std::vector<double> lo, hi;
  };
  void descend(std::size_t level, std::int64_t x, std::int64_t y, std::int64_t z, double t,
               std::vector<std::uint8_t>& active, std::uint64_t& count) const;
  Index3 dims_{0, 0, 0};
  Index3 bricks_{0, 0, 0};
  std::vector<Level> levels_;  // levels_[0] = bricks
  // kRowBytes per brick (x fastest): for cell row jj + kBrick kk of the brick, the codes of
  // its minimum and maximum at 2 (jj + kBrick kk) and the byte after. Rows past the volume's
  // upper faces hold (255, 0), which brackets no code. Every byte is written by the build
  // (in parallel, which also spreads the first touch of its pages), so none is zeroed first.
  Buffer<std::uint8_t> rows_;
};

}  // namespace saddle::accel

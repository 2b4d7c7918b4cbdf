// Min-max octree over bricks of cells (Wilhelms & Van Gelder, "Octrees for faster isosurface
// generation", 1990; docs/algorithms.md, "The min–max octree").
//
// Level 0 holds, for each brick of kBrick^3 cells, the minimum and maximum of the samples at
// its corners (kBrick+1 per axis, so bricks overlap by one sample). Each level above halves
// the brick grid. A query for t descends only into nodes whose range can contain a crossed
// cell (min < t <= max), so its cost follows the number of crossed bricks, not the volume.
#pragma once

#include <cstdint>
#include <vector>

#include "saddle/progress.hpp"
#include "saddle/volume.hpp"

namespace saddle::accel {

constexpr std::int64_t kBrick = 8;

class MinMaxOctree {
 public:
  MinMaxOctree() = default;
  // One pass over the samples (parallel over brick layers with `threads`, 0 = all), read
  // through the view's strides. With `poll`, reports fractions from `begin` to `end` between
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

  // Brick grid for a volume, without building anything (a plain scan marks all bricks).
  static Index3 brick_grid(const Index3& dims);

 private:
  struct Level {
    Index3 size{0, 0, 0};
    std::vector<double> lo, hi;
  };
  void descend(std::size_t level, std::int64_t x, std::int64_t y, std::int64_t z, double t,
               std::vector<std::uint8_t>& active, std::uint64_t& count) const;
  Index3 bricks_{0, 0, 0};
  std::vector<Level> levels_;  // levels_[0] = bricks
};

}  // namespace saddle::accel

#include "accel/minmax_octree.hpp"

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <limits>

#include "core/arenas.hpp"
#include "core/dispatch.hpp"

namespace saddle::accel {

Index3 MinMaxOctree::brick_grid(const Index3& dims) {
  Index3 b{};
  for (int a = 0; a < 3; ++a) b[static_cast<std::size_t>(a)] = (dims[static_cast<std::size_t>(a)] - 1 + kBrick - 1) / kBrick;
  return b;
}

std::uint64_t MinMaxOctree::brick_count() const noexcept {
  return static_cast<std::uint64_t>(bricks_[0] * bricks_[1] * bricks_[2]);
}

std::uint64_t MinMaxOctree::bytes() const noexcept {
  std::uint64_t n = 0;
  for (const auto& l : levels_) n += (l.lo.size() + l.hi.size()) * sizeof(double);
  return n;
}

MinMaxOctree::MinMaxOctree(const VolumeView& volume, int threads, ProgressPoll* poll, double begin, double end) {
  const Index3 dims = volume.dims;
  bricks_ = brick_grid(dims);
  Level base;
  base.size = bricks_;
  const auto nb = static_cast<std::size_t>(bricks_[0] * bricks_[1] * bricks_[2]);
  base.lo.assign(nb, 0.0);
  base.hi.assign(nb, 0.0);
  // Never more workers than hardware threads, as in the pipeline: TBB would cap them anyway and
  // say so on stderr. (accel may not use extract, so the two-line rule is not shared.)
  const int hardware = tbb::info::default_concurrency();
  ArenaLease arena(threads > 0 ? std::min(threads, hardware) : hardware);
  std::atomic<std::int64_t> done{0};
  dispatch_scalar(volume.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const T* data = reinterpret_cast<const T*>(volume.data);
    const std::int64_t sx = volume.strides[0], sy = volume.strides[1], sz = volume.strides[2];
    arena.execute([&] {
      tbb::parallel_for(std::int64_t{0}, bricks_[2], [&](std::int64_t bz) {
        if (poll && poll->stopped()) return;
        const std::int64_t z0 = bz * kBrick, z1 = std::min(z0 + kBrick, dims[2] - 1);
        for (std::int64_t by = 0; by < bricks_[1]; ++by) {
          const std::int64_t y0 = by * kBrick, y1 = std::min(y0 + kBrick, dims[1] - 1);
          for (std::int64_t bx = 0; bx < bricks_[0]; ++bx) {
            const std::int64_t x0 = bx * kBrick, x1 = std::min(x0 + kBrick, dims[0] - 1);
            T lo = data[x0 * sx + y0 * sy + z0 * sz], hi = lo;
            for (std::int64_t z = z0; z <= z1; ++z)
              for (std::int64_t y = y0; y <= y1; ++y) {
                const T* row = data + (y * sy + z * sz);
                if (sx == 1) {
                  for (std::int64_t x = x0; x <= x1; ++x) {
                    lo = std::min(lo, row[x]);
                    hi = std::max(hi, row[x]);
                  }
                } else {
                  for (std::int64_t x = x0; x <= x1; ++x) {
                    lo = std::min(lo, row[x * sx]);
                    hi = std::max(hi, row[x * sx]);
                  }
                }
              }
            const auto b = static_cast<std::size_t>(bx + bricks_[0] * (by + bricks_[1] * bz));
            base.lo[b] = static_cast<double>(lo);
            base.hi[b] = static_cast<double>(hi);
          }
        }
        const std::int64_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
        // Below `end` until the whole build is done (the caller reports `end` itself).
        if (poll) poll->poll(begin + (end - begin) * static_cast<double>(d) / static_cast<double>(bricks_[2] + 1));
      });
    });
  });
  if (poll) poll->throw_if_stopped("volume");
  levels_.push_back(std::move(base));
  while (levels_.back().size[0] > 1 || levels_.back().size[1] > 1 || levels_.back().size[2] > 1) {
    const Level& child = levels_.back();
    Level up;
    for (int a = 0; a < 3; ++a) up.size[static_cast<std::size_t>(a)] = (child.size[static_cast<std::size_t>(a)] + 1) / 2;
    const auto n = static_cast<std::size_t>(up.size[0] * up.size[1] * up.size[2]);
    up.lo.assign(n, std::numeric_limits<double>::infinity());
    up.hi.assign(n, -std::numeric_limits<double>::infinity());
    for (std::int64_t z = 0; z < child.size[2]; ++z)
      for (std::int64_t y = 0; y < child.size[1]; ++y)
        for (std::int64_t x = 0; x < child.size[0]; ++x) {
          const auto c = static_cast<std::size_t>(x + child.size[0] * (y + child.size[1] * z));
          const auto p = static_cast<std::size_t>(x / 2 + up.size[0] * (y / 2 + up.size[1] * (z / 2)));
          up.lo[p] = std::min(up.lo[p], child.lo[c]);
          up.hi[p] = std::max(up.hi[p], child.hi[c]);
        }
    levels_.push_back(std::move(up));
  }
}

void MinMaxOctree::descend(std::size_t level, std::int64_t x, std::int64_t y, std::int64_t z, double t,
                           std::vector<std::uint8_t>& active, std::uint64_t& count) const {
  const Level& l = levels_[level];
  if (x >= l.size[0] || y >= l.size[1] || z >= l.size[2]) return;
  const auto i = static_cast<std::size_t>(x + l.size[0] * (y + l.size[1] * z));
  // A crossed cell needs a black corner (>= t) and a white one (< t).
  if (!(l.lo[i] < t && l.hi[i] >= t)) return;
  if (level == 0) {
    active[i] = 1;
    ++count;
    return;
  }
  for (int c = 0; c < 8; ++c)
    descend(level - 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1), t, active, count);
}

std::uint64_t MinMaxOctree::query(double t, std::vector<std::uint8_t>& active) const {
  active.assign(static_cast<std::size_t>(brick_count()), 0);
  std::uint64_t count = 0;
  if (!levels_.empty()) descend(levels_.size() - 1, 0, 0, 0, t, active, count);
  return count;
}

}  // namespace saddle::accel

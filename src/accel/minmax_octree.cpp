#include "accel/minmax_octree.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstring>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/arenas.hpp"
#include "core/dispatch.hpp"

namespace saddle::accel {

namespace {

// The code of v on a brick's range starting at lo: (v - lo) scale, clamped to [0, 255] and
// rounded down. Each step (the subtraction, the product, the clamps, the cut) is monotone
// non-decreasing in v, so a <= t <= b gives code(a) <= code(t) <= code(b) whatever the
// rounding. Scale 0 (a range too wide or too narrow for a finite scale) codes everything 0,
// so every row is kept; max(0, NaN) is 0, which covers an infinite difference times 0.
inline std::uint8_t code(double v, double lo, double scale) {
  const double x = std::min(std::max(0.0, (v - lo) * scale), 255.0);
  return static_cast<std::uint8_t>(static_cast<int>(x));
}
inline double code_scale(double lo, double hi) {
  const double s = 255.0 / (hi - lo);
  return s > 0.0 && s < std::numeric_limits<double>::infinity() ? s : 0.0;
}

// The cell rows of a brick whose codes (kRowBytes: minimum and maximum code of each row)
// bracket code c: bit r for row r when codes[2 r] <= c <= codes[2 r + 1].
inline std::uint64_t bracketing_rows(const std::uint8_t* codes, std::uint8_t c) {
  std::uint64_t bits = 0;
#if defined(__SSE2__)
  // Eight rows a step: bytes <= c and >= c by unsigned maxima, the minimum's test at the even
  // bytes and the maximum's at the odd ones, then the even bits gathered into eight.
  const __m128i cv = _mm_set1_epi8(static_cast<char>(c));
  for (int q = 0; q < 8; ++q) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(codes + 16 * q));
    const __m128i m = _mm_max_epu8(v, cv);
    const auto le = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(m, cv)));
    const auto ge = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(m, v)));
    unsigned x = le & ge >> 1 & 0x5555u;
    x = (x | x >> 1) & 0x3333u;
    x = (x | x >> 2) & 0x0F0Fu;
    x = (x | x >> 4) & 0x00FFu;
    bits |= std::uint64_t{x} << (8 * q);
  }
#else
  for (int r = 0; r < 64; ++r) bits |= std::uint64_t{codes[2 * r] <= c && c <= codes[2 * r + 1]} << r;
#endif
  return bits;
}

// Per worker, reused across brick layers: the ranges of the sample-row segments of two point
// layers, and the ranges of the cell rows of one brick layer.
template <class T>
struct BuildScratch {
  std::vector<T> seg_lo[2], seg_hi[2];  // [y * bricks_x + bx]
  std::vector<T> row_lo, row_hi;        // [(kk * (ny - 1) + j) * bricks_x + bx]
  std::vector<T> acc_lo, acc_hi;        // [bx]
  std::vector<double> lo, scale;        // [bx]: the code of each brick of a brick row
};

// Minimum and maximum of samples [x0, x1] of a row.
template <class T>
inline void segment_range(const T* row, std::int64_t sx, std::int64_t x0, std::int64_t x1, T& lo, T& hi) {
  T l = row[x0 * sx], h = l;
  for (std::int64_t x = x0 + 1; x <= x1; ++x) {
    l = std::min(l, row[x * sx]);
    h = std::max(h, row[x * sx]);
  }
  lo = l;
  hi = h;
}

}  // namespace

std::uint64_t MinMaxOctree::brick_count() const noexcept {
  return static_cast<std::uint64_t>(bricks_[0] * bricks_[1] * bricks_[2]);
}

std::uint64_t MinMaxOctree::bytes() const noexcept {
  std::uint64_t n = rows_.size();
  for (const auto& l : levels_) n += (l.lo.size() + l.hi.size()) * sizeof(double);
  return n;
}

// Per brick layer, each sample row of its point layers is cut into segments of kBrick + 1
// samples (one per brick along x, sharing its end sample with the next), read once; a cell
// row's range joins the four segments at its cells' corners, a brick's range its cell rows'.
// Only the layer shared with the next brick layer is read twice.
MinMaxOctree::MinMaxOctree(const VolumeView& volume, int threads, ProgressPoll* poll, double begin, double end) {
  const Index3 dims = volume.dims;
  dims_ = dims;
  bricks_ = brick_grid(dims);
  Level base;
  base.size = bricks_;
  const auto nb = static_cast<std::size_t>(bricks_[0] * bricks_[1] * bricks_[2]);
  base.lo.assign(nb, 0.0);
  base.hi.assign(nb, 0.0);
  rows_.resize(nb * kRowBytes);
  // Never more workers than hardware threads, as in the pipeline: TBB would cap them anyway and
  // say so on stderr. (accel may not use extract, so the two-line rule is not shared.)
  const int hardware = tbb::info::default_concurrency();
  ArenaLease arena(threads > 0 ? std::min(threads, hardware) : hardware);
  std::atomic<std::int64_t> done{0};
  dispatch_scalar(volume.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const T* data = reinterpret_cast<const T*>(volume.data);
    const std::int64_t sx = volume.strides[0], sy = volume.strides[1], sz = volume.strides[2];
    const std::int64_t nx = dims[0], ny = dims[1], nz = dims[2];
    const std::int64_t nbx = bricks_[0], nby = bricks_[1];
    const auto seg_size = static_cast<std::size_t>(ny * nbx);
    const auto layer_rows = static_cast<std::size_t>((ny - 1) * nbx);
    // Bricks along x whose segment is a whole kBrick + 1 samples.
    const std::int64_t whole = (nx - 1) / kBrick;
    tbb::enumerable_thread_specific<BuildScratch<T>> scratches;
    arena.execute([&] {
      tbb::parallel_for(std::int64_t{0}, bricks_[2], [&](std::int64_t bz) {
        if (poll && poll->stopped()) return;
        BuildScratch<T>& sc = scratches.local();
        for (int p = 0; p < 2; ++p) {
          sc.seg_lo[p].resize(seg_size);
          sc.seg_hi[p].resize(seg_size);
        }
        sc.row_lo.resize(static_cast<std::size_t>(kBrick) * layer_rows);
        sc.row_hi.resize(static_cast<std::size_t>(kBrick) * layer_rows);
        sc.acc_lo.resize(static_cast<std::size_t>(nbx));
        sc.acc_hi.resize(static_cast<std::size_t>(nbx));
        sc.lo.resize(static_cast<std::size_t>(nbx));
        sc.scale.resize(static_cast<std::size_t>(nbx));
        const std::int64_t z0 = bz * kBrick, z1 = std::min(z0 + kBrick, nz - 1);
        for (std::int64_t z = z0; z <= z1; ++z) {
          const int cur = static_cast<int>((z - z0) & 1);
          T* slo = sc.seg_lo[cur].data();
          T* shi = sc.seg_hi[cur].data();
          for (std::int64_t y = 0; y < ny; ++y) {
            const T* row = data + (y * sy + z * sz);
            T* lo = slo + y * nbx;
            T* hi = shi + y * nbx;
            std::int64_t bx = 0;
            if (sx == 1) {
              for (; bx < whole; ++bx) {
                const T* p = row + bx * kBrick;
                T l = p[0], h = p[0];
                for (std::int64_t d = 1; d <= kBrick; ++d) {
                  l = std::min(l, p[d]);
                  h = std::max(h, p[d]);
                }
                lo[bx] = l;
                hi[bx] = h;
              }
            }
            for (; bx < nbx; ++bx)
              segment_range(row, sx, bx * kBrick, std::min(bx * kBrick + kBrick, nx - 1), lo[bx], hi[bx]);
          }
          if (z == z0) continue;
          // Cell layer z - 1: its rows j join segments j and j + 1 of point layers z - 1 and z.
          const T* plo = sc.seg_lo[cur ^ 1].data();
          const T* phi = sc.seg_hi[cur ^ 1].data();
          T* rlo = sc.row_lo.data() + static_cast<std::size_t>(z - 1 - z0) * layer_rows;
          T* rhi = sc.row_hi.data() + static_cast<std::size_t>(z - 1 - z0) * layer_rows;
          const auto n = static_cast<std::ptrdiff_t>(layer_rows);
          for (std::ptrdiff_t r = 0; r < n; ++r) {
            rlo[r] = std::min(std::min(plo[r], plo[r + nbx]), std::min(slo[r], slo[r + nbx]));
            rhi[r] = std::max(std::max(phi[r], phi[r + nbx]), std::max(shi[r], shi[r + nbx]));
          }
        }
        const std::int64_t layers = z1 - z0;
        T* alo = sc.acc_lo.data();
        T* ahi = sc.acc_hi.data();
        for (std::int64_t by = 0; by < nby; ++by) {
          const std::int64_t j0 = by * kBrick, j1 = std::min(j0 + kBrick, ny - 1);
          const std::size_t first = static_cast<std::size_t>(j0 * nbx);
          std::copy_n(sc.row_lo.data() + first, nbx, alo);
          std::copy_n(sc.row_hi.data() + first, nbx, ahi);
          for (std::int64_t kk = 0; kk < layers; ++kk)
            for (std::int64_t j = j0; j < j1; ++j) {
              const std::size_t r = static_cast<std::size_t>(kk) * layer_rows + static_cast<std::size_t>(j * nbx);
              const T* rlo = sc.row_lo.data() + r;
              const T* rhi = sc.row_hi.data() + r;
              for (std::int64_t bx = 0; bx < nbx; ++bx) {
                alo[bx] = std::min(alo[bx], rlo[bx]);
                ahi[bx] = std::max(ahi[bx], rhi[bx]);
              }
            }
          const auto b0 = static_cast<std::size_t>(nbx * (by + nby * bz));
          for (std::int64_t bx = 0; bx < nbx; ++bx) {
            const auto b = b0 + static_cast<std::size_t>(bx);
            const double lo = static_cast<double>(alo[bx]), hi = static_cast<double>(ahi[bx]);
            base.lo[b] = lo;
            base.hi[b] = hi;
            sc.lo[static_cast<std::size_t>(bx)] = lo;
            sc.scale[static_cast<std::size_t>(bx)] = code_scale(lo, hi);
          }
          std::uint8_t* codes = rows_.data() + b0 * kRowBytes;
          // Bricks on the upper faces: rows past the volume bracket nothing.
          if (layers < kBrick || j1 - j0 < kBrick)
            for (std::size_t c = 0; c < static_cast<std::size_t>(nbx) * kRowBytes; c += 2) {
              codes[c] = 255;
              codes[c + 1] = 0;
            }
          for (std::int64_t kk = 0; kk < layers; ++kk)
            for (std::int64_t j = j0; j < j1; ++j) {
              const std::size_t r = static_cast<std::size_t>(kk) * layer_rows + static_cast<std::size_t>(j * nbx);
              const T* rlo = sc.row_lo.data() + r;
              const T* rhi = sc.row_hi.data() + r;
              std::uint8_t* out = codes + 2 * ((j - j0) + kBrick * kk);
              for (std::int64_t bx = 0; bx < nbx; ++bx) {
                const auto x = static_cast<std::size_t>(bx);
                out[x * kRowBytes] = code(static_cast<double>(rlo[x]), sc.lo[x], sc.scale[x]);
                out[x * kRowBytes + 1] = code(static_cast<double>(rhi[x]), sc.lo[x], sc.scale[x]);
              }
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

CellRows MinMaxOctree::cell_rows(double t) const {
  CellRows rows(dims_);
  std::vector<std::uint8_t> active;
  const std::uint64_t marked = query(t, active);
  rows.set_visited_bricks(marked);
  rows.reserve(static_cast<std::size_t>(marked));
  const std::int64_t nbx = bricks_[0], nby = bricks_[1], nbz = bricks_[2];
  const Level& base = levels_.front();
  for (std::int64_t g = 0; g < nby * nbz; ++g) {
    const std::uint8_t* a = active.data() + nbx * g;
    for (std::int64_t bx = 0; bx < nbx;) {
      // Eight unmarked bricks at once (most of a sparse surface's).
      if (bx + 8 <= nbx) {
        std::uint64_t w;
        std::memcpy(&w, a + bx, 8);
        if (w == 0) {
          bx += 8;
          continue;
        }
      }
      if (a[bx]) {
        const auto b = static_cast<std::size_t>(bx + nbx * g);
        const double lo = base.lo[b];
        const std::uint64_t kept = bracketing_rows(rows_.data() + b * kRowBytes, code(t, lo, code_scale(lo, base.hi[b])));
        if (kept) rows.add(static_cast<std::int32_t>(bx), kept);
      }
      ++bx;
    }
    rows.close_brick_row();
  }
  return rows;
}

}  // namespace saddle::accel

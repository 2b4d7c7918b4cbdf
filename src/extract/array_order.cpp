// extract_array_order (saddle/extract.hpp): the mesh in a NumPy array's axis order, as
// scikit-image's marching_cubes lays it out, written in that layout once.
//
// Columns: the pipeline runs in the world frame of a copy of the view whose direction matrix
// swaps x and z (spacing 1, origin 0), so it writes every position and normal straight in
// (k, j, i) order; a permutation's entries are 0 and 1, so the positions are the index
// coordinates bit for bit. Winding: that matrix mirrors (det -1), and the pipeline keeps
// right-hand normals toward decreasing values in the frame it writes; 'descent' asks for the
// other winding, so it runs flipped, and its gradient normals (then toward increasing values)
// are negated in the one pass over the vertices that computes `values`.
//
// Values: a vertex lies in the cells that contain it (four around an edge, one for an interior
// vertex), and every one of them is crossed and uses it (each cell's triangulation joins the
// vertices of all its crossed edges), so scikit-image's per-cell spread is a function of the
// vertex's own place: found from its index position where float32 holds it exactly (every
// axis below 2^15 samples: an edge vertex keeps 1/256 of a cell from the samples, at least a
// float32 step there), otherwise from the pipeline's carriers, which a mask needs anyway to
// know each triangle's cell.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <new>

#include "core/arenas.hpp"
#include "core/dispatch.hpp"
#include "extract/pipeline.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/progress.hpp"

namespace saddle {
namespace {

// Where a vertex lies: on the grid edge from sample `p` along `axis`, or (axis < 0) inside the
// cell with lowest corner `p`.
struct Place {
  std::int64_t p[3];
  int axis;
};

// Largest coordinate for which a vertex's float32 index position tells its place (see above).
constexpr std::int64_t kExactPlaceLimit = std::int64_t{1} << 15;

// std::min and std::max by value: compiled to minss/maxss (or cmov) rather than branches,
// which the references std::min and std::max return kept here.
template <class T>
T lower(T a, T b) {
  return b < a ? b : a;
}
template <class T>
T upper(T a, T b) {
  return a < b ? b : a;
}

template <class T>
class Spreads {
 public:
  Spreads(const VolumeView& v, double iso, const VolumeView* mask)
      : data_(reinterpret_cast<const T*>(v.data)),
        s_{v.strides[0], v.strides[1], v.strides[2]},
        n_{v.dims[0], v.dims[1], v.dims[2]},
        iso_(iso),
        mask_(mask ? reinterpret_cast<const std::uint8_t*>(mask->data) : nullptr),
        ms_{mask ? mask->strides[0] : 0, mask ? mask->strides[1] : 0, mask ? mask->strides[2] : 0} {}

  // scikit-image's value of a vertex: the largest spread of the kept cells containing it.
  float value(const Place& place) const {
    switch (place.axis) {
      case 0: return edge_value<0>(place.p);
      case 1: return edge_value<1>(place.p);
      case 2: return edge_value<2>(place.p);
      default: return kept(place.p) ? static_cast<float>(spread(cell_min(place.p), cell_max(place.p))) : 0.0f;
    }
  }

  // Around an edge along axis A: the nine sample columns along A (two samples each), which the
  // four cells take two by two. Away from the grid's faces and without a mask, no checks.
  template <int A>
  float edge_value(const std::int64_t* p) const {
    constexpr int B = (A + 1) % 3, C = (A + 2) % 3;
    const std::int64_t sa = s_[A], sb = s_[B], sc = s_[C];
    const T* o = data_ + offset(p);
    T lo[3][3], hi[3][3];
    if (!mask_ && p[B] >= 1 && p[B] + 1 < n_[B] && p[C] >= 1 && p[C] + 1 < n_[C]) {
      // Column (ub, uc) pairs up along B first (rows r), then the cells take two rows.
      T rlo[2][3], rhi[2][3];
      for (int uc = 0; uc < 3; ++uc) {
        const T* q = o + (uc - 1) * sc - sb;
        const T a0 = lower(q[0], q[sa]), a1 = upper(q[0], q[sa]);
        const T b0 = lower(q[sb], q[sb + sa]), b1 = upper(q[sb], q[sb + sa]);
        const T c0 = lower(q[2 * sb], q[2 * sb + sa]), c1 = upper(q[2 * sb], q[2 * sb + sa]);
        rlo[0][uc] = lower(a0, b0);
        rhi[0][uc] = upper(a1, b1);
        rlo[1][uc] = lower(b0, c0);
        rhi[1][uc] = upper(b1, c1);
      }
      double best = 0.0;
      for (int db = 0; db < 2; ++db)
        for (int dc = 0; dc < 2; ++dc)
          best = upper(best, spread(lower(rlo[db][dc], rlo[db][dc + 1]), upper(rhi[db][dc], rhi[db][dc + 1])));
      return static_cast<float>(best);
    }
    bool have[3][3];
    for (int ub = 0; ub < 3; ++ub)
      for (int uc = 0; uc < 3; ++uc) {
        const std::int64_t qb = p[B] + ub - 1, qc = p[C] + uc - 1;
        have[ub][uc] = qb >= 0 && qb < n_[B] && qc >= 0 && qc < n_[C];
        if (!have[ub][uc]) continue;
        const T* q = o + (ub - 1) * sb + (uc - 1) * sc;
        lo[ub][uc] = lower(q[0], q[sa]);
        hi[ub][uc] = upper(q[0], q[sa]);
      }
    double best = 0.0;
    for (int db = 0; db < 2; ++db)
      for (int dc = 0; dc < 2; ++dc) {
        if (!(have[db][dc] && have[db + 1][dc] && have[db][dc + 1] && have[db + 1][dc + 1])) continue;
        std::int64_t corner[3] = {p[0], p[1], p[2]};
        corner[B] += db - 1;
        corner[C] += dc - 1;
        if (kept(corner)) best = upper(best, spread(lo, hi, db, dc));
      }
    return static_cast<float>(best);
  }

  // Whether the cell with lowest corner p is kept (the mask at its highest corner).
  bool kept(const std::int64_t* p) const {
    return !mask_ || mask_[(p[0] + 1) * ms_[0] + (p[1] + 1) * ms_[1] + (p[2] + 1) * ms_[2]] != 0;
  }

 private:
  std::int64_t offset(const std::int64_t* q) const { return q[0] * s_[0] + q[1] * s_[1] + q[2] * s_[2]; }
  T at(const std::int64_t* q) const { return data_[offset(q)]; }
  T cell_min(const std::int64_t* p) const { return corners(p, [](T x, T y) { return lower(x, y); }); }
  T cell_max(const std::int64_t* p) const { return corners(p, [](T x, T y) { return upper(x, y); }); }
  template <class F>
  T corners(const std::int64_t* p, F&& f) const {
    const std::int64_t o = offset(p);
    T r = data_[o];
    for (int n = 1; n < 8; ++n) r = f(r, data_[o + (n & 1) * s_[0] + ((n >> 1) & 1) * s_[1] + (n >> 2) * s_[2]]);
    return r;
  }
  // max(0, max(v - iso)) - min(0, min(v - iso)) over a cell's samples v read as float32, from
  // their raw extremes: v -> double(float(v)) - iso never decreases, so the extremes map to the
  // extremes. (Rounding to float32 never decreases either, so the largest of several spreads
  // is rounded once.)
  double spread(T m, T M) const {
    const double hi = upper(0.0, static_cast<double>(static_cast<float>(M)) - iso_);
    const double lo = lower(0.0, static_cast<double>(static_cast<float>(m)) - iso_);
    return hi - lo;
  }
  // The spread of the cell made of columns (db..db+1, dc..dc+1).
  double spread(const T (&lo)[3][3], const T (&hi)[3][3], int db, int dc) const {
    const T m = lower(lower(lo[db][dc], lo[db + 1][dc]), lower(lo[db][dc + 1], lo[db + 1][dc + 1]));
    const T M = upper(upper(hi[db][dc], hi[db + 1][dc]), upper(hi[db][dc + 1], hi[db + 1][dc + 1]));
    return spread(m, M);
  }

  const T* data_;
  std::int64_t s_[3], n_[3];
  double iso_;
  const std::uint8_t* mask_;
  std::int64_t ms_[3];
};

// The place of a vertex from its (k, j, i) float32 index position (exact below the limit).
Place place_of_position(const Vec3f& kji) {
  Place place{{0, 0, 0}, -1};
  int fractional = 0;
  for (int a = 0; a < 3; ++a) {
    // Index coordinates are >= 0, so truncation is the floor.
    const float x = kji[static_cast<std::size_t>(2 - a)];
    place.p[a] = static_cast<std::int64_t>(x);
    if (static_cast<float>(place.p[a]) != x) {
      place.axis = a;
      ++fractional;
    }
  }
  // One fractional coordinate: an edge vertex along it; three: an interior vertex (the
  // pipeline makes no others).
  if (fractional != 1) place.axis = -1;
  return place;
}

// The place of a vertex from its carrier (extract/pipeline.hpp).
Place place_of_carrier(std::uint64_t carrier, const Index3& dims) {
  const auto nx = static_cast<std::uint64_t>(dims[0]), ny = static_cast<std::uint64_t>(dims[1]);
  Place place{{0, 0, 0}, -1};
  std::uint64_t linear = carrier & ~pipeline::Carriers::kInteriorBit;
  if (!(carrier & pipeline::Carriers::kInteriorBit)) {
    place.axis = static_cast<int>(linear % 3);
    linear /= 3;
  }
  place.p[0] = static_cast<std::int64_t>(linear % nx);
  place.p[1] = static_cast<std::int64_t>((linear / nx) % ny);
  place.p[2] = static_cast<std::int64_t>(linear / (nx * ny));
  return place;
}

void require_options(const VolumeView& volume, const ArrayOrderOptions& options) {
  if (!(std::isfinite(options.scale) && options.scale > 0.0))
    throw Error(ErrorCode::usage, "scale", fmt::format("{} is not a finite positive scale", options.scale));
  if (options.threads < 0)
    throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
  if (const VolumeView* m = options.mask) {
    if (m->dims != volume.dims)
      throw Error(ErrorCode::usage, "mask",
                  fmt::format("the mask has {} x {} x {} samples and the volume {} x {} x {}", m->dims[0], m->dims[1],
                              m->dims[2], volume.dims[0], volume.dims[1], volume.dims[2]));
    if (scalar_size(m->type) != 1)
      throw Error(ErrorCode::usage, "mask", "the mask must have 1-byte samples (0: cell dropped)");
    require_valid_view(*m, "mask");
  }
}

}  // namespace

Mesh extract_array_order(const VolumeView& volume, double iso, const ArrayOrderOptions& options,
                         ExtractStats* stats) try {
  const auto start = std::chrono::steady_clock::now();
  ProgressPoll poll(options.progress);
  if (volume.dims[0] < 2 || volume.dims[1] < 2 || volume.dims[2] < 2)
    throw Error(ErrorCode::bad_input, "volume",
                fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis",
                            volume.dims[0], volume.dims[1], volume.dims[2]));
  require_valid_view(volume, "volume");
  require_options(volume, options);
  require_finite(volume, "volume", poll);

  VolumeView reversed = volume;
  reversed.spacing = {1.0, 1.0, 1.0};
  reversed.origin = {0.0, 0.0, 0.0};
  reversed.direction = {0, 0, 1, 0, 1, 0, 1, 0, 0};
  ExtractOptions o;
  o.method = options.method;
  o.normals = true;
  o.flip = options.descent;
  o.frame = Frame::world;
  o.threads = options.threads;
  // The pipeline takes the first 90% of the progress range, the pass over the vertices the rest.
  if (options.progress) o.progress = [&](double f) { return options.progress(0.9 * f); };

  const bool by_carrier = options.mask != nullptr ||
                          std::max({volume.dims[0], volume.dims[1], volume.dims[2]}) > kExactPlaceLimit;
  pipeline::Carriers carriers;
  ExtractStats st;
  Mesh mesh = pipeline::run(reversed, iso, o, nullptr, &st, {}, by_carrier ? &carriers : nullptr);

  if (options.mask) {
    // Drop the triangles of cells the mask leaves out, then the vertices no triangle uses.
    const auto nx = static_cast<std::uint64_t>(volume.dims[0]), ny = static_cast<std::uint64_t>(volume.dims[1]);
    dispatch_scalar(volume.type, [&](auto tag) {
      const Spreads<typename decltype(tag)::type> spreads(volume, iso, options.mask);
      std::size_t kept = 0;
      for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const std::uint64_t c = carriers.triangle_cell[t];
        const std::int64_t p[3] = {static_cast<std::int64_t>(c % nx), static_cast<std::int64_t>((c / nx) % ny),
                                   static_cast<std::int64_t>(c / (nx * ny))};
        if (spreads.kept(p)) mesh.triangles[kept++] = mesh.triangles[t];
      }
      mesh.triangles.resize(kept);
    });
    constexpr std::uint32_t kUnused = 0xFFFFFFFFu;
    Buffer<std::uint32_t> renumber(mesh.vertex_count());
    std::fill(renumber.begin(), renumber.end(), kUnused);
    for (const Triangle& tri : mesh.triangles)
      for (std::uint32_t v : tri) renumber[v] = 0;
    std::uint32_t next = 0;
    for (std::size_t v = 0; v < renumber.size(); ++v)
      if (renumber[v] == 0) {
        renumber[v] = next;
        mesh.positions[next] = mesh.positions[v];
        mesh.normals[next] = mesh.normals[v];
        carriers.vertex[next] = carriers.vertex[v];
        ++next;
      }
    mesh.positions.resize(next);
    mesh.normals.resize(next);
    carriers.vertex.resize(next);
    for (Triangle& tri : mesh.triangles)
      for (std::uint32_t& v : tri) v = renumber[v];
  }

  // One pass over the vertices: values, the normals' sign for 'descent', the scale.
  const std::size_t nv = mesh.vertex_count();
  mesh.values.resize(nv);
  const auto scale = static_cast<float>(options.scale);
  const bool negate = options.descent, scaled = options.scale != 1.0;
  std::atomic<std::size_t> done{0};
  ArenaLease arena(pipeline::worker_count(options.threads));
  dispatch_scalar(volume.type, [&](auto tag) {
    const Spreads<typename decltype(tag)::type> spreads(volume, iso, options.mask);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        if (poll.stopped()) return;
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          const Place place = by_carrier ? place_of_carrier(carriers.vertex[v], volume.dims)
                                         : place_of_position(mesh.positions[v]);
          mesh.values[v] = spreads.value(place);
          if (negate)
            for (float& x : mesh.normals[v]) x = -x;
          if (scaled)
            for (float& x : mesh.positions[v]) x *= scale;
        }
        const std::size_t d = done.fetch_add(r.size(), std::memory_order_relaxed) + r.size();
        poll.poll(0.9 + 0.1 * static_cast<double>(d) / static_cast<double>(nv));
      });
    });
  });
  poll.throw_if_stopped("extract");
  if (!poll.report(1.0)) poll.throw_if_stopped("extract");
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats) *stats = st;
  return mesh;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, "extract",
              fmt::format("out of memory while extracting the isosurface at iso {} from a {} x {} x {} volume", iso,
                          volume.dims[0], volume.dims[1], volume.dims[2]),
              "use a machine with more memory, or crop or downsample the volume");
}

}  // namespace saddle

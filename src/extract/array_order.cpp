// extract_array_order (saddle/extract.hpp): the mesh in a NumPy array's axis order, as
// scikit-image's marching_cubes lays it out, written in that layout once.
//
// Columns: the pipeline runs in the index frame (its positions are the index coordinates bit for
// bit, its normals unit index-space gradients), wound as `descent` asks: extract()'s winding
// for 'descent', flipped for 'ascent'. The one pass over the vertices that computes `values`
// reverses the columns of positions and normals where they lie (and negates the flipped
// run's normals, so that they point toward decreasing values either way); each vertex is
// read and written once, by the thread that reads the samples around it.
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
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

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

// The place of a vertex from its (i, j, k) float32 index position (exact below the limit),
// without a branch on the axis: one fractional coordinate is an edge vertex along it, three an
// interior vertex (the pipeline makes no others).
Place place_of_position(const Vec3f& ijk) {
#if defined(__SSE2__)
  // Coordinates are below kExactPlaceLimit here, so int32 holds them.
  const __m128 x = _mm_movelh_ps(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(ijk.data())),
                                 _mm_load_ss(ijk.data() + 2));
  const __m128i floor = _mm_cvttps_epi32(x);
  const auto fractional = static_cast<unsigned>(_mm_movemask_ps(_mm_cmpneq_ps(_mm_cvtepi32_ps(floor), x))) & 7u;
  alignas(16) std::int32_t p[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(p), floor);
  Place place{{p[0], p[1], p[2]}, -1};
#else
  // Index coordinates are >= 0, so truncation is the floor.
  Place place{{static_cast<std::int64_t>(ijk[0]), static_cast<std::int64_t>(ijk[1]), static_cast<std::int64_t>(ijk[2])},
              -1};
  const unsigned fractional = static_cast<unsigned>(static_cast<float>(place.p[0]) != ijk[0]) |
                              static_cast<unsigned>(static_cast<float>(place.p[1]) != ijk[1]) << 1 |
                              static_cast<unsigned>(static_cast<float>(place.p[2]) != ijk[2]) << 2;
#endif
  constexpr int kAxisOf[8] = {-1, 0, 1, -1, 2, -1, -1, -1};
  place.axis = kAxisOf[fractional];
  return place;
}

// The common case of Spreads::edge_value (no mask, the edge away from the grid's faces along
// the other two axes), with the axis a runtime table rather than a template: vertices along
// the three axes alternate unpredictably, and one code path has no branch to mispredict.
// Every sample is rounded to float32 first, as the measure reads them: rounding is monotone,
// so the extremes of the rounded samples are the rounded extremes and the values are
// Spreads'.
struct EdgeStencil {
  std::int64_t step;        // along the edge
  std::int64_t column[9];   // the nine columns (ub, uc) around it, ub along B, uc along C
  int b, c;                 // the other two axes
};

#if defined(__SSE2__)
inline double max0(double x) { return _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(x), _mm_setzero_pd())); }
inline double min0(double x) { return _mm_cvtsd_f64(_mm_min_sd(_mm_set_sd(x), _mm_setzero_pd())); }
inline double max2(double x, double y) { return _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(x), _mm_set_sd(y))); }
#else
inline double max0(double x) { return upper(0.0, x); }
inline double min0(double x) { return lower(0.0, x); }
inline double max2(double x, double y) { return upper(x, y); }
#endif

template <class T>
float inner_edge_value(const T* o, const EdgeStencil& e, double iso) {
  float lo[9], hi[9];
  for (int n = 0; n < 9; ++n) {
    const float a = static_cast<float>(o[e.column[n]]), b = static_cast<float>(o[e.column[n] + e.step]);
    lo[n] = lower(a, b);
    hi[n] = upper(a, b);
  }
  // Pairs of columns along B (rows of the cells), then the four cells (db, dc) take two rows.
  float rlo[6], rhi[6];
  for (int n = 0; n < 6; ++n) {
    rlo[n] = lower(lo[n], lo[n + 3]);
    rhi[n] = upper(hi[n], hi[n + 3]);
  }
  double best = 0.0;
  for (int db = 0; db < 2; ++db)
    for (int dc = 0; dc < 2; ++dc) {
      const int n = 3 * db + dc;
      const float m = lower(rlo[n], rlo[n + 1]), M = upper(rhi[n], rhi[n + 1]);
      best = max2(best, max0(static_cast<double>(M) - iso) - min0(static_cast<double>(m) - iso));
    }
  return static_cast<float>(best);
}

#if defined(__SSE2__)
// The same four cells at once: a row of three columns (uc) per SSE register, the cells' extremes
// as four lanes, their spreads in two double registers. For the sample types whose values an
// int32 or a float holds (cvtdq2ps rounds as static_cast<float> does); the others take the
// scalar form.
template <class T>
constexpr bool kPackedSpread = std::is_same_v<T, float> || (std::is_integral_v<T> && sizeof(T) <= 2) ||
                               std::is_same_v<T, std::int32_t>;

template <class T>
__m128 row_of(const T* o, const std::int64_t* column) {
  if constexpr (std::is_same_v<T, float>) {
    const __m128 x = _mm_set_ss(o[column[0]]), y = _mm_set_ss(o[column[1]]), z = _mm_set_ss(o[column[2]]);
    return _mm_movelh_ps(_mm_unpacklo_ps(x, y), _mm_unpacklo_ps(z, z));
  } else {
    const int z = static_cast<int>(o[column[2]]);
    return _mm_cvtepi32_ps(_mm_setr_epi32(static_cast<int>(o[column[0]]), static_cast<int>(o[column[1]]), z, z));
  }
}

template <class T>
float packed_edge_value(const T* o, const EdgeStencil& e, double iso) {
  __m128 lo[3], hi[3];
  for (int ub = 0; ub < 3; ++ub) {
    const __m128 a = row_of(o, e.column + 3 * ub), b = row_of(o + e.step, e.column + 3 * ub);
    lo[ub] = _mm_min_ps(a, b);
    hi[ub] = _mm_max_ps(a, b);
  }
  // Rows db = 0, 1 (columns ub, ub + 1), then lanes dc = 0, 1 (columns uc, uc + 1).
  const __m128 r0lo = _mm_min_ps(lo[0], lo[1]), r1lo = _mm_min_ps(lo[1], lo[2]);
  const __m128 r0hi = _mm_max_ps(hi[0], hi[1]), r1hi = _mm_max_ps(hi[1], hi[2]);
  constexpr int kNext = _MM_SHUFFLE(3, 3, 2, 1);
  const __m128 c0lo = _mm_min_ps(r0lo, _mm_shuffle_ps(r0lo, r0lo, kNext));
  const __m128 c1lo = _mm_min_ps(r1lo, _mm_shuffle_ps(r1lo, r1lo, kNext));
  const __m128 c0hi = _mm_max_ps(r0hi, _mm_shuffle_ps(r0hi, r0hi, kNext));
  const __m128 c1hi = _mm_max_ps(r1hi, _mm_shuffle_ps(r1hi, r1hi, kNext));
  const __m128 m = _mm_movelh_ps(c0lo, c1lo), M = _mm_movelh_ps(c0hi, c1hi);
  // max(0, M - iso) - min(0, m - iso) per cell, as Spreads::spread: maxpd/minpd return their
  // second operand (+0) on ties, as upper(0.0, x) and lower(0.0, x) do.
  const __m128d t = _mm_set1_pd(iso), zero = _mm_setzero_pd();
  const __m128d s01 = _mm_sub_pd(_mm_max_pd(_mm_sub_pd(_mm_cvtps_pd(M), t), zero),
                                 _mm_min_pd(_mm_sub_pd(_mm_cvtps_pd(m), t), zero));
  const __m128d s23 = _mm_sub_pd(_mm_max_pd(_mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(M, M)), t), zero),
                                 _mm_min_pd(_mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(m, m)), t), zero));
  const __m128d best2 = _mm_max_pd(s01, s23);
  return static_cast<float>(_mm_cvtsd_f64(_mm_max_sd(best2, _mm_unpackhi_pd(best2, best2))));
}
#endif

// The common path's value, by the fastest form the sample type allows.
template <class T>
float common_edge_value(const T* o, const EdgeStencil& e, double iso) {
#if defined(__SSE2__)
  if constexpr (kPackedSpread<T>) return packed_edge_value(o, e, iso);
#endif
  return inner_edge_value(o, e, iso);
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

  ExtractOptions o;
  o.method = options.method;
  o.normals = true;
  o.flip = !options.descent;
  o.frame = Frame::index;
  o.threads = options.threads;
  // The pipeline takes the first 90% of the progress range, the pass over the vertices the rest.
  if (options.progress) o.progress = [&](double f) { return options.progress(0.9 * f); };

  const bool by_carrier = options.mask != nullptr ||
                          std::max({volume.dims[0], volume.dims[1], volume.dims[2]}) > kExactPlaceLimit;
  pipeline::Carriers carriers;
  ExtractStats st;
  Mesh mesh = pipeline::run(volume, iso, o, nullptr, &st, {}, by_carrier ? &carriers : nullptr);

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

  // One pass over the vertices: values, the columns reversed, the normals' sign, the scale.
  const std::size_t nv = mesh.vertex_count();
  mesh.values.resize(nv);
  const auto scale = static_cast<float>(options.scale);
  const bool negate = !options.descent, scaled = options.scale != 1.0;
  EdgeStencil stencils[3];
  for (int a = 0; a < 3; ++a) {
    EdgeStencil& e = stencils[a];
    e.b = (a + 1) % 3;
    e.c = (a + 2) % 3;
    e.step = volume.strides[static_cast<std::size_t>(a)];
    for (int ub = 0; ub < 3; ++ub)
      for (int uc = 0; uc < 3; ++uc)
        e.column[3 * ub + uc] = (ub - 1) * volume.strides[static_cast<std::size_t>(e.b)] +
                                (uc - 1) * volume.strides[static_cast<std::size_t>(e.c)];
  }
  // An edge vertex takes the common path when the columns around it lie inside the grid:
  // 1 <= p[x] <= n[x] - 2 along its other two axes, one unsigned compare each.
  std::uint64_t inner_width[3];
  for (std::size_t x = 0; x < 3; ++x) inner_width[x] = static_cast<std::uint64_t>(volume.dims[x] - 2);
  std::atomic<std::size_t> done{0};
  ArenaLease arena(pipeline::worker_count(options.threads));
  dispatch_scalar(volume.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const Spreads<T> spreads(volume, iso, options.mask);
    const T* const samples = reinterpret_cast<const T*>(volume.data);
    const std::int64_t* const st3 = volume.strides.data();
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        if (poll.stopped()) return;
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          Vec3f& pos = mesh.positions[v];
          float value;
          if (by_carrier) {
            value = spreads.value(place_of_carrier(carriers.vertex[v], volume.dims));
          } else {
            const Place place = place_of_position(pos);
            const int a = place.axis;
            const EdgeStencil& e = stencils[a < 0 ? 0 : a];
            if (a >= 0 && static_cast<std::uint64_t>(place.p[e.b] - 1) < inner_width[e.b] &&
                static_cast<std::uint64_t>(place.p[e.c] - 1) < inner_width[e.c])
              value = common_edge_value(samples + (place.p[0] * st3[0] + place.p[1] * st3[1] + place.p[2] * st3[2]), e,
                                       iso);
            else
              value = spreads.value(place);
          }
          mesh.values[v] = value;
          const Vec3f p = pos;
          pos = scaled ? Vec3f{p[2] * scale, p[1] * scale, p[0] * scale} : Vec3f{p[2], p[1], p[0]};
          Vec3f& n = mesh.normals[v];
          const Vec3f g = n;
          n = negate ? Vec3f{-g[2], -g[1], -g[0]} : Vec3f{g[2], g[1], g[0]};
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

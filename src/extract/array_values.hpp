// scikit-image's `values` (saddle/extract.hpp, extract_array_order) and the array-axis layout
// of positions and normals, shared by the pipeline's vertex writer (extract/pipeline.cpp),
// which writes extract_array_order's vertices in their final layout as it makes them, and by
// the pass over the vertices that a mask needs (extract/array_order.cpp).
//
// A vertex lies in the cells that contain it (four around an edge, one for an interior
// vertex), and every one of them is crossed and uses it (each cell's triangulation joins the
// vertices of all its crossed edges), so scikit-image's per-cell spread is a function of the
// vertex's own place: the writer knows it (the edge or cell it makes the vertex on), the pass
// after a mask reads it from the pipeline's carriers.
#pragma once

#include <algorithm>
#include <cstdint>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#include <xmmintrin.h>
#endif

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle::array_values {

// Where a vertex lies: on the grid edge from sample `p` along `axis`, or (axis < 0) inside the
// cell with lowest corner `p`.
struct Place {
  std::int64_t p[3];
  int axis;
};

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
[[gnu::always_inline]] inline float inner_edge_value(const T* o, const EdgeStencil& e, double iso) {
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
[[gnu::always_inline]] inline __m128 row_of(const T* o, const std::int64_t* column) {
  if constexpr (std::is_same_v<T, float>) {
    const __m128 x = _mm_set_ss(o[column[0]]), y = _mm_set_ss(o[column[1]]), z = _mm_set_ss(o[column[2]]);
    return _mm_movelh_ps(_mm_unpacklo_ps(x, y), _mm_unpacklo_ps(z, z));
  } else {
    const int z = static_cast<int>(o[column[2]]);
    return _mm_cvtepi32_ps(_mm_setr_epi32(static_cast<int>(o[column[0]]), static_cast<int>(o[column[1]]), z, z));
  }
}

// The four cells' spread from the extremes of the two samples of each column, a row ub of
// three columns (uc, lane 3 unused) per register.
[[gnu::always_inline]] inline float packed_spreads(const __m128 (&lo)[3], const __m128 (&hi)[3], double iso) {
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

template <class T>
[[gnu::always_inline]] inline float packed_edge_value(const T* o, const EdgeStencil& e, double iso) {
  __m128 lo[3], hi[3];
  for (int ub = 0; ub < 3; ++ub) {
    const __m128 a = row_of(o, e.column + 3 * ub), b = row_of(o + e.step, e.column + 3 * ub);
    lo[ub] = _mm_min_ps(a, b);
    hi[ub] = _mm_max_ps(a, b);
  }
  return packed_spreads(lo, hi, iso);
}

// The same for float samples whose x stride is 1, with fewer loads (the minima and maxima are
// exact whatever the order they are taken in, so the values are the same bits).
// Across x (edges along y and z, whose stencils have C = x): a row's three columns are three
// consecutive floats, two loads.
[[gnu::always_inline]] inline __m128 three_floats(const float* q) {
  return _mm_movelh_ps(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(q)), _mm_load_ss(q + 2));
}
[[gnu::always_inline]] inline float across_x_edge_value(const float* o, const EdgeStencil& e, double iso) {
  __m128 lo[3], hi[3];
  for (int ub = 0; ub < 3; ++ub) {
    const __m128 a = three_floats(o + e.column[3 * ub]), b = three_floats(o + e.step + e.column[3 * ub]);
    lo[ub] = _mm_min_ps(a, b);
    hi[ub] = _mm_max_ps(a, b);
  }
  return packed_spreads(lo, hi, iso);
}
// Along x: a column's two samples are two consecutive floats, one load.
[[gnu::always_inline]] inline float along_x_edge_value(const float* o, const EdgeStencil& e, double iso) {
  __m128 lo[3], hi[3];
  for (int ub = 0; ub < 3; ++ub) {
    const std::int64_t* c = e.column + 3 * ub;
    const __m128 pairs = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(o + c[0])),
                                      reinterpret_cast<const __m64*>(o + c[1]));
    const __m128 last = _mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(o + c[2]));
    const __m128 a = _mm_shuffle_ps(pairs, last, _MM_SHUFFLE(0, 0, 2, 0));
    const __m128 b = _mm_shuffle_ps(pairs, last, _MM_SHUFFLE(1, 1, 3, 1));
    lo[ub] = _mm_min_ps(a, b);
    hi[ub] = _mm_max_ps(a, b);
  }
  return packed_spreads(lo, hi, iso);
}
#endif

// The common path's value, by the fastest form the sample type allows. Inlined (with its
// parts) into the vertex writer: a call per vertex cost a tenth of the arithmetic.
template <class T>
[[gnu::always_inline]] inline float common_edge_value(const T* o, const EdgeStencil& e, double iso) {
#if defined(__SSE2__)
  if constexpr (kPackedSpread<T>) return packed_edge_value(o, e, iso);
#endif
  return inner_edge_value(o, e, iso);
}

// What the vertex writer needs to write extract_array_order's layout directly: the columns
// reversed to (k, j, i) and scaled, the normals reversed and turned toward decreasing values
// for 'ascent', and the values' stencils. Without a mask only (a mask drops vertices, whose
// values the pass after the compaction computes).
struct Layout {
  Layout(const VolumeView& v, double threshold, double step, bool descent)
      : iso(threshold),
        scale(static_cast<float>(step)),
        scaled(step != 1.0),
        negate(!descent),
        x_contiguous(v.strides[0] == 1) {
    for (int a = 0; a < 3; ++a) {
      EdgeStencil& e = stencils[a];
      // The four cells around an edge are the same whichever of the other two axes is B: C is
      // x for the edges along y and z, whose rows of columns are then consecutive samples.
      e.b = a == 1 ? 2 : 1;
      e.c = a == 0 ? 2 : 0;
      e.step = v.strides[static_cast<std::size_t>(a)];
      for (int ub = 0; ub < 3; ++ub)
        for (int uc = 0; uc < 3; ++uc)
          e.column[3 * ub + uc] = (ub - 1) * v.strides[static_cast<std::size_t>(e.b)] +
                                  (uc - 1) * v.strides[static_cast<std::size_t>(e.c)];
    }
    for (std::size_t x = 0; x < 3; ++x) inner_width[x] = static_cast<std::uint64_t>(v.dims[x] - 2);
    for (int n = 0; n < 8; ++n)
      corners[n] = (n & 1) * v.strides[0] + ((n >> 1) & 1) * v.strides[1] + (n >> 2) * v.strides[2];
  }

  // The index-frame position p (float32, as extract() writes it) in (k, j, i) columns, times
  // the scale in float32.
  Vec3f position(const Vec3f& p) const {
    return scaled ? Vec3f{p[2] * scale, p[1] * scale, p[0] * scale} : Vec3f{p[2], p[1], p[0]};
  }
  // The index-frame normal g (toward decreasing values for 'descent', increasing for the
  // flipped 'ascent' run) in (k, j, i) columns, toward decreasing values either way.
  Vec3f normal(const Vec3f& g) const { return negate ? Vec3f{-g[2], -g[1], -g[0]} : Vec3f{g[2], g[1], g[0]}; }

  // The common path's value of the vertex on the edge from sample p along `axis`, whose
  // samples start at `o`, when the nine columns around the edge lie inside the grid.
  template <class T>
  [[gnu::always_inline]] float inner_value(const T* o, int axis) const {
#if defined(__SSE2__)
    if constexpr (std::is_same_v<T, float>) {
      if (x_contiguous)
        return axis == 0 ? along_x_edge_value(o, stencils[0], iso) : across_x_edge_value(o, stencils[axis], iso);
    }
#endif
    return common_edge_value(o, stencils[axis], iso);
  }

  // The spread of the cell whose lowest sample is at `o`, rounded to float32 as scikit-image
  // reads its samples. Every value inner_value gives is the largest of four of these: rounding
  // to float32 never decreases, so the extremes of the rounded samples are the rounded
  // extremes of the raw ones, and the largest of the rounded spreads is the rounded largest
  // spread (spreads are never -0 or NaN: max(0, M - iso) - min(0, m - iso) >= +0).
  template <class T>
  [[gnu::always_inline]] float cell_value(const T* o) const {
    float m, M;
#if defined(__SSE2__)
    if constexpr (std::is_same_v<T, float>) {
      if (x_contiguous) {
        // The cell's four x pairs, two to a register: (y, z) = (0, 0), (1, 0) and (0, 1), (1, 1).
        const __m128 a = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(o)),
                                      reinterpret_cast<const __m64*>(o + corners[2]));
        const __m128 b = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(o + corners[4])),
                                      reinterpret_cast<const __m64*>(o + corners[6]));
        __m128 lo = _mm_min_ps(a, b), hi = _mm_max_ps(a, b);
        lo = _mm_min_ps(lo, _mm_movehl_ps(lo, lo));
        hi = _mm_max_ps(hi, _mm_movehl_ps(hi, hi));
        m = _mm_cvtss_f32(_mm_min_ss(lo, _mm_shuffle_ps(lo, lo, 1)));
        M = _mm_cvtss_f32(_mm_max_ss(hi, _mm_shuffle_ps(hi, hi, 1)));
        return static_cast<float>(max0(static_cast<double>(M) - iso) - min0(static_cast<double>(m) - iso));
      }
    }
#endif
    T lo = o[0], hi = lo;
    for (int n = 1; n < 8; ++n) {
      const T v = o[corners[n]];
      lo = lower(lo, v);
      hi = upper(hi, v);
    }
    m = static_cast<float>(lo);
    M = static_cast<float>(hi);
    return static_cast<float>(max0(static_cast<double>(M) - iso) - min0(static_cast<double>(m) - iso));
  }

  // cell_value of `room` or fewer cells from the one at `o` along x, into out[0..]: four at
  // once for float samples with x stride 1 (the same operations lane by lane, as cvtpd2ps
  // rounds as static_cast<float> does), otherwise one. Returns how many.
  template <class T>
  [[gnu::always_inline]] int cell_values(const T* o, std::int64_t room, float* out) const {
#if defined(__SSE2__)
    if constexpr (std::is_same_v<T, float>) {
      if (x_contiguous && room >= 4) {
        // The four cells' samples at x = 0..3 (a) and 1..4 (b) of their four rows.
        const float* r1 = o + corners[2];
        const float* r2 = o + corners[4];
        const float* r3 = o + corners[6];
        const __m128 a0 = _mm_loadu_ps(o), a1 = _mm_loadu_ps(r1), a2 = _mm_loadu_ps(r2), a3 = _mm_loadu_ps(r3);
        const __m128 b0 = _mm_loadu_ps(o + 1), b1 = _mm_loadu_ps(r1 + 1), b2 = _mm_loadu_ps(r2 + 1),
                     b3 = _mm_loadu_ps(r3 + 1);
        const __m128 lo = _mm_min_ps(_mm_min_ps(_mm_min_ps(a0, a1), _mm_min_ps(a2, a3)),
                                     _mm_min_ps(_mm_min_ps(b0, b1), _mm_min_ps(b2, b3)));
        const __m128 hi = _mm_max_ps(_mm_max_ps(_mm_max_ps(a0, a1), _mm_max_ps(a2, a3)),
                                     _mm_max_ps(_mm_max_ps(b0, b1), _mm_max_ps(b2, b3)));
        // max(0, M - iso) - min(0, m - iso) per cell, as max0 and min0 take them.
        const __m128d t = _mm_set1_pd(iso), zero = _mm_setzero_pd();
        const __m128d s01 = _mm_sub_pd(_mm_max_pd(_mm_sub_pd(_mm_cvtps_pd(hi), t), zero),
                                       _mm_min_pd(_mm_sub_pd(_mm_cvtps_pd(lo), t), zero));
        const __m128d s23 = _mm_sub_pd(_mm_max_pd(_mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(hi, hi)), t), zero),
                                       _mm_min_pd(_mm_sub_pd(_mm_cvtps_pd(_mm_movehl_ps(lo, lo)), t), zero));
        _mm_storeu_ps(out, _mm_movelh_ps(_mm_cvtpd_ps(s01), _mm_cvtpd_ps(s23)));
        return 4;
      }
    }
#endif
    *out = cell_value(o);
    return 1;
  }

  // The value of the vertex on the edge from sample p = (i, j, k) along `axis`, whose samples
  // start at `o`: the common path when the nine columns around the edge lie inside the grid
  // (1 <= p[x] <= n[x] - 2 along the other two axes, one unsigned compare each).
  template <class T>
  float edge_value(const Spreads<T>& spreads, const T* o, const Place& place) const {
    const EdgeStencil& e = stencils[place.axis];
    if (static_cast<std::uint64_t>(place.p[e.b] - 1) < inner_width[e.b] &&
        static_cast<std::uint64_t>(place.p[e.c] - 1) < inner_width[e.c])
      return inner_value(o, place.axis);
    return spreads.value(place);
  }

  double iso;
  float scale;
  bool scaled, negate;
  bool x_contiguous;  // the samples' x stride is 1
  EdgeStencil stencils[3];
  std::uint64_t inner_width[3];
  std::int64_t corners[8];  // a cell's samples from its lowest, x fastest
};

}  // namespace saddle::array_values

// The extraction pipeline: count -> prefix sum -> fill, over the bricks the min-max octree
// lets through (or all of them for a one-shot plain scan).
//
// Pass 1 (count, parallel over cell layers): per layer, the crossed owned edges of its points,
// the triangles and interior vertices of its cells. Prefix sums over layers give every layer
// its first vertex and first triangle. Pass 2 (fill, parallel over slabs of layers): each
// worker numbers the vertices of the point layers it touches (assembly/vertex_ids.hpp),
// writes the vertices of the layers it owns and the triangles of its cells straight into the
// output arrays, allocated once at their final size. The order of vertices and triangles is
// a function of the volume and threshold only, so any thread count gives the same mesh.
// Memory beyond input and output: two layers of vertex ids per worker.
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "accel/minmax_octree.hpp"
#include "assembly/vertex_ids.hpp"
#include "cases/cube.hpp"
#include "cases/triangulation.hpp"
#include "core/dispatch.hpp"
#include "extract/pipeline.hpp"
#include "saddle/error.hpp"
#include "topology/decide.hpp"

namespace saddle::pipeline {
namespace {

using assembly::LayerIds;
using cases::Entry;
using cases::Tables;

// An edge parameter of exactly 0 or 1 would put a vertex on a sample point, where the
// vertices of several edges (and so triangles) would collapse. Parameters are clamped into
// [kEdgeClamp, 1 - kEdgeClamp]: the vertex moves by at most 1/1024 of a cell, stays on its
// edge, and keeps the side of the sample it belongs to (docs/algorithms.md, "Ties").
constexpr double kEdgeClamp = 1.0 / 1024.0;

struct Span {
  std::int64_t begin, end;  // brick x range [begin, end)
};

struct LayerCounts {
  std::uint64_t edge_vertices = 0;      // owned by points of this point layer
  std::uint64_t interior_vertices = 0;  // in cells of this cell layer
  std::uint64_t triangles = 0;
  std::uint64_t crossed = 0, ambiguous = 0;
  std::uint32_t max_triangles = 0;
};

template <class T>
class Kernel {
 public:
  Kernel(const Volume& v, double iso, const ExtractOptions& o, const std::vector<std::vector<Span>>& spans,
         const Index3& bricks)
      : data_(v.data<T>()),
        nx_(v.dims()[0]),
        ny_(v.dims()[1]),
        nz_(v.dims()[2]),
        t_(iso),
        origin_(v.origin()),
        spacing_(v.spacing()),
        opt_(o),
        spans_(spans),
        bricks_(bricks),
        tables_(Tables::get()) {
    for (int n = 0; n < 8; ++n) {
      const auto p = cube::corner_position(n);
      corner_offset_[n] = p[0] + nx_ * (p[1] + ny_ * p[2]);
    }
  }

  std::int64_t nz() const { return nz_; }

  // ---- pass 1: counting -------------------------------------------------------------
  void count_layer(std::int64_t k, LayerCounts& out) const {
    out = {};
    // Owned edges of point layer k.
    for (std::int64_t j = 0; j < ny_; ++j)
      for_points(j, k, [&](std::int64_t i) { out.edge_vertices += static_cast<std::uint64_t>(__builtin_popcount(owned_crossings(i, j, k))); });
    if (k >= nz_ - 1) return;
    for (std::int64_t j = 0; j + 1 < ny_; ++j)
      for_cells(j, k, [&](std::int64_t i) {
        double s[8];
        const unsigned c = load(i, j, k, s);
        if (c == 0 || c == 255) return;
        bool ambiguous = false;
        const Entry& e = entry(c, s, ambiguous);
        ++out.crossed;
        out.ambiguous += ambiguous;
        out.triangles += e.count;
        out.interior_vertices += e.interior_count;
        out.max_triangles = std::max<std::uint32_t>(out.max_triangles, e.count);
      });
  }

  // ---- pass 2: filling --------------------------------------------------------------
  struct Scratch {
    LayerIds lower, upper;
  };

  // Meshes cell layers [k0, k1). vbase/tbase: first vertex / triangle of every layer.
  void fill_slab(std::int64_t k0, std::int64_t k1, const std::vector<std::uint64_t>& vbase,
                 const std::vector<std::uint64_t>& tbase, const std::vector<LayerCounts>& counts, Mesh& mesh,
                 Scratch& scratch) const {
    scratch.lower.reset(nx_, ny_);
    scratch.upper.reset(nx_, ny_);
    LayerIds* lower = &scratch.lower;
    LayerIds* upper = &scratch.upper;
    number_layer(k0, vbase[static_cast<std::size_t>(k0)], *lower, &mesh);
    for (std::int64_t k = k0; k < k1; ++k) {
      // The top point layer is written by whoever owns it: the next slab, or this one at the
      // top of the volume.
      const bool own_upper = k + 1 < k1 || k + 1 == nz_ - 1;
      number_layer(k + 1, vbase[static_cast<std::size_t>(k + 1)], *upper, own_upper ? &mesh : nullptr);
      fill_cells(k, *lower, *upper, vbase[static_cast<std::size_t>(k)] + counts[static_cast<std::size_t>(k)].edge_vertices,
                 tbase[static_cast<std::size_t>(k)], mesh);
      std::swap(lower, upper);
    }
  }

 private:
  // Brick x spans active in the brick row of point/cell row j, layer k.
  const std::vector<Span>& spans_for(std::int64_t by, std::int64_t bz) const {
    return spans_[static_cast<std::size_t>(by + bricks_[1] * bz)];
  }
  template <class F>
  void for_points(std::int64_t j, std::int64_t k, F&& f) const {
    const std::int64_t by = std::min(j / accel::kBrick, bricks_[1] - 1), bz = std::min(k / accel::kBrick, bricks_[2] - 1);
    for (const Span& s : spans_for(by, bz)) {
      const std::int64_t i0 = s.begin * accel::kBrick, i1 = s.end >= bricks_[0] ? nx_ : s.end * accel::kBrick;
      for (std::int64_t i = i0; i < i1; ++i) f(i);
    }
  }
  template <class F>
  void for_cells(std::int64_t j, std::int64_t k, F&& f) const {
    for (const Span& s : spans_for(j / accel::kBrick, k / accel::kBrick)) {
      const std::int64_t i0 = s.begin * accel::kBrick, i1 = std::min(s.end * accel::kBrick, nx_ - 1);
      for (std::int64_t i = i0; i < i1; ++i) f(i);
    }
  }

  std::int64_t index(std::int64_t i, std::int64_t j, std::int64_t k) const { return i + nx_ * (j + ny_ * k); }
  bool black(std::int64_t idx) const { return static_cast<double>(data_[idx]) >= t_; }

  // Bit a set when the owned edge along axis a of point (i,j,k) is crossed.
  unsigned owned_crossings(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t idx = index(i, j, k);
    const bool b = black(idx);
    unsigned bits = 0;
    if (i + 1 < nx_ && black(idx + 1) != b) bits |= 1u;
    if (j + 1 < ny_ && black(idx + nx_) != b) bits |= 2u;
    if (k + 1 < nz_ && black(idx + nx_ * ny_) != b) bits |= 4u;
    return bits;
  }

  unsigned load(std::int64_t i, std::int64_t j, std::int64_t k, double* s) const {
    const T* p = data_ + index(i, j, k);
    unsigned c = 0;
    for (int n = 0; n < 8; ++n) {
      s[n] = static_cast<double>(p[corner_offset_[n]]) - t_;
      c |= static_cast<unsigned>(s[n] >= 0.0) << n;
    }
    return c;
  }

  const Entry& entry(unsigned c, const double* s, bool& ambiguous) const {
    const cases::CaseInfo& ci = tables_.info(c);
    ambiguous = ci.ambiguous != 0 || ci.needs_interior;
    switch (opt_.method) {
      case Method::mc: return tables_.mc(c);
      case Method::greedy: return tables_.greedy(c);
      case Method::saddle: break;
    }
    if (!ambiguous) return tables_.entry_at(ci.base);
    const unsigned faces = topology::packed_face_decisions(s, ci);
    const unsigned interior = ci.needs_interior ? topology::interior_connections(s) : 0u;
    return tables_.entry(c, faces, interior);
  }

  // Index-space gradient at a sample point (central differences, one-sided at the border).
  std::array<double, 3> gradient(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t idx = index(i, j, k);
    std::array<double, 3> g{};
    const std::int64_t n[3] = {nx_, ny_, nz_}, stride[3] = {1, nx_, nx_ * ny_}, c[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      const bool lo = c[a] > 0, hi = c[a] + 1 < n[a];
      const double f1 = static_cast<double>(data_[hi ? idx + stride[a] : idx]);
      const double f0 = static_cast<double>(data_[lo ? idx - stride[a] : idx]);
      g[static_cast<std::size_t>(a)] = (f1 - f0) / ((hi && lo) ? 2.0 : 1.0);
    }
    return g;
  }

  // Unit normal from an index-space gradient: the gradient is a covector, so its world
  // components are divided (not multiplied) by the spacing. Points toward decreasing values
  // (black -> white) unless flipped.
  Vec3f normal_from(const std::array<double, 3>& g) const {
    double w[3] = {g[0] / spacing_[0], g[1] / spacing_[1], g[2] / spacing_[2]};
    const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    const double sign = opt_.flip ? 1.0 : -1.0;
    if (!(len > 0.0)) return {0.0f, 0.0f, 0.0f};
    return {static_cast<float>(sign * w[0] / len), static_cast<float>(sign * w[1] / len),
            static_cast<float>(sign * w[2] / len)};
  }

  Vec3f world(double x, double y, double z) const {
    return {static_cast<float>(origin_[0] + x * spacing_[0]), static_cast<float>(origin_[1] + y * spacing_[1]),
            static_cast<float>(origin_[2] + z * spacing_[2])};
  }

  // Numbers the crossed owned edges of point layer k from `base`; writes their vertices into
  // `mesh` when given (the layer's owner).
  void number_layer(std::int64_t k, std::uint64_t base, LayerIds& ids, Mesh* mesh) const {
    std::uint64_t next = base;
    for (std::int64_t j = 0; j < ny_; ++j)
      for_points(j, k, [&](std::int64_t i) {
        const unsigned bits = owned_crossings(i, j, k);
        for (int a = 0; a < 3; ++a) {
          if (!((bits >> a) & 1u)) continue;
          const auto id = static_cast<std::uint32_t>(next++);
          ids.at(i, j, a) = id;
          if (mesh) write_edge_vertex(i, j, k, a, id, *mesh);
        }
      });
  }

  void write_edge_vertex(std::int64_t i, std::int64_t j, std::int64_t k, int a, std::uint32_t id, Mesh& mesh) const {
    const std::int64_t stride[3] = {1, nx_, nx_ * ny_};
    const std::int64_t idx = index(i, j, k);
    const double f0 = static_cast<double>(data_[idx]), f1 = static_cast<double>(data_[idx + stride[a]]);
    const double s = std::clamp((t_ - f0) / (f1 - f0), kEdgeClamp, 1.0 - kEdgeClamp);
    double p[3] = {static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)};
    p[a] += s;
    mesh.positions[id] = world(p[0], p[1], p[2]);
    if (opt_.normals) {
      const auto g0 = gradient(i, j, k);
      const auto g1 = gradient(i + (a == 0), j + (a == 1), k + (a == 2));
      mesh.normals[id] = normal_from({g0[0] + s * (g1[0] - g0[0]), g0[1] + s * (g1[1] - g0[1]), g0[2] + s * (g1[2] - g0[2])});
    }
    if (opt_.values) mesh.values[id] = static_cast<float>(f0 + s * (f1 - f0));
  }

  // Trilinear value and index-space gradient at local point (x, y, z) of a cell (shifted).
  static double trilinear(const double* s, double x, double y, double z, double* g) {
    const double X[2] = {1 - x, x}, Y[2] = {1 - y, y}, Z[2] = {1 - z, z};
    double f = 0;
    g[0] = g[1] = g[2] = 0;
    for (int n = 0; n < 8; ++n) {
      const int a = n & 1, b = (n >> 1) & 1, c = (n >> 2) & 1;
      f += s[n] * X[a] * Y[b] * Z[c];
      g[0] += s[n] * (a ? 1 : -1) * Y[b] * Z[c];
      g[1] += s[n] * X[a] * (b ? 1 : -1) * Z[c];
      g[2] += s[n] * X[a] * Y[b] * (c ? 1 : -1);
    }
    return f;
  }

  // An interior vertex (the centre of a large disc, or a ring vertex of a tube): the centroid
  // of the edge vertices in its mask, moved onto the isosurface by a few Newton steps along
  // the gradient, and kept inside the cell.
  void write_interior(std::int64_t i, std::int64_t j, std::int64_t k, const double* s, std::uint16_t edges,
                    std::uint32_t id, Mesh& mesh) const {
    double p[3] = {0, 0, 0};
    int n = 0;
    for (int e = 0; e < 12; ++e) {
      if (!((edges >> e) & 1u)) continue;
      const auto c = cube::edge_corners(e);
      const double u = std::clamp(-s[c[0]] / (s[c[1]] - s[c[0]]), kEdgeClamp, 1.0 - kEdgeClamp);
      const auto q = cube::corner_position(c[0]);
      for (int a = 0; a < 3; ++a) p[a] += q[static_cast<std::size_t>(a)] + (a == cube::edge_axis(e) ? u : 0.0);
      ++n;
    }
    for (double& c : p) c /= n;
    double g[3];
    for (int it = 0; it < 8; ++it) {
      const double f = trilinear(s, p[0], p[1], p[2], g);
      const double gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
      if (!(gg > 0.0)) break;
      for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a] - f * g[a] / gg, kEdgeClamp, 1.0 - kEdgeClamp);
    }
    mesh.positions[id] = world(static_cast<double>(i) + p[0], static_cast<double>(j) + p[1], static_cast<double>(k) + p[2]);
    if (opt_.normals || opt_.values) {
      const double f = trilinear(s, p[0], p[1], p[2], g);
      if (opt_.normals) mesh.normals[id] = normal_from({g[0], g[1], g[2]});
      if (opt_.values) mesh.values[id] = static_cast<float>(f + t_);
    }
  }

  void fill_cells(std::int64_t k, const LayerIds& lower, const LayerIds& upper, std::uint64_t interior_base,
                  std::uint64_t tri_base, Mesh& mesh) const {
    if (k >= nz_ - 1) return;
    std::uint64_t next_interior = interior_base, next_tri = tri_base;
    for (std::int64_t j = 0; j + 1 < ny_; ++j)
      for_cells(j, k, [&](std::int64_t i) {
        double s[8];
        const unsigned c = load(i, j, k, s);
        if (c == 0 || c == 255) return;
        bool ambiguous = false;
        const Entry& e = entry(c, s, ambiguous);
        std::uint32_t local[cases::kInterior + cases::kMaxInterior];
        for (int edge = 0; edge < 12; ++edge) {
          if (!cube::edge_crossed(c, edge)) continue;
          const auto c0 = cube::corner_position(cube::edge_corners(edge)[0]);
          const LayerIds& ids = c0[2] ? upper : lower;
          local[edge] = ids.at(i + c0[0], j + c0[1], cube::edge_axis(edge));
        }
        const std::uint16_t* masks = tables_.interior(e);
        for (unsigned n = 0; n < e.interior_count; ++n) {
          local[cases::kInterior + n] = static_cast<std::uint32_t>(next_interior++);
          write_interior(i, j, k, s, masks[n], local[cases::kInterior + n], mesh);
        }
        const std::uint8_t* t = tables_.triangles(e);
        for (unsigned n = 0; n < e.count; ++n, t += 3)
          mesh.triangles[next_tri++] = {local[t[0]], local[t[1]], local[t[2]]};
      });
  }

  const T* data_;
  std::int64_t nx_, ny_, nz_;
  double t_;
  Vec3d origin_, spacing_;
  const ExtractOptions& opt_;
  const std::vector<std::vector<Span>>& spans_;
  Index3 bricks_;
  const Tables& tables_;
  std::int64_t corner_offset_[8];
};

}  // namespace

int worker_count(int requested) {
  // More workers than hardware threads gain nothing; TBB would cap them anyway (and say so
  // on stderr). The mesh does not depend on the count.
  const int hw = tbb::info::default_concurrency();
  return requested > 0 ? std::min(requested, hw) : hw;
}

Mesh run(const Volume& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (!std::isfinite(iso))
    throw Error(ErrorCode::usage, "threshold", fmt::format("{} is not a finite threshold", iso));
  const Index3 bricks = accel::MinMaxOctree::brick_grid(volume.dims());
  // Active brick spans per brick row (by, bz).
  std::vector<std::vector<Span>> spans(static_cast<std::size_t>(bricks[1] * bricks[2]));
  std::uint64_t visited = 0;
  for (std::int64_t bz = 0; bz < bricks[2]; ++bz)
    for (std::int64_t by = 0; by < bricks[1]; ++by) {
      auto& row = spans[static_cast<std::size_t>(by + bricks[1] * bz)];
      if (!active) {
        row.push_back({0, bricks[0]});
        visited += static_cast<std::uint64_t>(bricks[0]);
        continue;
      }
      const std::size_t base = static_cast<std::size_t>(bricks[0] * (by + bricks[1] * bz));
      for (std::int64_t bx = 0; bx < bricks[0]; ++bx) {
        if (!(*active)[base + static_cast<std::size_t>(bx)]) continue;
        ++visited;
        if (!row.empty() && row.back().end == bx) row.back().end = bx + 1;
        else row.push_back({bx, bx + 1});
      }
    }
  // A point owning a crossed edge always lies in an active brick (its cell in the same
  // brick is crossed), but its brick row for points is clamped at the top; bricks at the last
  // row/layer also cover the last point row/layer, handled by for_points.

  tbb::task_arena arena(worker_count(options.threads));
  Mesh mesh;
  dispatch_scalar(volume.type(), [&](auto tag) {
    using T = typename decltype(tag)::type;
    Kernel<T> kernel(volume, iso, options, spans, bricks);
    const std::int64_t nz = kernel.nz();
    std::vector<LayerCounts> counts(static_cast<std::size_t>(nz));
    const auto caller = std::this_thread::get_id();
    std::atomic<std::int64_t> done{0};
    auto report = [&](double base, double weight, std::int64_t total) {
      if (options.progress && std::this_thread::get_id() == caller)
        options.progress(base + weight * static_cast<double>(done.load()) / static_cast<double>(total));
    };
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nz, 4), [&](const tbb::blocked_range<std::int64_t>& r) {
        for (std::int64_t k = r.begin(); k < r.end(); ++k) kernel.count_layer(k, counts[static_cast<std::size_t>(k)]);
        done += r.size();
        report(0.0, 0.4, nz);
      });
    });
    // Prefix sums.
    std::vector<std::uint64_t> vbase(static_cast<std::size_t>(nz) + 1), tbase(static_cast<std::size_t>(nz) + 1);
    ExtractStats st;
    for (std::size_t k = 0; k < counts.size(); ++k) {
      vbase[k + 1] = vbase[k] + counts[k].edge_vertices + counts[k].interior_vertices;
      tbase[k + 1] = tbase[k] + counts[k].triangles;
      st.crossed_cells += counts[k].crossed;
      st.ambiguous_cells += counts[k].ambiguous;
      st.interior_vertices += counts[k].interior_vertices;
      st.max_triangles_per_cell = std::max(st.max_triangles_per_cell, counts[k].max_triangles);
    }
    const std::uint64_t nv = vbase.back(), nt = tbase.back();
    if (nv > 0xFFFFFFFEull)
      throw Error(ErrorCode::too_large, "extract",
                  fmt::format("the mesh would have {} vertices; 32-bit indices allow at most 4,294,967,294", nv),
                  "extract a sub-volume or a coarser sampling");
    try {
      mesh.positions.resize(nv);
      if (options.normals) mesh.normals.resize(nv);
      if (options.values) mesh.values.resize(nv);
      mesh.triangles.resize(nt);
    } catch (const std::bad_alloc&) {
      throw Error(ErrorCode::too_large, "extract",
                  fmt::format("cannot allocate a mesh of {} vertices and {} triangles", nv, nt));
    }
    using Scratch = typename Kernel<T>::Scratch;
    tbb::enumerable_thread_specific<Scratch> scratch;
    done = 0;
    const std::int64_t cell_layers = nz - 1;
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, cell_layers, 4), [&](const tbb::blocked_range<std::int64_t>& r) {
        kernel.fill_slab(r.begin(), r.end(), vbase, tbase, counts, mesh, scratch.local());
        done += r.size();
        report(0.4, 0.6, cell_layers);
      });
    });
    st.visited_bricks = visited;
    st.total_bricks = static_cast<std::uint64_t>(bricks[0] * bricks[1] * bricks[2]);
    if (stats) *stats = st;
  });
  if (options.progress) options.progress(1.0);
  if (stats) stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return mesh;
}

}  // namespace saddle::pipeline

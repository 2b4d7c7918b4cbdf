// Criterion (a) (Natarajan 1991, §2; docs/algorithms.md): mesh S and isosurface I within one
// cell of each other — every point of one has a point of the other inside the axis-aligned box of
// side 2*spacing centred on it, i.e. [p - 1, p + 1]^3 in index units. Sampled both ways:
//
//   S -> I at every vertex and triangle centroid. The box holds a point of I iff the minimum and
//   maximum of F over the box bracket t (the box is connected, F continuous). F is trilinear in
//   each cell, so its extremes over the box are at the corners of the box's pieces in each cell:
//   coordinates from {box end, grid planes inside the box} per axis, at most 4^3 evaluations.
//   A point inside a crossed cell passes at once: the box contains that whole cell.
//   I -> S at every crossing of a grid edge and at the exact surface points on four x-parallel
//   lines of each crossed cell. A cell holding a triangle lies inside the box of any of its
//   points, so such samples pass at once; otherwise the triangles of the cells the box overlaps
//   are tested against the box with the separating-axis test (Akenine-Möller, "Fast 3D
//   triangle-box overlap testing", JGT 6(1), 2001).
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

using P3 = std::array<double, 3>;

double dot(const P3& a, const P3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
P3 sub(const P3& a, const P3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
P3 cross(const P3& a, const P3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Does triangle (a, b, c) meet the box centred at `center` with half-width `half` (all axes)?
bool triangle_meets_box(const P3& center, double half, const P3& a, const P3& b, const P3& c) {
  const std::array<P3, 3> v{sub(a, center), sub(b, center), sub(c, center)};
  auto separated = [&](const P3& axis) {
    const double r = half * (std::abs(axis[0]) + std::abs(axis[1]) + std::abs(axis[2]));
    const double p0 = dot(v[0], axis), p1 = dot(v[1], axis), p2 = dot(v[2], axis);
    return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
  };
  for (std::size_t k = 0; k < 3; ++k) {
    P3 axis{0, 0, 0};
    axis[k] = 1;
    if (separated(axis)) return false;
  }
  const std::array<P3, 3> edge{sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])};
  if (separated(cross(edge[0], edge[1]))) return false;
  for (std::size_t k = 0; k < 3; ++k)
    for (const P3& e : edge) {
      P3 unit{0, 0, 0};
      unit[k] = 1;
      if (separated(cross(unit, e))) return false;
    }
  return true;
}

// One bit per cell of [first, first + n) (a slab's grid holds some cell layers).
class CellBits {
 public:
  CellBits(std::uint64_t first, std::uint64_t n) : first_(first), n_(n), bits_((n + 63) / 64, 0) {}
  void set(std::uint64_t i) {
    i -= first_;
    if (i < n_) bits_[i / 64] |= std::uint64_t{1} << (i % 64);
  }
  bool test(std::uint64_t i) const {
    i -= first_;
    return i < n_ && ((bits_[i / 64] >> (i % 64)) & 1u) != 0;
  }

 private:
  std::uint64_t first_, n_;
  std::vector<std::uint64_t> bits_;
};

}  // namespace

// How far vertex v is from the trilinear surface (VerifyReport::max_displacement), in cells.
double displacement(const SampleGrid& grid, const WorkMesh& mesh, std::size_t v) {
  const VertexInfo& info = mesh.info[v];
  if (info.kind == VertexKind::edge) {
    const Index3& l = info.lower;
    Index3 u = l;
    u[info.axis] += 1;
    const double f0 = grid.value(l[0], l[1], l[2]), f1 = grid.value(u[0], u[1], u[2]);
    return std::abs(info.param - (grid.iso() - f0) / (f1 - f0));
  }
  if (info.kind != VertexKind::interior) return 0.0;  // the crossings check reports those
  const std::array<double, 8> s = grid.cell_values(info.lower);
  P3 q{};
  for (std::size_t a = 0; a < 3; ++a) q[a] = std::clamp(mesh.index_pos[v][a] - static_cast<double>(info.lower[a]), 0.0, 1.0);
  const double x = q[0], y = q[1], z = q[2];
  double f = 0.0;
  P3 g{0, 0, 0};
  for (int n = 0; n < 8; ++n) {
    const double wx = (n & 1) ? x : 1 - x, wy = (n & 2) ? y : 1 - y, wz = (n & 4) ? z : 1 - z;
    const double sx = (n & 1) ? 1.0 : -1.0, sy = (n & 2) ? 1.0 : -1.0, sz = (n & 4) ? 1.0 : -1.0;
    const double value = s[static_cast<std::size_t>(n)];
    f += value * wx * wy * wz;
    g[0] += value * sx * wy * wz;
    g[1] += value * wx * sy * wz;
    g[2] += value * wx * wy * sz;
  }
  f -= grid.iso();
  const double diagonal = std::sqrt(3.0), len = std::sqrt(dot(g, g));
  if (f == 0.0) return 0.0;
  return len > 0.0 ? std::min(std::abs(f) / len, diagonal) : diagonal;
}

void GeometryTally::add(const GeometryTally& o) {
  mesh_samples += o.mesh_samples;
  mesh_far += o.mesh_far;
  surface_samples += o.surface_samples;
  surface_far += o.surface_far;
  displaced += o.displaced;
  largest = std::max(largest, o.largest);
}

void check_geometry(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                    int threads, double max_displacement, VerifyReport& report) {
  report_geometry(tally_geometry(grid, mesh, cells, threads, max_displacement, 0, grid.dims()[2]), max_displacement,
                  report);
}

GeometryTally tally_geometry(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                             int threads, double max_displacement, std::int64_t k0, std::int64_t k1) {
  const Index3& d = grid.dims();
  const double iso = grid.iso();
  CellBits has_triangles(grid.first_cell(), grid.end_cell() - grid.first_cell());
  for (std::uint64_t c : cells.cells) has_triangles.set(c);

  // Triangles that span cells, bucketed by the cells their bounding box overlaps (large ones
  // are kept in one list that every slow query scans).
  std::vector<std::pair<std::uint64_t, std::uint32_t>> spanning_buckets;
  std::vector<std::uint32_t> spanning_large;
  for (std::uint32_t t : cells.spanning) {
    Index3 lo{}, hi{};
    std::uint64_t volume = 1;
    for (std::size_t a = 0; a < 3; ++a) {
      double mn = mesh.index_pos[mesh.triangles[t][0]][a], mx = mn;
      for (std::uint32_t v : mesh.triangles[t]) {
        mn = std::min(mn, mesh.index_pos[v][a]);
        mx = std::max(mx, mesh.index_pos[v][a]);
      }
      const double top = static_cast<double>(d[a] - 2);
      lo[a] = static_cast<std::int64_t>(std::clamp(std::floor(mn), 0.0, top));
      hi[a] = static_cast<std::int64_t>(std::clamp(std::floor(mx), 0.0, top));
      volume *= static_cast<std::uint64_t>(hi[a] - lo[a] + 1);
    }
    if (volume > 512) {
      spanning_large.push_back(t);
      continue;
    }
    for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
      for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i) spanning_buckets.emplace_back(grid.cell_index(i, j, k), t);
  }
  std::sort(spanning_buckets.begin(), spanning_buckets.end());

  auto cell_crossed = [&](const Index3& c) {
    const int ci = SampleGrid::case_index(grid.cell_values(c), iso);
    return ci != 0 && ci != 255;
  };
  // S -> I: is there a point of I in the box [p - 1, p + 1] (clipped to the volume)?
  auto surface_near = [&](const P3& p) {
    bool inside = true;
    for (std::size_t a = 0; a < 3; ++a)
      inside = inside && p[a] >= 0.0 && p[a] <= static_cast<double>(d[a] - 1);
    if (inside && cell_crossed(grid.cell_containing(p))) return true;
    std::array<std::array<double, 4>, 3> coords{};
    std::array<int, 3> count{};
    for (std::size_t a = 0; a < 3; ++a) {
      const double lo = std::max(p[a] - 1.0, 0.0), hi = std::min(p[a] + 1.0, static_cast<double>(d[a] - 1));
      if (lo > hi) return false;
      int n = 0;
      coords[a][static_cast<std::size_t>(n++)] = lo;
      for (double g = std::floor(lo) + 1.0; g < hi && n < 3; g += 1.0) coords[a][static_cast<std::size_t>(n++)] = g;
      if (hi > lo) coords[a][static_cast<std::size_t>(n++)] = hi;
      count[a] = n;
    }
    double mn = INFINITY, mx = -INFINITY;
    for (int i = 0; i < count[0]; ++i)
      for (int j = 0; j < count[1]; ++j)
        for (int k = 0; k < count[2]; ++k) {
          const double f = grid.interpolate({coords[0][static_cast<std::size_t>(i)], coords[1][static_cast<std::size_t>(j)],
                                             coords[2][static_cast<std::size_t>(k)]});
          mn = std::min(mn, f);
          mx = std::max(mx, f);
        }
    return mn <= iso && iso <= mx;
  };
  // I -> S: does a triangle meet the box [q - 1, q + 1]?
  auto mesh_near = [&](const P3& q) {
    auto meets = [&](std::uint32_t t) {
      const Triangle& tri = mesh.triangles[t];
      return triangle_meets_box(q, 1.0, mesh.index_pos[tri[0]], mesh.index_pos[tri[1]], mesh.index_pos[tri[2]]);
    };
    Index3 lo{}, hi{};
    for (std::size_t a = 0; a < 3; ++a) {
      const double top = static_cast<double>(d[a] - 2);
      lo[a] = static_cast<std::int64_t>(std::clamp(std::floor(q[a] - 1.0), 0.0, top));
      hi[a] = static_cast<std::int64_t>(std::clamp(std::floor(q[a] + 1.0), 0.0, top));
    }
    for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
      for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
          const std::uint64_t cell = grid.cell_index(i, j, k);
          if (has_triangles.test(cell)) {
            const auto [first, last] = triangles_of_cell(cells, cell);
            for (std::size_t x = first; x < last; ++x)
              if (meets(cells.triangles_by_cell[x])) return true;
          }
          auto it = std::lower_bound(spanning_buckets.begin(), spanning_buckets.end(),
                                     std::pair<std::uint64_t, std::uint32_t>{cell, 0});
          for (; it != spanning_buckets.end() && it->first == cell; ++it)
            if (meets(it->second)) return true;
        }
    for (std::uint32_t t : spanning_large)
      if (meets(t)) return true;
    return false;
  };

  // S -> I over vertices, then centroids.
  const std::size_t nv = mesh.info.size(), nt = mesh.triangles.size();
  constexpr std::size_t grain = 1 << 14;
  std::vector<std::uint64_t> far_vertex(chunk_count(nv, grain), 0), far_centroid(chunk_count(nt, grain), 0);
  std::vector<std::uint64_t> vertex_samples(far_vertex.size(), 0);
  parallel_chunks(nv, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t v = begin; v < end; ++v) {
      if (!mesh.used[v] || !mesh.owns_vertex(v)) continue;
      ++vertex_samples[chunk];
      if (!surface_near(mesh.index_pos[v])) ++far_vertex[chunk];
    }
  });
  parallel_chunks(nt, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t t = begin; t < end; ++t) {
      if (!mesh.owns_triangle(t)) continue;
      const Triangle& tri = mesh.triangles[t];
      P3 c{};
      for (std::size_t a = 0; a < 3; ++a)
        c[a] = (mesh.index_pos[tri[0]][a] + mesh.index_pos[tri[1]][a] + mesh.index_pos[tri[2]][a]) / 3.0;
      if (!surface_near(c)) ++far_centroid[chunk];
    }
  });
  std::uint64_t mesh_samples = 0, mesh_far = 0;
  for (std::size_t t = 0; t < nt; ++t) mesh_samples += mesh.owns_triangle(t);
  for (std::size_t c = 0; c < far_vertex.size(); ++c) {
    mesh_samples += vertex_samples[c];
    mesh_far += far_vertex[c];
  }
  for (std::uint64_t f : far_centroid) mesh_far += f;

  // I -> S over the grid points' edges and the crossed cells' x-lines.
  const std::uint64_t first_point = grid.point_index(0, 0, k0);
  const std::uint64_t points = grid.point_index(0, 0, k1) - first_point;
  constexpr std::size_t pgrain = 1 << 15;
  const std::size_t pchunks = chunk_count(points, pgrain);
  std::vector<std::uint64_t> surf_samples(pchunks, 0), surf_far(pchunks, 0);
  parallel_chunks(points, pgrain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t p = begin + first_point; p < end + first_point; ++p) {
      const Index3 q = grid.point_of_index(p);
      const double f0 = grid.value(p);
      // Edge crossings.
      for (int axis = 0; axis < 3; ++axis) {
        const auto a = static_cast<std::size_t>(axis);
        if (q[a] + 1 >= d[a]) continue;
        Index3 r = q;
        r[a] += 1;
        const double f1 = grid.value(r[0], r[1], r[2]);
        if ((f0 >= iso) == (f1 >= iso)) continue;
        ++surf_samples[chunk];
        bool near = false;
        const std::size_t b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
        for (int db = 0; db < 2 && !near; ++db)
          for (int dc = 0; dc < 2 && !near; ++dc) {
            Index3 cell = q;
            cell[b] -= db;
            cell[c] -= dc;
            if (cell[b] < 0 || cell[c] < 0 || cell[b] > d[b] - 2 || cell[c] > d[c] - 2) continue;
            near = has_triangles.test(grid.cell_index(cell[0], cell[1], cell[2]));
          }
        if (!near) {
          P3 x{static_cast<double>(q[0]), static_cast<double>(q[1]), static_cast<double>(q[2])};
          x[a] += (iso - f0) / (f1 - f0);
          near = mesh_near(x);
        }
        if (!near) ++surf_far[chunk];
      }
      // Surface points inside the cell whose corner 0 is this point.
      if (q[0] + 1 >= d[0] || q[1] + 1 >= d[1] || q[2] + 1 >= d[2]) continue;
      const std::uint64_t cell = grid.cell_index(q[0], q[1], q[2]);
      const std::array<double, 8> v = grid.cell_values(q);
      const int ci = SampleGrid::case_index(v, iso);
      if (ci == 0 || ci == 255) continue;
      const bool cell_has = has_triangles.test(cell);
      for (double y : {0.25, 0.75})
        for (double z : {0.25, 0.75}) {
          const double g0 = (1 - y) * (1 - z) * v[0] + y * (1 - z) * v[2] + (1 - y) * z * v[4] + y * z * v[6] - iso;
          const double g1 = (1 - y) * (1 - z) * v[1] + y * (1 - z) * v[3] + (1 - y) * z * v[5] + y * z * v[7] - iso;
          if ((g0 >= 0) == (g1 >= 0)) continue;
          ++surf_samples[chunk];
          if (cell_has) continue;
          const P3 x{static_cast<double>(q[0]) + g0 / (g0 - g1), static_cast<double>(q[1]) + y,
                     static_cast<double>(q[2]) + z};
          if (!mesh_near(x)) ++surf_far[chunk];
        }
    }
  });
  std::uint64_t surface_samples = 0, surface_far = 0;
  for (std::size_t c = 0; c < pchunks; ++c) {
    surface_samples += surf_samples[c];
    surface_far += surf_far[c];
  }

  double largest = 0.0;
  std::uint64_t displaced = 0;
  for (std::size_t v = 0; v < mesh.info.size(); ++v) {
    if (!mesh.used[v] || !mesh.owns_vertex(v)) continue;
    const double dv = displacement(grid, mesh, v);
    largest = std::max(largest, dv);
    displaced += dv > max_displacement;
  }
  GeometryTally tally;
  tally.mesh_samples = mesh_samples;
  tally.mesh_far = mesh_far;
  tally.surface_samples = surface_samples;
  tally.surface_far = surface_far;
  tally.displaced = displaced;
  tally.largest = largest;
  return tally;
}

void report_geometry(const GeometryTally& tally, double max_displacement, VerifyReport& report) {
  const std::uint64_t mesh_samples = tally.mesh_samples, mesh_far = tally.mesh_far;
  const std::uint64_t surface_samples = tally.surface_samples, surface_far = tally.surface_far;
  const std::uint64_t displaced = tally.displaced;
  const double largest = tally.largest;
  report.max_displacement = largest;

  VerifyCheck check;
  check.name = "geometry";
  check.tested = mesh_samples + surface_samples;
  check.failed = mesh_far + surface_far + displaced;
  check.passed = check.failed == 0;
  check.summary = fmt::format(
      "{} of {} mesh samples (vertices, centroids) have no isosurface point within one cell; {} of {} "
      "isosurface samples (edge crossings, in-cell points) have no mesh point within one cell; "
      "largest vertex displacement {:.3g} cells",
      group_digits(mesh_far), group_digits(mesh_samples), group_digits(surface_far),
      group_digits(surface_samples), largest);
  if (std::isfinite(max_displacement))
    check.summary += fmt::format(" ({} vertices beyond {:.3g})", group_digits(displaced), max_displacement);
  report.checks.push_back(std::move(check));
}

}  // namespace saddle::verify_detail

// Self-intersections: no two triangles of the (welded) mesh share a point other than a common
// vertex or a point of a common edge. The only file of saddle that uses CGAL: its
// Exact_predicates_inexact_constructions_kernel evaluates every predicate below exactly on
// double input (interval filter, exact fallback), and the positions tested are the doubles of
// WorkMesh::index_pos, so the answer has no epsilon.
//
// The pair test (triangles_intersect), by the number of vertices the two triangles share:
//   0  CGAL's triangle-triangle test (it handles the coplanar case);
//   1  (common vertex s; a = s b c, a' = s e f) they meet beyond s iff segment bc meets a' or
//      segment ef meets a. Not coplanar: a ∩ a' lies on the line L where the planes meet, which
//      passes through s, and a ∩ L = [s, q] with q on bc (or q = s); likewise a' ∩ L = [s, q'],
//      q' on ef; the two overlap beyond s iff the nearer of q, q' lies in the other triangle.
//      Coplanar: near s the triangles are their angular sectors at s; if the sectors overlap
//      beyond s, follow a boundary ray of their intersection (an edge of one triangle, say from s
//      to x): it leaves the other triangle through that one's opposite edge at y, and the nearer
//      of x, y is a point of an opposite edge inside the other triangle. The converse is plain:
//      a point of bc is not s.
//   2  (common edge pq, apexes r and r') not coplanar: the planes meet in the line pq, and each
//      triangle meets that line in pq only; coplanar: they overlap iff r and r' are on the same
//      side of pq.
//   3  the same triangle twice: they coincide, which is an intersection.
// Triangles with collinear corners have no plane; they are skipped and counted
// (degenerate_triangles reports them).
//
// Candidate pairs. When every triangle has a cell and lies (exactly, in index coordinates) in
// its closed cell, and no grid edge carries two vertices, only pairs in one cell and pairs in two
// cells sharing a face need a test. For triangles a in cell A and a' in cell B != A: a ∩ a' lies
// in G = A ∩ B (empty, a grid point, a grid edge or a face), and a ∩ G is the convex hull of the
// vertices of a that lie in G (G is a face of the box A, cut out by a supporting plane, and a is
// in A). If G is a grid edge or point, it holds at most one vertex, so the two hulls are that
// vertex at most: a common vertex. If G is a face, with S and S' the vertices of a and a' in G,
// a ∩ a' = hull(S) ∩ hull(S'): nothing to test when either set is in the other and has at most
// two vertices (the hull is then a common vertex or edge), a comparison of positions when both
// are single vertices, the pair test otherwise. This is the argument of the issue ("a per-cell
// guarantee is enough"), made exact: the pairs across a face are still tested, because two
// cells may pair the crossings on their common face differently. Any other mesh gets a uniform
// grid over the triangles' bounding boxes; a pair is tested in the bucket that holds the lowest
// corner of the intersection of its two boxes, so exactly once.
//
// Pairs are reported in triangle order whatever the thread count.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Intersections_3/Segment_3_Triangle_3.h>
#include <CGAL/Intersections_3/Triangle_3_Triangle_3.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Segment = Kernel::Segment_3;
using Face3 = Kernel::Triangle_3;

constexpr std::uint64_t kNoCell = ~std::uint64_t{0};

struct Box {
  std::array<double, 3> lo{}, hi{};
};

bool boxes_meet(const Box& a, const Box& b) {
  for (std::size_t i = 0; i < 3; ++i)
    if (a.hi[i] < b.lo[i] || b.hi[i] < a.lo[i]) return false;
  return true;
}

// Exact: do the triangles share a point other than a common vertex or a point of a common edge?
bool triangles_intersect(const Triangle& a, const Triangle& b, const std::vector<Point>& pts) {
  std::array<bool, 3> a_shared{}, b_shared{};
  int shared = 0;
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      if (a[i] == b[j]) {
        a_shared[i] = b_shared[j] = true;
        ++shared;
      }
  auto at = [&](std::uint32_t v) -> const Point& { return pts[v]; };
  if (shared == 3) return true;
  if (shared == 0) return CGAL::do_intersect(Face3(at(a[0]), at(a[1]), at(a[2])), Face3(at(b[0]), at(b[1]), at(b[2])));
  std::array<std::uint32_t, 3> ra{}, rb{};
  {
    // a's shared corners first, then its others; b: the same shared corners, then its others.
    int k = 0;
    for (std::size_t i = 0; i < 3; ++i)
      if (a_shared[i]) ra[static_cast<std::size_t>(k++)] = a[i];
    for (std::size_t i = 0; i < 3; ++i)
      if (!a_shared[i]) ra[static_cast<std::size_t>(k++)] = a[i];
    for (int i = 0; i < shared; ++i) rb[static_cast<std::size_t>(i)] = ra[static_cast<std::size_t>(i)];
    k = shared;
    for (std::size_t j = 0; j < 3; ++j)
      if (!b_shared[j]) rb[static_cast<std::size_t>(k++)] = b[j];
  }
  if (shared == 2) {
    const Point &p = at(ra[0]), &q = at(ra[1]), &r = at(ra[2]), &s = at(rb[2]);
    if (!CGAL::coplanar(p, q, r, s)) return false;
    return CGAL::coplanar_orientation(p, q, r, s) == CGAL::POSITIVE;
  }
  const Point& s = at(ra[0]);
  return CGAL::do_intersect(Segment(at(ra[1]), at(ra[2])), Face3(s, at(rb[1]), at(rb[2]))) ||
         CGAL::do_intersect(Segment(at(rb[1]), at(rb[2])), Face3(s, at(ra[1]), at(ra[2])));
}

struct PairList {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (smaller, larger) work indices
  std::uint64_t tested = 0;
};

// Runs of equal cells in CellAssignment::cells.
struct CellRuns {
  std::vector<std::uint64_t> cell;
  std::vector<std::size_t> begin;  // begin[i] .. begin[i + 1]
};

CellRuns cell_runs(const CellAssignment& cells) {
  CellRuns runs;
  for (std::size_t i = 0; i < cells.cells.size(); ++i)
    if (i == 0 || cells.cells[i] != cells.cells[i - 1]) {
      runs.cell.push_back(cells.cells[i]);
      runs.begin.push_back(i);
    }
  runs.begin.push_back(cells.cells.size());
  return runs;
}

// Every triangle lies in its closed cell, exactly.
bool triangles_in_their_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                              int threads) {
  constexpr std::size_t grain = 1 << 15;
  std::vector<std::uint8_t> outside(chunk_count(cells.cells.size(), grain), 0);
  parallel_chunks(cells.cells.size(), grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end && !outside[chunk]; ++i) {
      if (!mesh.owns_triangle(cells.triangles_by_cell[i])) continue;
      const Index3 c = grid.cell_of_index(cells.cells[i]);
      for (std::uint32_t v : mesh.triangles[cells.triangles_by_cell[i]])
        for (std::size_t a = 0; a < 3; ++a) {
          const double x = mesh.index_pos[v][a];
          if (!(x >= static_cast<double>(c[a]) && x <= static_cast<double>(c[a] + 1))) outside[chunk] = 1;
        }
    }
  });
  return std::find(outside.begin(), outside.end(), 1) == outside.end();
}

// No grid edge (a closed segment between neighbouring grid points) holds two vertices.
bool one_vertex_per_grid_edge(const SampleGrid& grid, const WorkMesh& mesh, const Ownership& own) {
  const Index3& d = grid.dims();
  std::vector<std::uint64_t> keys;
  for (std::size_t v = 0; v < mesh.index_pos.size(); ++v) {
    if (!mesh.used[v]) continue;
    const std::array<double, 3>& p = mesh.index_pos[v];
    std::array<bool, 3> integral{};
    for (std::size_t a = 0; a < 3; ++a)
      integral[a] = p[a] == std::floor(p[a]) && p[a] >= 0.0 && p[a] <= static_cast<double>(d[a] - 1);
    for (std::size_t a = 0; a < 3; ++a) {
      const std::size_t b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
      if (!integral[b] || !integral[c] || !(p[a] >= 0.0 && p[a] <= static_cast<double>(d[a] - 1))) continue;
      const auto lo = static_cast<std::int64_t>(std::floor(p[a]));
      for (std::int64_t e : {integral[a] ? lo - 1 : lo, lo}) {
        if (e < 0 || e > d[a] - 2) continue;
        if (!integral[a] && e != lo) continue;
        Index3 q{static_cast<std::int64_t>(p[0]), static_cast<std::int64_t>(p[1]), static_cast<std::int64_t>(p[2])};
        q[a] = e;
        keys.push_back(edge_key(grid.point_index(q[0], q[1], q[2]), static_cast<int>(a)));
        if (!integral[a]) break;
      }
    }
  }
  std::sort(keys.begin(), keys.end());
  // Only the edges of owned point layers count (all the vertices near them are at hand).
  const auto layer = static_cast<std::uint64_t>(d[0] * d[1]);
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] == keys[i - 1] && own.point_layer(static_cast<std::int64_t>(keys[i] / 3 / layer))) return false;
  return true;
}

}  // namespace

namespace {

struct Search {
  bool by_cell = true;
  std::uint64_t tested = 0, degenerate = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // work indices, sorted
};

// The candidate pairs' exact tests: cell by cell (within a cell, across its upper faces) when
// every triangle lies in its cell and no grid edge holds two vertices, else (when
// `allow_grid`) on a uniform grid of the triangles' boxes. Counts what `own` owns.
Search search_pairs(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells, int threads,
                    const Ownership& own, bool allow_grid, bool force_grid = false) {
  const std::size_t nt = mesh.triangles.size();
  std::vector<Point> pts;
  pts.reserve(mesh.index_pos.size());
  for (const std::array<double, 3>& p : mesh.index_pos) pts.emplace_back(p[0], p[1], p[2]);

  constexpr std::size_t grain = 1 << 14;
  std::vector<std::uint8_t> degenerate(nt, 0);
  parallel_chunks(nt, grain, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t t = begin; t < end; ++t) {
      const Triangle& tri = mesh.triangles[t];
      degenerate[t] = CGAL::collinear(pts[tri[0]], pts[tri[1]], pts[tri[2]]) ? 1 : 0;
    }
  });
  std::uint64_t degenerate_count = 0;
  for (std::size_t t = 0; t < nt; ++t) degenerate_count += degenerate[t] != 0 && mesh.owns_triangle(t);
  // Boxes are recomputed where needed rather than stored (the mesh may have millions of triangles).
  auto box_of = [&](std::uint32_t t) {
    Box b;
    const Triangle& tri = mesh.triangles[t];
    for (std::size_t a = 0; a < 3; ++a) {
      const double x = mesh.index_pos[tri[0]][a], y = mesh.index_pos[tri[1]][a], z = mesh.index_pos[tri[2]][a];
      b.lo[a] = std::min({x, y, z});
      b.hi[a] = std::max({x, y, z});
    }
    return b;
  };

  bool spanning_owned = false;
  for (std::uint32_t t : cells.spanning) spanning_owned = spanning_owned || mesh.owns_triangle(t);
  const bool by_cell = !force_grid && !spanning_owned && triangles_in_their_cells(grid, mesh, cells, threads) &&
                       one_vertex_per_grid_edge(grid, mesh, own);
  Search result;
  result.by_cell = by_cell;
  result.degenerate = degenerate_count;
  if (!by_cell && !allow_grid) return result;

  // Tests one candidate pair (boxes already known to meet, neither triangle degenerate).
  auto test = [&](PairList& out, std::uint32_t s, std::uint32_t t) {
    ++out.tested;
    if (triangles_intersect(mesh.triangles[s], mesh.triangles[t], pts))
      out.pairs.emplace_back(std::min(s, t), std::max(s, t));
  };

  std::vector<PairList> lists;
  if (by_cell) {
    const CellRuns runs = cell_runs(cells);
    const std::size_t run_count = runs.cell.size();
    constexpr std::size_t run_grain = 1 << 12;
    lists.resize(chunk_count(run_count, run_grain));
    auto run_of = [&](std::uint64_t cell) -> std::ptrdiff_t {
      const auto it = std::lower_bound(runs.cell.begin(), runs.cell.end(), cell);
      return it != runs.cell.end() && *it == cell ? it - runs.cell.begin() : -1;
    };
    parallel_chunks(run_count, run_grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
      PairList& out = lists[chunk];
      for (std::size_t r = begin; r < end; ++r) {
        if (!own.cell_layer(grid.cell_of_index(runs.cell[r])[2])) continue;
        const std::size_t first = runs.begin[r], last = runs.begin[r + 1];
        const std::uint32_t* tris = cells.triangles_by_cell.data();
        // Pairs within the cell.
        for (std::size_t i = first; i < last; ++i) {
          if (degenerate[tris[i]]) continue;
          for (std::size_t j = i + 1; j < last; ++j)
            if (!degenerate[tris[j]] && boxes_meet(box_of(tris[i]), box_of(tris[j]))) test(out, tris[i], tris[j]);
        }
        // Pairs across the cell's three upper faces.
        const Index3 c = grid.cell_of_index(runs.cell[r]);
        for (std::size_t axis = 0; axis < 3; ++axis) {
          if (c[axis] + 1 >= grid.cell_dim(static_cast<int>(axis))) continue;
          const double plane = static_cast<double>(c[axis] + 1);
          // The vertices of a triangle on the face, as a sorted list of up to 3 indices.
          struct OnFace {
            std::uint32_t triangle;
            std::array<std::uint32_t, 3> v;
            int n;
          };
          auto on_face = [&](std::uint32_t t) {
            OnFace f{t, {}, 0};
            for (std::uint32_t v : mesh.triangles[t])
              if (mesh.index_pos[v][axis] == plane) f.v[static_cast<std::size_t>(f.n++)] = v;
            sort_small(f.v.data(), f.n);
            return f;
          };
          bool touches = false;
          for (std::size_t i = first; i < last && !touches; ++i) touches = box_of(tris[i]).hi[axis] == plane;
          if (!touches) continue;
          Index3 n = c;
          n[axis] += 1;
          const std::ptrdiff_t other = run_of(grid.cell_index(n[0], n[1], n[2]));
          if (other < 0) continue;
          const std::size_t ofirst = runs.begin[static_cast<std::size_t>(other)];
          const std::size_t olast = runs.begin[static_cast<std::size_t>(other) + 1];
          for (std::size_t i = first; i < last; ++i) {
            if (degenerate[tris[i]] || box_of(tris[i]).hi[axis] != plane) continue;
            const OnFace fa = on_face(tris[i]);
            for (std::size_t j = ofirst; j < olast; ++j) {
              if (degenerate[tris[j]] || box_of(tris[j]).lo[axis] != plane) continue;
              const OnFace fb = on_face(tris[j]);
              auto within = [](const OnFace& x, const OnFace& y) {
                return x.n <= 2 && std::includes(y.v.begin(), y.v.begin() + y.n, x.v.begin(), x.v.begin() + x.n);
              };
              if (within(fa, fb) || within(fb, fa)) continue;  // a common vertex or edge
              if (fa.n == 1 && fb.n == 1) {
                ++out.tested;
                if (mesh.index_pos[fa.v[0]] == mesh.index_pos[fb.v[0]])
                  out.pairs.emplace_back(std::min(fa.triangle, fb.triangle), std::max(fa.triangle, fb.triangle));
                continue;
              }
              if (boxes_meet(box_of(tris[i]), box_of(tris[j]))) test(out, tris[i], tris[j]);
            }
          }
        }
      }
    });
  } else {
    // Uniform grid over the boxes of the non-degenerate triangles.
    const auto top_cell = static_cast<double>(grid.dims()[2] - 2);
    std::vector<Box> boxes(nt);
    parallel_chunks(nt, grain, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
      for (std::size_t t = begin; t < end; ++t) boxes[t] = box_of(static_cast<std::uint32_t>(t));
    });
    Box all;
    all.lo.fill(std::numeric_limits<double>::infinity());
    all.hi.fill(-std::numeric_limits<double>::infinity());
    double extent = 0.0;
    std::size_t counted = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      if (degenerate[t]) continue;
      for (std::size_t a = 0; a < 3; ++a) {
        all.lo[a] = std::min(all.lo[a], boxes[t].lo[a]);
        all.hi[a] = std::max(all.hi[a], boxes[t].hi[a]);
      }
      extent += std::max({boxes[t].hi[0] - boxes[t].lo[0], boxes[t].hi[1] - boxes[t].lo[1], boxes[t].hi[2] - boxes[t].lo[2]});
      ++counted;
    }
    if (counted > 1) {
      // Buckets about twice the mean triangle size, at most about two per triangle.
      double h = std::max(2.0 * extent / static_cast<double>(counted), std::numeric_limits<double>::min());
      std::array<std::uint64_t, 3> n{};
      for (;;) {
        double total = 1.0;
        for (std::size_t a = 0; a < 3; ++a) {
          n[a] = static_cast<std::uint64_t>(std::clamp(std::floor((all.hi[a] - all.lo[a]) / h), 0.0, 1e6)) + 1;
          total *= static_cast<double>(n[a]);
        }
        if (total <= 2.0 * static_cast<double>(counted) + 8.0) break;
        h *= 1.25;
      }
      auto bucket = [&](std::size_t a, double x) {
        const double b = std::floor((x - all.lo[a]) / h);
        return std::min<std::uint64_t>(static_cast<std::uint64_t>(std::max(b, 0.0)), n[a] - 1);
      };
      auto key = [&](std::uint64_t x, std::uint64_t y, std::uint64_t z) { return x + n[0] * (y + n[1] * z); };
      std::vector<std::pair<std::uint64_t, std::uint32_t>> entries;
      for (std::size_t t = 0; t < nt; ++t) {
        if (degenerate[t]) continue;
        const Box& b = boxes[t];
        for (std::uint64_t z = bucket(2, b.lo[2]); z <= bucket(2, b.hi[2]); ++z)
          for (std::uint64_t y = bucket(1, b.lo[1]); y <= bucket(1, b.hi[1]); ++y)
            for (std::uint64_t x = bucket(0, b.lo[0]); x <= bucket(0, b.hi[0]); ++x)
              entries.emplace_back(key(x, y, z), static_cast<std::uint32_t>(t));
      }
      std::sort(entries.begin(), entries.end());
      std::vector<std::size_t> starts;
      for (std::size_t i = 0; i < entries.size(); ++i)
        if (i == 0 || entries[i].first != entries[i - 1].first) starts.push_back(i);
      starts.push_back(entries.size());
      const std::size_t bucket_count = starts.size() - 1;
      constexpr std::size_t bucket_grain = 1 << 10;
      lists.resize(chunk_count(bucket_count, bucket_grain));
      parallel_chunks(bucket_count, bucket_grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
        PairList& out = lists[chunk];
        for (std::size_t k = begin; k < end; ++k) {
          const std::uint64_t here = entries[starts[k]].first;
          for (std::size_t i = starts[k]; i < starts[k + 1]; ++i)
            for (std::size_t j = i + 1; j < starts[k + 1]; ++j) {
              const std::uint32_t s = entries[i].second, t = entries[j].second;
              if (!boxes_meet(boxes[s], boxes[t])) continue;
              std::array<double, 3> corner{};
              for (std::size_t a = 0; a < 3; ++a) corner[a] = std::max(boxes[s].lo[a], boxes[t].lo[a]);
              if (key(bucket(0, corner[0]), bucket(1, corner[1]), bucket(2, corner[2])) != here) continue;
              // A slab counts the pairs whose corner is in its own cell layers (each pair's
              // two boxes hold the corner, so both triangles are among the slab's).
              if (!own.cell_layer(static_cast<std::int64_t>(std::clamp(std::floor(corner[2]), 0.0, top_cell)))) continue;
              test(out, s, t);
            }
        }
      });
    }
  }

  for (PairList& l : lists) {
    result.tested += l.tested;
    result.pairs.insert(result.pairs.end(), l.pairs.begin(), l.pairs.end());
  }
  std::sort(result.pairs.begin(), result.pairs.end());
  return result;
}

// The report's form of the pairs: input indices, vertices, cells, and the cells' values.
SelfIntersectionTally tally_of(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                               const Mesh& input, Search&& found) {
  SelfIntersectionTally tally;
  tally.by_cell = found.by_cell;
  tally.tested = found.tested;
  tally.degenerate = found.degenerate;
  const auto& pairs = found.pairs;
  // The cell of every triangle of an intersecting pair (kNoCell when it spans cells).
  std::vector<std::uint32_t> involved;
  for (const auto& [a, b] : pairs) {
    involved.push_back(a);
    involved.push_back(b);
  }
  std::sort(involved.begin(), involved.end());
  involved.erase(std::unique(involved.begin(), involved.end()), involved.end());
  std::vector<std::uint64_t> involved_cell(involved.size(), kNoCell);
  if (!involved.empty())
    for (std::size_t i = 0; i < cells.cells.size(); ++i) {
      const auto it = std::lower_bound(involved.begin(), involved.end(), cells.triangles_by_cell[i]);
      if (it != involved.end() && *it == cells.triangles_by_cell[i])
        involved_cell[static_cast<std::size_t>(it - involved.begin())] = cells.cells[i];
    }
  auto cell_of = [&](std::uint32_t t) {
    return involved_cell[static_cast<std::size_t>(std::lower_bound(involved.begin(), involved.end(), t) - involved.begin())];
  };
  for (const auto& [a, b] : pairs) {
    PairInfo info;
    const std::array<std::uint32_t, 2> w{a, b};
    for (std::size_t k = 0; k < 2; ++k) {
      const std::uint32_t src = mesh.source_triangle[w[k]];
      info.triangles[k] = src;
      info.vertices[k] = input.triangles[src];
      info.cells[k] = cell_of(w[k]);
    }
    tally.pairs.push_back(info);
  }
  std::vector<std::uint64_t> hit_cells;
  for (std::uint64_t c : involved_cell)
    if (c != kNoCell) hit_cells.push_back(c);
  std::sort(hit_cells.begin(), hit_cells.end());
  hit_cells.erase(std::unique(hit_cells.begin(), hit_cells.end()), hit_cells.end());
  for (std::uint64_t c : hit_cells) tally.cell_values.emplace_back(c, grid.cell_values(grid.cell_of_index(c)));
  return tally;
}

}  // namespace

SelfIntersectionTally tally_self_intersections(const SampleGrid& grid, const WorkMesh& mesh,
                                               const CellAssignment& cells, const Mesh& input, int threads,
                                               std::int64_t k0, std::int64_t k1, bool boxes) {
  Ownership own;
  own.cell_k0 = k0;
  own.cell_k1 = k1;
  own.point_k0 = k0;
  own.point_k1 = k1 + 1 >= grid.dims()[2] ? Ownership::kAll : k1;
  return tally_of(grid, mesh, cells, input, search_pairs(grid, mesh, cells, threads, own, boxes, boxes));
}

void check_self_intersections(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                              const Mesh& input, const VerifyOptions& options, int threads,
                              VerifyReport& report) {
  report_self_intersections(grid, tally_of(grid, mesh, cells, input, search_pairs(grid, mesh, cells, threads, Ownership{}, true)),
                            options, report);
}

void report_self_intersections(const SampleGrid& grid, SelfIntersectionTally&& tally, const VerifyOptions& options,
                               VerifyReport& report) {
  const std::vector<PairInfo>& pairs = tally.pairs;
  const bool by_cell = tally.by_cell;
  const std::uint64_t tested = tally.tested, degenerate_count = tally.degenerate;
  auto values_of = [&](std::uint64_t cell) {
    const auto it = std::lower_bound(tally.cell_values.begin(), tally.cell_values.end(), cell,
                                     [](const auto& e, std::uint64_t c) { return e.first < c; });
    return it->second;
  };

  // Cells holding a triangle of an intersecting pair, with their pair count and first pair.
  struct CellHit {
    std::uint64_t cell;
    std::size_t pair;  // index into `pairs`
  };
  std::vector<CellHit> hits;
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const std::uint64_t a = pairs[p].cells[0], b = pairs[p].cells[1];
    if (a != kNoCell) hits.push_back({a, p});
    if (b != kNoCell && b != a) hits.push_back({b, p});
  }
  std::sort(hits.begin(), hits.end(), [](const CellHit& x, const CellHit& y) {
    return x.cell != y.cell ? x.cell < y.cell : x.pair < y.pair;
  });

  auto make_pair = [&](const PairInfo& p) {
    IntersectingPair out;
    for (std::size_t k = 0; k < 2; ++k) {
      out.triangles[k] = p.triangles[k];
      out.vertices[k] = p.vertices[k];
      out.cells[k] = p.cells[k] == kNoCell ? Index3{-1, -1, -1} : grid.cell_of_index(p.cells[k]);
    }
    return out;
  };
  std::size_t cell_count = 0;
  for (std::size_t i = 0; i < hits.size();) {
    std::size_t j = i;
    while (j < hits.size() && hits[j].cell == hits[i].cell) ++j;
    ++cell_count;
    ++report.offending_cell_count;
    if (report.offending_cells.size() < options.max_listed_cells) {
      const IntersectingPair first = make_pair(pairs[hits[i].pair]);
      OffendingCell o;
      o.cell = grid.cell_of_index(hits[i].cell);
      o.values = values_of(hits[i].cell);
      o.case_index = SampleGrid::case_index(o.values, grid.iso());
      o.check = "self_intersections";
      o.problem = fmt::format("{} intersecting triangle pair{}, first triangles {} and {}", j - i, j - i == 1 ? "" : "s",
                              first.triangles[0], first.triangles[1]);
      report.offending_cells.push_back(std::move(o));
    }
    i = j;
  }

  report.intersecting_pair_count = pairs.size();
  for (std::size_t p = 0; p < pairs.size() && p < options.max_listed_cells; ++p)
    report.intersecting_pairs.push_back(make_pair(pairs[p]));

  VerifyCheck check;
  check.name = "self_intersections";
  check.tested = tested;
  check.failed = pairs.size();
  check.passed = pairs.empty();
  std::string first;
  if (!pairs.empty()) {
    const IntersectingPair p = make_pair(pairs.front());
    auto cell_text = [](const Index3& c) {
      return c[0] < 0 ? std::string("no single cell") : fmt::format("cell ({},{},{})", c[0], c[1], c[2]);
    };
    first = fmt::format("; first: triangles {} and {} (vertices {} / {}) in {}{}", p.triangles[0], p.triangles[1],
                        fmt::join(p.vertices[0], " "), fmt::join(p.vertices[1], " "), cell_text(p.cells[0]),
                        p.cells[1] == p.cells[0] ? std::string() : " and " + cell_text(p.cells[1]));
  }
  check.summary = fmt::format(
      "{} intersecting triangle pairs in {} cells; {} candidate pairs tested exactly ({}){}{}",
      group_digits(pairs.size()), group_digits(cell_count), group_digits(tested),
      by_cell ? "within a cell and across a cell face" : "overlapping boxes on a uniform grid",
      degenerate_count ? fmt::format("; {} degenerate triangles not tested", group_digits(degenerate_count))
                       : std::string(),
      first);
  report.checks.push_back(std::move(check));
}

}  // namespace saddle::verify_detail

// The mesh, cut into per-cell pieces, and the topology of each piece.
//
// Assignment: a triangle belongs to the cell that contains all three of its vertices. A vertex
// on a grid edge lies in the (up to) 4 cells around that edge, an interior vertex in its cell,
// a vertex on a cell face in the 2 cells sharing the face; the triangle's cell is the
// intersection (the lowest cell index if several remain: the triangle lies in a cell face).
//
// Piece topology (analyze_piece) is combinatorial, not geometric:
//   C   = connected components of the piece (triangles joined through shared vertices);
//   L   = cycles of the piece's boundary edges (edges with one triangle in the cell);
//   chi = V - E + F of the piece.
// Which corners the piece separates (criterion (b) per cell) follows from its boundary alone.
// A connected surface properly embedded in the cell (a ball) separates it into two sides, and
// on the cell surface the side flips exactly where the path crosses one of that component's
// boundary loops. So, walking from corner 0 along the 12 cell edges, corner n's side with
// respect to component i is the parity of the crossings of component i's loops with the cell
// edges walked. A loop crosses a cell edge at a vertex on that edge whose two boundary edges lie
// on different cell faces (on the same face it only touches the edge). Two corners are in one
// region iff they are on the same side of every component. This needs no ray casting, so it has
// no degenerate ray/vertex cases; it assumes the piece does not intersect itself (not checked).
// The parities must be consistent around every cell face; a piece whose boundary leaves the
// cell surface (a hole inside the cell), runs along a cell edge, or is not a set of disjoint
// cycles is reported as not well formed.
#include <algorithm>
#include <bit>
#include <cmath>

#include <fmt/format.h>

#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

// Up to 4 candidate cells of one vertex.
struct CellSet {
  std::array<std::uint64_t, 4> cell{};
  int count = 0;
};

CellSet candidate_cells(const SampleGrid& grid, const VertexInfo& info) {
  CellSet set;
  auto valid = [&](const Index3& c) {
    for (int a = 0; a < 3; ++a)
      if (c[static_cast<std::size_t>(a)] < 0 || c[static_cast<std::size_t>(a)] > grid.cell_dim(a) - 1) return false;
    return true;
  };
  auto add = [&](const Index3& c) {
    if (valid(c)) set.cell[static_cast<std::size_t>(set.count++)] = grid.cell_index(c[0], c[1], c[2]);
  };
  switch (info.kind) {
    case VertexKind::edge:
    case VertexKind::uncrossed_edge: {
      const int a = info.axis;
      const int b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
      for (int db = 0; db < 2; ++db)
        for (int dc = 0; dc < 2; ++dc) {
          Index3 cell = info.lower;
          cell[static_cast<std::size_t>(b)] -= db;
          cell[static_cast<std::size_t>(c)] -= dc;
          add(cell);
        }
      break;
    }
    case VertexKind::face: {
      // On a grid plane: the cells on both sides of it.
      Index3 base = info.lower;
      const auto pa = static_cast<std::size_t>(info.plane_axis);
      base[pa] = info.plane;
      Index3 below = base;
      below[pa] -= 1;
      add(below);
      add(base);
      break;
    }
    case VertexKind::interior: add(info.lower); break;
    case VertexKind::outside: break;
  }
  sort_small(set.cell.data(), set.count);
  return set;
}

// Faces (bit 2*axis + side) of cell `c` on which a vertex lies.
unsigned face_mask(const Index3& c, const VertexInfo& info) {
  unsigned mask = 0;
  if (info.kind == VertexKind::edge || info.kind == VertexKind::uncrossed_edge) {
    const int a = info.axis;
    for (int other = 0; other < 3; ++other) {
      if (other == a) continue;
      const auto o = static_cast<std::size_t>(other);
      const std::int64_t side = info.lower[o] - c[o];
      if (side == 0 || side == 1) mask |= 1u << (2 * other + static_cast<int>(side));
    }
    if (info.at_grid_point) mask |= 1u << (2 * a + (info.param >= 0.5 ? 1 : 0));
    return mask;
  }
  if (info.kind == VertexKind::face) {
    const auto pa = static_cast<std::size_t>(info.plane_axis);
    const std::int64_t side = info.plane - c[pa];
    if (side == 0 || side == 1) mask |= 1u << (2 * info.plane_axis + static_cast<int>(side));
  }
  return mask;
}

}  // namespace

CellAssignment assign_triangles_to_cells(const SampleGrid& grid, const WorkMesh& mesh, int threads) {
  const std::size_t nt = mesh.triangles.size();
  constexpr std::uint64_t kNone = ~std::uint64_t{0};
  std::vector<std::uint64_t> cell_of(nt, kNone);
  constexpr std::size_t grain = 1 << 15;
  std::vector<std::uint64_t> boundary_per_chunk(chunk_count(nt, grain), 0);
  // Triangles that fit several cells (they lie in a cell face), with their candidates.
  std::vector<std::vector<std::pair<std::uint32_t, CellSet>>> ambiguous_per_chunk(boundary_per_chunk.size());
  parallel_chunks(nt, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t t = begin; t < end; ++t) {
      std::array<CellSet, 3> sets{};
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint32_t v = mesh.triangles[t][k];
        sets[k] = candidate_cells(grid, mesh.info[v]);
      }
      CellSet common;
      for (int i = 0; i < sets[0].count; ++i) {
        const std::uint64_t c = sets[0].cell[static_cast<std::size_t>(i)];
        if (std::binary_search(sets[1].cell.begin(), sets[1].cell.begin() + sets[1].count, c) &&
            std::binary_search(sets[2].cell.begin(), sets[2].cell.begin() + sets[2].count, c))
          common.cell[static_cast<std::size_t>(common.count++)] = c;
      }
      if (common.count == 1) cell_of[t] = common.cell[0];
      if (common.count > 1) {
        boundary_per_chunk[chunk] += mesh.owns_triangle(t);
        ambiguous_per_chunk[chunk].emplace_back(static_cast<std::uint32_t>(t), common);
      }
    }
  });
  // A triangle lying in a cell face belongs with the cell whose triangles share its edges (it
  // continues that cell's piece); ties go to the lowest cell index.
  std::vector<std::pair<std::uint32_t, CellSet>> ambiguous;
  for (auto& list : ambiguous_per_chunk) ambiguous.insert(ambiguous.end(), list.begin(), list.end());
  // Two rounds, so that a run of such triangles can lean on its already placed neighbours.
  for (int round = 0; round < 2 && !ambiguous.empty(); ++round) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> by_cell;
    for (std::size_t t = 0; t < nt; ++t)
      if (cell_of[t] != kNone) by_cell.emplace_back(cell_of[t], static_cast<std::uint32_t>(t));
    std::sort(by_cell.begin(), by_cell.end());
    for (const auto& [t, candidates] : ambiguous) {
      const Triangle& tri = mesh.triangles[t];
      int best_shared = -1;
      for (int i = 0; i < candidates.count; ++i) {
        const std::uint64_t c = candidates.cell[static_cast<std::size_t>(i)];
        int shared = 0;
        auto it = std::lower_bound(by_cell.begin(), by_cell.end(), std::pair<std::uint64_t, std::uint32_t>{c, 0});
        for (; it != by_cell.end() && it->first == c; ++it) {
          if (it->second == t) continue;
          const Triangle& other = mesh.triangles[it->second];
          for (std::size_t k = 0; k < 3; ++k) {
            const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
            for (std::size_t m = 0; m < 3; ++m) {
              const std::uint32_t x = other[m], y = other[(m + 1) % 3];
              shared += (a == x && b == y) || (a == y && b == x);
            }
          }
        }
        if (shared > best_shared) {
          best_shared = shared;
          cell_of[t] = c;
        }
      }
    }
  }
  CellAssignment out;
  for (std::uint64_t b : boundary_per_chunk) out.on_cell_boundary += b;
  std::size_t assigned = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    if (cell_of[t] == kNone) out.spanning.push_back(static_cast<std::uint32_t>(t));
    else ++assigned;
  }
  // Sort the assigned triangles by cell, keeping triangle order within a cell: a counting sort
  // when the cell range is comparable to the mesh, else a stable comparison sort.
  out.cells.resize(assigned);
  out.triangles_by_cell.resize(assigned);
  // A slab's grid holds some cell layers: the counting sort covers those (the same order).
  const std::uint64_t base = grid.first_cell();
  const std::uint64_t cells = grid.end_cell() - base;
  bool in_range = true;
  for (std::size_t t = 0; t < nt && in_range; ++t)
    in_range = cell_of[t] == kNone || (cell_of[t] >= base && cell_of[t] - base < cells);
  if (in_range && cells <= 4 * static_cast<std::uint64_t>(nt) + (std::uint64_t{1} << 20)) {
    std::vector<std::uint32_t> start(cells + 1, 0);
    for (std::size_t t = 0; t < nt; ++t)
      if (cell_of[t] != kNone) ++start[cell_of[t] - base + 1];
    for (std::uint64_t c = 0; c < cells; ++c) start[c + 1] += start[c];
    for (std::size_t t = 0; t < nt; ++t) {
      if (cell_of[t] == kNone) continue;
      const std::uint32_t slot = start[cell_of[t] - base]++;
      out.triangles_by_cell[slot] = static_cast<std::uint32_t>(t);
      out.cells[slot] = cell_of[t];
    }
  } else {
    std::size_t k = 0;
    for (std::size_t t = 0; t < nt; ++t)
      if (cell_of[t] != kNone) out.triangles_by_cell[k++] = static_cast<std::uint32_t>(t);
    std::stable_sort(out.triangles_by_cell.begin(), out.triangles_by_cell.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return cell_of[a] < cell_of[b]; });
    for (std::size_t i = 0; i < assigned; ++i) out.cells[i] = cell_of[out.triangles_by_cell[i]];
  }
  for (std::size_t i = 0; i < out.cells.size();) {
    std::size_t j = i;
    while (j < out.cells.size() && out.cells[j] == out.cells[i]) ++j;
    if (j - i > out.max_per_cell) {
      out.max_per_cell = static_cast<std::uint32_t>(j - i);
      out.max_cell = out.cells[i];
    }
    i = j;
  }
  return out;
}

std::pair<std::size_t, std::size_t> triangles_of_cell(const CellAssignment& a, std::uint64_t cell) {
  const auto range = std::equal_range(a.cells.begin(), a.cells.end(), cell);
  return {static_cast<std::size_t>(range.first - a.cells.begin()),
          static_cast<std::size_t>(range.second - a.cells.begin())};
}

PieceTopology analyze_piece(const Index3& cell, const std::uint32_t* triangles, std::size_t count,
                            const WorkMesh& mesh, PieceScratch& scratch) {
  PieceTopology piece;
  if (count == 0) return piece;

  // Local vertices.
  std::vector<std::uint32_t>& verts = scratch.verts;
  verts.clear();
  for (std::size_t t = 0; t < count; ++t)
    for (std::uint32_t v : mesh.triangles[triangles[t]]) verts.push_back(v);
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  auto local = [&](std::uint32_t v) {
    return static_cast<std::uint32_t>(std::lower_bound(verts.begin(), verts.end(), v) - verts.begin());
  };
  const std::size_t nv = verts.size();
  std::vector<unsigned>& mask = scratch.mask;
  mask.assign(nv, 0u);
  for (std::size_t i = 0; i < nv; ++i) {
    const VertexInfo& info = mesh.info[verts[i]];
    mask[i] = face_mask(cell, info);
    if ((info.kind == VertexKind::edge || info.kind == VertexKind::uncrossed_edge) && info.at_grid_point)
      piece.touches_grid_point = true;
  }

  // Local edges (low, high), sorted; an edge used once is a boundary edge.
  using LocalEdge = PieceScratch::LocalEdge;
  std::vector<LocalEdge>& edges = scratch.edges;
  edges.clear();
  DisjointSets& components = scratch.components;
  components.reset(nv);
  for (std::size_t t = 0; t < count; ++t) {
    const Triangle& tri = mesh.triangles[triangles[t]];
    std::array<std::uint32_t, 3> l{local(tri[0]), local(tri[1]), local(tri[2])};
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t a = l[k], b = l[(k + 1) % 3];
      edges.push_back({std::min(a, b), std::max(a, b)});
      components.join(a, b);
    }
  }
  std::sort(edges.begin(), edges.end(),
            [](const LocalEdge& x, const LocalEdge& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
  std::vector<LocalEdge>& boundary = scratch.boundary;
  boundary.clear();
  std::size_t distinct_edges = 0;
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
    ++distinct_edges;
    if (j - i == 1) boundary.push_back(edges[i]);
    if (j - i > 2 && piece.well_formed) {
      piece.well_formed = false;
      piece.problem = fmt::format("an edge has {} triangles in the cell", j - i);
    }
    i = j;
  }

  std::vector<std::uint32_t>& roots = scratch.roots;
  roots.clear();
  for (std::size_t i = 0; i < nv; ++i) roots.push_back(components.find(static_cast<std::uint32_t>(i)));
  std::vector<std::uint32_t>& distinct_roots = scratch.distinct_roots;
  distinct_roots.assign(roots.begin(), roots.end());
  std::sort(distinct_roots.begin(), distinct_roots.end());
  distinct_roots.erase(std::unique(distinct_roots.begin(), distinct_roots.end()), distinct_roots.end());
  piece.components = static_cast<int>(distinct_roots.size());
  piece.euler = static_cast<int>(nv) - static_cast<int>(distinct_edges) + static_cast<int>(count);

  // Boundary loops and, per boundary vertex, the faces of its (two) boundary edges.
  DisjointSets& loop_sets = scratch.loops;
  loop_sets.reset(nv);
  std::vector<int>& degree = scratch.degree;
  degree.assign(nv, 0);
  std::vector<std::array<int, 2>>& incident_face = scratch.incident_face;
  incident_face.assign(nv, {-1, -1});
  for (const LocalEdge& e : boundary) {
    loop_sets.join(e.a, e.b);
    const unsigned common = mask[e.a] & mask[e.b];
    int face = -1;
    if (std::popcount(common) == 1) {
      face = std::countr_zero(common);
    } else if (piece.well_formed) {
      piece.well_formed = false;
      piece.problem = common == 0 ? "the piece has a boundary inside the cell (a hole or a missing triangle)"
                                  : "a boundary edge of the piece runs along a cell edge";
    }
    for (std::uint32_t v : {e.a, e.b}) {
      const int d = degree[v]++;
      if (d < 2) incident_face[v][static_cast<std::size_t>(d)] = face;
    }
  }
  int loops = 0;
  for (std::size_t i = 0; i < nv; ++i) {
    if (degree[i] == 0) continue;
    if (loop_sets.find(static_cast<std::uint32_t>(i)) == i) ++loops;
    if (degree[i] != 2 && piece.well_formed) {
      piece.well_formed = false;
      piece.problem = fmt::format("a boundary vertex of the piece has {} boundary edges", degree[i]);
    }
  }
  piece.loops = loops;
  if (piece.touches_grid_point && piece.well_formed) {
    piece.well_formed = false;
    piece.problem = "the piece passes through a sample point (a vertex on a cell corner)";
  }
  if (!piece.well_formed) return piece;
  if (distinct_roots.size() > 64) {
    piece.well_formed = false;
    piece.problem = fmt::format("{} components in one cell", distinct_roots.size());
    return piece;
  }

  // Corner sides per component from the crossings of its loops with the cell edges.
  std::array<std::uint64_t, 12> crossing_parity{};  // bit i: component i crosses the edge oddly
  for (std::size_t i = 0; i < nv; ++i) {
    if (degree[i] != 2) continue;
    const VertexInfo& info = mesh.info[verts[i]];
    if (info.kind != VertexKind::edge && info.kind != VertexKind::uncrossed_edge) continue;
    if (incident_face[i][0] == incident_face[i][1]) continue;  // touches the edge, no crossing
    int lower = 0;
    for (int a = 0; a < 3; ++a) {
      if (a == info.axis) continue;
      lower |= static_cast<int>(info.lower[static_cast<std::size_t>(a)] - cell[static_cast<std::size_t>(a)]) << a;
    }
    const int e = cell_edge_between(lower, lower | (1 << info.axis));
    const auto component = static_cast<std::size_t>(
        std::lower_bound(distinct_roots.begin(), distinct_roots.end(), roots[i]) - distinct_roots.begin());
    crossing_parity[static_cast<std::size_t>(e)] ^= std::uint64_t{1} << component;
  }
  std::array<std::uint64_t, 8> side{};
  for (int n = 1; n < 8; ++n) {
    const int bit = std::countr_zero(static_cast<unsigned>(n));
    const int m = n ^ (1 << bit);
    side[static_cast<std::size_t>(n)] =
        side[static_cast<std::size_t>(m)] ^ crossing_parity[static_cast<std::size_t>(cell_edge_between(m, n))];
  }
  for (std::size_t e = 0; e < 12; ++e) {
    const CellEdge& edge = kCellEdges[e];
    if ((side[static_cast<std::size_t>(edge.lower)] ^ side[static_cast<std::size_t>(edge.upper)]) != crossing_parity[e]) {
      piece.well_formed = false;
      piece.problem = "the piece's boundary loops do not separate the cell faces consistently";
      return piece;
    }
  }
  std::array<std::uint8_t, 8> labels{};
  for (std::size_t n = 0; n < 8; ++n) {
    std::size_t first = n;
    for (std::size_t m = 0; m < n; ++m)
      if (side[m] == side[n]) {
        first = m;
        break;
      }
    labels[n] = static_cast<std::uint8_t>(first);
  }
  piece.corner_region = canonical_labels(labels);
  return piece;
}

}  // namespace saddle::verify_detail

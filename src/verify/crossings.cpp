// Crossings: every grid edge whose end colours differ (colour rule of docs/algorithms.md) carries
// exactly one vertex, and no vertex sits anywhere else except strictly inside a cell.
//
// The grid edges are visited in key order (3 * point index + axis), merged with the sorted keys
// of the vertices matched to edges (vertex_classify.cpp), in parallel over point ranges.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "verify/internal.hpp"

namespace saddle::verify_detail {

void CrossingTally::add(const CrossingTally& o) {
  crossed += o.crossed;
  missing += o.missing;
  extra += o.extra;
  uncrossed += o.uncrossed;
  on_face += o.on_face;
  outside += o.outside;
  interior += o.interior;
  max_interior = std::max(max_interior, o.max_interior);
  worst_param = std::max(worst_param, o.worst_param);
}

void check_crossings(const SampleGrid& grid, const WorkMesh& mesh, int threads, VerifyReport& report) {
  report_crossings(tally_crossings(grid, mesh, threads, 0, grid.dims()[2]), report);
}

CrossingTally tally_crossings(const SampleGrid& grid, const WorkMesh& mesh, int threads, std::int64_t k0,
                              std::int64_t k1) {
  const std::size_t nv = mesh.info.size();
  std::vector<std::uint64_t> keys;
  std::uint64_t uncrossed = 0, on_face = 0, outside = 0, interior = 0;
  std::vector<std::uint64_t> interior_cells;
  double worst_param = 0.0;
  for (std::size_t v = 0; v < nv; ++v) {
    poll_progress(v);
    if (!mesh.used[v] || !mesh.owns_vertex(v)) continue;
    const VertexInfo& info = mesh.info[v];
    switch (info.kind) {
      case VertexKind::edge: {
        const Index3& l = info.lower;
        keys.push_back(edge_key(grid.point_index(l[0], l[1], l[2]), info.axis));
        Index3 u = l;
        u[info.axis] += 1;
        const double f0 = grid.value(l[0], l[1], l[2]), f1 = grid.value(u[0], u[1], u[2]);
        const double s = (grid.iso() - f0) / (f1 - f0);
        worst_param = std::max(worst_param, std::abs(info.param - s));
        break;
      }
      case VertexKind::uncrossed_edge: ++uncrossed; break;
      case VertexKind::face: ++on_face; break;
      case VertexKind::outside: ++outside; break;
      case VertexKind::interior:
        ++interior;
        interior_cells.push_back(grid.cell_index(info.lower[0], info.lower[1], info.lower[2]));
        break;
    }
  }
  polled_sort(keys.begin(), keys.end());
  polled_sort(interior_cells.begin(), interior_cells.end());
  std::uint64_t max_interior = 0;
  for (std::size_t i = 0; i < interior_cells.size();) {
    std::size_t j = i;
    while (j < interior_cells.size() && interior_cells[j] == interior_cells[i]) ++j;
    max_interior = std::max<std::uint64_t>(max_interior, j - i);
    i = j;
  }

  // Walk the grid edges.
  const Index3& d = grid.dims();
  const std::uint64_t first_point = grid.point_index(0, 0, k0);
  const std::uint64_t points = grid.point_index(0, 0, k1) - first_point;
  constexpr std::size_t grain = 1 << 16;
  const std::size_t chunks = chunk_count(points, grain);
  struct Counts {
    std::uint64_t crossed = 0, missing = 0, extra = 0;
  };
  std::vector<Counts> counts(chunks);
  parallel_chunks(points, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    Counts& c = counts[chunk];
    begin += first_point;
    end += first_point;
    auto it = std::lower_bound(keys.begin(), keys.end(), edge_key(begin, 0));
    for (std::size_t p = begin; p < end; ++p) {
      const Index3 q = grid.point_of_index(p);
      const bool black = grid.black(p);
      for (int axis = 0; axis < 3; ++axis) {
        const std::uint64_t key = edge_key(p, axis);
        std::uint64_t on_edge = 0;
        while (it != keys.end() && *it < key) ++it;
        while (it != keys.end() && *it == key) {
          ++on_edge;
          ++it;
        }
        if (q[static_cast<std::size_t>(axis)] + 1 >= d[static_cast<std::size_t>(axis)]) continue;
        Index3 r = q;
        r[static_cast<std::size_t>(axis)] += 1;
        const bool crossed = black != grid.black(grid.point_index(r[0], r[1], r[2]));
        if (!crossed) continue;  // vertices here were classified as uncrossed_edge
        ++c.crossed;
        if (on_edge == 0) ++c.missing;
        if (on_edge > 1) c.extra += on_edge - 1;
      }
    }
  });
  CrossingTally total;
  for (const Counts& c : counts) {
    total.crossed += c.crossed;
    total.missing += c.missing;
    total.extra += c.extra;
  }
  total.uncrossed = uncrossed;
  total.on_face = on_face;
  total.outside = outside;
  total.interior = interior;
  total.max_interior = max_interior;
  total.worst_param = worst_param;
  return total;
}

void report_crossings(const CrossingTally& total, VerifyReport& report) {
  report.crossed_edges = total.crossed;

  VerifyCheck check;
  check.name = "crossings";
  check.tested = total.crossed;
  check.failed = total.missing + total.extra + total.uncrossed + total.on_face + total.outside;
  check.passed = check.failed == 0;
  check.summary = fmt::format(
      "{} crossed grid edges: {} without a vertex, {} extra vertices on them; {} vertices on "
      "uncrossed edges, {} on cell faces off the edges, {} outside the box; {} interior vertices "
      "(at most {} in a cell); largest edge-parameter error {:.3g} cells",
      group_digits(total.crossed), group_digits(total.missing), group_digits(total.extra),
      group_digits(total.uncrossed), group_digits(total.on_face), group_digits(total.outside),
      group_digits(total.interior), total.max_interior, total.worst_param);
  report.checks.push_back(std::move(check));
}

}  // namespace saddle::verify_detail

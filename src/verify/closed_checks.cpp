// Verifying a closed solid (VerifyOptions::closed): the surface's checks on the mesh without its
// caps, the closed-surface checks on the whole mesh, the caps against the samples on the box,
// and the enclosed volume against an independent integration of the solid.
#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include "saddle/verify.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {

namespace {

// A cap triangle has its three corners on one box face plane. Surface vertices are either on
// grid edges strictly between their samples (the extractor keeps them 1/256 of a cell away
// from the samples) or strictly inside cells, so no surface triangle comes this close to a
// face plane with all three corners.
constexpr double kPlaneTolerance = 1e-4;


const VerifyCheck* find_check(const VerifyReport& r, std::string_view name) { return r.find(name); }

bool near_integer(double x, std::int64_t& out) {
  const double r = std::round(x);
  if (std::abs(x - r) > kPlaneTolerance) return false;
  out = static_cast<std::int64_t>(r);
  return true;
}

// Length of {z in [0, 1] : a + (b - a) z >= 0}: the interpolant is linear along z.
double z_length(double a, double b) {
  if (a >= 0.0 && b >= 0.0) return 1.0;
  if (a < 0.0 && b < 0.0) return 0.0;
  const double z = a / (a - b);
  return a >= 0.0 ? z : 1.0 - z;
}

// Volume of {F >= t} in one cell (corner order n = x + 2y + 4z, values minus t), by an n x n
// midpoint rule across x, y of the exact length along z.
double cell_black_volume(const std::array<double, 8>& c, int n) {
  double sum = 0.0;
  const double h = 1.0 / n;
  for (int iy = 0; iy < n; ++iy) {
    const double y = (iy + 0.5) * h;
    for (int ix = 0; ix < n; ++ix) {
      const double x = (ix + 0.5) * h;
      const double bottom = (c[0] * (1 - x) + c[1] * x) * (1 - y) + (c[2] * (1 - x) + c[3] * x) * y;
      const double top = (c[4] * (1 - x) + c[5] * x) * (1 - y) + (c[6] * (1 - x) + c[7] * x) * y;
      sum += z_length(bottom, top);
    }
  }
  return sum * h * h;
}

}  // namespace

SolidVolume integrate_black_volume(const SampleGrid& grid, int threads) {
  const std::int64_t cx = grid.cell_dim(0), cy = grid.cell_dim(1), cz = grid.cell_dim(2);
  const auto layers = static_cast<std::size_t>(cz);
  std::vector<SolidVolume> slot(layers);
  parallel_chunks(layers, 1, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      SolidVolume& s = slot[k];
      for (std::int64_t j = 0; j < cy; ++j)
        for (std::int64_t i = 0; i < cx; ++i) {
          std::array<double, 8> c = grid.cell_values({i, j, static_cast<std::int64_t>(k)});
          int black = 0;
          for (double& v : c) {
            black += v >= grid.iso();
            v -= grid.iso();
          }
          if (black == 8) {
            s.volume += 1.0;
          } else if (black > 0) {
            ++s.crossed_cells;
            const double fine = cell_black_volume(c, 16);
            s.volume += fine;
            s.error += std::abs(fine - cell_black_volume(c, 8));
          }
        }
    }
  });
  SolidVolume total;
  for (const SolidVolume& s : slot) {
    total.volume += s.volume;
    total.error += s.error;
    total.crossed_cells += s.crossed_cells;
  }
  return total;
}

VerifyReport verify_closed(const VolumeView& volume, double iso, const Mesh& mesh, const VerifyOptions& options,
                           int threads) {
  const SampleGrid grid(volume, iso);
  const Index3& n = grid.dims();
  WeldResult weld;
  const WorkMesh work = build_work_mesh(grid, volume, mesh, options, threads, weld);

  // Caps: the triangles on a box face plane.
  std::vector<std::uint8_t> cap_input(mesh.triangles.size(), 0);
  std::vector<std::uint8_t> cap_vertex(work.info.size(), 0), surface_vertex(work.info.size(), 0);
  for (std::size_t t = 0; t < work.triangles.size(); ++t) {
    const Triangle& tri = work.triangles[t];
    bool cap = false;
    for (std::size_t a = 0; a < 3 && !cap; ++a)
      for (const double plane : {0.0, static_cast<double>(n[a] - 1)}) {
        bool all = true;
        for (std::uint32_t v : tri) all = all && std::abs(work.index_pos[v][a] - plane) <= kPlaneTolerance;
        if (all) cap = true;
      }
    if (cap) cap_input[work.source_triangle[t]] = 1;
    for (std::uint32_t v : tri) (cap ? cap_vertex : surface_vertex)[v] = 1;
  }

  // The surface: the input without its caps, its vertices renumbered in input order.
  Mesh surface;
  std::vector<std::uint32_t> renumber(mesh.positions.size(), 0xFFFFFFFFu);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (cap_input[t]) continue;
    Triangle out{};
    for (std::size_t c = 0; c < 3; ++c) {
      const std::uint32_t v = mesh.triangles[t][c];
      if (renumber[v] == 0xFFFFFFFFu) {
        renumber[v] = static_cast<std::uint32_t>(surface.positions.size());
        surface.positions.push_back(mesh.positions[v]);
      }
      out[c] = renumber[v];
    }
    surface.triangles.push_back(out);
  }
  VerifyOptions surface_options = options;
  surface_options.closed = false;
  surface_options.check_self_intersections = false;
  surface_options.progress = [&](double f) { return !options.progress || options.progress(0.6 * f); };
  const VerifyReport part = verify_mesh(volume, iso, surface, surface_options);

  VerifyReport whole;
  whole.input_vertices = mesh.positions.size();
  whole.input_triangles = mesh.triangles.size();
  check_hygiene(grid, volume, work, weld, options, threads, whole);

  VerifyReport report;
  report.input_vertices = mesh.positions.size();
  report.input_triangles = mesh.triangles.size();
  report.welded_vertices = work.info.size();
  report.crossed_cells = part.crossed_cells;
  report.crossed_edges = part.crossed_edges;
  report.offending_cells = part.offending_cells;
  report.offending_cell_count = part.offending_cell_count;
  for (const char* name : {"welded", "degenerate_triangles", "duplicate_triangles", "manifold_edges", "manifold_vertices"})
    report.checks.push_back(*find_check(whole, name));
  const VerifyCheck* edges = find_check(whole, "manifold_edges");
  const std::uint64_t boundary = find_check(whole, "holes")->tested;
  report.checks.push_back(make_check("closed", edges->tested, boundary,
                               fmt::format("{} of {} edges have one triangle (a closed surface has none)",
                                           group_digits(boundary), group_digits(edges->tested))));
  report.checks.push_back(*find_check(whole, "orientation"));
  std::uint64_t cap_triangles = 0;
  for (std::uint8_t c : cap_input) cap_triangles += c;
  for (const VerifyCheck& c : part.checks) {
    if (c.name == "welded" || c.name == "degenerate_triangles" || c.name == "duplicate_triangles" ||
        c.name == "manifold_edges" || c.name == "manifold_vertices" || c.name == "orientation")
      continue;
    VerifyCheck copy = c;
    if (c.name == "holes")
      copy.summary += fmt::format(" (the surface without its {} cap triangles)", group_digits(cap_triangles));
    report.checks.push_back(std::move(copy));
  }

  // Which colour the solid has: the normals face away from it.
  const FrameTransform frame = frame_transform(volume, mesh_frame(options));
  double signed_volume = 0.0;
  const std::array<double, 3> centre{0.5 * static_cast<double>(n[0] - 1), 0.5 * static_cast<double>(n[1] - 1),
                                     0.5 * static_cast<double>(n[2] - 1)};
  for (const Triangle& t : work.triangles) {
    std::array<std::array<double, 3>, 3> p{};
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t a = 0; a < 3; ++a) p[c][a] = work.index_pos[t[c]][a] - centre[a];
    signed_volume += (p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1]) - p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0]) +
                      p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0])) /
                     6.0;
  }
  if (frame.mirrored) signed_volume = -signed_volume;

  if (!options.subset) {
    bool solid_black = options.normals != NormalDirection::toward_increasing;
    std::uint64_t tested = 0, failed = 0, stray = 0, wrong = 0, missing = 0;
    std::unordered_set<std::uint64_t> cap_points;
    bool first = true;
    for (std::size_t v = 0; v < work.info.size(); ++v) {
      if (!cap_vertex[v]) continue;
      ++tested;
      Index3 p{};
      bool at_point = true;
      for (std::size_t a = 0; a < 3; ++a) at_point = at_point && near_integer(work.index_pos[v][a], p[a]);
      if (!at_point) {
        // Not a sample: it must be a surface vertex the cap shares.
        if (!surface_vertex[v]) ++stray;
        continue;
      }
      const bool black = grid.black(grid.point_index(p[0], p[1], p[2]));
      if (first && options.normals == NormalDirection::either) solid_black = black;
      first = false;
      if (black != solid_black) ++wrong;
      cap_points.insert(grid.point_index(p[0], p[1], p[2]));
    }
    for (std::int64_t k = 0; k < n[2]; ++k)
      for (std::int64_t j = 0; j < n[1]; ++j)
        for (std::int64_t i = 0; i < n[0]; ++i) {
          const bool on_box = i == 0 || j == 0 || k == 0 || i == n[0] - 1 || j == n[1] - 1 || k == n[2] - 1;
          if (!on_box) {
            i = n[0] - 2;  // jump to the last sample of the row
            continue;
          }
          const std::uint64_t point = grid.point_index(i, j, k);
          if (grid.black(point) == solid_black && !cap_points.count(point)) ++missing;
        }
    failed = stray + wrong + missing;
    report.checks.push_back(make_check(
        "caps", tested, failed,
        fmt::format("{} cap triangles; of {} cap vertices {} off the samples and the surface, {} on samples outside "
                    "the solid; {} samples of the solid on the box faces not covered (solid: {} t)",
                    group_digits(cap_triangles), group_digits(tested), group_digits(stray), group_digits(wrong),
                    group_digits(missing), solid_black ? "F >=" : "F <")));

    const SolidVolume solid = integrate_black_volume(grid, threads);
    const double box = static_cast<double>(n[0] - 1) * static_cast<double>(n[1] - 1) * static_cast<double>(n[2] - 1);
    const double expected = solid_black ? solid.volume : box - solid.volume;
    // Plus the rounding of the two sums, far below a cell.
    const double bound = options.volume_tolerance * static_cast<double>(solid.crossed_cells) + solid.error + 1e-9 * box;
    const double difference = std::abs(signed_volume - expected);
    report.mesh_volume = signed_volume;
    report.solid_volume = expected;
    report.volume_bound = bound;
    VerifyCheck v = make_check("enclosed_volume", 1, difference <= bound ? 0 : 1,
                         fmt::format("mesh {:.6g}, solid {:.6g} cells (|difference| {:.3g}, {:.3g} per crossed cell; "
                                     "bound {:.3g} = {} x {} crossed cells + quadrature {:.2g} + rounding)",
                                     signed_volume, expected, difference,
                                     solid.crossed_cells ? difference / static_cast<double>(solid.crossed_cells) : 0.0,
                                     bound, options.volume_tolerance, group_digits(solid.crossed_cells), solid.error));
    report.checks.push_back(std::move(v));
  } else {
    report.mesh_volume = signed_volume;
  }
  if (options.progress) options.progress(0.8);
  if (options.check_self_intersections) {
    const CellAssignment cells = assign_triangles_to_cells(grid, work, threads);
    check_self_intersections(grid, work, cells, mesh, options, threads, report);
  }
  return report;
}

}  // namespace saddle::verify_detail

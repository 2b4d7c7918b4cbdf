// verify_mesh(): validates the request, builds the working mesh, and runs the checks in the
// order documented in saddle/verify.hpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/verify.hpp"
#include "verify/internal.hpp"

namespace saddle {

VerifyReport verify_mesh(const Volume& volume, double iso, const Mesh& mesh, const VerifyOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (!std::isfinite(iso))
    throw Error(ErrorCode::usage, "verify", fmt::format("threshold {} is not a finite number", iso),
                "pass the threshold the mesh was extracted at");
  if (!(options.edge_tolerance >= 0.0 && options.edge_tolerance < 0.25))
    throw Error(ErrorCode::usage, "verify",
                fmt::format("edge tolerance {} is outside [0, 0.25)", options.edge_tolerance),
                "the tolerance is in cell units; the default is 1e-3");
  if (options.threads < 0)
    throw Error(ErrorCode::usage, "verify", fmt::format("thread count {} is negative", options.threads),
                "use 0 for all hardware threads");
  if (!(options.normal_agreement >= 0.0 && options.normal_agreement <= 1.0))
    throw Error(ErrorCode::usage, "verify",
                fmt::format("normal agreement {} is outside [0, 1]", options.normal_agreement));
  for (std::int64_t d : volume.dims())
    if (d < 2)
      throw Error(ErrorCode::bad_input, "verify", fmt::format("volume dimension {} is below 2", d));
  if (mesh.positions.size() >= (std::size_t{1} << 31))
    throw Error(ErrorCode::too_large, "verify",
                fmt::format("{} vertices: verify handles up to 2^31 - 1", mesh.positions.size()));
  require_finite(volume, "verify");

  const int threads = verify_detail::resolve_threads(options.threads);
  const verify_detail::SampleGrid grid(volume, iso);

  VerifyReport report;
  report.input_vertices = mesh.positions.size();
  report.input_triangles = mesh.triangles.size();

  verify_detail::WeldResult weld;
  const verify_detail::WorkMesh work = verify_detail::build_work_mesh(grid, volume, mesh, options, threads, weld);
  report.welded_vertices = work.info.size();

  verify_detail::check_hygiene(grid, volume, work, weld, options, threads, report);
  const verify_detail::CellAssignment cells =
      verify_detail::assign_triangles_to_cells(grid, work, threads);
  // check_cells counts the crossed cells that triangles_per_cell reports, so it runs first and
  // triangles_per_cell is slotted into its documented place, before crossings.
  const std::size_t hygiene_checks = report.checks.size();
  verify_detail::check_crossings(grid, work, threads, report);
  verify_detail::check_cells(grid, work, cells, options, threads, report);
  verify_detail::check_cell_sizes(grid, cells, options, report);
  std::rotate(report.checks.begin() + static_cast<std::ptrdiff_t>(hygiene_checks), report.checks.end() - 1,
              report.checks.end());
  if (options.check_geometry) verify_detail::check_geometry(grid, work, cells, threads, report);
  if (options.check_self_intersections)
    verify_detail::check_self_intersections(grid, work, cells, mesh, options, threads, report);

  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace saddle

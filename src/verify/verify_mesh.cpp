// verify_mesh(): validates the request, builds the working mesh, and runs the checks in the
// order documented in saddle/verify.hpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/verify.hpp"
#include "saddle/progress.hpp"
#include "verify/internal.hpp"

namespace saddle {

namespace {
// Where each stage ends, as a fraction of a whole run: welding; hygiene and cell assignment;
// crossings; the per-cell partition and topology checks; geometry; the rest is the
// self-intersection check. Averages of the stage times on the demo volume (160^3), avg152T1
// and carotid, with the self-intersection check taking about a quarter of a run (white noise).
constexpr double kVerifyStageEnd[5] = {0.13, 0.31, 0.36, 0.63, 0.73};
}  // namespace

// A function-try-block: std::bad_alloc from any phase, a worker thread's included
// (parallel_chunks carries it to this thread), becomes one Error naming the sizes.
VerifyReport verify_mesh(const Volume& volume, double iso, const Mesh& mesh, const VerifyOptions& options) {
  return verify_mesh(volume.view(), iso, mesh, options);
}

VerifyReport verify_mesh(const VolumeView& volume, double iso, const Mesh& mesh, const VerifyOptions& options) try {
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
  for (std::int64_t d : volume.dims)
    if (d < 2)
      throw Error(ErrorCode::bad_input, "verify", fmt::format("volume dimension {} is below 2", d));
  require_valid_view(volume, "volume");
  if (mesh.positions.size() >= (std::size_t{1} << 31))
    throw Error(ErrorCode::too_large, "verify",
                fmt::format("{} vertices: verify handles up to 2^31 - 1", mesh.positions.size()));
  // Progress and stop requests for every stage (internal.hpp, parallel_chunks); the scan
  // belongs to the first one.
  ProgressPoll poll(options.progress);
  struct Active {
    explicit Active(ProgressPoll* p) { verify_detail::active_poll() = p; }
    ~Active() { verify_detail::active_poll() = nullptr; }
    Active(const Active&) = delete;
    Active& operator=(const Active&) = delete;
  } active(&poll);
  auto progress = [&](double fraction, double next_end) {
    if (!poll.report(fraction)) poll.throw_if_stopped("verify");
    poll.set_stage_end(next_end);
  };
  progress(0.0, kVerifyStageEnd[0]);
  require_finite(volume, "volume", poll);

  const int threads = verify_detail::resolve_threads(options.threads);
  const verify_detail::SampleGrid grid(volume, iso);

  VerifyReport report;
  report.input_vertices = mesh.positions.size();
  report.input_triangles = mesh.triangles.size();

  verify_detail::WeldResult weld;
  const verify_detail::WorkMesh work = verify_detail::build_work_mesh(grid, volume, mesh, options, threads, weld);
  report.welded_vertices = work.info.size();
  progress(kVerifyStageEnd[0], kVerifyStageEnd[1]);

  verify_detail::check_hygiene(grid, volume, work, weld, options, threads, report);
  const verify_detail::CellAssignment cells =
      verify_detail::assign_triangles_to_cells(grid, work, threads);
  progress(kVerifyStageEnd[1], kVerifyStageEnd[2]);
  // check_cells counts the crossed cells that triangles_per_cell reports, so it runs first and
  // triangles_per_cell is slotted into its documented place, before crossings.
  const std::size_t hygiene_checks = report.checks.size();
  verify_detail::check_crossings(grid, work, threads, report);
  progress(kVerifyStageEnd[2], kVerifyStageEnd[3]);
  verify_detail::check_cells(grid, work, cells, options, threads, report);
  progress(kVerifyStageEnd[3], kVerifyStageEnd[4]);
  verify_detail::check_cell_sizes(grid, cells, options, report);
  std::rotate(report.checks.begin() + static_cast<std::ptrdiff_t>(hygiene_checks), report.checks.end() - 1,
              report.checks.end());
  if (options.check_geometry) verify_detail::check_geometry(grid, work, cells, threads, report);
  progress(kVerifyStageEnd[4], 1.0);
  if (options.check_self_intersections)
    verify_detail::check_self_intersections(grid, work, cells, mesh, options, threads, report);

  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress(1.0, 1.0);
  return report;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, "verify",
              fmt::format("out of memory while checking a mesh of {} vertices and {} triangles against a {} x {} x {} "
                          "volume",
                          mesh.positions.size(), mesh.triangles.size(), volume.dims[0], volume.dims[1],
                          volume.dims[2]),
              "use a machine with more memory, or check a smaller volume or mesh");
}

}  // namespace saddle

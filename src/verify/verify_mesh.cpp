// verify_mesh(): validates the request, builds the working mesh, and runs the checks in the
// order documented in saddle/verify.hpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <new>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/verify.hpp"
#include "saddle/progress.hpp"
#include "verify/internal.hpp"

namespace saddle {

namespace {
void progress_done(const VerifyOptions& options) {
  if (options.progress) options.progress(1.0);
}
// Where each stage ends, as a fraction of a whole run: welding; hygiene and cell assignment;
// crossings; the per-cell partition and topology checks; geometry; the rest is the
// self-intersection check. Averages of the stage times on the demo volume (160^3), avg152T1
// and carotid, with the self-intersection check taking about a quarter of a run (white noise).
constexpr double kVerifyStageEnd[5] = {0.13, 0.31, 0.36, 0.63, 0.73};
// Slabs read by the caller's reader into a buffer of whole layers (the loader copies).
verify_detail::SlabLoader copying_loader(const VolumeView& geometry, const VerifySlabReader& read) {
  verify_detail::SlabLoader load;
  load.copies = true;
  load.read = [&geometry, &read](std::int64_t k0, std::int64_t k1, std::vector<std::byte>& buffer) {
    const auto layer = static_cast<std::size_t>(geometry.dims[0] * geometry.dims[1]) * scalar_size(geometry.type);
    buffer.resize(static_cast<std::size_t>(k1 - k0) * layer);
    read(k0, k1, buffer.data());
    VolumeView slab = geometry;
    slab.data = buffer.data();
    slab.dims[2] = k1 - k0;
    slab.strides = {1, geometry.dims[0], geometry.dims[0] * geometry.dims[1]};
    return slab;
  };
  return load;
}

}  // namespace

std::uint64_t verify_memory_estimate(const Index3& dims, std::uint64_t vertices, std::uint64_t triangles,
                                     bool closed) {
  // Measured peaks (VmHWM less the volume and the mesh, bench/README.md): 93 to 106 bytes per
  // triangle on gyroids of 5 to 81 million triangles (2 vertices per 4 triangles), 94 on white
  // noise; the per-cell working set is a few hundred bytes per worker. The coefficients leave
  // about 30% on top.
  const std::uint64_t cells = static_cast<std::uint64_t>(std::max<std::int64_t>(dims[0] - 1, 1)) *
                              static_cast<std::uint64_t>(std::max<std::int64_t>(dims[1] - 1, 1)) *
                              static_cast<std::uint64_t>(std::max<std::int64_t>(dims[2] - 1, 1));
  std::uint64_t bytes = 100 * triangles + 60 * vertices +
                        12 * static_cast<std::uint64_t>(dims[0]) * static_cast<std::uint64_t>(dims[1]) +
                        (std::uint64_t{64} << 20);
  // The assignment of triangles to cells counting-sorts them when the cell range is small.
  if (cells <= 4 * triangles + (std::uint64_t{1} << 20)) bytes += 4 * cells;
  // A closed solid: the working mesh of the whole, the surface's copy and its own checks.
  if (closed) bytes = 2 * bytes + 24 * triangles + 16 * vertices;
  return bytes;
}

namespace verify_detail {
std::string byte_size_text(std::uint64_t bytes) {
  // Rounded up, so that a minimum printed this way is enough.
  const double gib = static_cast<double>(bytes) / static_cast<double>(std::uint64_t{1} << 30);
  if (gib >= 1.0) return fmt::format("{:.1f}G", std::ceil(gib * 10.0) / 10.0);
  const double mib = static_cast<double>(bytes) / static_cast<double>(std::uint64_t{1} << 20);
  return fmt::format("{:.0f}M", std::ceil(mib));
}

// A filtered mesh lacks the components it dropped: what compares it with the whole surface
// cannot hold, and is not claimed.
void add_subset_check(VerifyReport& report) {
  VerifyCheck subset;
  subset.name = "subset";
  subset.summary = "the mesh holds some components of the surface: crossings, partition, topology, geometry, "
                   "caps and enclosed_volume not checked";
  report.checks.push_back(std::move(subset));
}
}  // namespace verify_detail

// A function-try-block: std::bad_alloc from any phase, a worker thread's included
// (parallel_chunks carries it to this thread), becomes one Error naming the sizes.
VerifyReport verify_mesh(const Volume& volume, double iso, const Mesh& mesh, const VerifyOptions& options) {
  return verify_mesh(volume.view(), iso, mesh, options);
}

namespace {

[[noreturn]] void refuse(const Index3& dims, std::uint64_t triangles, std::uint64_t needed, std::uint64_t limit) {
  throw Error(ErrorCode::too_large, "verify",
              fmt::format("checking {} triangles against a {} x {} x {} volume needs about {} of working memory, "
                          "over the limit of {}",
                          triangles, dims[0], dims[1], dims[2], verify_detail::byte_size_text(needed),
                          verify_detail::byte_size_text(limit)),
              fmt::format("a limit of at least {} would do", verify_detail::byte_size_text(needed)));
}

// The progress callback of a nested in-memory run that follows some streamed work: its
// fractions map onto [base, 1].
Progress after(const Progress& progress, double base) {
  if (!progress) return nullptr;
  return [progress, base](double f) { return progress(base + (1.0 - base) * f); };
}

void validate(const VolumeView& volume, double iso, const Mesh& mesh, const VerifyOptions& options, bool view) {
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
  if (!(options.max_displacement >= 0.0))
    throw Error(ErrorCode::usage, "verify",
                fmt::format("maximum displacement {} is not a distance >= 0", options.max_displacement),
                "the distance is in cell units; leave it unset for no limit");
  for (std::int64_t d : volume.dims)
    if (d < 2)
      throw Error(ErrorCode::bad_input, "verify", fmt::format("volume dimension {} is below 2", d));
  if (view) require_valid_view(volume, "volume");
  if (mesh.positions.size() >= (std::size_t{1} << 31))
    throw Error(ErrorCode::too_large, "verify",
                fmt::format("{} vertices: verify handles up to 2^31 - 1", mesh.positions.size()));
  if (!(options.volume_tolerance >= 0.0))
    throw Error(ErrorCode::usage, "verify", fmt::format("volume tolerance {} is negative", options.volume_tolerance),
                "it is in cell volumes per crossed cell; the default is 0.05");
}

struct Active {
  // verify_closed verifies the surface without its caps through verify_mesh: the inner call's
  // poll is active while it runs, then the outer one again.
  explicit Active(ProgressPoll* p) : previous(verify_detail::active_poll()) { verify_detail::active_poll() = p; }
  ~Active() { verify_detail::active_poll() = previous; }
  ProgressPoll* previous;
  Active(const Active&) = delete;
  Active& operator=(const Active&) = delete;
};

[[noreturn]] void out_of_memory(const VolumeView& volume, const Mesh& mesh) {
  throw Error(ErrorCode::too_large, "verify",
              fmt::format("out of memory while checking a mesh of {} vertices and {} triangles against a {} x {} x {} "
                          "volume",
                          mesh.positions.size(), mesh.triangles.size(), volume.dims[0], volume.dims[1],
                          volume.dims[2]),
              "use a machine with more memory, or check a smaller volume or mesh");
}

}  // namespace

VerifyReport verify_mesh(const VolumeView& volume, double iso, const Mesh& mesh, const VerifyOptions& options) try {
  const auto start = std::chrono::steady_clock::now();
  validate(volume, iso, mesh, options, true);
  // Under a memory limit the checks stream when they would not fit in memory: a slab of cell
  // layers at a time (verify_streaming.cpp), with the same report.
  bool stream = verify_detail::forced_slab_layers() > 0 && !options.closed;
  if (options.memory_limit != 0) {
    const std::uint64_t needed = verify_memory_estimate(volume.dims, mesh.positions.size(), mesh.triangles.size(),
                                                        options.closed);
    if (needed > options.memory_limit) {
      if (options.closed) refuse(volume.dims, mesh.triangles.size(), needed, options.memory_limit);
      stream = true;
    }
  }
  // Progress and stop requests for every stage (internal.hpp, parallel_chunks); the scan
  // belongs to the first one.
  ProgressPoll poll(options.progress);
  Active active(&poll);
  auto progress = [&](double fraction, double next_end) {
    if (!poll.report(fraction)) poll.throw_if_stopped("verify");
    poll.set_stage_end(next_end);
  };
  progress(0.0, kVerifyStageEnd[0]);
  require_finite(volume, "volume", poll);

  const int threads = verify_detail::resolve_threads(options.threads);
  if (stream) {
    verify_detail::SlabLoader load;
    load.read = [&volume](std::int64_t k0, std::int64_t k1, std::vector<std::byte>&) {
      VolumeView slab = volume;
      slab.data += k0 * volume.strides[2] * static_cast<std::int64_t>(scalar_size(volume.type));
      slab.dims[2] = k1 - k0;
      return slab;
    };
    VerifyReport report =
        verify_detail::verify_streamed(volume, load, iso, mesh, options, threads, options.memory_limit, poll);
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress(1.0, 1.0);
    return report;
  }
  if (options.closed) {
    VerifyReport closed = verify_detail::verify_closed(volume, iso, mesh, options, threads);
    closed.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress_done(options);
    return closed;
  }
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
  if (!options.subset) {
    verify_detail::check_crossings(grid, work, threads, report);
    progress(kVerifyStageEnd[2], kVerifyStageEnd[3]);
    verify_detail::check_cells(grid, work, cells, options, threads, report);
  }
  progress(kVerifyStageEnd[3], kVerifyStageEnd[4]);
  verify_detail::check_cell_sizes(grid, cells, options, report);
  std::rotate(report.checks.begin() + static_cast<std::ptrdiff_t>(hygiene_checks), report.checks.end() - 1,
              report.checks.end());
  if (options.subset) {
    verify_detail::add_subset_check(report);
  } else if (options.check_geometry) {
    verify_detail::check_geometry(grid, work, cells, threads, options.max_displacement, report);
  }
  progress(kVerifyStageEnd[4], 1.0);
  if (options.check_self_intersections)
    verify_detail::check_self_intersections(grid, work, cells, mesh, options, threads, report);

  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress(1.0, 1.0);
  return report;
} catch (const std::bad_alloc&) {
  out_of_memory(volume, mesh);
}

VerifyReport verify_mesh(const VolumeView& geometry, const VerifySlabReader& read, double iso, const Mesh& mesh,
                         const VerifyOptions& options) try {
  const auto start = std::chrono::steady_clock::now();
  validate(geometry, iso, mesh, options, false);
  const std::size_t sample_size = scalar_size(geometry.type);
  const std::uint64_t samples = geometry.sample_count() * sample_size;
  const std::uint64_t whole_need =
      samples + verify_memory_estimate(geometry.dims, mesh.positions.size(), mesh.triangles.size(), options.closed);
  // The whole volume in memory, then verify_mesh on it, within what the limit leaves.
  auto in_memory = [&](double base) {
    if (options.memory_limit != 0 && whole_need > options.memory_limit)
      refuse(geometry.dims, mesh.triangles.size(), whole_need, options.memory_limit);
    std::vector<std::byte> all(samples);
    if (geometry.dims[2] > 0) read(0, geometry.dims[2], all.data());
    VolumeView view = geometry;
    view.data = all.data();
    view.strides = {1, geometry.dims[0], geometry.dims[0] * geometry.dims[1]};
    VerifyOptions rest = options;
    if (rest.memory_limit != 0) rest.memory_limit -= samples;
    rest.progress = after(options.progress, base);
    const std::int64_t forced = std::exchange(verify_detail::forced_slab_layers(), 0);
    struct Restore {
      std::int64_t layers;
      ~Restore() { verify_detail::forced_slab_layers() = layers; }
    } restore{forced};
    VerifyReport report = verify_mesh(view, iso, mesh, rest);
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
  };
  const bool stream = !options.closed && (verify_detail::forced_slab_layers() > 0 ||
                                          (options.memory_limit != 0 && whole_need > options.memory_limit));
  if (!stream) return in_memory(0.0);
  ProgressPoll poll(options.progress);
  Active active(&poll);
  if (!poll.report(0.0)) poll.throw_if_stopped("verify");
  const int threads = verify_detail::resolve_threads(options.threads);
  const verify_detail::SlabLoader load = copying_loader(geometry, read);
  VerifyReport report = verify_detail::verify_streamed(geometry, load, iso, mesh, options, threads,
                                                       options.memory_limit == 0 ? ~std::uint64_t{0} : options.memory_limit,
                                                       poll);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!poll.report(1.0)) poll.throw_if_stopped("verify");
  return report;
} catch (const std::bad_alloc&) {
  out_of_memory(geometry, mesh);
}

VerifyReport verify_mesh(const VolumeView& geometry, const VerifySlabReader& read, double iso,
                         const VerifyMeshPasses& mesh, const VerifyOptions& options) try {
  const auto start = std::chrono::steady_clock::now();
  validate(geometry, iso, Mesh{}, options, false);
  if (mesh.vertices >= (std::uint64_t{1} << 31))
    throw Error(ErrorCode::too_large, "verify", fmt::format("{} vertices: verify handles up to 2^31 - 1", mesh.vertices));
  if (options.closed)
    throw Error(ErrorCode::usage, "verify", "a closed solid is checked whole, not from a mesh read in passes",
                "read the mesh into a Mesh and pass that");
  ProgressPoll poll(options.progress);
  Active active(&poll);
  if (!poll.report(0.0)) poll.throw_if_stopped("verify");
  const int threads = verify_detail::resolve_threads(options.threads);
  const verify_detail::SlabLoader load = copying_loader(geometry, read);
  VerifyReport report = verify_detail::verify_spilled(geometry, load, iso, mesh, options, threads, poll);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!poll.report(1.0)) poll.throw_if_stopped("verify");
  return report;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, mesh.name,
              fmt::format("out of memory while checking a mesh of {} vertices against a {} x {} x {} volume",
                          mesh.vertices, geometry.dims[0], geometry.dims[1], geometry.dims[2]),
              "give a smaller --memory-limit, or use a machine with more memory");
}

}  // namespace saddle

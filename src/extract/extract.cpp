// Public entry points: one-shot extraction (plain scan) and the Extractor, which keeps a
// min-max octree so that each further threshold visits only the cell rows of the crossed
// bricks that its row summary lets through.
#include "saddle/extract.hpp"

#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <new>
#include <optional>

#include <fmt/format.h>

#include "accel/minmax_octree.hpp"
#include "saddle/progress.hpp"
#include "extract/closed.hpp"
#include "extract/pipeline.hpp"
#include "extract/smooth.hpp"
#include "saddle/error.hpp"

namespace saddle {

std::string_view method_name(Method m) {
  switch (m) {
    case Method::mc: return "mc";
    case Method::greedy: return "greedy";
    case Method::saddle: return "saddle";
  }
  return "saddle";
}

std::optional<Method> parse_method(std::string_view name) {
  if (name == "mc") return Method::mc;
  if (name == "greedy") return Method::greedy;
  if (name == "saddle") return Method::saddle;
  return std::nullopt;
}

std::string_view interpolant_name(Interpolant i) {
  switch (i) {
    case Interpolant::trilinear: return "trilinear";
    case Interpolant::smoothstep: return "smoothstep";
  }
  return "trilinear";
}

std::optional<Interpolant> parse_interpolant(std::string_view name) {
  if (name == "trilinear") return Interpolant::trilinear;
  if (name == "smoothstep") return Interpolant::smoothstep;
  return std::nullopt;
}

namespace {

// A default-constructed Volume has dims 0 x 0 x 0: without this check the pipeline would size
// its per-layer arrays by a negative layer count (std::length_error, or worse).
void require_dims(const Index3& d, std::string_view hint) {
  if (d[0] < 2 || d[1] < 2 || d[2] < 2)
    throw Error(ErrorCode::bad_input, "volume",
                fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis",
                            d[0], d[1], d[2]),
                std::string(hint));
}

constexpr std::string_view kEmptyVolumeHint =
    "a default-constructed Volume is empty: construct it with dims and a type, or read one";

void require_extractable(const VolumeView& volume, ProgressPoll& poll) {
  require_dims(volume.dims, "a view needs at least 2 samples along each axis");
  require_valid_view(volume, "volume");
  require_finite(volume, "volume", poll);
}

// Marching cubes leaves cracks on ambiguous interior faces: caps cannot make such a mesh a
// closed solid, so the request is refused rather than half done.
void require_closable(const ExtractOptions& options) {
  if (options.closed && options.method == Method::mc)
    throw Error(ErrorCode::usage, "--closed", "the mc method can crack on ambiguous faces, so its mesh cannot be closed into a solid",
                "use --method saddle (the default) or greedy");
  // The caps weld to the surface's rim vertices where the pipeline put them; moved vertices
  // (smoothing, a trimonotonic interpolant) would no longer meet them.
  if (options.closed && (options.smooth != 0 || options.interpolant != Interpolant::trilinear))
    throw Error(ErrorCode::usage, "--closed", "closed solids are built from the unmoved surface: --smooth and --interpolant cannot be combined with --closed",
                "drop --smooth / --interpolant, or --closed");
}

// The pipeline, then (when asked for) the caps of extract/closed.hpp or the vertex moves of
// extract/smooth.hpp. Extraction takes the first half of the progress range when vertices are
// moved afterwards.
Mesh extract_and_move(const VolumeView& volume, double iso, const ExtractOptions& options,
                      const accel::CellRows& rows, ExtractStats* stats, pipeline::WorkspacePool* workspaces = nullptr) {
  if (options.smooth < 0)
    throw Error(ErrorCode::usage, "smooth", fmt::format("{} smoothing iterations: the count must be >= 0", options.smooth));
  if (options.smooth == 0 && options.interpolant == Interpolant::trilinear) {
    Mesh mesh = pipeline::run(volume, iso, options, rows, stats, {}, nullptr, workspaces);
    if (options.closed) closing::close_on_box(volume, iso, options, mesh);
    return mesh;
  }
  const auto start = std::chrono::steady_clock::now();
  ExtractOptions first = options;
  first.normals = first.values = false;  // computed for the final positions instead
  if (options.progress) first.progress = [&](double f) { return options.progress(0.5 * f); };
  pipeline::Carriers carriers;
  ExtractStats st;
  Mesh mesh = pipeline::run(volume, iso, first, rows, &st, {}, &carriers, workspaces);
  const auto moving = std::chrono::steady_clock::now();
  std::function<void(double)> progress;
  if (options.progress) progress = [&](double f) { (void)options.progress(0.5 + 0.5 * f); };
  try {
    st.held_vertices = smooth::apply(volume, iso, options, carriers, mesh, progress).held_vertices;
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, "extract",
                fmt::format("out of memory while smoothing a mesh of {} vertices", mesh.vertex_count()),
                "use a machine with more memory, or smooth a cropped volume");
  }
  const auto end = std::chrono::steady_clock::now();
  st.smooth_seconds = std::chrono::duration<double>(end - moving).count();
  st.seconds = std::chrono::duration<double>(end - start).count();
  // Smoothing iterations end at 1; placement alone (smooth == 0) reports nothing itself.
  if (options.progress && options.smooth == 0) (void)options.progress(1.0);
  if (stats) *stats = st;
  return mesh;
}

}  // namespace

Mesh extract(const Volume& volume, double iso, const ExtractOptions& options, ExtractStats* stats) {
  require_dims(volume.dims(), kEmptyVolumeHint);
  return extract(volume.view(), iso, options, stats);
}

Mesh extract(const VolumeView& volume, double iso, const ExtractOptions& options, ExtractStats* stats) {
  {
    // The scan reports (and may be stopped) through the same callback; the pipeline then
    // starts its own fractions from 0, which the scan never left.
    ProgressPoll poll(options.progress);
    require_extractable(volume, poll);
  }
  require_closable(options);
  // One threshold: building the octree costs a full pass, as much as the scan it would save.
  return extract_and_move(volume, iso, options, accel::CellRows::all(volume.dims), stats);
}

struct Extractor::Impl {
  Impl(const VolumeView& v, std::shared_ptr<const void> keep, accel::MinMaxOctree&& tree, double seconds)
      : volume(v), keep_alive(std::move(keep)), octree(std::move(tree)), build_seconds(seconds) {}
  VolumeView volume;
  std::shared_ptr<const void> keep_alive;
  accel::MinMaxOctree octree;
  double build_seconds = 0.0;
  // Its calls' working storage, kept between thresholds (saddle/extract.hpp, "Working memory").
  pipeline::WorkspacePool workspaces;
};

Extractor::Extractor(const Volume& volume, int threads, Progress progress)
    : Extractor((require_dims(volume.dims(), kEmptyVolumeHint), volume.view()), threads, {}, std::move(progress)) {}

Extractor::Extractor(const VolumeView& volume, int threads, std::shared_ptr<const void> keep_alive, Progress progress) {
  ProgressPoll poll(progress);
  // The scan is the first half of the work, the octree build the second.
  poll.set_stage_end(0.5);
  require_extractable(volume, poll);
  if (!poll.report(0.5)) poll.throw_if_stopped("volume");
  const auto start = std::chrono::steady_clock::now();
  std::optional<accel::MinMaxOctree> built;
  try {
    built.emplace(volume, threads, &poll, 0.5, 1.0);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, "volume",
                fmt::format("out of memory while building the min/max octree of a {} x {} x {} volume",
                            volume.dims[0], volume.dims[1], volume.dims[2]),
                "use a machine with more memory, or crop or downsample the volume");
  }
  accel::MinMaxOctree octree = std::move(*built);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  impl_ = std::make_unique<Impl>(volume, std::move(keep_alive), std::move(octree), seconds);
  if (!poll.report(1.0)) poll.throw_if_stopped("volume");
}

Extractor::~Extractor() = default;

Mesh Extractor::extract(double iso, const ExtractOptions& options, ExtractStats* stats) const {
  require_closable(options);
  return extract_and_move(impl_->volume, iso, options, impl_->octree.cell_rows(iso), stats, &impl_->workspaces);
}

const VolumeView& Extractor::volume() const noexcept { return impl_->volume; }
double Extractor::octree_build_seconds() const noexcept { return impl_->build_seconds; }
std::uint64_t Extractor::octree_bytes() const noexcept { return impl_->octree.bytes(); }
std::uint64_t Extractor::working_memory_bytes() const noexcept { return impl_->workspaces.idle_bytes(); }

}  // namespace saddle

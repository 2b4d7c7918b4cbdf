// Public entry points: one-shot extraction (plain scan) and the Extractor, which keeps a
// min-max octree so that each further threshold visits only the crossed bricks.
#include "saddle/extract.hpp"

#include <fmt/format.h>

#include <chrono>
#include <new>
#include <optional>

#include <fmt/format.h>

#include "accel/minmax_octree.hpp"
#include "saddle/progress.hpp"
#include "extract/pipeline.hpp"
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
  // One threshold: building the octree costs a full pass, as much as the scan it would save.
  return pipeline::run(volume, iso, options, nullptr, stats);
}

struct Extractor::Impl {
  VolumeView volume;
  std::shared_ptr<const void> keep_alive;
  accel::MinMaxOctree octree;
  double build_seconds = 0.0;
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
  impl_ = std::make_unique<Impl>(Impl{volume, std::move(keep_alive), std::move(octree), seconds});
  if (!poll.report(1.0)) poll.throw_if_stopped("volume");
}

Extractor::~Extractor() = default;

Mesh Extractor::extract(double iso, const ExtractOptions& options, ExtractStats* stats) const {
  std::vector<std::uint8_t> active;
  impl_->octree.query(iso, active);
  return pipeline::run(impl_->volume, iso, options, &active, stats);
}

const VolumeView& Extractor::volume() const noexcept { return impl_->volume; }
double Extractor::octree_build_seconds() const noexcept { return impl_->build_seconds; }
std::uint64_t Extractor::octree_bytes() const noexcept { return impl_->octree.bytes(); }

}  // namespace saddle

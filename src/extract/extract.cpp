// Public entry points: one-shot extraction (plain scan) and the Extractor, which keeps a
// min-max octree so that each further threshold visits only the crossed bricks.
#include "saddle/extract.hpp"

#include <fmt/format.h>

#include <chrono>
#include <new>
#include <optional>

#include <fmt/format.h>

#include "accel/minmax_octree.hpp"
#include "extract/closed.hpp"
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
void require_extractable(const Volume& volume) {
  const Index3& d = volume.dims();
  if (d[0] < 2 || d[1] < 2 || d[2] < 2)
    throw Error(ErrorCode::bad_input, "volume",
                fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis",
                            d[0], d[1], d[2]),
                "a default-constructed Volume is empty: construct it with dims and a type, or read one");
  require_finite(volume, "volume");
}

// Marching cubes leaves cracks on ambiguous interior faces: caps cannot make such a mesh a
// closed solid, so the request is refused rather than half done.
void require_closable(const ExtractOptions& options) {
  if (options.closed && options.method == Method::mc)
    throw Error(ErrorCode::usage, "--closed", "the mc method can crack on ambiguous faces, so its mesh cannot be closed into a solid",
                "use --method saddle (the default) or greedy");
}

Mesh finish(const Volume& volume, double iso, const ExtractOptions& options, Mesh mesh) {
  if (options.closed) closing::close_on_box(volume, iso, options, mesh);
  return mesh;
}

}  // namespace

Mesh extract(const Volume& volume, double iso, const ExtractOptions& options, ExtractStats* stats) {
  require_extractable(volume);
  require_closable(options);
  // One threshold: building the octree costs a full pass, as much as the scan it would save.
  return finish(volume, iso, options, pipeline::run(volume, iso, options, nullptr, stats));
}

struct Extractor::Impl {
  const Volume& volume;
  accel::MinMaxOctree octree;
  double build_seconds = 0.0;
};

Extractor::Extractor(const Volume& volume, int threads) {
  require_extractable(volume);
  const auto start = std::chrono::steady_clock::now();
  std::optional<accel::MinMaxOctree> built;
  try {
    built.emplace(volume, threads);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, "volume",
                fmt::format("out of memory while building the min/max octree of a {} x {} x {} volume",
                            volume.dims()[0], volume.dims()[1], volume.dims()[2]),
                "use a machine with more memory, or crop or downsample the volume");
  }
  accel::MinMaxOctree octree = std::move(*built);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  impl_ = std::make_unique<Impl>(Impl{volume, std::move(octree), seconds});
}

Extractor::~Extractor() = default;

Mesh Extractor::extract(double iso, const ExtractOptions& options, ExtractStats* stats) const {
  require_closable(options);
  std::vector<std::uint8_t> active;
  impl_->octree.query(iso, active);
  return finish(impl_->volume, iso, options, pipeline::run(impl_->volume, iso, options, &active, stats));
}

double Extractor::octree_build_seconds() const noexcept { return impl_->build_seconds; }
std::uint64_t Extractor::octree_bytes() const noexcept { return impl_->octree.bytes(); }

}  // namespace saddle

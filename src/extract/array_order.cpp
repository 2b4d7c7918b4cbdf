// extract_array_order (saddle/extract.hpp): the mesh in a NumPy array's axis order, as
// scikit-image's marching_cubes lays it out, written in that layout once.
//
// Columns: the pipeline runs in the index frame (its positions are the index coordinates bit for
// bit, its normals unit index-space gradients), wound as `descent` asks: extract()'s winding
// for 'descent', flipped for 'ascent'. Without a mask its vertex writer writes every vertex in
// the final layout as it makes it (extract/array_values.hpp): the columns reversed and scaled,
// the flipped run's normals negated (so that they point toward decreasing values either way),
// and scikit-image's value from the edge or cell the vertex lies on; no pass over the mesh
// follows. With a mask the triangles of dropped cells and the vertices no kept triangle uses
// go first, so the pipeline writes extract()'s index-frame layout with carriers, and one pass
// over the kept vertices finishes them in place, each vertex's place read from its carrier.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <new>
#include <type_traits>

#include "core/arenas.hpp"
#include "core/dispatch.hpp"
#include "extract/array_values.hpp"
#include "extract/pipeline.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/progress.hpp"

namespace saddle {
namespace {

using array_values::Place;
using array_values::Spreads;

// The place of a vertex from its carrier (extract/pipeline.hpp).
Place place_of_carrier(std::uint64_t carrier, const Index3& dims) {
  const auto nx = static_cast<std::uint64_t>(dims[0]), ny = static_cast<std::uint64_t>(dims[1]);
  Place place{{0, 0, 0}, -1};
  std::uint64_t linear = carrier & ~pipeline::Carriers::kInteriorBit;
  if (!(carrier & pipeline::Carriers::kInteriorBit)) {
    place.axis = static_cast<int>(linear % 3);
    linear /= 3;
  }
  place.p[0] = static_cast<std::int64_t>(linear % nx);
  place.p[1] = static_cast<std::int64_t>((linear / nx) % ny);
  place.p[2] = static_cast<std::int64_t>(linear / (nx * ny));
  return place;
}

void require_options(const VolumeView& volume, const ArrayOrderOptions& options) {
  if (!(std::isfinite(options.scale) && options.scale > 0.0))
    throw Error(ErrorCode::usage, "scale", fmt::format("{} is not a finite positive scale", options.scale));
  if (options.threads < 0)
    throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
  if (const VolumeView* m = options.mask) {
    if (m->dims != volume.dims)
      throw Error(ErrorCode::usage, "mask",
                  fmt::format("the mask has {} x {} x {} samples and the volume {} x {} x {}", m->dims[0], m->dims[1],
                              m->dims[2], volume.dims[0], volume.dims[1], volume.dims[2]));
    if (scalar_size(m->type) != 1)
      throw Error(ErrorCode::usage, "mask", "the mask must have 1-byte samples (0: cell dropped)");
    require_valid_view(*m, "mask");
  }
}

// require_finite(volume, "volume", poll), the volume's z-layers split among `workers` threads
// when there are several: the scan reads every sample (4.2 M instructions of a gyroid-128 call),
// and before the pipeline it would otherwise run on one thread alone. A part that finds a
// non-finite sample only marks it; the whole scan then names the first one, as on one thread.
// Volumes under 1 Mi samples (a tenth of a millisecond's scan) keep the one-thread scan, which
// costs no arena entry.
void require_finite_on(const VolumeView& volume, int workers, ProgressPoll& poll) {
  const std::int64_t nz = volume.dims[2];
  if (workers <= 1 || !is_floating(volume.type) || nz < 2 || volume.sample_count() < (std::uint64_t{1} << 20)) {
    require_finite(volume, "volume", poll);
    return;
  }
  // About four parts per worker, of at most 4 Mi samples each (a stop request is seen between parts).
  const std::int64_t layer = std::max<std::int64_t>(volume.dims[0] * volume.dims[1], 1);
  const std::int64_t most = std::max<std::int64_t>((std::int64_t{1} << 22) / layer, 1);
  const std::int64_t part_layers = std::clamp<std::int64_t>(nz / (4 * std::int64_t{workers}), 1, most);
  std::atomic<bool> found{false};
  ArenaLease arena(workers);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::int64_t>(0, nz, part_layers),
        [&](const tbb::blocked_range<std::int64_t>& r) {
          if (found.load(std::memory_order_relaxed) || !poll.poll(poll.in_stage())) return;
          VolumeView part = volume;
          part.data = volume.data + r.begin() * volume.strides[2] * static_cast<std::int64_t>(scalar_size(volume.type));
          part.dims[2] = r.end() - r.begin();
          try {
            require_finite(part, "volume");
          } catch (const Error&) {
            found.store(true, std::memory_order_relaxed);
          }
        },
        tbb::simple_partitioner());
  });
  poll.throw_if_stopped("volume");
  if (found.load(std::memory_order_relaxed)) require_finite(volume, "volume", poll);
}

}  // namespace

Mesh extract_array_order(const VolumeView& volume, double iso, const ArrayOrderOptions& options,
                         ExtractStats* stats) try {
  const auto start = std::chrono::steady_clock::now();
  ProgressPoll poll(options.progress);
  if (volume.dims[0] < 2 || volume.dims[1] < 2 || volume.dims[2] < 2)
    throw Error(ErrorCode::bad_input, "volume",
                fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis",
                            volume.dims[0], volume.dims[1], volume.dims[2]));
  require_valid_view(volume, "volume");
  require_options(volume, options);
  require_finite_on(volume, pipeline::worker_count(options.threads), poll);

  ExtractOptions o;
  o.method = options.method;
  o.normals = true;
  o.flip = !options.descent;
  o.frame = Frame::index;
  o.threads = options.threads;
  ExtractStats st;
  if (!options.mask) {
    // The whole layout from the vertex writer; the pipeline reports the whole progress range.
    o.progress = options.progress;
    const array_values::Layout layout(volume, iso, options.scale, options.descent);
    Mesh mesh = pipeline::run(volume, iso, o, nullptr, &st, {}, nullptr, nullptr, &layout);
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (stats) *stats = st;
    return mesh;
  }
  // The pipeline takes the first 90% of the progress range, the pass over the vertices the rest.
  if (options.progress) o.progress = [&](double f) { return options.progress(0.9 * f); };
  pipeline::Carriers carriers;
  Mesh mesh = pipeline::run(volume, iso, o, nullptr, &st, {}, &carriers);

  {
    // Drop the triangles of cells the mask leaves out, then the vertices no triangle uses.
    const auto nx = static_cast<std::uint64_t>(volume.dims[0]), ny = static_cast<std::uint64_t>(volume.dims[1]);
    dispatch_scalar(volume.type, [&](auto tag) {
      const Spreads<typename decltype(tag)::type> spreads(volume, iso, options.mask);
      std::size_t kept = 0;
      for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        const std::uint64_t c = carriers.triangle_cell[t];
        const std::int64_t p[3] = {static_cast<std::int64_t>(c % nx), static_cast<std::int64_t>((c / nx) % ny),
                                   static_cast<std::int64_t>(c / (nx * ny))};
        if (spreads.kept(p)) mesh.triangles[kept++] = mesh.triangles[t];
      }
      mesh.triangles.resize(kept);
    });
    constexpr std::uint32_t kUnused = 0xFFFFFFFFu;
    Buffer<std::uint32_t> renumber(mesh.vertex_count());
    std::fill(renumber.begin(), renumber.end(), kUnused);
    for (const Triangle& tri : mesh.triangles)
      for (std::uint32_t v : tri) renumber[v] = 0;
    std::uint32_t next = 0;
    for (std::size_t v = 0; v < renumber.size(); ++v)
      if (renumber[v] == 0) {
        renumber[v] = next;
        mesh.positions[next] = mesh.positions[v];
        mesh.normals[next] = mesh.normals[v];
        carriers.vertex[next] = carriers.vertex[v];
        ++next;
      }
    mesh.positions.resize(next);
    mesh.normals.resize(next);
    carriers.vertex.resize(next);
    for (Triangle& tri : mesh.triangles)
      for (std::uint32_t& v : tri) v = renumber[v];
  }

  // One pass over the kept vertices: values, the columns reversed, the normals' sign, the scale.
  const std::size_t nv = mesh.vertex_count();
  mesh.values.resize(nv);
  const array_values::Layout layout(volume, iso, options.scale, options.descent);
  std::atomic<std::size_t> done{0};
  ArenaLease arena(pipeline::worker_count(options.threads));
  dispatch_scalar(volume.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const Spreads<T> spreads(volume, iso, options.mask);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        if (poll.stopped()) return;
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          mesh.values[v] = spreads.value(place_of_carrier(carriers.vertex[v], volume.dims));
          mesh.positions[v] = layout.position(mesh.positions[v]);
          mesh.normals[v] = layout.normal(mesh.normals[v]);
        }
        const std::size_t d = done.fetch_add(r.size(), std::memory_order_relaxed) + r.size();
        poll.poll(0.9 + 0.1 * static_cast<double>(d) / static_cast<double>(nv));
      });
    });
  });
  poll.throw_if_stopped("extract");
  if (!poll.report(1.0)) poll.throw_if_stopped("extract");
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats) *stats = st;
  return mesh;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, "extract",
              fmt::format("out of memory while extracting the isosurface at iso {} from a {} x {} x {} volume", iso,
                          volume.dims[0], volume.dims[1], volume.dims[2]),
              "use a machine with more memory, or crop or downsample the volume");
}

}  // namespace saddle

// Out-of-core extraction (saddle/extract.hpp, "Out-of-core extraction"): the memory plan, the
// slab buffer fed from a SlabSource, and the streaming writers the surfaces' parts go to.
// The pipeline itself runs in pipeline::run_slabs, over the same kernel as in memory.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <type_traits>

#include <fmt/format.h>

#include "core/dispatch.hpp"
#include "extract/pipeline.hpp"
#include "io/mesh_stream.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::int64_t kDefaultSlabLayers = 64;
// Thread stacks, allocator slack and the small arrays of the pass (per-layer counts).
constexpr std::uint64_t kMargin = std::uint64_t{8} << 20;
// Above the minimum, a suggested limit leaves room for the resident memory of another launch,
// which differs by a MiB or two with what the page cache holds of the libraries.
constexpr std::uint64_t kLimitHeadroom = std::uint64_t{4} << 20;
constexpr std::uint64_t kMiB = std::uint64_t{1} << 20;
// Cell layers per worker a slab needs for the pass's speed: two of the pipeline's grains of 4
// layers each, so that a worker that ends early finds another.
constexpr std::uint64_t kSlabLayersPerWorker = 8;

std::uint64_t status_field(const char* file, const char* key) noexcept {
  std::FILE* f = std::fopen(file, "r");
  if (!f) return 0;
  char line[256];
  std::uint64_t value = 0;
  const std::size_t n = std::strlen(key);
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, key, n) == 0 && line[n] == ':') {
      value = std::strtoull(line + n + 1, nullptr, 10) * 1024;  // kB
      break;
    }
  }
  std::fclose(f);
  return value;
}

std::string mib(std::uint64_t bytes) { return fmt::format("{:.1f} MiB", static_cast<double>(bytes) / 1048576.0); }

// The samples of the current slab: layers shared with the previous slab (its top ghost
// layers are this one's bottom) are moved down rather than read again.
class SlabBuffer final : public pipeline::SlabFeed {
 public:
  // A part of a surface, and about the share of the volume's layers read so far.
  using Emit = std::function<void(std::size_t, const Mesh&, std::uint64_t, std::size_t, double)>;
  // The next part of a surface begins, with this cell layer.
  using BeginPart = std::function<void(std::size_t, std::size_t, std::int64_t)>;
  // `above`: the point layers run_slabs reads above a slab's last cell layer and the one after.
  SlabBuffer(SlabSource& source, std::uint64_t layer_bytes, std::int64_t capacity_layers, std::int64_t above, Emit emit,
             BeginPart begin, StreamStats& stats)
      : source_(source), layer_bytes_(layer_bytes), above_(above), emit_(std::move(emit)), begin_(std::move(begin)),
        stats_(stats) {
    const std::uint64_t bytes = layer_bytes * static_cast<std::uint64_t>(capacity_layers);
    buffer_.reset(new std::byte[bytes]);
    // The first slab's read touches every page of the buffer: one fault per 2 MiB, not 4 KiB.
    detail::advise_huge_pages(buffer_.get(), bytes);
  }

  const std::byte* layers(std::int64_t z0, std::int64_t z1) override {
    std::int64_t first_new = z0;
    if (z1_ > z0 && z0 >= z0_) {
      const std::int64_t keep = z1_ - z0;
      std::memmove(buffer_.get(), buffer_.get() + static_cast<std::uint64_t>(z0 - z0_) * layer_bytes_,
                   static_cast<std::uint64_t>(keep) * layer_bytes_);
      first_new = z1_;
    }
    if (first_new < z1) {
      const auto start = Clock::now();
      std::byte* at = buffer_.get() + static_cast<std::uint64_t>(first_new - z0) * layer_bytes_;
      source_.read(first_new, z1, at);
      stats_.read_seconds += std::chrono::duration<double>(Clock::now() - start).count();
      stats_.bytes_read += static_cast<std::uint64_t>(z1 - first_new) * layer_bytes_;
      require_finite_layers(at, first_new, z1);
    }
    // The next slab's new layers, read ahead by the kernel while this one is extracted (a
    // file larger than the page cache then arrives at the disk's rate, not one slab after
    // another behind the extraction).
    const std::int64_t nz = source_.geometry().dims[2];
    if (z1 < nz) source_.prefetch(z1, std::min(nz, z1 + (z1 - z0)));
    z0_ = z0;
    z1_ = z1;
    ++stats_.slabs;
    return buffer_.get();
  }

  void emit(std::size_t surface, const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices) override {
    const std::int64_t nz = source_.geometry().dims[2];
    // The share of the cell layers meshed by the end of this slab, which the writer's guess of
    // the header extrapolates from: the slab's point layers would count its ghost layers (an
    // eighth too many for a slab of 16 layers), and a guess with a digit too few moves every
    // vertex once more.
    const double done = z1_ >= nz ? 1.0 : static_cast<double>(z1_ - 1 - above_) / static_cast<double>(nz - 1);
    emit_(surface, chunk, first_vertex, vertices, done);
  }

  void begin_part(std::size_t surface, std::size_t part, std::int64_t first_layer) override {
    begin_(surface, part, first_layer);
  }

 private:
  // The NaN/Inf scan of extract(), a slab at a time: the first bad sample in index order is
  // the one it names, since layers arrive in order and each once.
  void require_finite_layers(const std::byte* data, std::int64_t k0, std::int64_t k1) const {
    const VolumeView& g = source_.geometry();
    dispatch_scalar(g.type, [&](auto tag) {
      using T = typename decltype(tag)::type;
      if constexpr (std::is_floating_point_v<T>) {
        const T* p = reinterpret_cast<const T*>(data);
        const auto n = static_cast<std::uint64_t>(k1 - k0) * static_cast<std::uint64_t>(g.dims[0] * g.dims[1]);
        for (std::uint64_t i = 0; i < n; ++i) {
          if (std::isfinite(p[i])) continue;
          const auto nx = static_cast<std::uint64_t>(g.dims[0]), ny = static_cast<std::uint64_t>(g.dims[1]);
          const std::uint64_t at = static_cast<std::uint64_t>(k0) * nx * ny + i;
          throw Error(ErrorCode::bad_input, "volume",
                      fmt::format("sample {} at index (i={}, j={}, k={}) is {}; isosurfaces need finite samples", at,
                                  at % nx, (at / nx) % ny, at / (nx * ny), std::isnan(p[i]) ? "NaN" : "infinite"),
                      "replace non-finite values (e.g. with the background value) before extracting");
        }
      }
    });
  }

  SlabSource& source_;
  std::uint64_t layer_bytes_;
  std::int64_t above_;
  Emit emit_;
  BeginPart begin_;
  StreamStats& stats_;
  std::unique_ptr<std::byte[]> buffer_;
  std::int64_t z0_ = 0, z1_ = 0;  // layers in the buffer
};

void require_streamable(const ExtractOptions& options) {
  if (options.closed)
    throw Error(ErrorCode::usage, "--closed", "closing the surface on the box needs the whole mesh at once, so it cannot stream",
                "drop --memory-limit (extract in memory), or --closed");
  if (options.smooth != 0)
    throw Error(ErrorCode::usage, "--smooth", "smoothing moves vertices across slabs, so it cannot stream",
                "drop --memory-limit (extract in memory), or --smooth");
  if (options.interpolant != Interpolant::trilinear)
    throw Error(ErrorCode::usage, "--interpolant", "vertices placed on another interpolant are moved after extraction, which cannot stream",
                "drop --memory-limit (extract in memory), or --interpolant");
}

bool wants_next_positions(const std::vector<StreamTarget>& targets) {
  for (const StreamTarget& t : targets) {
    const auto format = t.write.format ? t.write.format : mesh_format_from_path(t.path);
    if (format == MeshFormat::stl) return true;
  }
  return false;
}

}  // namespace

std::uint64_t max_mesh_vertices() { return pipeline::vertex_index_limit(); }

std::filesystem::path part_path(const std::filesystem::path& target, std::size_t part) {
  return target.parent_path() / fmt::format("{}-part{}{}", target.stem().string(), part, target.extension().string());
}

std::uint64_t resident_bytes() noexcept { return status_field("/proc/self/status", "VmRSS"); }
std::uint64_t peak_resident_bytes() noexcept { return status_field("/proc/self/status", "VmHWM"); }
std::uint64_t available_memory_bytes() noexcept { return status_field("/proc/meminfo", "MemAvailable"); }

StreamPlan plan_stream(const VolumeView& geometry, std::size_t targets, const ExtractOptions& options,
                       const StreamOptions& stream, std::uint64_t source_working_bytes) {
  const auto nx = static_cast<std::uint64_t>(geometry.dims[0]), ny = static_cast<std::uint64_t>(geometry.dims[1]);
  const std::int64_t layers = geometry.dims[2] - 1;
  const std::uint64_t cells = nx * ny;
  const std::uint64_t layer_bytes = cells * scalar_size(geometry.type);
  // STL's positions of the next layer's vertices need one more layer with normals; planning
  // for it always keeps the plan independent of the formats.
  // A split counts, hence reads, one layer more ahead (pipeline::SlabPlan::part_vertices).
  const std::int64_t ghosts = pipeline::SlabPlan::ghost_below(options) + pipeline::SlabPlan::ghost_above(options, true) + 1 +
                              (stream.split_vertices > 0 ? 1 : 0);
  StreamPlan plan;
  if (stream.memory_limit == 0) {
    plan.slab_layers = std::min<std::int64_t>(layers, stream.slab_layers > 0 ? stream.slab_layers : kDefaultSlabLayers);
    plan.slab_bytes = layer_bytes * static_cast<std::uint64_t>(plan.slab_layers + ghosts);
    return plan;
  }
  const auto workers = static_cast<std::uint64_t>(pipeline::worker_count(options.threads));
  // Per worker: three point layers of vertex ids (3 x 4 bytes per point) and a layer of cases.
  const std::uint64_t scratch = workers * (37 * cells + 4 * nx);
  const std::uint64_t fixed = resident_bytes() + kMargin + scratch + targets * io::MeshStreamWriter::buffer_bytes() +
                              io::MeshStreamWriter::shared_buffer_bytes() + source_working_bytes;
  const std::uint64_t records = 8 * cells * targets;  // a record per crossed cell, at most every cell
  const std::uint64_t per_layer = layer_bytes + records;
  // Three quarters of what is left for samples and records, a quarter for mesh arrays.
  const std::uint64_t one_slab = layer_bytes * static_cast<std::uint64_t>(1 + ghosts) + 2 * records;
  plan.minimum_limit = fixed + (one_slab * 4 + 2) / 3;
  plan.suggested_limit = ((plan.minimum_limit + kMiB - 1) & ~(kMiB - 1)) + kLimitHeadroom;
  if (stream.memory_limit < plan.minimum_limit)
    throw Error(ErrorCode::too_large, "extract",
                fmt::format("a memory limit of {} cannot hold one slab of this {} x {} x {} {} volume: at least {} "
                            "({} bytes) is needed",
                            mib(stream.memory_limit), geometry.dims[0], geometry.dims[1], geometry.dims[2],
                            scalar_name(geometry.type), mib(plan.minimum_limit), plan.minimum_limit),
                fmt::format("give --memory-limit {}M or more", plan.suggested_limit >> 20));
  const std::uint64_t room = stream.memory_limit - fixed;
  plan.output_bytes = room / 4;
  const std::uint64_t for_slab = room - plan.output_bytes;
  const std::uint64_t slab_fixed = layer_bytes * static_cast<std::uint64_t>(ghosts) + records;
  const std::uint64_t fit = (for_slab - slab_fixed) / per_layer;
  // A slab larger than a quarter of the room, and than kSlabLayersPerWorker layers a worker,
  // makes the pass no faster (a slab's cost is its layers'); the room it would take holds the
  // faces instead, which then are written once (MeshStreamWriter).
  const std::uint64_t quarter = room / 4 > slab_fixed ? (room / 4 - slab_fixed) / per_layer : 0;
  const std::uint64_t wanted = std::max<std::uint64_t>(quarter, kSlabLayersPerWorker * workers);
  plan.slab_layers =
      std::clamp<std::int64_t>(static_cast<std::int64_t>(std::min<std::uint64_t>({fit, wanted, 1u << 30})), 1, layers);
  plan.slab_bytes = layer_bytes * static_cast<std::uint64_t>(plan.slab_layers + ghosts);
  const std::uint64_t reserved =
      fixed + plan.slab_bytes + records * static_cast<std::uint64_t>(plan.slab_layers + 1) + plan.output_bytes;
  // What is left holds the later sections until their offset is known, less the records'
  // growth (a layer's vector that doubles holds the old array and the new one at once, one
  // layer per worker at a time) and an eighth for what the plan counts only roughly (the
  // allocator's slack, the kernel's per-layer tables).
  const std::uint64_t growing = workers * records;
  plan.hold_bytes = reserved + growing < stream.memory_limit ? (stream.memory_limit - reserved - growing) / 8 * 7 : 0;
  plan.estimated_peak = reserved + plan.hold_bytes;
  return plan;
}

StreamStats extract_stream(SlabSource& source, const std::vector<StreamTarget>& targets, const ExtractOptions& options,
                           const StreamOptions& stream) {
  const auto start = Clock::now();
  require_streamable(options);
  const VolumeView& geometry = source.geometry();
  if (geometry.dims[0] < 2 || geometry.dims[1] < 2 || geometry.dims[2] < 2)
    throw Error(ErrorCode::bad_input, "volume",
                fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis",
                            geometry.dims[0], geometry.dims[1], geometry.dims[2]));
  StreamStats stats;
  if (targets.empty()) return stats;
  const bool split = stream.split_vertices > 0;
  if (stream.split_vertices > pipeline::vertex_index_limit())
    throw Error(ErrorCode::usage, "--split-vertices",
                fmt::format("a part may hold at most {} vertices (32-bit indices), not {}",
                            pipeline::grouped(pipeline::vertex_index_limit()), stream.split_vertices));
  // Before the writers: they hand their blocks to it, and wait for it when they go.
  io::WriteQueue queue;
  // Per target, its writer, or with a split, one per part so far (the last one being filled).
  std::vector<std::vector<std::unique_ptr<io::MeshStreamWriter>>> writers(targets.size());
  std::vector<MeshFormat> formats;
  std::vector<double> isos;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const StreamTarget& t = targets[i];
    const std::optional<MeshFormat> format = t.write.format ? t.write.format : mesh_format_from_path(t.path);
    if (!format)
      throw Error(ErrorCode::usage, t.path.string(),
                  fmt::format("cannot tell the mesh format from the extension '{}'", t.path.extension().string()),
                  "use one of .ply, .obj, .stl, .off");
    if (split && t.fd >= 0)
      throw Error(ErrorCode::usage, t.path.string(), "a mesh split into parts needs a file name for each part",
                  "give -o a file name");
    // A split target's parts are opened as they begin (begin_part below).
    if (!split)
      writers[i].push_back(std::make_unique<io::MeshStreamWriter>(queue, t.path, *format, t.write.ascii, options.normals,
                                                                  options.values, t.fd));
    formats.push_back(*format);
    isos.push_back(t.iso);
  }
  stats.plan = plan_stream(geometry, targets.size(), options, stream, source.working_bytes());
  queue.set_hold_limit(stats.plan.hold_bytes);
  // The plan counts the records at their worst but not the kernel's tables of re-embedded
  // cells (about 15 bytes a cell in white noise), nor the allocator's slack: new held blocks
  // is also refused when the resident memory now, the new blocks and a sixteenth of the limit
  // (for the next slab being denser than this one) would pass the limit.
  if (stream.memory_limit > 0)
    queue.set_hold_check([limit = stream.memory_limit](std::uint64_t bytes) {
      return resident_bytes() + bytes + limit / 16 <= limit;
    });
  pipeline::SlabPlan plan;
  plan.slab_layers = stats.plan.slab_layers;
  plan.output_bytes = stats.plan.output_bytes;
  plan.write_top = wants_next_positions(targets) || split;
  plan.part_vertices = stream.split_vertices;
  // Every part is cut for STL's triangle count, so that the parts of one surface are the same
  // in every format (a PLY part then holds at most as many triangles as STL can).
  if (split) plan.part_triangles = pipeline::stl_triangle_limit();
  if (split) stats.parts.resize(targets.size());
  const std::uint64_t layer_bytes =
      static_cast<std::uint64_t>(geometry.dims[0] * geometry.dims[1]) * scalar_size(geometry.type);
  const std::int64_t capacity = plan.slab_layers + pipeline::SlabPlan::ghost_below(options) +
                                pipeline::SlabPlan::ghost_above(options, plan.write_top) + 1 + (split ? 1 : 0);
  SlabBuffer buffer(
      source, layer_bytes, std::min(capacity, geometry.dims[2]),
      pipeline::SlabPlan::ghost_above(options, plan.write_top || split) + (split ? 1 : 0),
      [&](std::size_t s, const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices, double done) {
        const auto t0 = Clock::now();
        writers[s].back()->add(chunk, first_vertex, vertices, done);
        stats.write_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      },
      [&](std::size_t s, std::size_t part, std::int64_t layer) {
        // The previous part is complete: its header and sections go into its temporary file
        // now, while it is renamed into place only with all the others.
        const auto t0 = Clock::now();
        if (!writers[s].empty()) writers[s].back()->complete();
        StreamPart p;
        p.path = part_path(targets[s].path, part);
        p.first_layer = layer;
        if (!stats.parts[s].empty()) stats.parts[s].back().end_layer = layer;
        stats.parts[s].push_back(p);
        writers[s].push_back(std::make_unique<io::MeshStreamWriter>(queue, p.path, formats[s], targets[s].write.ascii,
                                                                    options.normals, options.values));
        stats.write_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      },
      stats);
  stats.surfaces = pipeline::run_slabs(geometry, isos, options, plan, buffer);
  const auto t0 = Clock::now();
  for (auto& parts : writers)
    for (auto& w : parts) w->complete();
  for (std::size_t s = 0; s < writers.size(); ++s) {
    std::uint64_t vertices = 0, triangles = 0, bytes = 0, held = 0, spooled = 0;
    for (std::size_t p = 0; p < writers[s].size(); ++p) {
      const io::MeshStreamWriter& w = *writers[s][p];
      vertices += w.vertices();
      triangles += w.triangles();
      bytes += w.bytes_written();
      held += w.held_bytes();
      spooled += w.spooled_bytes();
      if (split) {
        StreamPart& part = stats.parts[s][p];
        part.vertices = w.vertices();
        part.triangles = w.triangles();
        part.bytes_written = w.bytes_written();
      }
    }
    if (split) stats.parts[s].back().end_layer = geometry.dims[2] - 1;
    stats.vertices.push_back(vertices);
    stats.triangles.push_back(triangles);
    stats.bytes_written.push_back(bytes);
    stats.held_bytes.push_back(held);
    stats.spooled_bytes.push_back(spooled);
  }
  stats.held_peak_bytes = queue.held_peak();
  for (auto& parts : writers)
    for (auto& w : parts) w->commit();
  stats.finish_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  stats.write_seconds += stats.finish_seconds;
  stats.write_wait_seconds = queue.waited_seconds();
  stats.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  for (ExtractStats& s : stats.surfaces) s.seconds = stats.seconds;
  return stats;
}

}  // namespace saddle

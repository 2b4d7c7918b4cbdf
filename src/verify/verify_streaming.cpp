// Streamed verification (VerifyOptions::memory_limit): the checks of verify_mesh a z-slab of
// cell layers at a time, with the same report.
//
// Every check counts items that are local to a few cells: vertices, mesh edges and vertex
// fans, triangles, cells, sample points and their grid edges. A slab owns its cell layers
// [k0, k1) and point layers (Ownership in internal.hpp) and works on the triangles within
// kGhost layers of them, the vertices there and the samples a few layers further, so that all
// it owns is computed exactly as the whole mesh would compute it; the slab tallies (counts,
// maxima, exact sums, the first offending cells, the intersecting pairs) add up to the whole.
// What is global merges across slab boundaries: the regions of the global partition carry
// the union-find labels of the top point layer into the next slab (LayerRegions), the
// intersecting pairs are collected and listed in triangle order at the end.
//
// A mesh whose self-intersections cannot be searched cell by cell (a triangle a hair outside
// its cell, as float rounding puts some of saddle's own world-frame vertices) is searched on
// boxes: the in-memory uniform grid tests every pair of triangles whose boxes overlap exactly
// once, whatever its buckets, so each slab tests the pairs whose overlap's lowest corner is in
// its layers, and the counts add up to the grid's. The slabs already checked cell by cell are
// checked again that way.
//
// No mesh needs the whole of it at once. A triangle spanning more than kMaxExtent layers (no
// extractor makes one, a broken mesh may) is in every slab its z range meets, as any triangle
// is, with its vertices; the slabs are sized with it in each of those slabs. A mesh whose cells
// disagree with the truth's partition has the two global partitions compared a cell layer at a
// time (PartitionCompare: the regions still open and the pairs of regions not yet settled, not
// check_cells' 16 bytes per sample point), from the first slab on once a slab finds such a cell.
//
// A mesh larger than memory (verify_spilled, VerifyMeshPasses) is not held: a first pass over
// it keeps each vertex's index-space z (4 bytes per vertex) and histograms each triangle's
// layer range, which sizes the slabs as the held mesh's would be sized; a second pass writes
// each slab's triangles and candidate vertices (16 bytes each, in input order) to its bucket
// of an unnamed spill file (a vertex of a long triangle is a candidate of every slab that
// triangle is in: the first pass keeps the z range of such vertices' long triangles); each slab reads its bucket back and selects exactly the triangles
// and vertices the held mesh's slab would, so every check sees the same slab meshes.
#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <system_error>
#include <unordered_map>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {

namespace {

constexpr double kMaxExtent = 2.0;  // cell layers a triangle may span
constexpr std::int64_t kGhost = 3;  // cell layers of triangles around a slab's own
// Point layers of samples beyond the ghost triangles' vertices: classification reads the grid
// points around a vertex, the geometry check the cells around a sample.
constexpr std::int64_t kSampleMargin = 3;

// Where the triangles lie, for placing them in slabs and sizing the slabs.
struct Plan {
  Plan(const VolumeView& geometry, bool read_copies)
      : d(geometry.dims), nz(geometry.dims[2]), sample_size(scalar_size(geometry.type)), copies(read_copies) {
    triangles_at.assign(static_cast<std::size_t>(nz), 0);
    vertices_at.assign(static_cast<std::size_t>(nz), 0);
  }
  Plan(const VolumeView& geometry, const Mesh& mesh, const VerifyOptions& options, bool read_copies)
      : Plan(geometry, read_copies) {
    const std::size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
    // Index z of every vertex, clamped to the box (what places triangles in slabs; the checks
    // use their own exact coordinates).
    const FrameTransform frame = frame_transform(geometry, mesh_frame(options));
    const double top = static_cast<double>(nz - 1);
    z.resize(nv);
    for (std::size_t v = 0; v < nv; ++v) {
      poll_progress(v);
      const Vec3d p{mesh.positions[v][0], mesh.positions[v][1], mesh.positions[v][2]};
      z[v] = static_cast<float>(std::clamp(frame.to_index(p)[2], 0.0, top));
    }
    // Triangles and vertices per cell layer.
    for (std::size_t t = 0; t < nt; ++t) {
      poll_progress(t);
      const Triangle& tri = mesh.triangles[t];
      add_triangle(std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), std::max({z[tri[0]], z[tri[1]], z[tri[2]]}));
    }
    for (std::size_t v = 0; v < nv; ++v) ++vertices_at[static_cast<std::size_t>(layer_of(z[v]))];
    finish();
    // Held for the whole run: the z per vertex and the map to a slab's vertices.
    persistent = 8 * static_cast<std::uint64_t>(nv) + 16 * static_cast<std::uint64_t>(nz);
  }
  // A triangle of z range [lo, hi], counted at its lowest layer; a long one also by its layers.
  void add_triangle(float lo, float hi) {
    ++triangles_at[static_cast<std::size_t>(layer_of(lo))];
    if (static_cast<double>(hi) - static_cast<double>(lo) <= kMaxExtent) return;
    too_long = true;
    if (long_from.empty()) {
      long_from.assign(static_cast<std::size_t>(nz) + 1, 0);
      long_to.assign(static_cast<std::size_t>(nz) + 1, 0);
    }
    ++long_from[static_cast<std::size_t>(layer_of(lo)) + 1];
    ++long_to[static_cast<std::size_t>(layer_of(hi)) + 1];
    if (reach_up.empty()) {
      reach_up.assign(static_cast<std::size_t>(nz), -1.0f);
      reach_down.assign(static_cast<std::size_t>(nz), static_cast<float>(nz));
    }
    float& up = reach_up[static_cast<std::size_t>(layer_of(lo))];
    up = std::max(up, hi);
    float& down = reach_down[static_cast<std::size_t>(layer_of(hi))];
    down = std::min(down, lo);
  }
  // After the last add_triangle: the long triangles' layer counts as prefix sums.
  void finish() {
    for (std::size_t k = 1; k < long_from.size(); ++k) {
      long_from[k] += long_from[k - 1];
      long_to[k] += long_to[k - 1];
    }
    for (std::size_t k = 1; k < reach_up.size(); ++k) reach_up[k] = std::max(reach_up[k], reach_up[k - 1]);
    for (std::size_t k = reach_down.size(); k-- > 1;) reach_down[k - 1] = std::min(reach_down[k - 1], reach_down[k]);
  }
  // The long triangles that meet cell layers [a, b) but are counted at a lower layer: those a
  // slab holds beyond its layers' counts (with their three vertices).
  std::uint64_t long_below(std::int64_t a) const {
    if (long_from.empty() || a <= 0) return 0;
    const auto at = static_cast<std::size_t>(std::min(a, nz));
    return long_from[at] - long_to[at];
  }
  // The long triangles counted at layers [a, b): their far vertices come with them.
  std::uint64_t long_from_within(std::int64_t a, std::int64_t b) const {
    if (long_from.empty()) return 0;
    auto at = [&](std::int64_t k) { return long_from[static_cast<std::size_t>(std::clamp<std::int64_t>(k, 0, nz))]; };
    return at(b) - at(a);
  }
  std::int64_t layer_of(double x) const {
    return static_cast<std::int64_t>(std::clamp(std::floor(x), 0.0, static_cast<double>(nz - 2)));
  }
  std::uint64_t sum(const std::vector<std::uint64_t>& per, std::int64_t a, std::int64_t b) const {
    std::uint64_t s = 0;
    for (std::int64_t k = std::max<std::int64_t>(a, 0); k < std::min(b, nz); ++k) s += per[static_cast<std::size_t>(k)];
    return s;
  }
  // The point layers a slab of cell layers [k0, k1) reads.
  // A long triangle the slab holds brings its far vertices, whose samples it reads too: the
  // slab's triangles are those meeting [k0 - kGhost, k1 + kGhost], and reach_up / reach_down
  // give the highest and lowest z of the long ones (a layer more each way for rounding).
  std::pair<std::int64_t, std::int64_t> loaded(std::int64_t k0, std::int64_t k1) const {
    std::int64_t p0 = k0 - kGhost - 2 - kSampleMargin, p1 = k1 + kGhost + 3 + kSampleMargin;
    if (!reach_up.empty()) {
      const auto up = static_cast<double>(reach_up[static_cast<std::size_t>(layer_of(static_cast<double>(k1 + kGhost)))]);
      const auto down =
          static_cast<double>(reach_down[static_cast<std::size_t>(layer_of(static_cast<double>(k0 - kGhost)))]);
      if (up >= 0.0) p1 = std::max(p1, static_cast<std::int64_t>(std::ceil(up)) + 2 + kSampleMargin);
      if (down < static_cast<double>(nz)) p0 = std::min(p0, static_cast<std::int64_t>(std::floor(down)) - 1 - kSampleMargin);
    }
    return {std::max<std::int64_t>(0, p0), std::min(nz, p1)};
  }
  // Working memory of that slab: its samples (when read), its mesh (positions, triangles,
  // their input indices and ownership) and its checks, and what the whole run holds. A
  // spilled mesh's slab also holds its bucket as read back: 16 bytes per triangle, and per
  // candidate vertex (those within two more layers, which sub_v covers) 16 bytes, 4 for its
  // mark and up to 8 for the map of input indices.
  std::uint64_t need(std::int64_t k0, std::int64_t k1) const {
    const auto [p0, p1] = loaded(k0, k1);
    const std::uint64_t reaching = long_below(k0 - kGhost - 3);
    const std::uint64_t sub_t = sum(triangles_at, k0 - kGhost - 3, k1 + kGhost + 1) + reaching;
    const std::uint64_t sub_v = sum(vertices_at, k0 - kGhost - 3, k1 + kGhost + 3) +
                                3 * (reaching + long_from_within(k0 - kGhost - 3, k1 + kGhost + 1));
    const std::uint64_t layer = static_cast<std::uint64_t>(d[0]) * static_cast<std::uint64_t>(d[1]);
    const std::uint64_t samples = copies ? static_cast<std::uint64_t>(p1 - p0) * layer * sample_size : 0;
    const std::uint64_t bucket = spilled ? 16 * sub_t + 28 * sub_v : 0;
    return persistent + samples + 30 * sub_t + 20 * sub_v + bucket +
           verify_memory_estimate({d[0], d[1], p1 - p0}, sub_v, sub_t);
  }
  // The least limit that streams: the largest one-layer slab.
  std::uint64_t minimum() const {
    std::uint64_t m = 0;
    for (std::int64_t k = 0; k + 1 < nz; ++k) m = std::max(m, need(k, k + 1));
    return m;
  }

  Index3 d;
  std::int64_t nz;
  std::size_t sample_size;
  bool copies;
  std::vector<float> z;
  std::vector<std::uint64_t> triangles_at, vertices_at;
  // Long triangles (more than kMaxExtent layers) with lowest / highest layer below each layer.
  std::vector<std::uint64_t> long_from, long_to;
  // The highest z of the long triangles whose lowest layer is at or below each layer, and the
  // lowest z of those whose highest layer is at or above it.
  std::vector<float> reach_up, reach_down;
  std::uint64_t persistent = 0;
  bool too_long = false;
  bool spilled = false;
};

using Slabs = std::vector<std::pair<std::int64_t, std::int64_t>>;

// The slabs of cell layers within `limit` (forced_slab_layers() when set); `refuse(minimum)`
// throws when one cell layer does not fit.
template <class Refuse>
Slabs plan_slabs(const Plan& plan, std::uint64_t limit, const Refuse& refuse) {
  Slabs slabs;
  const std::int64_t cell_layers = plan.nz - 1;
  if (forced_slab_layers() > 0) {
    for (std::int64_t k = 0; k < cell_layers; k += forced_slab_layers())
      slabs.emplace_back(k, std::min(cell_layers, k + forced_slab_layers()));
    return slabs;
  }
  const std::uint64_t minimum = plan.minimum();
  if (minimum > limit) refuse(minimum);
  for (std::int64_t k = 0; k < cell_layers;) {
    std::int64_t k1 = k + 1;
    while (k1 < cell_layers && plan.need(k, k1 + 1) <= limit) ++k1;
    slabs.emplace_back(k, k1);
    k = k1;
  }
  return slabs;
}

// What one slab's checks work on: the triangles within kGhost layers of it, in input order,
// and their vertices with those lying there, in input order, as the slab's own mesh.
struct SlabMesh {
  Mesh sub;
  std::vector<std::uint32_t> triangles;  // the input index of each of sub's triangles
  std::vector<std::uint32_t> vertices;   // the input index of each of sub's vertices
  std::vector<std::uint8_t> owned;       // the triangle's lowest vertex lies in the slab
};
// Fills a SlabMesh for slab `s`, cell layers [k0, k1), selecting z in [lo, hi].
using SelectSlab = std::function<void(std::size_t s, std::int64_t k0, std::int64_t k1, double lo, double hi,
                                      SlabMesh& out)>;

VerifyReport check_slabs(const VolumeView& geometry, const SlabLoader& load, double iso, std::size_t nv,
                         std::size_t nt, const Plan& plan, const Slabs& slabs, const VerifyOptions& options,
                         int threads, ProgressPoll& poll, const SelectSlab& select);

}  // namespace

std::int64_t& forced_slab_layers() noexcept {
  static std::int64_t layers = 0;
  return layers;
}

std::uint64_t& peak_partition_bytes() noexcept {
  static std::uint64_t bytes = 0;
  return bytes;
}

std::int64_t& streamed_slabs() noexcept {
  static std::int64_t slabs = 0;
  return slabs;
}

const char*& fallback_reason() noexcept {
  static const char* why = nullptr;
  return why;
}

VerifyReport verify_streamed(const VolumeView& geometry, const SlabLoader& load, double iso, const Mesh& mesh,
                             const VerifyOptions& options, int threads, std::uint64_t limit, ProgressPoll& poll) {
  fallback_reason() = nullptr;
  const Index3& d = geometry.dims;
  const std::int64_t nz = d[2];
  const std::size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
  // The mesh's own errors, as build_work_mesh words them (the volume's come first: every
  // slab's samples are scanned before a slab is checked).
  if (nv > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::too_large, "mesh", fmt::format("{} vertices exceed 32-bit indices", nv));
  std::optional<Error> mesh_error;
  for (std::size_t t = 0; t < nt && !mesh_error; ++t) {
    poll_progress(t);
    for (std::uint32_t v : mesh.triangles[t])
      if (v >= nv && !mesh_error)
        mesh_error = Error(ErrorCode::bad_input, "mesh",
                           fmt::format("triangle {} uses vertex {} but the mesh has {} vertices", t, v, nv),
                           "the mesh file is corrupt or was truncated");
  }
  for (std::size_t v = 0; v < nv && !mesh_error; ++v)
    for (float c : mesh.positions[v])
      if (!std::isfinite(c) && !mesh_error)
        mesh_error = Error(ErrorCode::bad_input, "mesh", fmt::format("vertex {} has a non-finite coordinate", v),
                           "remove NaN/Inf vertices before verifying");
  if (mesh_error) {
    // The in-memory order: the samples' NaN/Inf scan, then the mesh.
    std::vector<std::byte> buffer;
    for (std::int64_t k = 0; k < nz; k += 64) {
      const VolumeView slab = load(k, std::min(nz, k + 64), buffer);
      require_finite_layers(slab, k, d);
    }
    throw *mesh_error;
  }

  Plan plan(geometry, mesh, options, load.copies);
  const std::vector<float>& z = plan.z;
  const Slabs slabs = plan_slabs(plan, limit, [&](std::uint64_t minimum) {
    throw Error(ErrorCode::too_large, "verify",
                fmt::format("checking {} triangles against a {} x {} x {} volume needs about {} of working memory, "
                            "over the limit of {}",
                            nt, d[0], d[1], d[2], byte_size_text(minimum), byte_size_text(limit)),
                fmt::format("a limit of at least {} would do", byte_size_text(minimum)));
  });
  std::vector<std::uint32_t> local(nv);  // vertex -> its index in the slab's mesh
  auto select = [&](std::size_t, std::int64_t k0, std::int64_t k1, double lo, double hi, SlabMesh& out) {
    constexpr std::uint32_t kOut = ~0u;
    std::fill(local.begin(), local.end(), kOut);
    for (std::size_t t = 0; t < nt; ++t) {
      poll_progress(t);
      const Triangle& tri = mesh.triangles[t];
      const float tlo = std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), thi = std::max({z[tri[0]], z[tri[1]], z[tri[2]]});
      if (static_cast<double>(thi) < lo || static_cast<double>(tlo) > hi) continue;
      out.triangles.push_back(static_cast<std::uint32_t>(t));
      for (std::uint32_t v : tri) local[v] = 0;
    }
    for (std::size_t v = 0; v < nv; ++v) {
      if (local[v] == kOut && !(static_cast<double>(z[v]) >= lo && static_cast<double>(z[v]) <= hi)) continue;
      local[v] = static_cast<std::uint32_t>(out.vertices.size());
      out.vertices.push_back(static_cast<std::uint32_t>(v));
      out.sub.positions.push_back(mesh.positions[v]);
    }
    out.owned.resize(out.triangles.size());
    out.sub.triangles.reserve(out.triangles.size());
    for (std::size_t i = 0; i < out.triangles.size(); ++i) {
      const Triangle& tri = mesh.triangles[out.triangles[i]];
      out.sub.triangles.push_back({local[tri[0]], local[tri[1]], local[tri[2]]});
      const std::int64_t layer = plan.layer_of(std::min({z[tri[0]], z[tri[1]], z[tri[2]]}));
      out.owned[i] = layer >= k0 && layer < k1 ? 1 : 0;
    }
  };
  return check_slabs(geometry, load, iso, nv, nt, plan, slabs, options, threads, poll, select);
}

namespace {

VerifyReport check_slabs(const VolumeView& geometry, const SlabLoader& load, double iso, std::size_t nv,
                         std::size_t nt, const Plan& plan, const Slabs& slabs, const VerifyOptions& options,
                         int threads, ProgressPoll& poll, const SelectSlab& select) {
  const Index3& d = geometry.dims;
  const std::int64_t nz = d[2];
  const std::size_t sample_size = scalar_size(geometry.type);
  auto loaded = [&](std::int64_t k0, std::int64_t k1) { return plan.loaded(k0, k1); };
  const FrameTransform frame = frame_transform(geometry, mesh_frame(options));
  const std::int64_t cell_layers = nz - 1;
  HygieneTally hygiene;
  CrossingTally crossings;
  CellTally cell_tally;
  CellSizeTally sizes;
  GeometryTally geometry_tally;
  SelfIntersectionTally pairs;
  // The pairs are searched cell by cell until a slab finds a triangle outside its cell (or two
  // vertices on a grid edge); the in-memory checks then search the whole mesh on a uniform
  // grid, so every slab is checked again, its pairs of overlapping boxes counted.
  bool box_pairs = false;
  const bool global_partition = static_cast<std::uint64_t>(d[0]) * static_cast<std::uint64_t>(d[1]) *
                                    static_cast<std::uint64_t>(d[2]) <
                                kGlobalPartitionLimit;
  // The regions are counted on one partition while every cell agrees; once a slab finds a cell
  // that does not, the two partitions are compared from the first slab on (PartitionCompare).
  bool compare = always_full_partition_union_find();
  peak_partition_bytes() = 0;
  std::optional<LayerRegions> regions;
  std::optional<PartitionCompare> compared;
  auto start_partitions = [&] {
    regions.reset();
    compared.reset();
    if (options.subset || !global_partition) return;
    if (compare) compared.emplace(d);
    else regions.emplace(d);
  };
  start_partitions();
  bool restarted = false;

  std::vector<std::byte> buffer;
  for (std::size_t s = 0; s < slabs.size(); ++s) {
    if (s == 0 && restarted) {
      hygiene = {};
      crossings = {};
      cell_tally = {};
      sizes = {};
      geometry_tally = {};
      pairs = {};
      start_partitions();
    }
    const auto [k0, k1] = slabs[s];
    const bool last = k1 == cell_layers;
    if (!poll.report(static_cast<double>(s) / static_cast<double>(slabs.size()))) poll.throw_if_stopped("verify");
    poll.set_stage_end(static_cast<double>(s + 1) / static_cast<double>(slabs.size()));

    // The slab's mesh: the triangles within kGhost layers, in input order, and their vertices
    // with those lying there, in input order.
    const double lo = static_cast<double>(k0 - kGhost), hi = static_cast<double>(k1 + kGhost);
    SlabMesh slab_mesh;
    select(s, k0, k1, lo, hi, slab_mesh);
    const Mesh& sub = slab_mesh.sub;
    const std::vector<std::uint32_t>& sub_triangles = slab_mesh.triangles;
    const std::vector<std::uint32_t>& sub_vertices = slab_mesh.vertices;
    const std::vector<std::uint8_t>& owned_input = slab_mesh.owned;

    // Every point layer the slab's vertices need: the plan counts the long triangles' reach
    // (Plan::loaded); a vertex beyond it (a z the plan rounded otherwise) widens the slab, and a
    // limit the wider slab does not fit is refused.
    auto [p0, p1] = loaded(k0, k1);
    {
      const auto [planned0, planned1] = std::pair{p0, p1};
      double zlo = static_cast<double>(nz), zhi = 0.0;
      for (const auto& position : sub.positions) {
        const double zi = frame.to_index(Vec3d{position[0], position[1], position[2]})[2];
        zlo = std::min(zlo, zi);
        zhi = std::max(zhi, zi);
      }
      if (!sub.positions.empty()) {
        const auto top = static_cast<double>(nz - 1);
        p0 = std::min(p0, static_cast<std::int64_t>(std::floor(std::clamp(zlo, 0.0, top))) - kSampleMargin);
        p1 = std::max(p1, static_cast<std::int64_t>(std::ceil(std::clamp(zhi, 0.0, top))) + 1 + kSampleMargin);
        p0 = std::max<std::int64_t>(p0, 0);
        p1 = std::min(p1, nz);
      }
      const std::uint64_t extra = plan.copies ? static_cast<std::uint64_t>((planned0 - p0) + (p1 - planned1)) *
                                                    static_cast<std::uint64_t>(d[0]) * static_cast<std::uint64_t>(d[1]) *
                                                    sample_size
                                              : 0;
      if (extra > 0 && options.memory_limit != 0 && plan.need(k0, k1) + extra > options.memory_limit)
        throw Error(ErrorCode::too_large, "verify",
                    fmt::format("triangles of the mesh reach from point layer {} to {}; checking them in one slab "
                                "needs {} more than the memory limit of {}",
                                p0, p1 - 1, byte_size_text(plan.need(k0, k1) + extra - options.memory_limit),
                                byte_size_text(options.memory_limit)),
                    "give a larger --memory-limit, or verify without one");
    }
    const VolumeView slab = load(p0, p1, buffer);
    // The samples of the slab's own point layers (each scanned once).
    {
      VolumeView own_layers = slab;
      own_layers.data += (k0 - p0) * slab.strides[2] * static_cast<std::int64_t>(sample_size);
      own_layers.dims[2] = (last ? nz : k1) - k0;
      require_finite_layers(own_layers, k0, d);
    }
    const SampleGrid grid(slab, iso, d, p0);
    Ownership own;
    own.cell_k0 = k0;
    own.cell_k1 = k1;
    own.point_k0 = k0;
    own.point_k1 = last ? Ownership::kAll : k1;
    const std::int64_t point_end = last ? nz : k1;

    WeldResult weld;
    const WorkMesh work = build_work_mesh(grid, geometry, sub, options, threads, weld, own, owned_input);
    hygiene.add(tally_hygiene(grid, geometry, work, weld, options, threads));
    const CellAssignment cells = assign_triangles_to_cells(grid, work, threads);
    if (!options.subset) {
      crossings.add(tally_crossings(grid, work, threads, k0, point_end));
      CellTally t = tally_cells(grid, work, cells, options, threads, k0, k1, compare);
      // (Past 2^31 sample points the global comparison is skipped either way.)
      if (!t.partitions_agree && !compare && global_partition) {
        // This slab's cells disagree with the truth: start again, comparing the partitions.
        compare = true;
        restarted = true;
        s = std::numeric_limits<std::size_t>::max();  // the loop's ++s makes it 0
        continue;
      }
      if (regions) regions->add(grid, t.codes, k0, k1);
      if (compared) {
        compared->add(grid, t.codes, t.mesh_codes, k0, k1);
        peak_partition_bytes() = std::max(peak_partition_bytes(), compared->bytes());
      }
      t.codes.clear();
      t.mesh_codes.clear();
      cell_tally.add(std::move(t), options.max_listed_cells);
      if (options.check_geometry)
        geometry_tally.add(tally_geometry(grid, work, cells, threads, options.max_displacement, k0, point_end));
    }
    sizes.add(tally_cell_sizes(grid, work, cells, k0, k1));
    if (options.check_self_intersections) {
      SelfIntersectionTally found = tally_self_intersections(grid, work, cells, sub, threads, k0, k1, box_pairs);
      if (!box_pairs && !found.by_cell) {
        // This slab's triangles cannot be searched cell by cell: start again on boxes.
        box_pairs = true;
        restarted = true;
        s = std::numeric_limits<std::size_t>::max();  // the loop's ++s makes it 0
        continue;
      }
      pairs.by_cell = found.by_cell;
      pairs.tested += found.tested;
      pairs.degenerate += found.degenerate;
      for (PairInfo& p : found.pairs) {
        for (std::size_t k = 0; k < 2; ++k) {
          p.triangles[k] = sub_triangles[static_cast<std::size_t>(p.triangles[k])];
          for (std::uint32_t& v : p.vertices[k]) v = sub_vertices[v];
        }
        pairs.pairs.push_back(p);
      }
      for (const auto& cv : found.cell_values) pairs.cell_values.push_back(cv);
    }
  }

  streamed_slabs() = static_cast<std::int64_t>(slabs.size());
  // The report, in verify_mesh's order.
  VerifyReport report;
  report.input_vertices = nv;
  report.input_triangles = nt;
  report.welded_vertices = hygiene.welded_vertices;
  report_hygiene(hygiene, options, report);
  const std::size_t hygiene_checks = report.checks.size();
  if (!options.subset) {
    report_crossings(crossings, report);
    const std::string global = regions    ? agreeing_regions_text(*regions)
                               : compared ? compared->text()
                                          : std::string(kGlobalPartitionSkipped);
    report_cells(std::move(cell_tally), global, !compared || compared->agree(), options, report);
  }
  const SampleGrid dims_only(geometry, iso);
  report_cell_sizes(dims_only, sizes, options, report);
  std::rotate(report.checks.begin() + static_cast<std::ptrdiff_t>(hygiene_checks), report.checks.end() - 1,
              report.checks.end());
  if (options.subset) {
    add_subset_check(report);
  } else if (options.check_geometry) {
    report_geometry(geometry_tally, options.max_displacement, report);
  }
  if (options.check_self_intersections) {
    std::sort(pairs.pairs.begin(), pairs.pairs.end(),
              [](const PairInfo& a, const PairInfo& b) { return a.triangles < b.triangles; });
    std::sort(pairs.cell_values.begin(), pairs.cell_values.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    pairs.cell_values.erase(std::unique(pairs.cell_values.begin(), pairs.cell_values.end(),
                                        [](const auto& a, const auto& b) { return a.first == b.first; }),
                            pairs.cell_values.end());
    report_self_intersections(dims_only, std::move(pairs), options, report);
  }
  return report;
}

}  // namespace

void require_finite_layers(const VolumeView& layers, std::int64_t first_layer, const Index3& dims) {
  try {
    require_finite(layers, "volume");
  } catch (const Error& e) {
    if (e.code() != ErrorCode::bad_input) throw;
    // The same message with the sample's place in the whole volume.
    const auto nx = static_cast<std::uint64_t>(dims[0]), ny = static_cast<std::uint64_t>(dims[1]);
    const SampleGrid grid(layers, 0.0, dims, first_layer);
    const std::uint64_t begin = grid.point_index(0, 0, first_layer);
    const std::uint64_t end = grid.point_index(0, 0, first_layer + layers.dims[2]);
    for (std::uint64_t at = begin; at < end; ++at) {
      const double x = grid.value(at);
      if (std::isfinite(x)) continue;
      throw Error(ErrorCode::bad_input, "volume",
                  fmt::format("sample {} at index (i={}, j={}, k={}) is {}; isosurfaces need finite samples", at,
                              at % nx, (at / nx) % ny, at / (nx * ny), std::isnan(x) ? "NaN" : "infinite"),
                  "replace non-finite values (e.g. with the background value) before extracting");
    }
    throw;
  }
}

std::uint64_t& spilled_bytes() noexcept {
  static std::uint64_t bytes = 0;
  return bytes;
}

std::uint64_t& spill_capacity() noexcept {
  static std::uint64_t bytes = 0;
  return bytes;
}

namespace {

// byte_size_text, with whole KiB below 1 MiB (as --memory-limit 64K is written).
std::string size_text(std::uint64_t bytes) {
  if (bytes >= (std::uint64_t{1} << 20)) return byte_size_text(bytes);
  return fmt::format("{}K", (bytes + 1023) >> 10);
}

// The spill file: unnamed (unlinked as soon as it is made), so that no exit leaves it behind,
// and written and read at offsets.
class SpillFile {
 public:
  SpillFile(std::string directory, std::uint64_t bytes) : directory_(std::move(directory)), bytes_(bytes) {
    std::string pattern = (std::filesystem::path(directory_) / "saddle-verify-spill-XXXXXX").string();
    fd_ = ::mkstemp(pattern.data());
    if (fd_ < 0)
      throw Error(ErrorCode::output, directory_,
                  fmt::format("cannot create the spill file for the mesh: {}",
                              std::system_category().message(errno)),
                  fmt::format("set TMPDIR to a writable directory with {} free", size_text(bytes_)));
    ::unlink(pattern.c_str());
    struct statvfs fs{};
    if (::fstatvfs(fd_, &fs) == 0 && fs.f_blocks > 0 &&
        static_cast<std::uint64_t>(fs.f_bavail) * static_cast<std::uint64_t>(fs.f_frsize) < bytes_)
      full();
  }
  ~SpillFile() { ::close(fd_); }
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  void write_at(std::uint64_t offset, const void* data, std::size_t n) {
    const char* p = static_cast<const char*>(data);
    while (n > 0) {
      if (spill_capacity() != 0 && offset + n > spill_capacity()) full();
      const ssize_t wrote = ::pwrite(fd_, p, n, static_cast<off_t>(offset));
      if (wrote < 0 && errno == EINTR) continue;
      if (wrote < 0 && (errno == ENOSPC || errno == EDQUOT)) full();
      if (wrote <= 0)
        throw Error(ErrorCode::output, directory_,
                    fmt::format("writing the mesh's spill file failed: {}", std::system_category().message(errno)));
      p += wrote;
      offset += static_cast<std::uint64_t>(wrote);
      n -= static_cast<std::size_t>(wrote);
    }
  }
  void read_at(std::uint64_t offset, void* data, std::size_t n) const {
    char* p = static_cast<char*>(data);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, p, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0)
        throw Error(ErrorCode::output, directory_,
                    fmt::format("reading the mesh's spill file back failed: {}",
                                got == 0 ? std::string("it is shorter than written")
                                         : std::system_category().message(errno)));
      p += got;
      offset += static_cast<std::uint64_t>(got);
      n -= static_cast<std::size_t>(got);
    }
  }

 private:
  [[noreturn]] void full() const {
    throw Error(ErrorCode::output, directory_,
                fmt::format("the disk is full: spilling the mesh needs {} of temporary file here",
                            size_text(bytes_)),
                "set TMPDIR to a directory with that much free space");
  }
  std::string directory_;
  std::uint64_t bytes_;
  int fd_ = -1;
};

// A bucket's records (16 bytes each): a vertex with its input index, a triangle with its
// input index and vertices.
struct VertexRecord {
  std::uint32_t index;
  Vec3f position;
};
struct TriangleRecord {
  std::uint32_t index;
  Triangle vertices;
};
static_assert(sizeof(VertexRecord) == 16 && sizeof(TriangleRecord) == 16);

// One slab's bucket of one kind: its place in the file and a buffer before it.
template <class Record>
struct Bucket {
  std::uint64_t at = 0, end = 0;  // the next record's offset, the region's end
  std::vector<Record> buffer;
};

std::string spill_directory(const VerifyMeshPasses& mesh) {
  if (!mesh.spill_directory.empty()) return mesh.spill_directory;
  if (const char* tmp = std::getenv("TMPDIR"); tmp != nullptr && *tmp != '\0') return tmp;
  return "/tmp";
}

}  // namespace

VerifyReport verify_spilled(const VolumeView& geometry, const SlabLoader& load, double iso,
                            const VerifyMeshPasses& passes, const VerifyOptions& options, int threads,
                            ProgressPoll& poll) {
  fallback_reason() = nullptr;
  spilled_bytes() = 0;
  const Index3& d = geometry.dims;
  const std::int64_t nz = d[2];
  const std::uint64_t nv = passes.vertices, held = passes.held_elsewhere;
  // The limit counts what the caller holds besides; the rest is this run's.
  const bool limited = options.memory_limit != 0;
  const std::uint64_t limit =
      !limited ? ~std::uint64_t{0} : options.memory_limit > held ? options.memory_limit - held : 0;
  const std::string limit_text = size_text(options.memory_limit);
  auto refuse = [&](std::uint64_t needed, std::uint64_t slab, const char* hint) {
    throw Error(ErrorCode::too_large, passes.name,
                fmt::format("verifying the mesh spilled to disk needs about {} of memory ({} for the z of its {} "
                            "vertices, 4 bytes each; {} for the checks of one slab; {} held besides), over the "
                            "limit of {}",
                            size_text(needed + held), size_text(4 * nv), nv, size_text(slab),
                            size_text(held), limit_text),
                fmt::format(fmt::runtime(hint), size_text(needed + held)));
  };
  // The z must fit before the first pass (the slabs' fixed 64 MiB come on top of any slab).
  if (limited && 4 * nv > limit)
    refuse(4 * nv + (std::uint64_t{64} << 20), std::uint64_t{64} << 20,
           "a limit of {} is the least that could do; the mesh's slabs come on top");

  // Pass 1: each vertex's z, and each triangle's layer range, counted per layer.
  Plan plan(geometry, load.copies);
  plan.spilled = true;
  plan.persistent = 4 * nv + 16 * static_cast<std::uint64_t>(nz);
  std::vector<float>& z = plan.z;
  z.resize(static_cast<std::size_t>(nv));
  const FrameTransform frame = frame_transform(geometry, mesh_frame(options));
  const double top = static_cast<double>(nz - 1);
  std::vector<std::uint64_t> lowest_at(static_cast<std::size_t>(nz)), highest_at(static_cast<std::size_t>(nz));
  std::uint64_t seen_vertices = 0, nt = 0;
  std::optional<std::uint64_t> non_finite;
  std::optional<Error> bad_triangle;
  bool counted = true;  // every triangle came after every vertex
  auto out_of_order = [&](const char* what, std::uint64_t first, std::uint64_t expected) {
    throw Error(ErrorCode::internal, passes.name,
                fmt::format("a pass over the mesh gave {} from {} on where {} came next", what, first, expected));
  };
  auto on_vertices = [&](std::uint64_t first, const Vec3f* p, std::size_t n) {
    if (first != seen_vertices || n > nv - first) out_of_order("vertices", first, seen_vertices);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t v = first + i;
      poll_progress(static_cast<std::size_t>(v));
      if (!(std::isfinite(p[i][0]) && std::isfinite(p[i][1]) && std::isfinite(p[i][2]))) {
        if (!non_finite) non_finite = v;
        continue;
      }
      const Vec3d position{p[i][0], p[i][1], p[i][2]};
      z[v] = static_cast<float>(std::clamp(frame.to_index(position)[2], 0.0, top));
      ++plan.vertices_at[static_cast<std::size_t>(plan.layer_of(z[v]))];
    }
    seen_vertices = first + n;
  };
  // The z range of the long triangles at each of their vertices.
  std::unordered_map<std::uint32_t, std::pair<float, float>> long_reach;
  auto count_triangle = [&](const Triangle& tri) {
    const float tlo = std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), thi = std::max({z[tri[0]], z[tri[1]], z[tri[2]]});
    plan.add_triangle(tlo, thi);
    if (static_cast<double>(thi) - static_cast<double>(tlo) > kMaxExtent)
      for (std::uint32_t v : tri) {
        const auto [it, fresh] = long_reach.try_emplace(v, tlo, thi);
        if (!fresh) it->second = {std::min(it->second.first, tlo), std::max(it->second.second, thi)};
      }
    ++lowest_at[static_cast<std::size_t>(std::ceil(tlo))];
    ++highest_at[static_cast<std::size_t>(std::floor(thi))];
  };
  auto on_triangles = [&](std::uint64_t first, const Triangle* t, std::size_t n) {
    if (first != nt) out_of_order("triangles", first, nt);
    for (std::size_t i = 0; i < n && !bad_triangle; ++i)
      for (std::uint32_t v : t[i])
        if (v >= nv && !bad_triangle)
          bad_triangle = Error(ErrorCode::bad_input, "mesh",
                               fmt::format("triangle {} uses vertex {} but the mesh has {} vertices", first + i, v, nv),
                               "the mesh file is corrupt or was truncated");
    nt = first + n;
    if (seen_vertices < nv) counted = false;
    if (!counted || bad_triangle || non_finite) return;
    for (std::size_t i = 0; i < n; ++i) {
      poll_progress(static_cast<std::size_t>(first + i));
      count_triangle(t[i]);
    }
  };
  passes.read(on_vertices, on_triangles);
  if (seen_vertices != nv) out_of_order("no more vertices", seen_vertices, nv);
  // The mesh's own errors, after the volume's (as verify_streamed orders them).
  if (bad_triangle || non_finite) {
    std::vector<std::byte> buffer;
    for (std::int64_t k = 0; k < nz; k += 64) {
      const VolumeView slab = load(k, std::min(nz, k + 64), buffer);
      require_finite_layers(slab, k, d);
    }
    if (bad_triangle) throw *bad_triangle;
    throw Error(ErrorCode::bad_input, "mesh", fmt::format("vertex {} has a non-finite coordinate", *non_finite),
                "remove NaN/Inf vertices before verifying");
  }
  if (nt > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::too_large, passes.name, fmt::format("{} triangles exceed 32-bit indices", nt));
  if (!counted) {
    // The triangles came before the vertices (a PLY whose face element comes first): again.
    std::uint64_t next = 0;
    passes.read([](std::uint64_t, const Vec3f*, std::size_t) {},
                [&](std::uint64_t first, const Triangle* t, std::size_t n) {
                  if (first != next || first + n > nt) out_of_order("triangles", first, next);
                  for (std::size_t i = 0; i < n; ++i) {
                    poll_progress(static_cast<std::size_t>(first + i));
                    count_triangle(t[i]);
                  }
                  next = first + n;
                });
  }

  plan.finish();
  // The long triangles' vertices' ranges, held for the run (a hash node each).
  plan.persistent += 48 * static_cast<std::uint64_t>(long_reach.size());

  const Slabs slabs = plan_slabs(plan, limit, [&](std::uint64_t minimum) {
    refuse(minimum, minimum - plan.persistent, "a limit of at least {} would do");
  });
  const std::size_t slab_count = slabs.size();
  // The range of slabs whose z range, widened by `margin` layers, meets [a, b]: a slab's
  // triangles are those with max z >= k0 - kGhost and min z <= k1 + kGhost (as selected from
  // a held mesh), its candidate vertices those within two layers more (a triangle spans at
  // most kMaxExtent layers, so its vertices are candidates of every slab it is in).
  std::vector<double> slab_lo(slab_count), slab_hi(slab_count);
  for (std::size_t s = 0; s < slab_count; ++s) {
    slab_lo[s] = static_cast<double>(slabs[s].first - kGhost);
    slab_hi[s] = static_cast<double>(slabs[s].second + kGhost);
  }
  auto slab_range = [&](double a, double b, double margin) {
    const auto first = std::partition_point(slab_hi.begin(), slab_hi.end(), [&](double hi) { return hi + margin < a; });
    const auto end = std::partition_point(slab_lo.begin(), slab_lo.end(), [&](double lo) { return lo - margin <= b; });
    const auto first_index = static_cast<std::size_t>(first - slab_hi.begin());
    return std::pair<std::size_t, std::size_t>(first_index,
                                               std::max(first_index, static_cast<std::size_t>(end - slab_lo.begin())));
  };
  constexpr double kCandidateMargin = kMaxExtent;

  // Each slab's bucket sizes: its candidate vertices from the z, its triangles from the counts
  // per layer (max z >= lo exactly when floor(max z) >= lo, lo being whole; min z <= hi when
  // ceil(min z) <= hi).
  std::vector<std::uint64_t> vertex_count(slab_count), triangle_count(slab_count);
  // A vertex is a candidate of the slabs within the margin of its z, and of every slab one of its
  // long triangles is in (those slabs and the first ones overlap: both hold the slab of its z).
  auto candidate_slabs = [&](std::uint64_t v) {
    const double zv = static_cast<double>(z[v]);
    std::pair<std::size_t, std::size_t> range = slab_range(zv, zv, kCandidateMargin);
    if (!long_reach.empty())
      if (const auto it = long_reach.find(static_cast<std::uint32_t>(v)); it != long_reach.end()) {
        const auto reach = slab_range(static_cast<double>(it->second.first), static_cast<double>(it->second.second), 0.0);
        range = {std::min(range.first, reach.first), std::max(range.second, reach.second)};
      }
    return range;
  };
  for (std::uint64_t v = 0; v < nv; ++v) {
    poll_progress(static_cast<std::size_t>(v));
    const auto [s0, s1] = candidate_slabs(v);
    for (std::size_t s = s0; s < s1; ++s) ++vertex_count[s];
  }
  std::vector<std::uint64_t> below(static_cast<std::size_t>(nz) + 1), above(static_cast<std::size_t>(nz) + 1);
  for (std::int64_t k = 0; k < nz; ++k) below[static_cast<std::size_t>(k) + 1] = below[static_cast<std::size_t>(k)] + highest_at[static_cast<std::size_t>(k)];
  for (std::int64_t k = nz - 1; k >= 0; --k) above[static_cast<std::size_t>(k)] = above[static_cast<std::size_t>(k) + 1] + lowest_at[static_cast<std::size_t>(k)];
  auto clamp_layer = [&](std::int64_t k) { return static_cast<std::size_t>(std::clamp<std::int64_t>(k, 0, nz)); };
  std::uint64_t total = 0;
  std::vector<Bucket<VertexRecord>> vertex_buckets(slab_count);
  std::vector<Bucket<TriangleRecord>> triangle_buckets(slab_count);
  for (std::size_t s = 0; s < slab_count; ++s) {
    const std::int64_t lo = slabs[s].first - kGhost, hi = slabs[s].second + kGhost;
    // Triangles with floor(max z) < lo, and with ceil(min z) > hi (never both: min <= max).
    triangle_count[s] = nt - below[clamp_layer(lo)] - above[clamp_layer(hi + 1)];
    vertex_buckets[s].at = total;
    total += 16 * vertex_count[s];
    vertex_buckets[s].end = total;
    triangle_buckets[s].at = total;
    total += 16 * triangle_count[s];
    triangle_buckets[s].end = total;
  }
  // The buffers: what the limit leaves beside the z, up to 64 MiB, at least 4 KiB a bucket.
  const std::uint64_t room = limited ? limit - std::min(limit, plan.persistent) : std::uint64_t{128} << 20;
  const std::uint64_t buffer_records =
      std::max<std::uint64_t>(256, std::min<std::uint64_t>(std::uint64_t{64} << 20, room / 2) / (32 * slab_count));
  if (limited && plan.persistent + 32 * buffer_records * slab_count > limit)
    refuse(plan.persistent + 32 * buffer_records * slab_count, 32 * buffer_records * slab_count,
           "a limit of at least {} would do");

  // Pass 2: the buckets.
  SpillFile spill(spill_directory(passes), total);
  auto changed = [&] {
    throw Error(ErrorCode::bad_input, passes.name, "the mesh changed while it was read",
                "verify a mesh that is not being written");
  };
  auto put = [&](auto& bucket, const auto& record) {
    if (bucket.buffer.capacity() == 0) bucket.buffer.reserve(static_cast<std::size_t>(buffer_records));
    bucket.buffer.push_back(record);
    if (bucket.buffer.size() == buffer_records) {
      const std::uint64_t bytes = 16 * bucket.buffer.size();
      if (bucket.at + bytes > bucket.end) changed();
      spill.write_at(bucket.at, bucket.buffer.data(), static_cast<std::size_t>(bytes));
      bucket.at += bytes;
      bucket.buffer.clear();
    }
  };
  std::uint64_t next_vertex = 0, next_triangle = 0;
  passes.read(
      [&](std::uint64_t first, const Vec3f* p, std::size_t n) {
        if (first != next_vertex || n > nv - first) out_of_order("vertices", first, next_vertex);
        for (std::size_t i = 0; i < n; ++i) {
          const std::uint64_t v = first + i;
          poll_progress(static_cast<std::size_t>(v));
          const auto [s0, s1] = candidate_slabs(v);
          for (std::size_t s = s0; s < s1; ++s) put(vertex_buckets[s], VertexRecord{static_cast<std::uint32_t>(v), p[i]});
        }
        next_vertex = first + n;
      },
      [&](std::uint64_t first, const Triangle* t, std::size_t n) {
        if (first != next_triangle || n > nt - first) changed();
        for (std::size_t i = 0; i < n; ++i) {
          poll_progress(static_cast<std::size_t>(first + i));
          const Triangle& tri = t[i];
          if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv) changed();
          const float tlo = std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), thi = std::max({z[tri[0]], z[tri[1]], z[tri[2]]});
          const auto [s0, s1] = slab_range(static_cast<double>(tlo), static_cast<double>(thi), 0.0);
          for (std::size_t s = s0; s < s1; ++s)
            put(triangle_buckets[s], TriangleRecord{static_cast<std::uint32_t>(first + i), tri});
        }
        next_triangle = first + n;
      });
  if (next_vertex != nv || next_triangle != nt) changed();
  auto finish = [&](auto& buckets) {
    for (auto& bucket : buckets) {
      const std::uint64_t bytes = 16 * bucket.buffer.size();
      if (bucket.at + bytes != bucket.end) changed();
      if (bytes > 0) spill.write_at(bucket.at, bucket.buffer.data(), static_cast<std::size_t>(bytes));
      bucket.buffer = {};
    }
  };
  finish(vertex_buckets);
  finish(triangle_buckets);
  spilled_bytes() = total;

  // Each slab's mesh from its bucket: the same triangles and vertices a held mesh's slab
  // selects (candidates and triangles are in input order).
  auto select = [&](std::size_t s, std::int64_t k0, std::int64_t k1, double lo, double hi, SlabMesh& out) {
    std::vector<VertexRecord> candidates(static_cast<std::size_t>(vertex_count[s]));
    std::vector<TriangleRecord> triangles(static_cast<std::size_t>(triangle_count[s]));
    spill.read_at(triangle_buckets[s].end - 16 * triangle_count[s], triangles.data(), triangles.size() * 16);
    spill.read_at(vertex_buckets[s].end - 16 * vertex_count[s], candidates.data(), candidates.size() * 16);
    poll_progress();
    // Input index -> candidate: a table over the indices' span when it is dense (saddle
    // numbers vertices by z-layer), a binary search otherwise.
    const std::uint32_t base = candidates.empty() ? 0 : candidates.front().index;
    const std::uint64_t span = candidates.empty() ? 0 : std::uint64_t{candidates.back().index} - base + 1;
    std::vector<std::uint32_t> table;
    if (span <= 2 * candidates.size()) {
      table.assign(static_cast<std::size_t>(span), ~0u);
      for (std::size_t i = 0; i < candidates.size(); ++i) table[candidates[i].index - base] = static_cast<std::uint32_t>(i);
    }
    auto candidate = [&](std::uint32_t v) -> std::uint32_t {
      if (!table.empty()) {
        if (v >= base && v - base < table.size() && table[v - base] != ~0u) return table[v - base];
      } else {
        const auto it = std::lower_bound(candidates.begin(), candidates.end(), v,
                                         [](const VertexRecord& r, std::uint32_t x) { return r.index < x; });
        if (it != candidates.end() && it->index == v) return static_cast<std::uint32_t>(it - candidates.begin());
      }
      throw Error(ErrorCode::internal, passes.name, fmt::format("vertex {} is missing from slab {}'s bucket", v, s));
    };
    constexpr std::uint32_t kOut = ~0u;
    std::vector<std::uint32_t> local(candidates.size(), kOut);
    out.owned.resize(triangles.size());
    out.triangles.resize(triangles.size());
    for (std::size_t i = 0; i < triangles.size(); ++i) {
      poll_progress(i);
      TriangleRecord& r = triangles[i];
      const std::int64_t layer =
          plan.layer_of(std::min({z[r.vertices[0]], z[r.vertices[1]], z[r.vertices[2]]}));
      out.owned[i] = layer >= k0 && layer < k1 ? 1 : 0;
      out.triangles[i] = r.index;
      for (std::uint32_t& v : r.vertices) {
        v = candidate(v);
        local[v] = 0;
      }
    }
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const double zv = static_cast<double>(z[candidates[i].index]);
      if (local[i] == kOut && !(zv >= lo && zv <= hi)) continue;
      local[i] = static_cast<std::uint32_t>(out.vertices.size());
      out.vertices.push_back(candidates[i].index);
      out.sub.positions.push_back(candidates[i].position);
    }
    out.sub.triangles.reserve(triangles.size());
    for (const TriangleRecord& r : triangles)
      out.sub.triangles.push_back({local[r.vertices[0]], local[r.vertices[1]], local[r.vertices[2]]});
  };
  return check_slabs(geometry, load, iso, static_cast<std::size_t>(nv), static_cast<std::size_t>(nt), plan, slabs,
                     options, threads, poll, select);
}

}  // namespace saddle::verify_detail

namespace saddle {

std::uint64_t verify_streaming_minimum(const VolumeView& geometry, const Mesh& mesh, const VerifyOptions& options) {
  const std::uint64_t samples = geometry.sample_count() * scalar_size(geometry.type);
  const std::uint64_t whole =
      samples + verify_memory_estimate(geometry.dims, mesh.positions.size(), mesh.triangles.size(), options.closed);
  if (options.closed || geometry.dims[2] < 2) return whole;
  for (const Triangle& t : mesh.triangles)
    for (std::uint32_t v : t)
      if (v >= mesh.positions.size()) return whole;  // verify_mesh names the error
  const verify_detail::Plan plan(geometry, mesh, options, true);
  return std::min(whole, plan.minimum());
}

}  // namespace saddle

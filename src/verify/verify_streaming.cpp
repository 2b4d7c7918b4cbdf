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
// Two cases need the whole mesh at once, and are checked in memory (when that fits the
// limit; Error(too_large) naming the need otherwise): a triangle spanning more than
// kMaxExtent layers (no extractor makes one) and a mesh whose cells disagree with the truth's
// partition (the comparison of two global partitions is 16 bytes per sample point).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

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
  Plan(const VolumeView& geometry, const Mesh& mesh, const VerifyOptions& options, bool read_copies)
      : d(geometry.dims), nz(geometry.dims[2]), sample_size(scalar_size(geometry.type)), copies(read_copies) {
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
    triangles_at.assign(static_cast<std::size_t>(nz), 0);
    vertices_at.assign(static_cast<std::size_t>(nz), 0);
    for (std::size_t t = 0; t < nt; ++t) {
      poll_progress(t);
      const Triangle& tri = mesh.triangles[t];
      const float lo = std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), hi = std::max({z[tri[0]], z[tri[1]], z[tri[2]]});
      if (static_cast<double>(hi) - static_cast<double>(lo) > kMaxExtent) too_long = true;
      ++triangles_at[static_cast<std::size_t>(layer_of(lo))];
    }
    for (std::size_t v = 0; v < nv; ++v) ++vertices_at[static_cast<std::size_t>(layer_of(z[v]))];
    // Held for the whole run: the z per vertex and the map to a slab's vertices.
    persistent = 8 * static_cast<std::uint64_t>(nv) + 16 * static_cast<std::uint64_t>(nz);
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
  std::pair<std::int64_t, std::int64_t> loaded(std::int64_t k0, std::int64_t k1) const {
    return {std::max<std::int64_t>(0, k0 - kGhost - 2 - kSampleMargin), std::min(nz, k1 + kGhost + 3 + kSampleMargin)};
  }
  // Working memory of that slab: its samples (when read), its mesh (positions, triangles,
  // their input indices and ownership) and its checks, and what the whole run holds.
  std::uint64_t need(std::int64_t k0, std::int64_t k1) const {
    const auto [p0, p1] = loaded(k0, k1);
    const std::uint64_t sub_t = sum(triangles_at, k0 - kGhost - 3, k1 + kGhost + 1);
    const std::uint64_t sub_v = sum(vertices_at, k0 - kGhost - 3, k1 + kGhost + 3);
    const std::uint64_t layer = static_cast<std::uint64_t>(d[0]) * static_cast<std::uint64_t>(d[1]);
    const std::uint64_t samples = copies ? static_cast<std::uint64_t>(p1 - p0) * layer * sample_size : 0;
    return persistent + samples + 30 * sub_t + 20 * sub_v + verify_memory_estimate({d[0], d[1], p1 - p0}, sub_v, sub_t);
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
  std::uint64_t persistent = 0;
  bool too_long = false;
};

}  // namespace

std::int64_t& forced_slab_layers() noexcept {
  static std::int64_t layers = 0;
  return layers;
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
                             const VerifyOptions& options, int threads, std::uint64_t limit, ProgressPoll& poll,
                             const WholeMeshFallback& whole_mesh) {
  fallback_reason() = nullptr;
  auto fallback = [&](const char* why) {
    streamed_slabs() = 0;
    fallback_reason() = why;
    return whole_mesh(why);
  };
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
  const std::size_t sample_size = scalar_size(geometry.type);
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
  if (plan.too_long) return fallback("a triangle spans more than two cell layers");
  const std::vector<float>& z = plan.z;
  auto layer_of = [&](double x) { return plan.layer_of(x); };
  auto loaded = [&](std::int64_t k0, std::int64_t k1) { return plan.loaded(k0, k1); };
  auto need = [&](std::int64_t k0, std::int64_t k1) { return plan.need(k0, k1); };
  std::vector<std::pair<std::int64_t, std::int64_t>> slabs;
  const std::int64_t cell_layers = nz - 1;
  if (forced_slab_layers() > 0) {
    for (std::int64_t k = 0; k < cell_layers; k += forced_slab_layers())
      slabs.emplace_back(k, std::min(cell_layers, k + forced_slab_layers()));
  } else {
    const std::uint64_t minimum = plan.minimum();
    if (minimum > limit)
      throw Error(ErrorCode::too_large, "verify",
                  fmt::format("checking {} triangles against a {} x {} x {} volume needs about {} of working memory, "
                              "over the limit of {}",
                              nt, d[0], d[1], d[2], byte_size_text(minimum), byte_size_text(limit)),
                  fmt::format("a limit of at least {} would do", byte_size_text(minimum)));
    for (std::int64_t k = 0; k < cell_layers;) {
      std::int64_t k1 = k + 1;
      while (k1 < cell_layers && need(k, k1 + 1) <= limit) ++k1;
      slabs.emplace_back(k, k1);
      k = k1;
    }
  }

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
  std::optional<LayerRegions> regions;
  if (!options.subset && global_partition) regions.emplace(d);

  std::vector<std::uint32_t> local(nv);  // vertex -> its index in the slab's mesh
  std::vector<std::byte> buffer;
  for (std::size_t s = 0; s < slabs.size(); ++s) {
    if (s == 0 && box_pairs) {
      hygiene = {};
      crossings = {};
      cell_tally = {};
      sizes = {};
      geometry_tally = {};
      pairs = {};
      if (regions) regions.emplace(d);
    }
    const auto [k0, k1] = slabs[s];
    const bool last = k1 == cell_layers;
    if (!poll.report(static_cast<double>(s) / static_cast<double>(slabs.size()))) poll.throw_if_stopped("verify");
    poll.set_stage_end(static_cast<double>(s + 1) / static_cast<double>(slabs.size()));

    // The slab's mesh: the triangles within kGhost layers, in input order, and their vertices
    // with those lying there, in input order.
    const double lo = static_cast<double>(k0 - kGhost), hi = static_cast<double>(k1 + kGhost);
    constexpr std::uint32_t kOut = ~0u;
    std::fill(local.begin(), local.end(), kOut);
    std::vector<std::uint32_t> sub_triangles;
    for (std::size_t t = 0; t < nt; ++t) {
      poll_progress(t);
      const Triangle& tri = mesh.triangles[t];
      const float tlo = std::min({z[tri[0]], z[tri[1]], z[tri[2]]}), thi = std::max({z[tri[0]], z[tri[1]], z[tri[2]]});
      if (static_cast<double>(thi) < lo || static_cast<double>(tlo) > hi) continue;
      sub_triangles.push_back(static_cast<std::uint32_t>(t));
      for (std::uint32_t v : tri) local[v] = 0;
    }
    Mesh sub;
    std::vector<std::uint32_t> sub_vertices;
    for (std::size_t v = 0; v < nv; ++v) {
      if (local[v] == kOut && !(static_cast<double>(z[v]) >= lo && static_cast<double>(z[v]) <= hi)) continue;
      local[v] = static_cast<std::uint32_t>(sub_vertices.size());
      sub_vertices.push_back(static_cast<std::uint32_t>(v));
      sub.positions.push_back(mesh.positions[v]);
    }
    std::vector<std::uint8_t> owned_input(sub_triangles.size());
    sub.triangles.reserve(sub_triangles.size());
    for (std::size_t i = 0; i < sub_triangles.size(); ++i) {
      const Triangle& tri = mesh.triangles[sub_triangles[i]];
      sub.triangles.push_back({local[tri[0]], local[tri[1]], local[tri[2]]});
      const std::int64_t layer = layer_of(std::min({z[tri[0]], z[tri[1]], z[tri[2]]}));
      owned_input[i] = layer >= k0 && layer < k1 ? 1 : 0;
    }

    const auto [p0, p1] = loaded(k0, k1);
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
      CellTally t = tally_cells(grid, work, cells, options, threads, k0, k1);
      // (Past 2^31 sample points the global comparison is skipped either way.)
      if ((!t.partitions_agree || always_full_partition_union_find()) && global_partition)
        return fallback("the mesh's cells disagree with the truth's partition");
      if (regions) regions->add(grid, t.codes, k0, k1);
      t.codes.clear();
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
    report_cells(std::move(cell_tally), regions ? agreeing_regions_text(*regions) : kGlobalPartitionSkipped, true,
                 options, report);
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
  return plan.too_long ? whole : std::min(whole, plan.minimum());
}

}  // namespace saddle

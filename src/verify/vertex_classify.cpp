// From the input mesh to verify's working mesh: index coordinates, welding by position, and
// the match of every vertex to a grid edge (or to a cell interior).
//
// Matching (VerifyOptions::edge_tolerance, in cell units): a vertex is on the grid edge along
// axis a when its two other coordinates are within the tolerance of grid lines; near a grid
// point several edges qualify; the crossed one whose crossing (docs/algorithms.md, s = (t - F0) /
// (F1 - F0)) is nearest wins. A vertex on no edge is on a cell face when one coordinate is on a
// grid plane to float32 rounding (kFaceUlps units in the last place of its world coordinate),
// otherwise strictly inside a cell, however close to a face: extractors keep interior vertices a
// small distance inside (saddle uses 2^-10 cells), and that is allowed.
//
// Welding: positions are compared as float32, the type saddle::Mesh stores: two vertices are
// coincident when every coordinate differs by at most kWeldUlps units in the last place. That
// merges copies of one crossing computed by different formulas (VTK, scikit-image and MeshLab
// all write float32) without merging distinct vertices that float32 can tell apart.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

constexpr std::int64_t kWeldUlps = 2;
constexpr double kFaceUlps = 4;
// An edge vertex this close to an end (in cell units) counts as sitting on the grid point.
constexpr double kGridPointTolerance = 1e-9;

// float -> integer whose order is the float order, so that ulp distance is a difference.
std::int64_t ordered_bits(float f) {
  const auto u = std::bit_cast<std::int32_t>(f == 0.0f ? 0.0f : f);
  return u >= 0 ? static_cast<std::int64_t>(u) : -static_cast<std::int64_t>(u & 0x7fffffff);
}

// `face_tol` is, per axis, the distance (in cell units) within which the vertex counts as lying
// on a grid plane when it is on no edge.
VertexInfo classify_vertex(const SampleGrid& grid, const std::array<double, 3>& p, double tol,
                           const std::array<double, 3>& face_tol) {
  VertexInfo info;
  const Index3& dims = grid.dims();
  for (std::size_t a = 0; a < 3; ++a) {
    const double hi = static_cast<double>(dims[a] - 1);
    if (!(p[a] >= -tol && p[a] <= hi + tol)) {
      info.kind = VertexKind::outside;
      return info;
    }
  }
  std::array<bool, 3> on_plane{};
  std::array<std::int64_t, 3> rounded{};
  for (std::size_t a = 0; a < 3; ++a) {
    const double r = std::round(p[a]);
    rounded[a] = static_cast<std::int64_t>(r);
    on_plane[a] = std::abs(p[a] - r) <= tol && rounded[a] >= 0 && rounded[a] <= dims[a] - 1;
  }
  bool found_edge = false;
  std::array<double, 3> best{};
  for (int axis = 0; axis < 3; ++axis) {
    const auto a = static_cast<std::size_t>(axis);
    const std::size_t b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;
    if (!on_plane[b] || !on_plane[c]) continue;
    std::array<std::int64_t, 3> candidates{};
    int count = 0;
    candidates[static_cast<std::size_t>(count++)] = static_cast<std::int64_t>(std::floor(p[a]));
    if (std::abs(p[a] - static_cast<double>(rounded[a])) <= tol) {
      candidates[static_cast<std::size_t>(count++)] = rounded[a] - 1;
      candidates[static_cast<std::size_t>(count++)] = rounded[a];
    }
    for (int ci = 0; ci < count; ++ci) {
      const std::int64_t e = candidates[static_cast<std::size_t>(ci)];
      if (e < 0 || e > dims[a] - 2) continue;
      Index3 lower{};
      lower[a] = e;
      lower[b] = rounded[b];
      lower[c] = rounded[c];
      Index3 upper = lower;
      upper[a] += 1;
      const double f0 = grid.value(lower[0], lower[1], lower[2]);
      const double f1 = grid.value(upper[0], upper[1], upper[2]);
      const bool crossed = (f0 >= grid.iso()) != (f1 >= grid.iso());
      const double param = std::clamp(p[a] - static_cast<double>(e), 0.0, 1.0);
      // Rank candidates by the distance from the edge's line first (a vertex placed on an edge
      // near a grid point is also within the tolerance of the other edges there, but exactly on
      // its own), then crossed before uncrossed, then by the distance along the edge to the true
      // crossing.
      const double db = p[b] - static_cast<double>(rounded[b]);
      const double dc = p[c] - static_cast<double>(rounded[c]);
      // A coordinate within float32 rounding of its grid line counts as exactly on it.
      const double off_line = std::max(std::abs(db) <= face_tol[b] ? 0.0 : std::abs(db),
                                       std::abs(dc) <= face_tol[c] ? 0.0 : std::abs(dc));
      const double along =
          crossed ? std::abs(p[a] - (static_cast<double>(e) + (grid.iso() - f0) / (f1 - f0))) : 0.0;
      const std::array<double, 3> rank{off_line, crossed ? 0.0 : 1.0, along};
      if (found_edge && !(rank < best)) continue;
      best = rank;
      info.kind = crossed ? VertexKind::edge : VertexKind::uncrossed_edge;
      info.axis = static_cast<std::uint8_t>(axis);
      info.lower = lower;
      info.param = param;
      info.at_grid_point = param <= kGridPointTolerance || param >= 1.0 - kGridPointTolerance;
      found_edge = true;
    }
  }
  if (found_edge) return info;
  info.kind = VertexKind::interior;
  info.lower = grid.cell_containing(p);
  for (std::size_t a = 0; a < 3; ++a) {
    if (std::abs(p[a] - static_cast<double>(rounded[a])) <= face_tol[a] && rounded[a] >= 0 && rounded[a] <= dims[a] - 1) {
      info.kind = VertexKind::face;
      info.plane_axis = static_cast<std::int8_t>(a);
      info.plane = rounded[a];
      break;
    }
  }
  return info;
}

}  // namespace

WorkMesh build_work_mesh(const SampleGrid& grid, const VolumeView& volume, const Mesh& mesh,
                         const VerifyOptions& options, int threads, WeldResult& weld) {
  return build_work_mesh(grid, volume, mesh, options, threads, weld, Ownership{}, {});
}

WorkMesh build_work_mesh(const SampleGrid& grid, const VolumeView& volume, const Mesh& mesh,
                         const VerifyOptions& options, int threads, WeldResult& weld, const Ownership& own,
                         const std::vector<std::uint8_t>& owned_input_triangle) {
  const std::size_t nv = mesh.positions.size();
  if (nv > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::too_large, "mesh", fmt::format("{} vertices exceed 32-bit indices", nv));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    poll_progress(t);
    for (std::uint32_t v : mesh.triangles[t])
      if (v >= nv)
        throw Error(ErrorCode::bad_input, "mesh",
                    fmt::format("triangle {} uses vertex {} but the mesh has {} vertices", t, v, nv),
                    "the mesh file is corrupt or was truncated");
  }
  for (std::size_t v = 0; v < nv; ++v) {
    poll_progress(v);
    for (float c : mesh.positions[v])
      if (!std::isfinite(c))
        throw Error(ErrorCode::bad_input, "mesh", fmt::format("vertex {} has a non-finite coordinate", v),
                    "remove NaN/Inf vertices before verifying");
  }

  // Index coordinates and classification of every input vertex.
  const FrameTransform frame = frame_transform(volume, mesh_frame(options));
  WorkMesh work;
  work.index_pos.resize(nv);
  work.info.resize(nv);
  parallel_chunks(nv, 1 << 14, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t v = begin; v < end; ++v) {
      const Vec3d p{mesh.positions[v][0], mesh.positions[v][1], mesh.positions[v][2]};
      work.index_pos[v] = frame.to_index(p);
      // The float32 rounding happens in the frame, per coordinate; its size in index units
      // along axis a is |row a of the inverse map| applied to the per-coordinate ulps.
      Vec3d ulp{};
      for (std::size_t b = 0; b < 3; ++b) ulp[b] = std::ldexp(std::max(1.0, std::abs(p[b])), -23);
      std::array<double, 3> face_tol{};
      for (std::size_t a = 0; a < 3; ++a) {
        double index_ulp = 0.0;
        for (std::size_t b = 0; b < 3; ++b) index_ulp += std::abs(frame.inverse[3 * a + b]) * ulp[b];
        face_tol[a] = std::min(options.edge_tolerance, kFaceUlps * index_ulp / frame.scale[a]);
      }
      work.info[v] = classify_vertex(grid, work.index_pos[v], options.edge_tolerance, face_tol);
    }
  });

  // Welding: coincident vertices classify alike, so they share a group (the grid edge for edge
  // vertices, the cell for the others); within a group compare the float32 positions.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> groups(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    poll_progress(v);
    const VertexInfo& i = work.info[v];
    const Index3& l = i.lower;
    const std::uint64_t point = grid.point_index(std::max<std::int64_t>(l[0], 0), std::max<std::int64_t>(l[1], 0),
                                                 std::max<std::int64_t>(l[2], 0));
    std::uint64_t group = 2;
    switch (i.kind) {
      case VertexKind::edge:
      case VertexKind::uncrossed_edge: group = edge_key(point, i.axis) << 2; break;
      case VertexKind::face:
      case VertexKind::interior: group = (point << 2) | 1; break;
      case VertexKind::outside: break;
    }
    groups[v] = {group, static_cast<std::uint32_t>(v)};
  }
  polled_sort(groups.begin(), groups.end());
  poll_progress();
  auto bits = [&](std::uint32_t v) {
    return std::array<std::int64_t, 3>{ordered_bits(mesh.positions[v][0]), ordered_bits(mesh.positions[v][1]),
                                       ordered_bits(mesh.positions[v][2])};
  };
  auto coincident = [](const std::array<std::int64_t, 3>& x, const std::array<std::int64_t, 3>& y) {
    return std::abs(x[0] - y[0]) <= kWeldUlps && std::abs(x[1] - y[1]) <= kWeldUlps && std::abs(x[2] - y[2]) <= kWeldUlps;
  };
  DisjointSets sets(nv);
  std::vector<std::pair<std::array<std::int64_t, 3>, std::uint32_t>> run;
  std::size_t visited_groups = 0;
  for (std::size_t i = 0; i < nv;) {
    poll_progress(++visited_groups);
    std::size_t j = i + 1;
    while (j < nv && groups[j].first == groups[i].first) ++j;
    if (j - i > 1) {
      // Sorted by x bits, coincident vertices lie within kWeldUlps of each other in x. A group
      // can hold most of the mesh (every vertex outside the volume is in one), so each pass
      // over it polls.
      run.clear();
      for (std::size_t k = i; k < j; ++k) {
        poll_progress(k - i + 1);
        run.emplace_back(bits(groups[k].second), groups[k].second);
      }
      polled_sort(run.begin(), run.end());
      for (std::size_t a = 0; a < run.size(); ++a) {
        poll_progress(a + 1);
        for (std::size_t b = a + 1; b < run.size() && run[b].first[0] - run[a].first[0] <= kWeldUlps; ++b)
          if (coincident(run[a].first, run[b].first)) sets.join(run[a].second, run[b].second);
      }
    }
    i = j;
  }
  groups.clear();
  groups.shrink_to_fit();

  // New ids in increasing order of each set's smallest member (the root); the arrays are
  // compacted in place (a root's new id never exceeds its old one).
  std::vector<std::uint32_t> remap(nv);
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    poll_progress(v);
    const std::uint32_t root = sets.find(static_cast<std::uint32_t>(v));
    if (root == v) {
      remap[v] = next;
      work.index_pos[next] = work.index_pos[v];
      work.info[next] = work.info[v];
      ++next;
    } else {
      remap[v] = remap[root];
      ++weld.duplicate_vertices;
    }
  }
  work.index_pos.resize(next);
  work.info.resize(next);
  // A slab's mesh (ownership given) owns only part of its vertices, even one without triangles
  // (its unused vertices may lie in another slab's layers too).
  const bool partial = !owned_input_triangle.empty() || own.cell_k0 != 0 || own.cell_k1 != Ownership::kAll;
  if (partial) {
    work.owned_vertex.resize(next);
    const std::int64_t top_cell = grid.dims()[2] - 2;
    for (std::size_t v = 0; v < next; ++v) {
      poll_progress(v);
      const VertexInfo& i = work.info[v];
      bool owned = false;
      switch (i.kind) {
        case VertexKind::edge:
        case VertexKind::uncrossed_edge: owned = own.point_layer(i.lower[2]); break;
        case VertexKind::face:
        case VertexKind::interior: owned = own.cell_layer(i.lower[2]); break;
        case VertexKind::outside:
          owned = own.cell_layer(static_cast<std::int64_t>(
              std::clamp(std::floor(work.index_pos[v][2]), 0.0, static_cast<double>(top_cell))));
          break;
      }
      work.owned_vertex[v] = owned ? 1 : 0;
    }
    // Only the owned sets' merged vertices count.
    weld.duplicate_vertices = 0;
    for (std::size_t v = 0; v < nv; ++v) {
      poll_progress(v);
      if (sets.find(static_cast<std::uint32_t>(v)) != v && work.owned_vertex[remap[v]]) ++weld.duplicate_vertices;
    }
  }
  work.used.assign(next, 0);
  std::vector<std::uint8_t> input_used(nv, 0);
  work.triangles.reserve(mesh.triangles.size());
  work.source_triangle.reserve(mesh.triangles.size());
  for (const Triangle& t : mesh.triangles) {
    const auto index = static_cast<std::size_t>(&t - mesh.triangles.data());
    poll_progress(index);
    const bool owned = !partial || owned_input_triangle[index] != 0;
    for (std::uint32_t v : t) input_used[v] = 1;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      weld.repeated_index_input += owned;
      continue;
    }
    const Triangle w{remap[t[0]], remap[t[1]], remap[t[2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
      weld.collapsed_by_weld += owned;
      continue;
    }
    for (std::uint32_t v : w) work.used[v] = 1;
    work.triangles.push_back(w);
    work.source_triangle.push_back(static_cast<std::uint32_t>(index));
    if (partial) work.owned_triangle.push_back(owned ? 1 : 0);
  }
  for (std::size_t v = 0; v < nv; ++v) {
    poll_progress(v);
    weld.unreferenced += input_used[v] == 0 && work.owns_vertex(remap[v]);
  }
  return work;
}

}  // namespace saddle::verify_detail

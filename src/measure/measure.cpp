// Connected components of a mesh, their measures, and keeping some of them.
#include "saddle/measure.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "saddle/error.hpp"

namespace saddle {
namespace {

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::uint32_t> parent_;
};

void require_indices(const Mesh& mesh) {
  const std::size_t n = mesh.positions.size();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::uint32_t v : mesh.triangles[t])
      if (v >= n)
        throw Error(ErrorCode::bad_input, "mesh",
                    fmt::format("triangle {} uses vertex {}, but the mesh has {} vertices", t, v, n));
}

Vec3d to_d(const Vec3f& p) { return {p[0], p[1], p[2]}; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

}  // namespace

MeshComponents label_components(const Mesh& mesh) {
  require_indices(mesh);
  UnionFind sets(mesh.positions.size());
  for (const Triangle& t : mesh.triangles) {
    sets.join(t[0], t[1]);
    sets.join(t[0], t[2]);
  }
  MeshComponents out;
  out.vertex.assign(mesh.positions.size(), kNoComponent);
  out.triangle.resize(mesh.triangles.size());
  std::vector<std::uint32_t> id_of_root(mesh.positions.size(), kNoComponent);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    std::uint32_t& id = id_of_root[sets.find(mesh.triangles[t][0])];
    if (id == kNoComponent) id = out.count++;
    out.triangle[t] = id;
    for (std::uint32_t v : mesh.triangles[t]) out.vertex[v] = id;
  }
  return out;
}

MeshMeasures measure_mesh(const Mesh& mesh) {
  const MeshComponents labels = label_components(mesh);
  MeshMeasures out;
  out.components.resize(labels.count);
  std::vector<Vec3d> reference(labels.count);  // a vertex of each component, for volume
  for (std::size_t t = labels.triangle.size(); t-- > 0;) {
    ComponentMeasures& c = out.components[labels.triangle[t]];
    c.first_triangle = t;
    reference[labels.triangle[t]] = to_d(mesh.positions[mesh.triangles[t][0]]);
  }
  std::vector<double> volume(labels.count, 0.0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const std::uint32_t id = labels.triangle[t];
    ComponentMeasures& c = out.components[id];
    ++c.triangles;
    // Relative to a vertex of the component: the products then stay the size of the piece,
    // not of its distance from the origin.
    const Vec3d a = sub(to_d(mesh.positions[mesh.triangles[t][0]]), reference[id]);
    const Vec3d b = sub(to_d(mesh.positions[mesh.triangles[t][1]]), reference[id]);
    const Vec3d d = sub(to_d(mesh.positions[mesh.triangles[t][2]]), reference[id]);
    const Vec3d n = cross(sub(b, a), sub(d, a));
    c.area += 0.5 * std::sqrt(dot(n, n));
    volume[id] += dot(a, cross(b, d)) / 6.0;
  }
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const std::uint32_t id = labels.vertex[v];
    if (id == kNoComponent) continue;
    ComponentMeasures& c = out.components[id];
    const Vec3d p = to_d(mesh.positions[v]);
    if (c.vertices == 0) c.box = {p, p};
    for (std::size_t a = 0; a < 3; ++a) {
      c.box[0][a] = std::min(c.box[0][a], p[a]);
      c.box[1][a] = std::max(c.box[1][a], p[a]);
    }
    ++c.vertices;
  }
  // Edges: every triangle's three, grouped by their lower vertex with a counting sort, then
  // each vertex's short list of upper ends sorted, so that runs of one upper end are the uses
  // of one edge. Linear in the triangles (a sort of all 3T keys took most of the time on large
  // meshes) and 4 bytes per use instead of 8.
  const std::size_t vertex_count = mesh.positions.size();
  std::vector<std::uint64_t> end(vertex_count + 1, 0);  // after the fill: end[v + 1] ends v's list
  for (const Triangle& t : mesh.triangles)
    for (std::size_t e = 0; e < 3; ++e) ++end[std::min(t[e], t[(e + 1) % 3]) + std::size_t{1}];
  for (std::size_t v = 0; v < vertex_count; ++v) end[v + 1] += end[v];
  std::vector<std::uint32_t> upper(3 * mesh.triangles.size());
  for (const Triangle& t : mesh.triangles)
    for (std::size_t e = 0; e < 3; ++e) {
      const std::uint32_t a = t[e], b = t[(e + 1) % 3];
      upper[end[std::min(a, b)]++] = std::max(a, b);
    }
  // end[v] now ends v's list (it began where end[v - 1] ends).
  UnionFind boundary(vertex_count);
  std::vector<std::uint8_t> on_boundary(vertex_count, 0);
  for (std::size_t lo_index = 0; lo_index < vertex_count; ++lo_index) {
    const auto lo = static_cast<std::uint32_t>(lo_index);
    const auto first = upper.begin() + static_cast<std::ptrdiff_t>(lo_index == 0 ? 0 : end[lo_index - 1]);
    const auto last = upper.begin() + static_cast<std::ptrdiff_t>(end[lo_index]);
    if (first == last) continue;
    std::sort(first, last);
    ComponentMeasures& c = out.components[labels.vertex[lo]];
    for (auto i = first; i != last;) {
      auto j = i;
      while (j != last && *j == *i) ++j;
      const std::uint32_t hi = *i;
      ++c.edges;
      if (j - i == 1) {
        ++c.boundary_edges;
        boundary.join(lo, hi);
        on_boundary[lo] = on_boundary[hi] = 1;
      } else if (j - i > 2) {
        ++c.nonmanifold_edges;
      }
      i = j;
    }
  }
  for (std::size_t v = 0; v < mesh.positions.size(); ++v)
    if (on_boundary[v] && boundary.find(static_cast<std::uint32_t>(v)) == v) ++out.components[labels.vertex[v]].boundary_loops;

  out.closed = !out.components.empty();
  double total_volume = 0.0;
  for (std::size_t id = 0; id < out.components.size(); ++id) {
    ComponentMeasures& c = out.components[id];
    c.closed = c.boundary_edges == 0 && c.nonmanifold_edges == 0;
    c.euler = static_cast<std::int64_t>(c.vertices) - static_cast<std::int64_t>(c.edges) +
              static_cast<std::int64_t>(c.triangles);
    const std::int64_t twice_genus = 2 - c.euler - static_cast<std::int64_t>(c.boundary_loops);
    if (c.nonmanifold_edges == 0 && twice_genus >= 0 && twice_genus % 2 == 0) c.genus = twice_genus / 2;
    if (c.closed) {
      c.volume = volume[id];
      total_volume += volume[id];
    }
    out.area += c.area;
    out.closed = out.closed && c.closed;
  }
  if (out.closed) out.volume = total_volume;
  return out;
}

Mesh filter_components(const Mesh& mesh, const ComponentFilter& filter, FilterSummary* summary) {
  const MeshComponents labels = label_components(mesh);
  const MeshMeasures measures = measure_mesh(mesh);
  std::vector<std::uint32_t> candidates;
  for (std::uint32_t id = 0; id < labels.count; ++id) {
    const ComponentMeasures& c = measures.components[id];
    if (c.triangles < filter.min_triangles) continue;
    if (filter.min_volume > 0.0 && !(c.volume && std::abs(*c.volume) >= filter.min_volume)) continue;
    candidates.push_back(id);
  }
  if (filter.largest > 0 && candidates.size() > filter.largest) {
    std::stable_sort(candidates.begin(), candidates.end(), [&](std::uint32_t a, std::uint32_t b) {
      return measures.components[a].area > measures.components[b].area;
    });
    candidates.resize(filter.largest);
  }
  std::vector<std::uint8_t> keep(labels.count, 0);
  for (std::uint32_t id : candidates) keep[id] = 1;

  Mesh out;
  std::vector<std::uint32_t> new_index(mesh.positions.size(), kNoComponent);
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const std::uint32_t id = labels.vertex[v];
    if (id == kNoComponent || !keep[id]) continue;
    new_index[v] = static_cast<std::uint32_t>(out.positions.size());
    out.positions.push_back(mesh.positions[v]);
    if (mesh.has_normals()) out.normals.push_back(mesh.normals[v]);
    if (mesh.has_values()) out.values.push_back(mesh.values[v]);
    if (mesh.has_components()) out.vertex_component.push_back(mesh.vertex_component[v]);
  }
  const bool triangle_ids = mesh.triangle_component.size() == mesh.triangles.size() && !mesh.triangles.empty();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!keep[labels.triangle[t]]) continue;
    const Triangle& tri = mesh.triangles[t];
    out.triangles.push_back({new_index[tri[0]], new_index[tri[1]], new_index[tri[2]]});
    if (triangle_ids) out.triangle_component.push_back(mesh.triangle_component[t]);
  }
  if (summary) {
    summary->kept_components = candidates.size();
    summary->dropped_components = labels.count - candidates.size();
    summary->dropped_triangles = mesh.triangles.size() - out.triangles.size();
    summary->dropped_vertices = mesh.positions.size() - out.positions.size();
  }
  return out;
}

void attach_components(Mesh& mesh) {
  const MeshComponents labels = label_components(mesh);
  mesh.vertex_component.assign(labels.vertex.begin(), labels.vertex.end());
  mesh.triangle_component.assign(labels.triangle.begin(), labels.triangle.end());
}

}  // namespace saddle

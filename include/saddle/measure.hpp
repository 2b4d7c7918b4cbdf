// saddle — the pieces of a mesh and their measures: connected components, area, enclosed
// volume, Euler characteristic and genus, bounding box; and keeping only some pieces.
//
// Components are the classes of triangles connected through shared vertex indices (a welded
// mesh, as saddle writes and every reader returns, STL included). They are numbered 0, 1, 2, ...
// in the order of their first triangle, so the numbering is a function of the mesh alone.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle {

struct ComponentMeasures {
  std::uint64_t first_triangle = 0;   // the index of its first triangle in the mesh
  std::uint64_t triangles = 0, vertices = 0, edges = 0;
  std::uint64_t boundary_edges = 0;   // edges of one triangle
  std::uint64_t boundary_loops = 0;   // connected pieces of the boundary edges
  std::uint64_t nonmanifold_edges = 0;  // edges of three or more triangles
  bool closed = false;                // no boundary edge and no non-manifold edge
  double area = 0.0;                  // in the units of the positions, squared
  // Signed volume enclosed (divergence theorem: the sum of p0 · (p1 × p2) / 6), closed
  // components only. Positive when the triangles face outward, as saddle's do around the
  // solid; the inner surface of a hollow solid (a cavity) is negative.
  std::optional<double> volume;
  std::int64_t euler = 0;             // chi = V - E + F
  // (2 - chi - boundary loops) / 2, for a manifold component (no non-manifold edge) where
  // that is a whole number >= 0: a sphere or a disc 0, a torus 1.
  std::optional<std::int64_t> genus;
  std::array<Vec3d, 2> box{};         // [min, max] of its vertices
};

struct MeshMeasures {
  std::vector<ComponentMeasures> components;  // in order of first triangle
  double area = 0.0;                          // of the whole mesh
  std::optional<double> volume;               // the sum over components, when all are closed
  bool closed = false;                        // every component closed (and at least one)
};

// Component of every vertex (kNoComponent for a vertex no triangle uses) and of every triangle.
inline constexpr std::uint32_t kNoComponent = 0xFFFFFFFFu;
struct MeshComponents {
  std::uint32_t count = 0;
  std::vector<std::uint32_t> vertex;
  std::vector<std::uint32_t> triangle;
};
// Throws Error(bad_input) for a triangle index out of range.
MeshComponents label_components(const Mesh& mesh);

MeshMeasures measure_mesh(const Mesh& mesh);

// Which components to keep. A component is kept when it has at least `min_triangles`
// triangles and, when min_volume > 0, is closed with |volume| >= min_volume (an open one has
// no volume and is dropped); of those, when largest > 0, only the `largest` ones with the
// greatest area (ties: the earlier first triangle).
struct ComponentFilter {
  std::size_t largest = 0;
  std::uint64_t min_triangles = 0;
  double min_volume = 0.0;
  bool active() const noexcept { return largest > 0 || min_triangles > 0 || min_volume > 0.0; }
};

struct FilterSummary {
  std::uint64_t kept_components = 0, dropped_components = 0;
  std::uint64_t dropped_triangles = 0, dropped_vertices = 0;
};

// The mesh with only the kept components: their triangles in the original order, the
// vertices they use in the original order, renumbered (normals, values and component ids
// follow their vertices and triangles). Whole components are kept or dropped, so what is
// closed, manifold, oriented or free of self-intersections stays so.
Mesh filter_components(const Mesh& mesh, const ComponentFilter& filter, FilterSummary* summary = nullptr);

// Fills mesh.vertex_component and mesh.triangle_component from label_components.
void attach_components(Mesh& mesh);

}  // namespace saddle

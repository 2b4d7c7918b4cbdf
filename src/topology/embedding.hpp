// Exact triangle-triangle intersection tests for the embedding check (docs/algorithms.md,
// "Embedding"). Two triangles of a mesh may share a vertex or an edge; they intersect when
// they have a point in common beyond what they share. The tests take positions exactly as
// written (float) and decide with filtered-exact predicates (CGAL's Epick kernel: interval
// arithmetic, exact arithmetic where the interval cannot decide), never an epsilon. CGAL is
// confined to embedding.cpp.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "saddle/mesh.hpp"

namespace saddle::topology {

// Triangle over local vertex ids (a cell's vertices: edge vertices 0..11, interior 12..).
using LocalTri = std::array<std::uint8_t, 3>;

// Axis-aligned bounds of a triangle, for a cheap float rejection before the exact test.
struct Box {
  float lo[3], hi[3];
};
Box box_of(const Vec3f& a, const Vec3f& b, const Vec3f& c);
inline bool boxes_overlap(const Box& a, const Box& b) {
  for (int i = 0; i < 3; ++i)
    if (a.hi[i] < b.lo[i] || b.hi[i] < a.lo[i]) return false;
  return true;
}

// True when triangles (p[a0], p[a1], p[a2]) and (p[b0], ...) share a point beyond their
// common vertices (by id) and the edge between two common vertices. Two identical
// triangles intersect. A triangle with collinear corners intersects anything it touches.
bool triangles_intersect(const Vec3f* positions, const LocalTri& a, const LocalTri& b);

// The same for triangles with global vertex ids (whole meshes, in the tests and tools).
bool triangles_intersect(const Vec3f* positions, const Triangle& a, const Triangle& b);

// Number of intersecting pairs among `count` triangles over `positions`, stopping once
// `limit` pairs are found.
std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, std::size_t count,
                               std::size_t limit = ~std::size_t{0});

}  // namespace saddle::topology

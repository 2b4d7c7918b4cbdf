// Exact triangle-triangle intersection tests for the embedding check (docs/algorithms.md,
// "Embedding"). Two triangles of a mesh may share a vertex or an edge; they intersect when
// they have a point in common beyond what they share. The tests take positions exactly as
// written (float) and decide with filtered-exact predicates (CGAL's Epick kernel: interval
// arithmetic, exact arithmetic where the interval cannot decide), never an epsilon. CGAL is
// confined to embedding.cpp.
#pragma once

#include <algorithm>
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
inline Box box_of(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  Box r;
  for (std::size_t k = 0; k < 3; ++k) {
    r.lo[k] = std::min({a[k], b[k], c[k]});
    r.hi[k] = std::max({a[k], b[k], c[k]});
  }
  return r;
}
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

// What one triangle contributes to the cheap tests of its pairs, computed once per triangle:
// its box, its plane for a static orientation filter (Shewchuk's bound, as intersect's own),
// and its vertex ids as bits (0 when an id is 32 or more or repeats: no certificate then).
struct TriangleFilter {
  Box box;
  double a[3];   // first corner
  double m[3];   // minors of (b - a, c - a) along x, y, z: the plane's normal
  double pm[3];  // their permanents, for the error bound
  std::uint32_t mask;
};
TriangleFilter triangle_filter(const Vec3f* positions, const LocalTri& t);

// True when the filters certify that triangles a and b do not intersect (triangles_intersect
// would answer false): on a common edge, b's apex certainly off a's plane; with at most one
// common vertex, the other corners of one certainly strictly on one side of the other's plane.
// False means nothing: ask triangles_intersect. Boxes are not looked at.
bool certainly_apart(const Vec3f* positions, const LocalTri& a, const TriangleFilter& fa, const LocalTri& b,
                     const TriangleFilter& fb);

// True when the closed fan `tris[0..n)` around one centre is certainly embedded: every pair of
// its triangles meets only in what the two share (triangles_intersect would answer false for
// each). The fan must be shaped as the tables' and the re-triangulation's centre fans are:
// triangle k is (c, v[k+1], v[k]) for one centre c and n >= 3 distinct loop vertices v (ids
// below 64); any other shape is not certified. The certificate: along the axis where the fan's
// normal is largest, the projected triangles all turn the same way (orient2d under Shewchuk's
// static error bound) and wind once around c's projection, so they are wedges of a star around
// it with disjoint interiors; each triangle projects one to one, hence two of them meet only in
// the preimage of what their wedges share, the common spoke or c (docs/algorithms.md,
// "Embedding").
bool fan_certainly_embedded(const Vec3f* positions, const LocalTri* tris, std::size_t n);

// The same for an open fan around an apex c, as the tables fan a disc from one of its vertices:
// triangle k = (c, v[k+1], v[k]) for k < n, n >= 1, over n + 1 distinct loop vertices v (ids
// below 64, other than c). The certificate: every wedge (c, v[k], v[k+1]) turns the same way
// seen along the fan's normal, as above, and their angles add up to less than 2 pi (the
// direction of v[0] certainly in none of the closed wedges 2 .. n-1), so the projected wedges
// have disjoint interiors and meet only in the spoke two consecutive ones share, or in c.
bool open_fan_certainly_embedded(const Vec3f* positions, const LocalTri* tris, std::size_t n);

// Number of intersecting pairs among `count` triangles over `positions`, stopping once
// `limit` pairs are found.
std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, std::size_t count,
                               std::size_t limit = ~std::size_t{0});

// The same where `group[i]` names a set of triangles already certified pairwise embedded
// (fan_certainly_embedded), 0 for none (or `group` null): pairs within one such set are not
// tested. The count is intersecting_pairs' whenever every group is certified.
std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, const std::uint8_t* group,
                               std::size_t count, std::size_t limit);

// The same where, besides, bit j of `apart[i]` (j > i, j < 16; `apart` may be null) says that
// triangles i and j are known apart (cases::Tables::apart under apart_margin_holds): such
// pairs are not tested either. The count is intersecting_pairs' whenever that is true.
std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, const std::uint8_t* group,
                               const std::uint16_t* apart, std::size_t count, std::size_t limit);

// True when float rounding of the positions float(offset[a] + x[a] * scale[a]) (computed in
// double, as the extractor's axis-aligned frames compute them), for index coordinates x[a] in
// [0, extent[a]], moves no point by 1/1024 or more of index units along any direction with
// coefficients in {-1, 0, 1}: then two sets of vertices that such a direction separates by
// 1/256 in index space (cases::edge_triangles_apart) stay strictly on the two sides of one
// plane in the mesh's frame, and their triangles are apart (docs/algorithms.md, "Embedding").
// False for a zero, infinite or NaN scale or offset.
bool apart_margin_holds(const double* offset, const double* scale, const std::int64_t* extent);

}  // namespace saddle::topology

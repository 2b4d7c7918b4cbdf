// Components, measures and filtering on small meshes whose answers are known by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <utility>

#include "saddle/error.hpp"
#include "saddle/measure.hpp"

namespace saddle {
namespace {

// A tetrahedron with outward faces, its corner at `o`, edges of length s along the axes.
void add_tetrahedron(Mesh& m, Vec3f o, float s) {
  const auto b = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back(o);
  m.positions.push_back({o[0] + s, o[1], o[2]});
  m.positions.push_back({o[0], o[1] + s, o[2]});
  m.positions.push_back({o[0], o[1], o[2] + s});
  m.triangles.push_back({b, b + 2, b + 1});
  m.triangles.push_back({b, b + 1, b + 3});
  m.triangles.push_back({b, b + 3, b + 2});
  m.triangles.push_back({b + 1, b + 2, b + 3});
}

TEST(Measure, ATetrahedronIsAClosedSphere) {
  Mesh m;
  add_tetrahedron(m, {1, 2, 3}, 2.0f);
  const MeshMeasures mm = measure_mesh(m);
  ASSERT_EQ(mm.components.size(), 1u);
  const ComponentMeasures& c = mm.components[0];
  EXPECT_TRUE(c.closed);
  EXPECT_EQ(c.vertices, 4u);
  EXPECT_EQ(c.edges, 6u);
  EXPECT_EQ(c.triangles, 4u);
  EXPECT_EQ(c.euler, 2);
  EXPECT_EQ(c.genus, 0);
  ASSERT_TRUE(c.volume);
  EXPECT_DOUBLE_EQ(*c.volume, 8.0 / 6.0);
  EXPECT_DOUBLE_EQ(c.area, 3 * 2.0 + 0.5 * std::sqrt(3.0) * 8.0 / 2.0);
  EXPECT_EQ(c.box[0], (Vec3d{1, 2, 3}));
  EXPECT_EQ(c.box[1], (Vec3d{3, 4, 5}));
  EXPECT_TRUE(mm.closed);
  EXPECT_DOUBLE_EQ(*mm.volume, 8.0 / 6.0);
}

TEST(Measure, AnInwardTetrahedronHasNegativeVolume) {
  Mesh m;
  add_tetrahedron(m, {0, 0, 0}, 1.0f);
  for (Triangle& t : m.triangles) std::swap(t[1], t[2]);
  EXPECT_DOUBLE_EQ(*measure_mesh(m).volume, -1.0 / 6.0);
}

TEST(Measure, AnOpenPieceHasBoundaryLoopsAndNoVolume) {
  Mesh m;
  add_tetrahedron(m, {0, 0, 0}, 1.0f);
  m.triangles.pop_back();  // a disc: three triangles around one vertex
  const MeshMeasures mm = measure_mesh(m);
  const ComponentMeasures& c = mm.components[0];
  EXPECT_FALSE(c.closed);
  EXPECT_EQ(c.boundary_edges, 3u);
  EXPECT_EQ(c.boundary_loops, 1u);
  EXPECT_EQ(c.euler, 1);
  EXPECT_EQ(c.genus, 0);
  EXPECT_FALSE(c.volume);
  EXPECT_FALSE(mm.volume);
  EXPECT_FALSE(mm.closed);
}

TEST(Measure, AnEdgeOfThreeTrianglesIsNonManifold) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};  // a fin: edge {0, 1} in all three
  const ComponentMeasures c = measure_mesh(m).components.at(0);
  EXPECT_EQ(c.edges, 7u);
  EXPECT_EQ(c.nonmanifold_edges, 1u);
  EXPECT_EQ(c.boundary_edges, 6u);
  EXPECT_FALSE(c.closed);
  EXPECT_FALSE(c.genus);
}

// Edge counts against a map of every edge's uses, on soups with repeated, reversed and
// doubled edges, many vertices of no triangle, and components of every kind.
TEST(Measure, EdgeCountsMatchAMapOfEdgeUsesOnRandomSoups) {
  std::mt19937 random(20261217);
  const auto below = [&](std::uint64_t n) { return static_cast<std::uint32_t>(random() % n); };
  for (int round = 0; round < 40; ++round) {
    Mesh m;
    const std::uint32_t n = 5 + below(60);
    for (std::uint32_t v = 0; v < n; ++v) m.positions.push_back({float(v), float(v % 7), float(v % 3)});
    const std::size_t triangles = below(120);
    for (std::size_t t = 0; t < triangles; ++t) {
      std::uint32_t a = below(n), b = below(n), c = below(n);
      while (b == a) b = below(n);
      while (c == a || c == b) c = below(n);
      m.triangles.push_back({a, b, c});
    }
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    for (const Triangle& t : m.triangles)
      for (std::size_t e = 0; e < 3; ++e) ++uses[std::minmax(t[e], t[(e + 1) % 3])];
    std::uint64_t edges = 0, boundary = 0, nonmanifold = 0;
    for (const auto& [edge, count] : uses) {
      ++edges;
      boundary += count == 1;
      nonmanifold += count > 2;
    }
    const MeshMeasures mm = measure_mesh(m);
    std::uint64_t got_edges = 0, got_boundary = 0, got_nonmanifold = 0, got_triangles = 0;
    for (const ComponentMeasures& c : mm.components) {
      got_edges += c.edges;
      got_boundary += c.boundary_edges;
      got_nonmanifold += c.nonmanifold_edges;
      got_triangles += c.triangles;
    }
    SCOPED_TRACE(round);
    EXPECT_EQ(got_edges, edges);
    EXPECT_EQ(got_boundary, boundary);
    EXPECT_EQ(got_nonmanifold, nonmanifold);
    EXPECT_EQ(got_triangles, m.triangles.size());
  }
}

TEST(Measure, ComponentsAreNumberedByTheirFirstTriangle) {
  Mesh m;
  add_tetrahedron(m, {0, 0, 0}, 1.0f);
  add_tetrahedron(m, {5, 0, 0}, 3.0f);
  std::swap(m.triangles[0], m.triangles[7]);  // the big one now comes first
  m.positions.push_back({9, 9, 9});           // used by no triangle
  const MeshComponents labels = label_components(m);
  EXPECT_EQ(labels.count, 2u);
  EXPECT_EQ(labels.triangle[0], 0u);
  EXPECT_EQ(labels.triangle[1], 1u);
  EXPECT_EQ(labels.vertex[0], 1u);
  EXPECT_EQ(labels.vertex[4], 0u);
  EXPECT_EQ(labels.vertex[8], kNoComponent);
  const MeshMeasures mm = measure_mesh(m);
  EXPECT_DOUBLE_EQ(*mm.components[0].volume, 27.0 / 6.0);
  EXPECT_DOUBLE_EQ(*mm.volume, 28.0 / 6.0);
}

TEST(Measure, FiltersKeepWholeComponentsInOrderAndRenumberTheVertices) {
  Mesh m;
  add_tetrahedron(m, {0, 0, 0}, 1.0f);   // component 0: small
  add_tetrahedron(m, {5, 0, 0}, 3.0f);   // 1: large
  add_tetrahedron(m, {10, 0, 0}, 2.0f);  // 2: medium
  m.values.assign(m.positions.size(), 0.0f);
  for (std::size_t i = 0; i < m.values.size(); ++i) m.values[i] = static_cast<float>(i);
  ComponentFilter largest;
  largest.largest = 2;
  FilterSummary summary;
  const Mesh two = filter_components(m, largest, &summary);
  EXPECT_EQ(summary.kept_components, 2u);
  EXPECT_EQ(summary.dropped_components, 1u);
  EXPECT_EQ(summary.dropped_triangles, 4u);
  EXPECT_EQ(summary.dropped_vertices, 4u);
  ASSERT_EQ(two.positions.size(), 8u);
  EXPECT_EQ(two.positions[0], (Vec3f{5, 0, 0}));     // the large one, in its original order
  EXPECT_EQ(two.values[0], 4.0f);
  EXPECT_EQ(two.positions[4], (Vec3f{10, 0, 0}));
  EXPECT_EQ(two.triangles[0], (Triangle{0, 2, 1}));
  EXPECT_EQ(two.triangles[4], (Triangle{4, 6, 5}));
  EXPECT_TRUE(measure_mesh(two).closed);

  ComponentFilter volume;
  volume.min_volume = 1.0;  // the small one encloses 1/6
  EXPECT_EQ(label_components(filter_components(m, volume)).count, 2u);
  ComponentFilter none;
  none.min_triangles = 5;
  EXPECT_TRUE(filter_components(m, none).triangles.empty());
  // An open component has no volume, so a volume filter drops it.
  Mesh open = m;
  open.triangles.pop_back();
  volume.min_volume = 0.001;
  EXPECT_EQ(label_components(filter_components(open, volume)).count, 2u);
}

TEST(Measure, AttachedIdsFollowTheFilter) {
  Mesh m;
  add_tetrahedron(m, {0, 0, 0}, 1.0f);
  add_tetrahedron(m, {5, 0, 0}, 3.0f);
  attach_components(m);
  EXPECT_EQ(m.vertex_component[5], 1u);
  EXPECT_EQ(m.triangle_component[4], 1u);
  ComponentFilter f;
  f.largest = 1;
  const Mesh big = filter_components(m, f);
  ASSERT_EQ(big.vertex_component.size(), 4u);
  EXPECT_EQ(big.vertex_component[0], 1u);  // the ids of the input; attach again to renumber
  EXPECT_EQ(big.triangle_component.size(), 4u);
}

TEST(Measure, AnIndexOutOfRangeIsBadInput) {
  Mesh m;
  m.positions.push_back({0, 0, 0});
  m.triangles.push_back({0, 0, 3});
  EXPECT_THROW(measure_mesh(m), Error);
}

}  // namespace
}  // namespace saddle

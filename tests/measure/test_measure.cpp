// Components, measures and filtering on small meshes whose answers are known by hand.
#include <gtest/gtest.h>

#include <cmath>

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

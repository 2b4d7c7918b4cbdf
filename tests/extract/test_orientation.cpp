// Which way the output faces, as README.md and extract.hpp state it: triangle normals
// (right-hand rule) and gradient normals point from F >= iso toward F < iso; flip reverses
// both. So a signed distance field that is negative inside gets outward normals with iso 0
// and flip, inward ones without.
#include <cmath>

#include <gtest/gtest.h>

#include "extract/volumes.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

constexpr double kCentre = 15.5, kRadius = 9.3;

// Signed distance to a sphere, negative inside; spacing 0.5 so that world != index space.
Volume sphere_sdf() {
  Volume v = testing::make_volume({32, 32, 32}, ScalarType::f32, [](auto x, auto y, auto z) {
    const double dx = static_cast<double>(x) - kCentre, dy = static_cast<double>(y) - kCentre,
                 dz = static_cast<double>(z) - kCentre;
    return std::sqrt(dx * dx + dy * dy + dz * dz) - kRadius;
  });
  v.set_spacing({0.5, 0.5, 0.5});
  v.set_origin({-3.0, 1.0, 2.0});
  return v;
}

struct Facing {
  std::size_t outward_vertices = 0, inward_vertices = 0;
  std::size_t outward_triangles = 0, inward_triangles = 0;
};

Facing facing(const Mesh& mesh, const Volume& v) {
  const Vec3d c{v.origin()[0] + kCentre * 0.5, v.origin()[1] + kCentre * 0.5, v.origin()[2] + kCentre * 0.5};
  auto radial = [&](const Vec3f& p, int a) { return static_cast<double>(p[static_cast<std::size_t>(a)]) - c[static_cast<std::size_t>(a)]; };
  Facing f;
  for (std::size_t i = 0; i < mesh.normals.size(); ++i) {
    double dot = 0;
    for (int a = 0; a < 3; ++a) dot += mesh.normals[i][static_cast<std::size_t>(a)] * radial(mesh.positions[i], a);
    (dot > 0 ? f.outward_vertices : f.inward_vertices)++;
  }
  for (const Triangle& t : mesh.triangles) {
    const Vec3f &p0 = mesh.positions[t[0]], &p1 = mesh.positions[t[1]], &p2 = mesh.positions[t[2]];
    double e1[3], e2[3], centroid[3];
    for (int a = 0; a < 3; ++a) {
      const auto k = static_cast<std::size_t>(a);
      e1[a] = static_cast<double>(p1[k]) - p0[k];
      e2[a] = static_cast<double>(p2[k]) - p0[k];
      centroid[a] = (static_cast<double>(p0[k]) + p1[k] + p2[k]) / 3.0 - c[k];
    }
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double dot = n[0] * centroid[0] + n[1] * centroid[1] + n[2] * centroid[2];
    (dot > 0 ? f.outward_triangles : f.inward_triangles)++;
  }
  return f;
}

TEST(Orientation, SignedDistanceWithFlipFacesOutward) {
  const Volume v = sphere_sdf();
  ExtractOptions options;
  options.normals = true;
  options.flip = true;
  const Mesh mesh = extract(v, 0.0, options);
  ASSERT_GT(mesh.triangle_count(), 1000u);
  const Facing f = facing(mesh, v);
  EXPECT_EQ(f.inward_vertices, 0u);
  EXPECT_EQ(f.inward_triangles, 0u);
  EXPECT_EQ(f.outward_vertices, mesh.vertex_count());
}

TEST(Orientation, WithoutFlipNormalsPointTowardDecreasingValues) {
  // For the SDF that is inward; for a CT (bone brighter than tissue) it is outward.
  const Volume v = sphere_sdf();
  ExtractOptions options;
  options.normals = true;
  const Mesh mesh = extract(v, 0.0, options);
  const Facing f = facing(mesh, v);
  EXPECT_EQ(f.outward_vertices, 0u);
  EXPECT_EQ(f.outward_triangles, 0u);
  EXPECT_EQ(f.inward_triangles, mesh.triangle_count());
}

}  // namespace
}  // namespace saddle

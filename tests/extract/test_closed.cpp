// ExtractOptions::closed: the surface closed on the box faces into solids, checked with the
// independent verifier (VerifyOptions::closed) and the mesh measures.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/measure.hpp"
#include "saddle/verify.hpp"

namespace saddle {
namespace {

using testing::make_volume;

// Positive inside a ball of radius r centred at c (in samples).
Volume ball(Index3 dims, Vec3d c, double r) {
  return make_volume(dims, ScalarType::f32, [&](auto x, auto y, auto z) {
    const double dx = static_cast<double>(x) - c[0], dy = static_cast<double>(y) - c[1], dz = static_cast<double>(z) - c[2];
    return r - std::sqrt(dx * dx + dy * dy + dz * dz);
  });
}

Mesh closed_mesh(const Volume& v, double iso, Method method = Method::saddle, bool flip = false,
                 Frame frame = Frame::world, int threads = 0) {
  ExtractOptions o;
  o.closed = true;
  o.method = method;
  o.flip = flip;
  o.frame = frame;
  o.threads = threads;
  return extract(v, iso, o);
}

VerifyReport verify_closed(const Volume& v, double iso, const Mesh& m, bool flip = false, Frame frame = Frame::world) {
  VerifyOptions o;
  o.closed = true;
  o.frame = frame;
  o.normals = flip ? NormalDirection::toward_increasing : NormalDirection::toward_decreasing;
  return verify_mesh(v, iso, m, o);
}

bool same_bytes(const Mesh& a, const Mesh& b) {
  return a.positions.size() == b.positions.size() && a.triangles.size() == b.triangles.size() &&
         std::memcmp(a.positions.data(), b.positions.data(), a.positions.size() * sizeof(Vec3f)) == 0 &&
         std::memcmp(a.triangles.data(), b.triangles.data(), a.triangles.size() * sizeof(Triangle)) == 0;
}

TEST(Closed, ABallCutByTheBoxBecomesOneClosedSolidOfGenusZero) {
  const Volume v = ball({20, 20, 20}, {3.3, 9.5, 9.5}, 7.2);  // sticks out through x = 0
  const Mesh open = extract(v, 0.0);
  const Mesh m = closed_mesh(v, 0.0);
  const MeshMeasures open_measures = measure_mesh(open);
  ASSERT_EQ(open_measures.components.size(), 1u);
  EXPECT_FALSE(open_measures.components[0].closed);
  EXPECT_EQ(open_measures.components[0].boundary_loops, 1u);
  const MeshMeasures mm = measure_mesh(m);
  ASSERT_EQ(mm.components.size(), 1u);
  EXPECT_TRUE(mm.components[0].closed);
  EXPECT_EQ(mm.components[0].genus, 0);
  EXPECT_EQ(mm.components[0].euler, 2);
  ASSERT_TRUE(mm.volume);
  EXPECT_GT(*mm.volume, 0.0);
  const VerifyReport r = verify_closed(v, 0.0, m);
  EXPECT_TRUE(r.passed()) << r.text();
  EXPECT_NE(r.find("caps"), nullptr);
  EXPECT_NE(r.find("closed"), nullptr);
  EXPECT_NE(r.find("enclosed_volume"), nullptr);
  EXPECT_NE(r.find("self_intersections"), nullptr);
  EXPECT_NE(r.find("topology"), nullptr);
  EXPECT_EQ(r.find("closed")->failed, 0u);
}

TEST(Closed, TheOpenMeshIsAPrefixOfTheClosedOne) {
  const Volume v = testing::smoothed_noise(14);
  ExtractOptions o;
  o.normals = true;
  const Mesh open = extract(v, 0.0, o);
  o.closed = true;
  const Mesh m = extract(v, 0.0, o);
  // The surface's vertices on the rim keep their gradient normals.
  EXPECT_EQ(std::memcmp(m.normals.data(), open.normals.data(), open.normals.size() * sizeof(Vec3f)), 0);
  ASSERT_GT(m.triangles.size(), open.triangles.size());
  ASSERT_GE(m.positions.size(), open.positions.size());
  EXPECT_EQ(std::memcmp(m.positions.data(), open.positions.data(), open.positions.size() * sizeof(Vec3f)), 0);
  EXPECT_EQ(std::memcmp(m.triangles.data(), open.triangles.data(), open.triangles.size() * sizeof(Triangle)), 0);
}

TEST(Closed, EveryComponentOfNoiseIsAClosedSolidForSaddleAndGreedy) {
  // White noise: about half the faces are ambiguous, on the box as inside.
  const Volume v = testing::white_noise(10, 7);
  for (Method method : {Method::saddle, Method::greedy}) {
    const Mesh m = closed_mesh(v, 0.0, method);
    const MeshMeasures mm = measure_mesh(m);
    EXPECT_TRUE(mm.closed) << method_name(method);
    for (const ComponentMeasures& c : mm.components) {
      EXPECT_TRUE(c.closed);
      EXPECT_EQ(c.nonmanifold_edges, 0u);
    }
    if (method == Method::saddle) {
      const VerifyReport r = verify_closed(v, 0.0, m);
      EXPECT_TRUE(r.passed()) << r.text();
      EXPECT_NEAR(r.mesh_volume, *mm.volume, 1e-6 * std::abs(*mm.volume));  // index = world here
    } else {
      // greedy's topology is not the trilinear one, but its solid is still closed and
      // oriented: the whole-mesh checks hold.
      VerifyOptions o;
      o.closed = true;
      const VerifyReport r = verify_mesh(v, 0.0, m, o);
      for (const char* name : {"closed", "orientation", "manifold_edges", "manifold_vertices", "caps", "self_intersections"})
        EXPECT_TRUE(r.find(name)->passed) << name << ": " << r.find(name)->summary;
    }
  }
}

TEST(Closed, EnclosedVolumeAgreesWithTheIndependentIntegral) {
  const Volume v = ball({24, 24, 24}, {5.1, 4.2, 11.7}, 9.0);
  const Mesh m = closed_mesh(v, 0.0);
  const VerifyReport r = verify_closed(v, 0.0, m);
  ASSERT_TRUE(r.passed()) << r.text();
  // The mesh's volume and the trilinear solid's, in cells: a few parts in a thousand apart
  // (the chords of a curved surface), far inside the bound.
  EXPECT_NEAR(r.mesh_volume, r.solid_volume, 2e-3 * r.solid_volume);
  EXPECT_LT(std::abs(r.mesh_volume - r.solid_volume), 0.2 * r.volume_bound);
}

TEST(Closed, FlipClosesTheComplement) {
  const Volume v = ball({16, 16, 16}, {7.5, 7.5, 7.5}, 5.0);
  const Mesh m = closed_mesh(v, 0.0, Method::saddle, true);
  const MeshMeasures mm = measure_mesh(m);
  // The box minus the ball: the box's outer surface and the ball's, inward (a cavity).
  ASSERT_EQ(mm.components.size(), 2u);
  ASSERT_TRUE(mm.volume);
  const double box = 15.0 * 15.0 * 15.0;
  const VerifyReport r = verify_closed(v, 0.0, m, true);
  EXPECT_TRUE(r.passed()) << r.text();
  EXPECT_NEAR(*mm.volume, r.mesh_volume, 1e-6 * box);  // index = world here
  EXPECT_NEAR(r.mesh_volume, r.solid_volume, 2e-3 * r.solid_volume);
  EXPECT_NEAR(*mm.volume, box - 4.0 / 3.0 * M_PI * 125.0, 0.01 * box);
  // A wrong expectation of which side is solid fails the caps and the volume.
  const VerifyReport wrong = verify_closed(v, 0.0, m, false);
  EXPECT_FALSE(wrong.find("caps")->passed);
  EXPECT_FALSE(wrong.find("enclosed_volume")->passed);
}

TEST(Closed, MirroredWorldFramesKeepTheSolidOutward) {
  Volume v = ball({14, 12, 10}, {1.5, 5.5, 4.5}, 4.5);
  v.set_direction({-1, 0, 0, 0, 0, 1, 0, 1, 0});  // a mirror: x flipped, y and z swapped
  v.set_spacing({0.5, 1.25, 2.0});
  v.set_origin({10.0, -3.0, 7.0});
  for (Frame frame : {Frame::world, Frame::axis_aligned, Frame::index}) {
    const Mesh m = closed_mesh(v, 0.0, Method::saddle, false, frame);
    const MeshMeasures mm = measure_mesh(m);
    ASSERT_TRUE(mm.volume);
    const double cell = frame == Frame::index ? 1.0 : 0.5 * 1.25 * 2.0;
    const VerifyReport r = verify_closed(v, 0.0, m, false, frame);
    EXPECT_TRUE(r.passed()) << r.text();
    EXPECT_GT(*mm.volume, 0.0);
    EXPECT_NEAR(*mm.volume, r.mesh_volume * cell, 1e-4 * *mm.volume);
  }
}

TEST(Closed, TheSameBytesForEveryThreadCount) {
  const Volume v = testing::smoothed_noise(20, 5);
  const Mesh one = closed_mesh(v, 0.0, Method::saddle, false, Frame::world, 1);
  for (int threads : {2, 3, 8}) EXPECT_TRUE(same_bytes(one, closed_mesh(v, 0.0, Method::saddle, false, Frame::world, threads)));
}

TEST(Closed, CapVerticesCarryTheBoxNormalAndTheirSampleValue) {
  const Volume v = ball({10, 10, 10}, {0.0, 4.5, 4.5}, 3.7);
  ExtractOptions o;
  o.closed = true;
  o.normals = true;
  o.values = true;
  const Mesh open = extract(v, 0.0);
  const Mesh m = extract(v, 0.0, o);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  ASSERT_EQ(m.values.size(), m.positions.size());
  ASSERT_GT(m.positions.size(), open.positions.size());
  for (std::size_t i = open.positions.size(); i < m.positions.size(); ++i) {
    const Vec3f& p = m.positions[i];
    EXPECT_EQ(p[0], 0.0f);  // the ball pokes out of x = 0 only
    EXPECT_EQ(m.normals[i], (Vec3f{-1.0f, 0.0f, 0.0f}));
    EXPECT_EQ(m.values[i], static_cast<float>(v.value(0, static_cast<std::int64_t>(p[1]), static_cast<std::int64_t>(p[2]))));
    EXPECT_GE(m.values[i], 0.0f);
  }
}

TEST(Closed, AFullySolidVolumeIsItsBox) {
  const Volume v = make_volume({3, 3, 3}, ScalarType::u8, [](auto, auto, auto) { return 5.0; });
  const Mesh m = closed_mesh(v, 5.0);
  EXPECT_EQ(m.positions.size(), 26u);  // every sample on the box
  EXPECT_EQ(m.triangles.size(), 48u);  // 6 faces x 4 squares x 2
  const MeshMeasures mm = measure_mesh(m);
  ASSERT_TRUE(mm.volume);
  EXPECT_DOUBLE_EQ(*mm.volume, 8.0);
  EXPECT_DOUBLE_EQ(mm.area, 24.0);
  EXPECT_EQ(mm.components[0].genus, 0);
  EXPECT_TRUE(verify_closed(v, 5.0, m).passed()) << verify_closed(v, 5.0, m).text();
  EXPECT_TRUE(closed_mesh(v, 6.0).triangles.empty());  // nothing solid: nothing to close
  // At a box corner, the normal is the sum of the three faces' normals, normalized.
  ExtractOptions o;
  o.closed = true;
  o.normals = true;
  const Mesh n = extract(v, 5.0, o);
  const float d = static_cast<float>(1.0 / std::sqrt(3.0));
  bool corner_seen = false;
  for (std::size_t i = 0; i < n.positions.size(); ++i)
    if (n.positions[i] == Vec3f{0.0f, 0.0f, 0.0f}) {
      corner_seen = true;
      EXPECT_NEAR(n.normals[i][0], -d, 1e-6f);
      EXPECT_NEAR(n.normals[i][1], -d, 1e-6f);
      EXPECT_NEAR(n.normals[i][2], -d, 1e-6f);
    }
  EXPECT_TRUE(corner_seen);
}

TEST(Closed, MarchingCubesIsRefused) {
  const Volume v = testing::white_noise(4);
  try {
    closed_mesh(v, 0.0, Method::mc);
    FAIL() << "mc was closed";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.context(), "--closed");
  }
}

TEST(Closed, MovedVerticesAreRefused) {
  const Volume v = testing::white_noise(4);
  for (int variant = 0; variant < 2; ++variant) {
    ExtractOptions o;
    o.closed = true;
    if (variant == 0) o.smooth = 3;
    else o.interpolant = Interpolant::smoothstep;
    try {
      (void)extract(v, 0.0, o);
      FAIL() << "a moved mesh was closed (variant " << variant << ")";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::usage);
      EXPECT_EQ(e.context(), "--closed");
      EXPECT_NE(std::string(e.what()).find("--smooth and --interpolant cannot be combined"), std::string::npos) << e.what();
    }
  }
}

// The Euler characteristic of the black samples' cubical complex (vertices, edges, squares,
// cubes whose corners are all black): where no cell is ambiguous it is that of the trilinear
// solid, and a closed surface has twice its solid's.
std::int64_t black_complex_euler(const Volume& v, double iso) {
  const Index3 n = v.dims();
  auto black = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return v.value(i, j, k) >= iso; };
  std::int64_t chi = 0;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i)
        for (int dx = 0; dx < 2; ++dx)
          for (int dy = 0; dy < 2; ++dy)
            for (int dz = 0; dz < 2; ++dz) {
              if (i + dx >= n[0] || j + dy >= n[1] || k + dz >= n[2]) continue;
              bool all = true;
              for (int c = 0; c < 8 && all; ++c)
                if ((c & 1) <= dx && ((c >> 1) & 1) <= dy && ((c >> 2) & 1) <= dz)
                  all = black(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
              if (all) chi += (dx + dy + dz) % 2 == 0 ? 1 : -1;
            }
  return chi;
}

TEST(Closed, GyroidSolidsInABoxHaveTheGenusOfTheirSamples) {
  for (const auto& [n, periods] : {std::pair<std::int64_t, double>{40, 1.0}, {40, 0.75}}) {
    const Volume v = testing::gyroid(n, periods);
    ExtractStats stats;
    ExtractOptions o;
    o.closed = true;
    const Mesh m = extract(v, 0.3, o, &stats);
    ASSERT_EQ(stats.ambiguous_cells, 0u) << "the comparison needs a field without ambiguous cells";
    const MeshMeasures mm = measure_mesh(m);
    ASSERT_TRUE(mm.closed);
    std::int64_t chi = 0, genus_sum = 0;
    for (const ComponentMeasures& c : mm.components) {
      chi += c.euler;
      ASSERT_TRUE(c.genus);
      genus_sum += *c.genus;
    }
    EXPECT_EQ(chi, 2 * black_complex_euler(v, 0.3)) << periods;
    std::printf("gyroid %g periods: %zu components, genus %lld in all\n", periods, mm.components.size(),
                static_cast<long long>(genus_sum));
    EXPECT_GT(genus_sum, 0);
  }
}

}  // namespace
}  // namespace saddle

// Whole volumes: every method on smooth, noisy, tied and anisotropic data. `saddle` and
// `greedy` must be watertight inside the box, manifold, oriented and welded with no
// degenerate triangles; `mc` is allowed cracks, and a test shows where they appear.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <random>

#include "hygiene.hpp"
#include "mesh_topology.hpp"
#include "saddle/extract.hpp"
#include "saddle/error.hpp"
#include "volumes.hpp"

namespace saddle {
namespace {

using testing::check_hygiene;

void expect_clean(const Mesh& m, const Volume& v, const std::string& what) {
  const auto h = check_hygiene(m, v);
  EXPECT_EQ(h.interior_open_edges, 0u) << what;
  EXPECT_EQ(h.non_manifold_edges, 0u) << what;
  EXPECT_EQ(h.misoriented_edges, 0u) << what;
  EXPECT_EQ(h.non_manifold_vertices, 0u) << what;
  EXPECT_EQ(h.repeated_index, 0u) << what;
  EXPECT_EQ(h.zero_area, 0u) << what;
  EXPECT_EQ(h.duplicate_positions, 0u) << what;
  EXPECT_EQ(h.unused_vertices, 0u) << what;
}

struct Case {
  std::string name;
  Volume volume;
  std::vector<double> isos;
};

std::vector<Case> volumes() {
  std::vector<Case> out;
  out.push_back({"white noise 64", testing::white_noise(64), {0.0, 0.3, -0.5}});
  out.push_back({"smoothed noise 64", testing::smoothed_noise(64), {0.0, 0.05}});
  out.push_back({"gyroid 64", testing::gyroid(64), {0.0, 0.7}});
  out.push_back({"sphere 48", testing::sphere(48, 17.3), {0.0}});
  out.push_back({"marschner-lobb 41", testing::marschner_lobb(41), {0.5}});
  // Integer data with integer thresholds: ties everywhere.
  std::mt19937 rng(7);
  out.push_back({"uint8 ties 40", testing::make_volume({40, 40, 40}, ScalarType::u8, [&](auto, auto, auto) { return double(rng() % 5); }),
                 {1.0, 2.0, 3.0}});
  out.push_back({"int16 smooth ties 48", testing::make_volume({48, 48, 48}, ScalarType::i16, [&](auto x, auto y, auto z) {
                   return std::round(4 * std::sin(0.4 * double(x)) + 4 * std::cos(0.3 * double(y)) + 2 * std::sin(0.5 * double(z)));
                 }),
                 {0.0, 2.0, -3.0}});
  Volume torus = testing::torus_anisotropic();
  out.push_back({"torus anisotropic", std::move(torus), {0.0, 2.5}});
  return out;
}

TEST(Volumes, SaddleAndGreedyAreWatertightManifoldOrientedWelded) {
  for (const auto& c : volumes())
    for (double iso : c.isos)
      for (Method m : {Method::saddle, Method::greedy}) {
        ExtractOptions o;
        o.method = m;
        ExtractStats st;
        const Mesh mesh = extract(c.volume, iso, o, &st);
        const std::string what = fmt::format("{} iso {} method {}", c.name, iso, method_name(m));
        EXPECT_GT(mesh.triangle_count(), 0u) << what;
        expect_clean(mesh, c.volume, what);
        // O(M): a bounded number of triangles per crossed cell.
        EXPECT_LE(st.max_triangles_per_cell, 24u) << what;
        EXPECT_LE(mesh.triangle_count(), 24u * st.crossed_cells) << what;
      }
}

TEST(Volumes, ClassicMarchingCubesCracksOnAmbiguousFacesOnly) {
  // On white noise the minority rule of classic MC disagrees across faces whose two cells
  // have different majorities: open edges appear inside the box, and only there.
  const Volume v = testing::white_noise(32, 11);
  ExtractOptions o;
  o.method = Method::mc;
  const Mesh m = extract(v, 0.0, o);
  const auto h = check_hygiene(m, v);
  EXPECT_GT(h.interior_open_edges, 0u);
  EXPECT_EQ(h.non_manifold_edges, 0u);
  // A smooth surface with no ambiguous faces has no cracks even with mc.
  const Volume s = testing::sphere(40, 13.7);
  const auto hs = check_hygiene(extract(s, 0.0, o), s);
  EXPECT_EQ(hs.interior_open_edges, 0u);
}

TEST(Volumes, SameMeshForAnyThreadCount) {
  for (const auto& c : volumes()) {
    ExtractOptions o;
    o.normals = true;
    o.threads = 1;
    const Mesh ref = extract(c.volume, c.isos[0], o);
    for (int threads : {2, 3, 8}) {
      o.threads = threads;
      const Mesh m = extract(c.volume, c.isos[0], o);
      ASSERT_EQ(m.positions, ref.positions) << c.name << " threads " << threads;
      ASSERT_EQ(m.normals, ref.normals) << c.name << " threads " << threads;
      ASSERT_EQ(m.triangles, ref.triangles) << c.name << " threads " << threads;
    }
  }
}

TEST(Volumes, NormalsFollowTheWorldGradientUnderAnisotropicSpacing) {
  // Field linear in world coordinates: f = 2X - Y + 3Z; the world gradient is (2,-1,3) and
  // the normal must point against it, whatever the spacing.
  Volume v = testing::make_volume({20, 20, 20}, ScalarType::f64, [](auto x, auto y, auto z) {
    return 2.0 * (double(x) * 0.5) - 1.0 * (double(y) * 3.0) + 3.0 * (double(z) * 1.25);
  });
  v.set_spacing({0.5, 3.0, 1.25});
  ExtractOptions o;
  o.normals = true;
  const Mesh m = extract(v, 10.0, o);
  ASSERT_GT(m.vertex_count(), 0u);
  const double len = std::sqrt(4.0 + 1.0 + 9.0);
  for (const auto& n : m.normals) {
    EXPECT_NEAR(n[0], -2.0 / len, 1e-5);
    EXPECT_NEAR(n[1], 1.0 / len, 1e-5);
    EXPECT_NEAR(n[2], -3.0 / len, 1e-5);
  }
  o.flip = true;
  const Mesh f = extract(v, 10.0, o);
  EXPECT_NEAR(f.normals[0][0], 2.0 / len, 1e-5);
  // --flip reverses the winding too.
  ASSERT_EQ(f.triangles.size(), m.triangles.size());
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    EXPECT_EQ(f.triangles[i], (Triangle{m.triangles[i][0], m.triangles[i][2], m.triangles[i][1]}));
  // Triangle winding agrees with the normals.
  for (const auto& t : m.triangles) {
    const auto &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
    const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double w[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double nx = u[1] * w[2] - u[2] * w[1], ny = u[2] * w[0] - u[0] * w[2], nz = u[0] * w[1] - u[1] * w[0];
    EXPECT_LT(2.0 * nx - 1.0 * ny + 3.0 * nz, 0.0);
  }
}

TEST(Volumes, WorldCoordinatesAreOriginPlusIndexTimesSpacing) {
  Volume v = testing::sphere(16, 5.0);
  v.set_spacing({0.5, 2.0, 3.0});
  v.set_origin({10.0, -4.0, 7.0});
  const Mesh m = extract(v, 0.0);
  for (const auto& p : m.positions) {
    for (int a = 0; a < 3; ++a) {
      const double idx = (p[a] - v.origin()[a]) / v.spacing()[a];
      EXPECT_GE(idx, 0.0);
      EXPECT_LE(idx, 15.0);
    }
  }
}

TEST(Volumes, OctreeQueriesGiveTheSameMeshAsAPlainScan) {
  std::mt19937 rng(5);
  const Volume s = testing::smoothed_noise(48, 9);
  Extractor ex(s);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int i = 0; i < 12; ++i) {
    // Include thresholds equal to sample values.
    const double iso = i % 3 == 0 ? s.value(static_cast<std::uint64_t>(rng() % s.sample_count())) : u(rng);
    for (Method m : {Method::saddle, Method::mc}) {
      ExtractOptions o;
      o.method = m;
      ExtractStats a, b;
      const Mesh plain = extract(s, iso, o, &a);
      const Mesh fast = ex.extract(iso, o, &b);
      // Same triangles over the same vertex positions (vertex order may differ only by the
      // bricks skipped, which own no crossed edges: the orders are identical).
      ASSERT_EQ(plain.positions, fast.positions) << iso;
      ASSERT_EQ(plain.triangles, fast.triangles) << iso;
      EXPECT_LE(b.visited_bricks, a.visited_bricks);
      EXPECT_EQ(a.crossed_cells, b.crossed_cells);
    }
  }
}

TEST(Volumes, NonFiniteSamplesAndThresholdAreRejectedBeforeAnyWork) {
  Volume v = testing::sphere(8, 3.0);
  v.set_value(v.linear_index(3, 4, 5), std::nan(""));
  try {
    extract(v, 0.0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_NE(std::string(e.what()).find("i=3, j=4, k=5"), std::string::npos) << e.what();
  }
  const Volume ok = testing::sphere(8, 3.0);
  EXPECT_THROW(extract(ok, std::nan("")), Error);
  // Infinities of either sign and negative NaNs, in float64 too; the largest finite values pass.
  for (double bad : {HUGE_VAL, -HUGE_VAL, -std::nan("")}) {
    Volume d = testing::make_volume({6, 5, 4}, ScalarType::f64, [](auto, auto, auto) { return 1.0; });
    d.set_value(d.linear_index(5, 4, 3), bad);
    EXPECT_THROW(extract(d, 0.5), Error) << bad;
  }
  Volume big = testing::make_volume({6, 5, 4}, ScalarType::f32, [](auto x, auto, auto) {
    return x % 2 ? double(std::numeric_limits<float>::max()) : -double(std::numeric_limits<float>::max());
  });
  EXPECT_GT(extract(big, 0.0).triangle_count(), 0u);
}

}  // namespace
}  // namespace saddle

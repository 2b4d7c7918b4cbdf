// Constrained smoothing (ExtractOptions::smooth): every vertex stays on its carrier, the mesh
// keeps every topological check of saddle verify, and the staircase of a label map gets closer
// to the surface it was cut from.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"

namespace saddle {
namespace {

constexpr double kRadius = 16.3;
constexpr std::int64_t kN = 48;

// A 0/1 label map of a ball: the staircase case (iso 0.5).
Volume label_sphere(std::int64_t n = kN, double r = kRadius) {
  const double c = 0.5 * static_cast<double>(n - 1);
  return testing::make_volume({n, n, n}, ScalarType::u8, [&](auto x, auto y, auto z) {
    const double dx = static_cast<double>(x) - c, dy = static_cast<double>(y) - c, dz = static_cast<double>(z) - c;
    return dx * dx + dy * dy + dz * dz <= r * r ? 1.0 : 0.0;
  });
}

Mesh extract_index(const Volume& v, double iso, int smooth, int threads = 0, ExtractStats* stats = nullptr) {
  ExtractOptions o;
  o.frame = Frame::index;
  o.smooth = smooth;
  o.threads = threads;
  return extract(v, iso, o, stats);
}

VerifyReport verify_index(const Volume& v, double iso, const Mesh& m) {
  VerifyOptions o;
  o.frame = Frame::index;
  return verify_mesh(v, iso, m, o);
}

void expect_all_checks_pass(const VerifyReport& r) {
  for (const VerifyCheck& c : r.checks) EXPECT_TRUE(c.passed) << c.name << ": " << c.summary;
  EXPECT_TRUE(r.passed());
}

bool is_integer(float f) { return std::floor(f) == f; }

// The smoothed vertex v lies on the same carrier as the extracted one, at least the margin
// inside it (up to float rounding of the written coordinate).
void expect_on_carrier(const Vec3f& before, const Vec3f& after) {
  int integer_axes = 0;
  for (int a = 0; a < 3; ++a) integer_axes += is_integer(before[static_cast<std::size_t>(a)]);
  ASSERT_TRUE(integer_axes == 2 || integer_axes == 0) << "extracted vertex on no edge or cell";
  for (std::size_t a = 0; a < 3; ++a) {
    if (integer_axes == 2 && is_integer(before[a])) {
      EXPECT_EQ(after[a], before[a]) << "left its grid edge";
      continue;
    }
    const double lo = std::floor(static_cast<double>(before[a]));
    const double slack = 1e-5;
    EXPECT_GE(after[a], lo + kSmoothMargin - slack);
    EXPECT_LE(after[a], lo + 1.0 - kSmoothMargin + slack);
  }
}

// The figures of docs/algorithms.md ("Constrained smoothing"), computed as
// scripts/smoothing_figures.py computes them: the shapes are exact distance fields.
struct Shape {
  bool torus = false;
  double distance(const std::array<double, 3>& p) const {
    const double c = 0.5 * static_cast<double>(kN - 1);
    const double x = p[0] - c, y = p[1] - c, z = p[2] - c;
    if (!torus) return std::sqrt(x * x + y * y + z * z) - kRadius;
    const double ring = std::sqrt(x * x + y * y) - 13.0;
    return std::sqrt(ring * ring + z * z) - 5.2;
  }
  std::array<double, 3> normal(const std::array<double, 3>& p) const {
    const double c = 0.5 * static_cast<double>(kN - 1);
    std::array<double, 3> q{p[0] - c, p[1] - c, p[2] - c};
    if (torus) {
      const double ring = std::sqrt(q[0] * q[0] + q[1] * q[1]);
      q[0] -= q[0] * 13.0 / ring;
      q[1] -= q[1] * 13.0 / ring;
    }
    const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    return {q[0] / len, q[1] / len, q[2] / len};
  }
  Volume label_map() const {
    return testing::make_volume({kN, kN, kN}, ScalarType::u8, [&](auto x, auto y, auto z) {
      return distance({static_cast<double>(x), static_cast<double>(y), static_cast<double>(z)}) <= 0 ? 1.0 : 0.0;
    });
  }
};

struct Figures {
  double rms_distance = 0, max_distance = 0, rms_normal_deg = 0, mean_radius_ratio = 0, min_angle_p5_deg = 0;
};

Figures figures(const Shape& shape, const Mesh& m) {
  Figures f;
  double sum = 0;
  for (const Vec3f& p : m.positions) {
    const double d = shape.distance({p[0], p[1], p[2]});
    sum += d * d;
    f.max_distance = std::max(f.max_distance, std::abs(d));
  }
  f.rms_distance = std::sqrt(sum / static_cast<double>(m.vertex_count()));
  double angle_sum = 0, area_sum = 0, ratio_sum = 0;
  std::vector<double> min_angles;
  for (const Triangle& t : m.triangles) {
    std::array<double, 3> v[3];
    for (std::size_t k = 0; k < 3; ++k)
      for (std::size_t a = 0; a < 3; ++a) v[k][a] = m.positions[t[k]][a];
    auto sub = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
      return std::array<double, 3>{a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    };
    auto norm = [](const std::array<double, 3>& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); };
    const auto u = sub(v[1], v[0]), w = sub(v[2], v[0]);
    const std::array<double, 3> n{u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const double area = 0.5 * norm(n);
    const std::array<double, 3> centroid{(v[0][0] + v[1][0] + v[2][0]) / 3, (v[0][1] + v[1][1] + v[2][1]) / 3,
                                         (v[0][2] + v[1][2] + v[2][2]) / 3};
    const auto g = shape.normal(centroid);
    const double cosine = std::clamp((n[0] * g[0] + n[1] * g[1] + n[2] * g[2]) / (2 * area), -1.0, 1.0);
    const double angle = std::acos(cosine) * 180.0 / M_PI;
    angle_sum += area * angle * angle;
    area_sum += area;
    const double la = norm(sub(v[1], v[2])), lb = norm(sub(v[2], v[0])), lc = norm(sub(v[0], v[1]));
    const double s = (la + lb + lc) / 2, inradius = area / s, circumradius = la * lb * lc / (4 * area);
    ratio_sum += 2 * inradius / circumradius;
    auto corner = [](double x, double y, double z) {
      return std::acos(std::clamp((y * y + z * z - x * x) / (2 * y * z), -1.0, 1.0)) * 180.0 / M_PI;
    };
    min_angles.push_back(std::min({corner(la, lb, lc), corner(lb, lc, la), corner(lc, la, lb)}));
  }
  f.rms_normal_deg = std::sqrt(angle_sum / area_sum);
  f.mean_radius_ratio = ratio_sum / static_cast<double>(m.triangle_count());
  // numpy's default percentile: linear between the closest ranks.
  std::sort(min_angles.begin(), min_angles.end());
  const double rank = 0.05 * static_cast<double>(min_angles.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const double frac = rank - static_cast<double>(lo);
  f.min_angle_p5_deg = min_angles[lo] + frac * (min_angles[std::min(lo + 1, min_angles.size() - 1)] - min_angles[lo]);
  return f;
}

TEST(Smooth, LabelMapMeshPassesEveryVerifyCheckAndReportsItsDisplacement) {
  const Volume v = Shape{}.label_map();
  const VerifyReport before = verify_index(v, 0.5, extract_index(v, 0.5, 0));
  expect_all_checks_pass(before);
  EXPECT_EQ(before.max_displacement, 0.0);  // binary samples: every crossing at the midpoint
  const Mesh m = extract_index(v, 0.5, 10);
  const VerifyReport r = verify_index(v, 0.5, m);
  expect_all_checks_pass(r);
  EXPECT_GT(r.max_displacement, 0.2);
  EXPECT_LT(r.max_displacement, 0.5);
  EXPECT_NE(r.find("geometry")->summary.find("largest vertex displacement"), std::string::npos);
}

TEST(Smooth, EveryVertexStaysOnItsEdgeOrInItsCellWithTheSameTriangles) {
  // White noise: ambiguous cells, interior vertices, re-embedded cells.
  const Volume v = testing::white_noise(14, 5);
  const Mesh plain = extract_index(v, 0.0, 0);
  const Mesh m = extract_index(v, 0.0, 8);
  ASSERT_EQ(m.vertex_count(), plain.vertex_count());
  ASSERT_EQ(m.triangle_count(), plain.triangle_count());
  EXPECT_TRUE(std::equal(m.triangles.begin(), m.triangles.end(), plain.triangles.begin()));
  std::size_t moved = 0, interior = 0;
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    expect_on_carrier(plain.positions[i], m.positions[i]);
    moved += m.positions[i] != plain.positions[i];
    interior += !is_integer(plain.positions[i][0]) && !is_integer(plain.positions[i][1]) &&
                !is_integer(plain.positions[i][2]);
  }
  EXPECT_GT(interior, 0u);
  EXPECT_GT(moved, m.vertex_count() / 2);
}

TEST(Smooth, NoiseMeshesKeepEveryCheckIncludingEmbedding) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const Volume v = testing::white_noise(16, seed);
    ExtractStats stats;
    const Mesh m = extract_index(v, 0.0, 10, 0, &stats);
    const VerifyReport r = verify_index(v, 0.0, m);
    expect_all_checks_pass(r);
    EXPECT_EQ(r.intersecting_pair_count, 0u);
    EXPECT_GT(r.max_displacement, 0.0);
    EXPECT_LT(stats.held_vertices, m.vertex_count());
  }
  const Volume g = testing::gyroid(24);
  expect_all_checks_pass(verify_index(g, 0.0, extract_index(g, 0.0, 10)));
}

TEST(Smooth, BackedOffMovesLeaveCellsEmbedded) {
  // Enough noise cells that some Taubin moves would fold a cell: they are held, and the mesh
  // stays embedded.
  const Volume v = testing::white_noise(24, 11);
  ExtractStats stats;
  const Mesh m = extract_index(v, 0.0, 20, 0, &stats);
  EXPECT_GT(stats.held_vertices, 0u);
  const VerifyReport r = verify_index(v, 0.0, m);
  EXPECT_EQ(r.intersecting_pair_count, 0u);
  expect_all_checks_pass(r);
}

TEST(Smooth, SameBytesForAnyThreadCountAndForTheExtractor) {
  const Volume v = testing::white_noise(20, 7);
  const Mesh one = extract_index(v, 0.1, 6, 1);
  const Mesh all = extract_index(v, 0.1, 6, 0);
  ASSERT_EQ(one.vertex_count(), all.vertex_count());
  EXPECT_EQ(std::memcmp(one.positions.data(), all.positions.data(), one.vertex_count() * sizeof(Vec3f)), 0);
  EXPECT_TRUE(std::equal(one.triangles.begin(), one.triangles.end(), all.triangles.begin()));
  ExtractOptions o;
  o.frame = Frame::index;
  o.smooth = 6;
  const Extractor ex(v, 1);
  const Mesh via = ex.extract(0.1, o);
  ASSERT_EQ(via.vertex_count(), one.vertex_count());
  EXPECT_EQ(std::memcmp(via.positions.data(), one.positions.data(), one.vertex_count() * sizeof(Vec3f)), 0);
}

TEST(Smooth, StaircaseOfAVoxelisedSphereGetsCloserToTheSphere) {
  // The table of docs/algorithms.md, "Constrained smoothing", to its printed digits.
  struct Row {
    bool torus;
    int smooth;
    Figures expected;
  };
  const Row rows[] = {
      {false, 0, {0.199, 0.448, 22.2, 0.799, 30.0}}, {false, 10, {0.144, 0.378, 14.3, 0.775, 25.3}},
      {false, 40, {0.138, 0.409, 13.5, 0.772, 24.6}}, {true, 0, {0.193, 0.427, 21.0, 0.803, 30.0}},
      {true, 10, {0.135, 0.330, 13.5, 0.780, 25.0}},  {true, 40, {0.125, 0.376, 12.6, 0.776, 24.1}},
  };
  for (const Row& row : rows) {
    const Shape shape{row.torus};
    const Volume v = shape.label_map();
    ExtractStats stats;
    const Figures f = figures(shape, extract_index(v, 0.5, row.smooth, 0, &stats));
    SCOPED_TRACE(::testing::Message() << (row.torus ? "torus" : "sphere") << " --smooth " << row.smooth);
    EXPECT_EQ(stats.held_vertices, 0u);
    EXPECT_NEAR(f.rms_distance, row.expected.rms_distance, 0.0005);
    EXPECT_NEAR(f.max_distance, row.expected.max_distance, 0.0005);
    EXPECT_NEAR(f.rms_normal_deg, row.expected.rms_normal_deg, 0.05);
    EXPECT_NEAR(f.mean_radius_ratio, row.expected.mean_radius_ratio, 0.0005);
    EXPECT_NEAR(f.min_angle_p5_deg, row.expected.min_angle_p5_deg, 0.05);
  }
}

TEST(Smooth, NormalsAreTheAreaWeightedTriangleNormals) {
  const Volume v = label_sphere(20, 6.2);
  ExtractOptions o;
  o.smooth = 4;
  o.normals = true;
  o.values = true;
  const Mesh m = extract(v, 0.5, o);
  ASSERT_TRUE(m.has_normals());
  std::vector<std::array<double, 3>> sum(m.vertex_count(), {0, 0, 0});
  for (const Triangle& t : m.triangles) {
    const auto& a = m.positions[t[0]];
    const auto& b = m.positions[t[1]];
    const auto& c = m.positions[t[2]];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    for (std::uint32_t i : t)
      for (int k = 0; k < 3; ++k) sum[i][static_cast<std::size_t>(k)] += n[k];
  }
  const double c = 9.5;
  for (std::size_t i = 0; i < m.vertex_count(); ++i) {
    const double len = std::hypot(sum[i][0], sum[i][1], sum[i][2]);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(m.normals[i][k], sum[i][k] / len, 1e-6);
    // Toward decreasing values: outward from the ball.
    const auto& p = m.positions[i];
    EXPECT_GT(m.normals[i][0] * (p[0] - c) + m.normals[i][1] * (p[1] - c) + m.normals[i][2] * (p[2] - c), 0.0);
    // Values: the interpolant at the moved vertex, 0 < F < 1 on an edge from 1 to 0.
    EXPECT_GT(m.values[i], 0.0f);
    EXPECT_LT(m.values[i], 1.0f);
  }
}

TEST(Smooth, WorldFrameWithSpacingAndDirectionKeepsEveryCheck) {
  Volume v = testing::smoothed_noise(18, 4);
  v.set_spacing({0.5, 1.0, 2.5});
  v.set_direction({0, -1, 0, 1, 0, 0, 0, 0, -1});  // a rotation with a mirror
  ExtractOptions o;
  o.smooth = 8;
  const Mesh m = extract(v, 0.0, o);
  VerifyOptions vo;
  expect_all_checks_pass(verify_mesh(v, 0.0, m, vo));
}

TEST(Smooth, ProgressIsMonotoneAndEndsAtOne) {
  const Volume v = label_sphere(16, 5.0);
  std::vector<double> seen;
  ExtractOptions o;
  o.smooth = 3;
  o.progress = [&](double f) { seen.push_back(f); };
  (void)extract(v, 0.5, o);
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 1.0);
  EXPECT_GT(std::count_if(seen.begin(), seen.end(), [](double f) { return f > 0.5 && f < 1.0; }), 0);
}

TEST(Smooth, NegativeIterationCountIsAUsageError) {
  const Volume v = label_sphere(8, 2.5);
  ExtractOptions o;
  o.smooth = -1;
  try {
    (void)extract(v, 0.5, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.context(), "smooth");
    EXPECT_EQ(e.problem(), "-1 smoothing iterations: the count must be >= 0");
  }
}

TEST(Smooth, VerifyFailsGeometryBeyondAGivenDisplacement) {
  const Volume v = label_sphere(24, 8.3);
  const Mesh m = extract_index(v, 0.5, 10);
  VerifyOptions o;
  o.frame = Frame::index;
  o.max_displacement = 0.01;
  const VerifyReport r = verify_mesh(v, 0.5, m, o);
  EXPECT_FALSE(r.find("geometry")->passed);
  EXPECT_TRUE(r.find("topology")->passed);
  EXPECT_NE(r.find("geometry")->summary.find("vertices beyond 0.01"), std::string::npos);
  o.max_displacement = r.max_displacement;
  EXPECT_TRUE(verify_mesh(v, 0.5, m, o).find("geometry")->passed);
}

}  // namespace
}  // namespace saddle

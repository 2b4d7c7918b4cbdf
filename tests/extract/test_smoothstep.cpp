// Vertex placement on the smoothstep trimonotonic interpolant (ExtractOptions::interpolant):
// the same triangles as the trilinear mesh, every vertex on G = F(w(x), w(y), w(z)), checked
// against a root finder written here (bisection, nothing shared with the library).
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"

namespace saddle {
namespace {

double smoothstep(double u) { return u * u * (3.0 - 2.0 * u); }

// The x in [0, 1] where f0 + w(x) (f1 - f0) = t, by bisection (f0 >= t > f1 or the reverse).
double bisect_edge(double f0, double f1, double t) {
  double lo = 0.0, hi = 1.0;
  const bool black0 = f0 >= t;
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    const bool black = f0 + smoothstep(mid) * (f1 - f0) >= t;
    (black == black0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// G at index point p, in the cell `cell`.
double trimonotonic(const Volume& v, const Index3& cell, const Vec3f& p) {
  double w[3];
  for (std::size_t a = 0; a < 3; ++a) w[a] = smoothstep(static_cast<double>(p[a]) - static_cast<double>(cell[a]));
  double f = 0.0;
  for (int n = 0; n < 8; ++n) {
    const int x = n & 1, y = (n >> 1) & 1, z = (n >> 2) & 1;
    f += v.value(cell[0] + x, cell[1] + y, cell[2] + z) * (x ? w[0] : 1 - w[0]) * (y ? w[1] : 1 - w[1]) *
         (z ? w[2] : 1 - w[2]);
  }
  return f;
}

Mesh extract_with(const Volume& v, double iso, Interpolant i, ExtractStats* stats = nullptr, int smooth = 0) {
  ExtractOptions o;
  o.frame = Frame::index;  // coordinates below 8: float32 keeps them to 4.8e-7
  o.interpolant = i;
  o.smooth = smooth;
  return extract(v, iso, o, stats);
}

struct Counts {
  std::size_t edge = 0, interior = 0, at_margin = 0;
};

// Every vertex of `m` on the smoothstep surface of `v` at `iso`.
Counts expect_on_smoothstep_surface(const Volume& v, double iso, const Mesh& m) {
  Counts n;
  double range = 0.0;
  for (std::uint64_t i = 0; i < static_cast<std::uint64_t>(v.sample_count()); ++i)
    range = std::max(range, std::abs(v.value(i) - iso));
  for (const Vec3f& p : m.positions) {
    int axis = -1, integer = 0;
    for (int a = 0; a < 3; ++a) {
      if (std::floor(p[static_cast<std::size_t>(a)]) == p[static_cast<std::size_t>(a)]) ++integer;
      else axis = a;
    }
    Index3 lo{};
    for (std::size_t a = 0; a < 3; ++a) lo[a] = static_cast<std::int64_t>(std::floor(p[a]));
    if (integer == 2) {
      ++n.edge;
      Index3 hi = lo;
      hi[static_cast<std::size_t>(axis)] += 1;
      const double x = bisect_edge(v.value(lo[0], lo[1], lo[2]), v.value(hi[0], hi[1], hi[2]), iso);
      const double expected = std::clamp(x, kSmoothMargin, 1.0 - kSmoothMargin);
      EXPECT_NEAR(static_cast<double>(p[static_cast<std::size_t>(axis)]) - static_cast<double>(lo[static_cast<std::size_t>(axis)]),
                  expected, 1e-6);
    } else {
      EXPECT_EQ(integer, 0) << "a vertex on a cell face";
      ++n.interior;
      // Unless held the margin off a face (where the surface may leave the cell's inner box),
      // G vanishes at the vertex up to the float32 rounding of its coordinates.
      bool at_margin = false;
      for (std::size_t a = 0; a < 3; ++a) {
        const double local = static_cast<double>(p[a]) - static_cast<double>(lo[a]);
        at_margin = at_margin || std::abs(local - kSmoothMargin) < 1e-6 || std::abs(local - (1 - kSmoothMargin)) < 1e-6;
      }
      n.at_margin += at_margin;
      if (!at_margin) {
        EXPECT_NEAR(trimonotonic(v, lo, p), iso, 1e-5 * range) << p[0] << " " << p[1] << " " << p[2];
      }
    }
  }
  return n;
}

TEST(Smoothstep, EdgeAndInteriorVerticesLieOnTheTrimonotonicSurface) {
  Counts total;
  for (std::uint32_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const Volume v = testing::white_noise(8, seed);
    ExtractStats stats;
    const Mesh m = extract_with(v, 0.05, Interpolant::smoothstep, &stats);
    EXPECT_EQ(stats.held_vertices, 0u);
    const Counts c = expect_on_smoothstep_surface(v, 0.05, m);
    total.edge += c.edge;
    total.interior += c.interior;
    total.at_margin += c.at_margin;
  }
  EXPECT_GT(total.edge, 1000u);
  EXPECT_GT(total.interior, 20u);
  EXPECT_LT(total.at_margin, total.interior / 10);
}

TEST(Smoothstep, SameTrianglesAsTheTrilinearMeshAndEveryVerifyCheckPasses) {
  for (const Volume& v : {testing::white_noise(12, 9), testing::gyroid(20), testing::sphere(16, 5.5)}) {
    const Mesh tri = extract_with(v, 0.0, Interpolant::trilinear);
    const Mesh ss = extract_with(v, 0.0, Interpolant::smoothstep);
    ASSERT_EQ(ss.vertex_count(), tri.vertex_count());
    ASSERT_EQ(ss.triangle_count(), tri.triangle_count());
    EXPECT_TRUE(std::equal(ss.triangles.begin(), ss.triangles.end(), tri.triangles.begin()));
    VerifyOptions o;
    o.frame = Frame::index;
    const VerifyReport r = verify_mesh(v, 0.0, ss, o);
    for (const VerifyCheck& c : r.checks) EXPECT_TRUE(c.passed) << c.name << ": " << c.summary;
    EXPECT_GT(r.max_displacement, 0.0);  // the vertices are off the trilinear surface
  }
}

TEST(Smoothstep, ValuesAreTheInterpolantAtTheVertexAndEqualTheThreshold) {
  const Volume v = testing::white_noise(8, 3);
  ExtractOptions o;
  o.frame = Frame::index;
  o.interpolant = Interpolant::smoothstep;
  o.values = true;
  const Mesh m = extract(v, 0.05, o);
  std::size_t unclamped = 0;
  for (std::size_t i = 0; i < m.vertex_count(); ++i)
    if (std::abs(m.values[i] - 0.05f) < 1e-5f) ++unclamped;
  // All but the vertices clamped off a sample by the margin.
  EXPECT_GT(unclamped, m.vertex_count() * 9 / 10);
}

TEST(Smoothstep, CombinesWithSmoothing) {
  const Volume v = testing::white_noise(12, 4);
  const Mesh m = extract_with(v, 0.0, Interpolant::smoothstep, nullptr, 5);
  VerifyOptions o;
  o.frame = Frame::index;
  const VerifyReport r = verify_mesh(v, 0.0, m, o);
  for (const VerifyCheck& c : r.checks) EXPECT_TRUE(c.passed) << c.name << ": " << c.summary;
}

TEST(Smoothstep, NamesRoundTrip) {
  for (Interpolant i : {Interpolant::trilinear, Interpolant::smoothstep})
    EXPECT_EQ(parse_interpolant(interpolant_name(i)), i);
  EXPECT_EQ(interpolant_name(Interpolant::smoothstep), "smoothstep");
  EXPECT_FALSE(parse_interpolant("cubic").has_value());
}

}  // namespace
}  // namespace saddle

// Vertices of one cell stay apart (docs/algorithms.md, "it is welded"): no two vertices of a
// cell are within `saddle verify`'s weld tolerance (2 units in the last place of every float32
// coordinate), and no two interior vertices of a cell are closer than
// topology::kInteriorSeparation along every axis in index space. Far from the origin float32
// has few values per cell, so two interior vertices that Newton steps bring within 5e-4 cells
// of each other become one position there (at origin 0 the same two points are thousands of
// units in the last place apart). Covers the cell where that was seen and white noise at far
// origins.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "topology/embed.hpp"

namespace saddle {
namespace {

// float -> integer in float order (as verify's welding compares positions).
std::int64_t ordered_bits(float f) {
  const auto u = std::bit_cast<std::int32_t>(f == 0.0f ? 0.0f : f);
  return u >= 0 ? static_cast<std::int64_t>(u) : -static_cast<std::int64_t>(u & 0x7fffffff);
}

struct Separation {
  std::uint64_t welded_pairs = 0;      // vertices of one cell within 2 ulps in x, y and z
  std::uint64_t close_interior = 0;    // interior vertices of one cell closer than the bound
  double min_interior = 1.0;           // least Chebyshev distance of two interior vertices of a cell
  std::uint64_t interior_vertices = 0;
  std::string first;
};

// Every pair of vertices used by the triangles of one cell (the cell holding the triangle's
// centroid), compared in float32 as written and, for interior vertices (no coordinate on a
// grid plane), in index space.
Separation separation(const Mesh& m, const Vec3d& origin, const Vec3d& spacing) {
  auto index = [&](std::uint32_t v, int a) {
    return (static_cast<double>(m.positions[v][static_cast<std::size_t>(a)]) - origin[static_cast<std::size_t>(a)]) /
           spacing[static_cast<std::size_t>(a)];
  };
  std::map<std::array<std::int64_t, 3>, std::set<std::uint32_t>> cells;
  for (const Triangle& t : m.triangles) {
    std::array<std::int64_t, 3> c{};
    for (int a = 0; a < 3; ++a)
      c[static_cast<std::size_t>(a)] =
          static_cast<std::int64_t>(std::floor((index(t[0], a) + index(t[1], a) + index(t[2], a)) / 3.0));
    cells[c].insert(t.begin(), t.end());
  }
  Separation s;
  auto interior = [&](std::uint32_t v) {
    for (int a = 0; a < 3; ++a) {
      const double x = index(v, a);
      if (std::abs(x - std::round(x)) < 1.0 / 512.0) return false;
    }
    return true;
  };
  for (const auto& [cell, set] : cells) {
    const std::vector<std::uint32_t> vs(set.begin(), set.end());
    for (std::size_t a = 0; a < vs.size(); ++a)
      for (std::size_t b = 0; b < a; ++b) {
        const Vec3f& p = m.positions[vs[a]];
        const Vec3f& q = m.positions[vs[b]];
        bool welded = true;
        for (std::size_t k = 0; k < 3; ++k) welded &= std::abs(ordered_bits(p[k]) - ordered_bits(q[k])) <= 2;
        s.welded_pairs += welded;
        if (welded && s.first.empty())
          s.first = fmt::format("cell ({}, {}, {}) vertices {} and {}", cell[0], cell[1], cell[2], vs[a], vs[b]);
        if (!interior(vs[a]) || !interior(vs[b])) continue;
        double d = 0;
        for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(index(vs[a], k) - index(vs[b], k)));
        s.min_interior = std::min(s.min_interior, d);
        // The bound holds in double before the float32 conversion, which moves each
        // coordinate by at most half a unit in the last place.
        const double ulp = std::ldexp(1.0, std::ilogb(std::abs(p[0]) + std::abs(p[1]) + std::abs(p[2]) + 1.0) - 23);
        if (d < topology::kInteriorSeparation - ulp / std::min({spacing[0], spacing[1], spacing[2]})) {
          ++s.close_interior;
          if (s.first.empty())
            s.first = fmt::format("cell ({}, {}, {}) interior vertices {} and {} at {}", cell[0], cell[1], cell[2], vs[a],
                                  vs[b], d);
        }
      }
    for (std::uint32_t v : vs) s.interior_vertices += interior(v);
  }
  return s;
}

const VerifyCheck& check(const VerifyReport& r, const std::string& name) {
  for (const VerifyCheck& c : r.checks)
    if (c.name == name) return c;
  ADD_FAILURE() << "no check " << name;
  return r.checks.front();
}

// The cell: its eight float32 values (x fastest) from white noise
// (numpy default_rng(7).random((30, 30, 30), dtype=float32), cell (2, 23, 4)), threshold 0.5.
// A tube whose loop passes within 1/256 of the corner at 0.50078: two ring vertices started
// from the loop vertices on its two edges ended 5e-4 cells apart, one float32 position at
// 2600 (verify: 1 duplicate vertex, 2 triangles collapsed by welding).
Volume issue_cell(const Vec3d& origin) {
  const std::array<float, 8> v{0.17751145362854004f, 0.753411591053009f, 0.5007756352424622f, 0.1247742772102356f,
                               0.6009284853935242f,  0.4022088646888733f, 0.9773727655410767f, 0.4644332528114319f};
  Volume vol({2, 2, 2}, ScalarType::f32);
  for (std::size_t n = 0; n < 8; ++n) vol.set_value(n, static_cast<double>(v[n]));
  vol.set_origin(origin);
  return vol;
}

TEST(Separation, TheCellOfTheIssueKeepsItsInteriorVerticesApart) {
  for (const Vec3d origin : {Vec3d{2602, 2623, 2604}, Vec3d{0, 0, 0}, Vec3d{1e4, 1e4, 1e4}}) {
    const Volume v = issue_cell(origin);
    ExtractOptions o;
    o.threads = 1;
    const Mesh m = extract(v, 0.5, o);
    const VerifyReport r = verify_mesh(v, 0.5, m, VerifyOptions{});
    EXPECT_TRUE(check(r, "welded").passed) << r.text();
    EXPECT_TRUE(check(r, "degenerate_triangles").passed) << r.text();
    EXPECT_TRUE(r.passed()) << r.text();
    const Separation s = separation(m, origin, {1, 1, 1});
    EXPECT_GE(s.interior_vertices, 2u);  // a tube with a ring: the case the bound is for
    EXPECT_EQ(s.welded_pairs, 0u) << s.first;
    EXPECT_EQ(s.close_interior, 0u) << s.first;
    if (origin[0] == 0) {
      EXPECT_GE(s.min_interior, topology::kInteriorSeparation);
    }
  }
}

// Random cells of every colouring, a quarter of their corners within 1e-3 of the threshold
// (loops that pass next to a sample, as in the cell above): interior vertices of one cell keep
// the bound (at origin 0, where float32 rounding is far below it), and verify's checks pass.
TEST(Separation, RandomCellsWithCornersNearTheThreshold) {
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uint64_t close = 0, with_two = 0, unverified = 0;
  std::string first;
  for (unsigned c = 0; c < 256; ++c)
    for (int r = 0; r < 400; ++r) {
      Volume vol({2, 2, 2}, ScalarType::f64);
      std::array<double, 8> v{};
      for (int n = 0; n < 8; ++n) {
        const double x = u(rng);
        const double scale = rng() % 4 == 0 ? 1e-3 : 1.0;
        v[static_cast<std::size_t>(n)] = ((c >> n) & 1u) ? scale * x : -scale * (x + 1e-9);
        vol.set_value(static_cast<std::uint64_t>(n), v[static_cast<std::size_t>(n)]);
      }
      ExtractOptions o;
      o.threads = 1;
      const Mesh m = extract(vol, 0.0, o);
      const Separation s = separation(m, {0, 0, 0}, {1, 1, 1});
      with_two += s.min_interior < 1.0;
      close += s.close_interior > 0 || s.welded_pairs > 0 || s.min_interior < topology::kInteriorSeparation;
      if (s.min_interior < topology::kInteriorSeparation && first.empty())
        first = fmt::format("values {}: {} {}", fmt::join(v, " "), s.min_interior, s.first);
      // verify on every 8th cell (it costs more than the extraction)
      // (normals, an area fraction over the mesh, says little of one cell this flat)
      if (r % 8 == 0) {
        const VerifyReport rep = verify_mesh(vol, 0.0, m, VerifyOptions{});
        bool ok = true;
        for (const VerifyCheck& k : rep.checks) ok &= k.passed || k.name == "normals";
        if (!ok && unverified++ == 0) std::cout << fmt::format("values {}\n", fmt::join(v, " ")) << rep.text();
      }
    }
  std::cout << fmt::format("near-threshold cells: {} of {} with two interior vertices or more closer than the bound\n",
                           close, with_two);
  EXPECT_GT(with_two, 1000u);
  EXPECT_EQ(close, 0u) << first;
  EXPECT_EQ(unverified, 0u);
}

// White noise in [0, 1) from a fixed generator (mt19937, 24 bits per value).
Volume noise(std::uint32_t seed, std::int64_t n) {
  std::mt19937 rng(seed);
  Volume v({n, n, n}, ScalarType::f32);
  for (std::uint64_t i = 0; i < static_cast<std::uint64_t>(n * n * n); ++i)
    v.set_value(i, static_cast<double>(rng() >> 8) * 0x1p-24);
  return v;
}

// 200 small white-noise volumes far from the origin (2600 and 1e4 with spacing 1, 1e5 with
// spacing 10, where spacing/256 is still above the float32 resolution): every verify check
// passes and no two vertices of a cell are near-coincident. Before interior vertices were
// kept apart 18 of these 200 volumes had two interior vertices of a cell closer than the
// bound, and 1 of them failed `welded` and `degenerate_triangles`.
TEST(Separation, WhiteNoiseFarFromTheOrigin) {
  int failed = 0, unverified = 0, close = 0;
  std::uint64_t interior = 0;
  double least = 1.0;
  for (std::uint32_t seed = 0; seed < 200; ++seed) {
    const std::int64_t n = 6 + seed % 15;
    Volume v = noise(seed, n);
    const double origin = seed % 3 == 0 ? 2600.0 : seed % 3 == 1 ? 1e4 : 1e5;
    const double spacing = seed % 3 == 2 ? 10.0 : 1.0;
    v.set_origin({origin, origin, origin});
    v.set_spacing({spacing, spacing, spacing});
    ExtractOptions o;
    o.threads = 1;
    const Mesh m = extract(v, 0.5, o);
    const VerifyReport r = verify_mesh(v, 0.5, m, VerifyOptions{});
    const Separation s = separation(m, {origin, origin, origin}, {spacing, spacing, spacing});
    interior += s.interior_vertices;
    least = std::min(least, s.min_interior);
    const bool ok = r.passed() && s.welded_pairs == 0 && s.close_interior == 0;
    failed += !ok;
    unverified += !r.passed();
    close += s.close_interior > 0;
    EXPECT_TRUE(ok) << fmt::format("seed {} size {} origin {}: {}\n{}", seed, n, origin, s.first, r.text());
  }
  std::cout << fmt::format(
      "far white noise: {} of 200 volumes failed ({} failed verify, {} had interior vertices of a cell closer than "
      "the bound); {} interior vertices, least distance {}\n",
      failed, unverified, close, interior, least);
  EXPECT_EQ(failed, 0);
  EXPECT_GT(interior, 1000u);
}

}  // namespace
}  // namespace saddle

// The static pair certificates of the case tables (cases::edge_triangles_apart, behind
// Tables::apart) and the per-volume bound on float rounding under which the extractor uses them
// (topology::apart_margin_holds), against the exact pair test. A certificate says "these two
// triangles never meet, wherever their vertices sit on their edges"; every certified pair of
// edge triples (none or one edge in common) is tested at all 64 combinations of extreme edge parameters (1/256 and 255/256,
// where two ranges come closest), at random parameters, in the unit frame and in frames at the
// limit of the rounding bound; and the test is shown to catch pairs that do meet.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "cases/cube.hpp"
#include "cases/triangulation.hpp"
#include "topology/embedding.hpp"

namespace saddle {
namespace {

using Tri = std::array<std::uint8_t, 3>;
constexpr double kLo = 1.0 / 256.0, kHi = 1.0 - 1.0 / 256.0;

struct Frame {
  double offset[3];
  double scale[3];
  double cell[3];  // index coordinates of the cell's first corner
};

// The vertex on cube edge e at parameter u, written as the extractor writes it in a frame
// without rotation: float(offset + x * scale), x the index coordinate.
Vec3f vertex(const Frame& f, int e, double u) {
  const auto c0 = cube::corner_position(cube::edge_corners(e)[0]);
  double x[3] = {f.cell[0] + c0[0], f.cell[1] + c0[1], f.cell[2] + c0[2]};
  x[cube::edge_axis(e)] += u;
  return {static_cast<float>(f.offset[0] + x[0] * f.scale[0]), static_cast<float>(f.offset[1] + x[1] * f.scale[1]),
          static_cast<float>(f.offset[2] + x[2] * f.scale[2])};
}

// Every unordered pair of edge triples with at most one edge in common (18,480).
std::vector<std::pair<Tri, Tri>> triple_pairs() {
  std::vector<Tri> triples;
  for (std::uint8_t a = 0; a < 12; ++a)
    for (std::uint8_t b = a + 1; b < 12; ++b)
      for (std::uint8_t c = b + 1; c < 12; ++c) triples.push_back({a, b, c});
  std::vector<std::pair<Tri, Tri>> pairs;
  for (std::size_t i = 0; i < triples.size(); ++i)
    for (std::size_t j = i + 1; j < triples.size(); ++j) {
      const Tri& a = triples[i];
      const Tri& b = triples[j];
      int common = 0;
      for (auto v : a) common += v == b[0] || v == b[1] || v == b[2];
      if (common <= 1) pairs.emplace_back(a, b);
    }
  return pairs;
}

// Whether triangles a and b meet beyond their common vertex with the vertex of edge e at
// parameter u[e].
bool meet(const Frame& f, const Tri& a, const Tri& b, const double* u) {
  std::array<Vec3f, 12> p{};
  for (const Tri* t : {&a, &b})
    for (const auto e : *t) p[e] = vertex(f, e, u[e]);
  return topology::triangles_intersect(p.data(), topology::LocalTri{a[0], a[1], a[2]},
                                       topology::LocalTri{b[0], b[1], b[2]});
}

// Whether the pair meets at any combination of extreme parameters of its edges, or at any of
// `random` random parameter sets.
bool meets_somewhere(const Frame& f, const Tri& a, const Tri& b, std::mt19937& rng, int random) {
  std::vector<std::uint8_t> edges(a.begin(), a.end());
  for (const auto e : b)
    if (e != a[0] && e != a[1] && e != a[2]) edges.push_back(e);
  double u[12] = {};
  for (unsigned m = 0; m < (1u << edges.size()); ++m) {
    for (std::size_t k = 0; k < edges.size(); ++k) u[edges[k]] = (m >> k) & 1u ? kHi : kLo;
    if (meet(f, a, b, u)) return true;
  }
  std::uniform_real_distribution<double> any(kLo, kHi);
  for (int r = 0; r < random; ++r) {
    for (const auto e : edges) u[e] = any(rng);
    if (meet(f, a, b, u)) return true;
  }
  return false;
}

TEST(StaticApart, CertifiedPairsNeverMeetAtAnyEdgePosition) {
  const Frame unit{{0, 0, 0}, {1, 1, 1}, {0, 0, 0}};
  std::mt19937 rng(14);
  std::size_t certified = 0, caught = 0;
  for (const auto& [a, b] : triple_pairs()) {
    ASSERT_EQ(cases::edge_triangles_apart(a, b), cases::edge_triangles_apart(b, a));
    if (cases::edge_triangles_apart(a, b)) {
      ++certified;
      ASSERT_FALSE(meets_somewhere(unit, a, b, rng, 16))
          << int(a[0]) << " " << int(a[1]) << " " << int(a[2]) << " / " << int(b[0]) << " " << int(b[1]) << " "
          << int(b[2]);
    } else if (meets_somewhere(unit, a, b, rng, 16)) {
      ++caught;
    }
  }
  // Many pairs are certified, and the sampling above finds many uncertified pairs meeting: a
  // certificate given to such a pair would fail the assertion.
  EXPECT_GT(certified, 4000u);
  EXPECT_GT(caught, 500u);
  std::printf("certified %zu, uncertified and meeting %zu\n", certified, caught);
}

TEST(StaticApart, CommonEdgesAndInteriorVerticesAreNeverCertified) {
  // Corner triangles at 0 and 7 are apart (x + y + z), but not with a common edge or an
  // interior vertex.
  EXPECT_TRUE(cases::edge_triangles_apart(Tri{0, 4, 8}, Tri{3, 7, 11}));
  EXPECT_FALSE(cases::edge_triangles_apart(Tri{0, 4, 8}, Tri{8, 4, 11}));  // a common edge
  EXPECT_FALSE(cases::edge_triangles_apart(Tri{0, 4, 8}, Tri{3, 7, 12}));
  EXPECT_FALSE(cases::edge_triangles_apart(Tri{12, 4, 8}, Tri{3, 7, 11}));
  // Two corner triangles on a face diagonal: apart by x + y = 1 with a gap of 2/256.
  EXPECT_TRUE(cases::edge_triangles_apart(Tri{0, 4, 8}, Tri{1, 5, 11}));
}

TEST(StaticApart, TablesHoldTheCertificateOfEveryPairOfAnEntry) {
  const cases::Tables& t = cases::Tables::get();
  std::size_t bits = 0;
  for (std::uint32_t i = 0; i < t.entry_count(); ++i) {
    const cases::Entry& e = t.entry_at(i);
    const std::uint8_t* tri = t.triangles(e);
    for (unsigned n = 0; n < e.count; ++n) {
      const Tri a{tri[3 * n], tri[3 * n + 1], tri[3 * n + 2]};
      for (unsigned m = 0; m < 16; ++m) {
        bool expected = false;
        if (m > n && m < e.count) {  // the masks hold the first 16 triangles of an entry
          const Tri b{tri[3 * m], tri[3 * m + 1], tri[3 * m + 2]};
          expected = cases::edge_triangles_apart(a, b);
        }
        ASSERT_EQ(((t.apart(e)[n] >> m) & 1u) != 0, expected) << i << " " << n << " " << m;
        bits += expected;
      }
    }
  }
  EXPECT_GT(bits, 0u);
}

TEST(StaticApart, MarginBoundRejectsDegenerateFrames) {
  const std::int64_t extent[3] = {512, 512, 512};
  const double zero[3] = {0, 0, 0}, one[3] = {1, 1, 1};
  EXPECT_TRUE(topology::apart_margin_holds(zero, one, extent));
  const double nan = std::nan(""), inf = INFINITY;
  for (const double bad : {0.0, nan, inf, -inf}) {
    const double scale[3] = {1, bad, 1}, offset[3] = {0, 0, bad};
    EXPECT_FALSE(topology::apart_margin_holds(zero, scale, extent)) << bad;
    if (bad != 0.0) {
      EXPECT_FALSE(topology::apart_margin_holds(offset, one, extent)) << bad;
    }
  }
  // Negative spacings count by their magnitude.
  const double flipped[3] = {-1, 1, -0.5};
  EXPECT_TRUE(topology::apart_margin_holds(zero, flipped, extent));
  // A millimetre grid a kilometre from the origin: rounding of 2^-23 * 1000 m is 0.12 cells.
  const double far[3] = {1000, 1000, 1000}, mm[3] = {0.001, 0.001, 0.001};
  EXPECT_FALSE(topology::apart_margin_holds(far, mm, extent));
  const std::int64_t huge[3] = {std::int64_t{1} << 20, 1, 1};
  EXPECT_FALSE(topology::apart_margin_holds(zero, one, huge));  // 2^20 cells: steps of 2^-4
}

// The largest power-of-two offset, in steps, at which the bound still holds for the frame.
double limit_offset(const double* scale, const std::int64_t* extent) {
  double o = 1.0;
  for (;;) {
    const double next[3] = {2 * o, 2 * o, 2 * o};
    if (!topology::apart_margin_holds(next, scale, extent)) return o;
    o *= 2;
  }
}

TEST(StaticApart, CertifiedPairsStayApartWhereTheRoundingBoundHolds) {
  // Frames at the bound's limit, the cell at the far corner of the grid (the coarsest floats),
  // and offsets 1.5 times the limit's (no longer a power of two, so the steps are not aligned).
  const std::int64_t extent[3] = {64, 64, 64};
  std::mt19937 rng(15);
  const auto pairs = triple_pairs();
  for (const double s : {1.0, 0.001, 3.7, 1.0 / 3.0}) {
    const double scale[3] = {s, s, -s};
    const double o = limit_offset(scale, extent);
    for (const double offset : {o, -o, 1.5 * o}) {
      const double off[3] = {offset, offset, offset};
      if (!topology::apart_margin_holds(off, scale, extent)) continue;
      const Frame f{{offset, offset, offset}, {s, s, -s}, {62, 62, 62}};
      for (const auto& [a, b] : pairs) {
        if (cases::edge_triangles_apart(a, b)) {
          ASSERT_FALSE(meets_somewhere(f, a, b, rng, 2)) << s << " " << offset << " " << int(a[0]) << " " << int(b[0]);
        }
      }
    }
  }
}

TEST(StaticApart, BeyondTheRoundingBoundCertifiedPairsCanMeet) {
  // At offset 2^24 the float steps are 2: every vertex rounds to a corner, and two triangles of
  // corners on a face diagonal touch at the corner between them. The bound says no there.
  const std::int64_t extent[3] = {64, 64, 64};
  const double offset[3] = {16777216.0, 16777216.0, 16777216.0}, scale[3] = {1, 1, 1};
  EXPECT_FALSE(topology::apart_margin_holds(offset, scale, extent));
  const Frame f{{offset[0], offset[1], offset[2]}, {1, 1, 1}, {0, 0, 0}};
  std::mt19937 rng(16);
  std::size_t met = 0;
  for (const auto& [a, b] : triple_pairs())
    if (cases::edge_triangles_apart(a, b)) met += meets_somewhere(f, a, b, rng, 0);
  EXPECT_GT(met, 0u);
}

}  // namespace
}  // namespace saddle

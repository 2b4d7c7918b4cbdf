// The cheap certificates of the embedding check (topology/embedding.hpp: TriangleFilter,
// certainly_apart) against the exact pair test they stand in front of. A certificate may only
// ever say "these two triangles do not intersect" where triangles_intersect says so too; the
// pair counts of intersecting_pairs, which uses them, must equal the exact test of every pair.
// The positions are chosen to be hard: a coarse lattice (coplanar corners, shared lines,
// touching corners, collapsed triangles), cell coordinates far from the origin (where float
// positions are coarse), near-coplanar perturbations of a few ulps, and triangles with every
// number of common vertex ids, repeated ids and ids beyond the 32 a mask can hold.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "topology/embedding.hpp"

namespace saddle::topology {
namespace {

constexpr std::size_t kVertices = 40;  // ids 32..39 leave the mask empty

// Positions of one trial, by kind: 0 lattice points of {0..3}^3; 1 the same far from the origin
// (offset 2^20, where float steps are 1/8); 2 lattice points nudged by a few ulps; 3 uniform in
// a unit cell; 4 points of a few planes (many exactly coplanar corners).
std::vector<Vec3f> positions(std::mt19937& rng, int kind) {
  std::uniform_int_distribution<int> lattice(0, 3);
  std::uniform_int_distribution<int> nudge(-3, 3);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::vector<Vec3f> p(kVertices);
  for (auto& v : p) {
    for (std::size_t k = 0; k < 3; ++k) {
      switch (kind) {
        case 0: v[k] = static_cast<float>(lattice(rng)); break;
        case 1: v[k] = 1048576.0f + 0.125f * static_cast<float>(lattice(rng)); break;
        case 2: {
          float x = static_cast<float>(lattice(rng)) + 0.5f;
          for (int n = nudge(rng); n != 0; n += n > 0 ? -1 : 1) x = std::nextafter(x, n > 0 ? 10.0f : -10.0f);
          v[k] = x;
          break;
        }
        case 3: v[k] = unit(rng); break;
        default: v[k] = k == 2 ? static_cast<float>(lattice(rng) % 2) : unit(rng); break;
      }
    }
  }
  return p;
}

// A triangle of a's ids for `shared` of its corners and fresh ones for the rest; now and then
// a repeated id or one beyond the mask.
LocalTri partner(std::mt19937& rng, const LocalTri& a, int shared) {
  std::uniform_int_distribution<int> any(0, static_cast<int>(kVertices) - 1);
  LocalTri b{};
  std::array<int, 3> order{0, 1, 2};
  std::shuffle(order.begin(), order.end(), rng);
  for (int k = 0; k < 3; ++k) {
    auto& id = b[static_cast<std::size_t>(k)];
    if (k < shared) {
      id = a[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])];
    } else {
      do id = static_cast<std::uint8_t>(any(rng));
      while (id == a[0] || id == a[1] || id == a[2]);
    }
  }
  std::shuffle(b.begin(), b.end(), rng);
  return b;
}

LocalTri random_tri(std::mt19937& rng) {
  std::uniform_int_distribution<int> any(0, static_cast<int>(kVertices) - 1);
  std::uniform_int_distribution<int> roll(0, 19);
  LocalTri t{};
  for (auto& id : t) id = static_cast<std::uint8_t>(any(rng));
  if (roll(rng) != 0)  // mostly three distinct ids; sometimes whatever came
    while (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      for (auto& id : t) id = static_cast<std::uint8_t>(any(rng));
  return t;
}

TEST(PairFilter, CertifiesOnlyPairsTheExactTestFindsApart) {
  std::mt19937 rng(14);
  std::uniform_int_distribution<int> shared_count(0, 3);
  long certified = 0, tested = 0;
  long certified_by_shared[4] = {0, 0, 0, 0};
  for (int trial = 0; trial < 4000; ++trial) {
    const auto p = positions(rng, trial % 5);
    for (int pair = 0; pair < 25; ++pair) {
      const LocalTri a = random_tri(rng);
      const int shared = shared_count(rng);
      const LocalTri b = partner(rng, a, shared);
      const TriangleFilter fa = triangle_filter(p.data(), a), fb = triangle_filter(p.data(), b);
      ++tested;
      if (!certainly_apart(p.data(), a, fa, b, fb)) continue;
      ++certified;
      ++certified_by_shared[shared];
      ASSERT_FALSE(triangles_intersect(p.data(), a, b))
          << "kind " << trial % 5 << " a " << int(a[0]) << ' ' << int(a[1]) << ' ' << int(a[2]) << " b " << int(b[0])
          << ' ' << int(b[1]) << ' ' << int(b[2]);
      // The certificate is symmetric in what it claims.
      ASSERT_FALSE(triangles_intersect(p.data(), b, a));
    }
  }
  // The filter must decide a fair share (the lattice kinds are mostly degenerate), or the
  // test says nothing.
  EXPECT_GT(certified, tested / 10);
  EXPECT_GT(certified_by_shared[0], 0);
  EXPECT_GT(certified_by_shared[1], 0);
  EXPECT_GT(certified_by_shared[2], 0);
  EXPECT_EQ(certified_by_shared[3], 0);  // identical triangles always intersect
}

TEST(PairFilter, NeverCertifiesAnIntersectingPair) {
  // Pairs built to intersect or touch: a triangle and one through its interior, across an
  // edge, touching a corner, coplanar and overlapping.
  const std::vector<Vec3f> p = {
      {0, 0, 0}, {4, 0, 0}, {0, 4, 0},                 // 0-2: a triangle in z = 0
      {1, 1, -1}, {1, 1, 1}, {2, 1, 1},                // 3-5: pierces it
      {2, 2, 0}, {1, 1, 0}, {3, -1, 0}, {1, 0, 0},     // 6-9: in its plane / on its boundary
      {0, 0, 1}, {4, 0, 0}, {0, 0, -1}, {2, 0, 0},     // 10-13: touching at a point or edge
  };
  const std::vector<std::pair<LocalTri, LocalTri>> pairs = {
      {{0, 1, 2}, {3, 4, 5}},    // pierced
      {{0, 1, 2}, {7, 8, 6}},    // coplanar overlap
      {{0, 1, 2}, {10, 12, 13}}, // edge (0,0,-1)-(0,0,1) through corner 0 of the other: 0 unshared
      {{0, 1, 2}, {0, 7, 4}},    // one common vertex, overlapping beyond it (7 in the plane, inside)
      {{0, 1, 2}, {0, 1, 7}},    // common edge, coplanar, same side
      {{0, 1, 2}, {9, 10, 12}},  // 9 on an edge of the other
  };
  for (const auto& [a, b] : pairs) {
    ASSERT_TRUE(triangles_intersect(p.data(), a, b));
    EXPECT_FALSE(certainly_apart(p.data(), a, triangle_filter(p.data(), a), b, triangle_filter(p.data(), b)));
    EXPECT_FALSE(certainly_apart(p.data(), b, triangle_filter(p.data(), b), a, triangle_filter(p.data(), a)));
  }
}

TEST(PairFilter, IntersectingPairsCountsWhatTheExactTestOfEveryPairCounts) {
  std::mt19937 rng(1414);
  std::uniform_int_distribution<int> size(2, 24);
  long with_crossings = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const auto p = positions(rng, trial % 5);
    std::vector<LocalTri> tris(static_cast<std::size_t>(size(rng)));
    for (auto& t : tris) t = random_tri(rng);
    // Now and then a fan or a strip over common vertices, as a cell's sheets are.
    if (trial % 3 == 0)
      for (std::size_t k = 1; k < tris.size(); ++k) tris[k] = partner(rng, tris[k - 1], 2);
    std::size_t exact = 0;
    for (std::size_t i = 0; i < tris.size(); ++i)
      for (std::size_t j = i + 1; j < tris.size(); ++j) exact += triangles_intersect(p.data(), tris[i], tris[j]);
    ASSERT_EQ(intersecting_pairs(p.data(), tris.data(), tris.size()), exact) << "trial " << trial;
    ASSERT_EQ(intersecting_pairs(p.data(), tris.data(), tris.size(), 1), std::min<std::size_t>(exact, 1));
    with_crossings += exact > 0;
  }
  EXPECT_GT(with_crossings, 100);
  EXPECT_LT(with_crossings, 3000);
}

}  // namespace
}  // namespace saddle::topology

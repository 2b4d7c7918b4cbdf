// The fan certificate of the embedding check (topology/embedding.hpp: fan_certainly_embedded)
// against the exact pair test it stands in for. A certified fan must have no intersecting pair
// by triangles_intersect, whatever the positions: fans around a centre as the tables build them
// (a loop of edge vertices around an interior vertex), random ones in a cell, lattice points
// (coplanar and collinear corners), fans far from the origin (coarse float positions), flat fans
// nudged by a few ulps, and loops that wind around the centre more than once. intersecting_pairs
// with the certified fans grouped must count what the exact test of every pair counts. The same
// for open fans (open_fan_certainly_embedded: a disc fanned from one of its vertices), with
// spirals that turn more than once and flat ones that close up exactly.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "topology/embedding.hpp"

namespace saddle::topology {
namespace {

constexpr std::uint8_t kCentre = 12;  // as a cell's first interior vertex

// Triangle k = (c, v[k+1], v[k]) over loop ids 0..n-1: the shape of a centre fan.
std::vector<LocalTri> fan(std::size_t n) {
  std::vector<LocalTri> t(n);
  for (std::size_t k = 0; k < n; ++k)
    t[k] = {kCentre, static_cast<std::uint8_t>((k + 1) % n), static_cast<std::uint8_t>(k)};
  return t;
}

std::size_t exact_pairs(const std::vector<Vec3f>& p, const std::vector<LocalTri>& t) {
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    for (std::size_t j = i + 1; j < t.size(); ++j) pairs += triangles_intersect(p.data(), t[i], t[j]);
  return pairs;
}

// Positions of one trial (ids 0..n-1 the loop, kCentre the centre; the others unused), by kind:
// 0 a loop around the centre in a cell, angles increasing, heights and radii random (a centre
// fan of the tables on a gently curved sheet); 1 every vertex uniform in the cell; 2 lattice
// points of {0..2}^3; 3 kind 0 moved far from the origin (offset 2^20, float steps of 1/8, the
// loop scaled up so that it is not all one point); 4 kind 0 flattened to z = 0.5 and nudged by a
// few ulps; 5 kind 0 with its angles walked twice or three times around (often folded).
std::vector<Vec3f> positions(std::mt19937& rng, int kind, std::size_t n) {
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> lattice(0, 2);
  std::uniform_int_distribution<int> nudge(-3, 3);
  std::vector<Vec3f> p(kCentre + 1, Vec3f{0, 0, 0});
  if (kind == 1 || kind == 2) {
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t a = 0; a < 3; ++a) p[k][a] = kind == 1 ? unit(rng) : static_cast<float>(lattice(rng));
    for (std::size_t a = 0; a < 3; ++a) p[kCentre][a] = kind == 1 ? unit(rng) : static_cast<float>(lattice(rng));
    return p;
  }
  const double turns = kind == 5 ? (n % 2 == 1 && n >= 5 ? 2.0 : 3.0) : 1.0;
  const double tilt = kind == 4 ? 0.0 : 0.4 * double(unit(rng));
  std::vector<double> angle(n);
  double total = 0;
  for (auto& a : angle) total += (a = 0.2 + double(unit(rng)));
  double at = 2 * std::numbers::pi * double(unit(rng));
  p[kCentre] = {0.5f, 0.5f, 0.5f};
  for (std::size_t k = 0; k < n; ++k) {
    const double r = 0.15 + 0.3 * double(unit(rng));
    const double h = kind == 4 ? 0.0 : tilt * (double(unit(rng)) - 0.5);
    p[k] = {static_cast<float>(0.5 + r * std::cos(at)), static_cast<float>(0.5 + r * std::sin(at)),
            static_cast<float>(0.5 + h)};
    at += 2 * std::numbers::pi * turns * angle[k] / total;
  }
  if (kind == 3)
    for (auto& v : p)
      for (std::size_t a = 0; a < 3; ++a) v[a] = 1048576.0f + 0.125f * std::round(64.0f * v[a]);
  if (kind == 4)
    for (auto& v : p)
      for (std::size_t a = 0; a < 3; ++a)
        for (int s = nudge(rng); s != 0; s += s > 0 ? -1 : 1) v[a] = std::nextafter(v[a], s > 0 ? 10.0f : -10.0f);
  return p;
}

// The rest of a cell-like set around a fan over ids 0..used-1 and kCentre: ids used..15 uniform
// in the cell, and 0 to 8 triangles over random ids (three distinct) appended to the fan's.
void add_random_rest(std::mt19937& rng, std::size_t used, std::vector<Vec3f>& p, std::vector<LocalTri>& t) {
  std::uniform_int_distribution<int> extra(0, 8), id(0, 15);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  p.resize(16);
  for (std::size_t k = used; k < 16; ++k)
    if (k != kCentre) p[k] = {unit(rng), unit(rng), unit(rng)};
  for (int e = extra(rng); e > 0; --e) {
    LocalTri x{};
    do
      for (auto& v : x) v = static_cast<std::uint8_t>(id(rng));
    while (x[0] == x[1] || x[1] == x[2] || x[0] == x[2]);
    t.push_back(x);
  }
}

TEST(FanCertificate, CertifiesOnlyFansWithoutAnIntersectingPair) {
  std::mt19937 rng(1414);
  std::uniform_int_distribution<int> size(3, 12);
  long certified[6] = {0, 0, 0, 0, 0, 0}, tried[6] = {0, 0, 0, 0, 0, 0};
  for (int trial = 0; trial < 12000; ++trial) {
    const int kind = trial % 6;
    const auto n = static_cast<std::size_t>(size(rng));
    const auto p = positions(rng, kind, n);
    const auto t = fan(n);
    ++tried[kind];
    if (!fan_certainly_embedded(p.data(), t.data(), n)) continue;
    ++certified[kind];
    ASSERT_EQ(exact_pairs(p, t), 0u) << "kind " << kind << " n " << n << " trial " << trial;
  }
  // The certificate must decide a fair share of the fans it is for, or the test says nothing.
  EXPECT_GT(certified[0], tried[0] * 9 / 10);
  EXPECT_GT(certified[3], tried[3] / 2);
  EXPECT_GT(certified[4], tried[4] / 2);
  EXPECT_GT(certified[1], 0);
  // Kind 5 is there for soundness alone: a loop walked twice around may still be a proper fan
  // seen the other way round (each of its wedges over pi), or a helix embedded in space.
  EXPECT_LT(certified[5], tried[5] / 2);
}

TEST(FanCertificate, NeverCertifiesAFlatLoopThatWindsTwice) {
  // Planar pentagrams and heptagrams around the centre: every wedge turns the same way (each
  // under pi), the wedges overlap, and coplanar overlapping triangles intersect.
  for (const auto& [n, step] : std::vector<std::pair<std::size_t, std::size_t>>{{5, 2}, {7, 2}, {7, 3}, {9, 2}, {9, 4}}) {
    std::vector<Vec3f> p(kCentre + 1, Vec3f{0, 0, 0});
    for (std::size_t k = 0; k < n; ++k) {
      const double a = 2 * std::numbers::pi * double(k * step % n) / double(n);
      p[k] = {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f};
    }
    const auto t = fan(n);
    ASSERT_GT(exact_pairs(p, t), 0u) << n << "/" << step;
    EXPECT_FALSE(fan_certainly_embedded(p.data(), t.data(), n)) << n << "/" << step;
  }
}

TEST(FanCertificate, TakesOnlyTheShapeOfACentreFan) {
  std::mt19937 rng(7);
  std::size_t n = 6;
  std::vector<Vec3f> p;
  do p = positions(rng, 0, n);
  while (!fan_certainly_embedded(p.data(), fan(n).data(), n));
  auto t = fan(n);
  t[2][0] = 3;  // a triangle not on the centre
  EXPECT_FALSE(fan_certainly_embedded(p.data(), t.data(), n));
  t = fan(n);
  t[2][1] = 4;  // the chain broken
  EXPECT_FALSE(fan_certainly_embedded(p.data(), t.data(), n));
  t = fan(n);
  t[4] = {kCentre, 3, 4};  // a loop vertex twice over
  t[3] = {kCentre, 4, 3};
  EXPECT_FALSE(fan_certainly_embedded(p.data(), t.data(), 5));
  EXPECT_FALSE(fan_certainly_embedded(p.data(), t.data(), 2));  // fewer than three triangles
  // Collapsed: the centre on a loop vertex.
  p[kCentre] = p[2];
  EXPECT_FALSE(fan_certainly_embedded(p.data(), fan(n).data(), n));
}

TEST(FanCertificate, GroupedPairsCountWhatTheExactTestOfEveryPairCounts) {
  // A cell-like set: a centre fan and random triangles over the loop and a few more vertices;
  // the fan grouped when certified.
  std::mt19937 rng(2024);
  std::uniform_int_distribution<int> size(3, 10);
  long grouped = 0, with_crossings = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const auto n = static_cast<std::size_t>(size(rng));
    auto p = positions(rng, trial % 5 == 1 ? 1 : 0, n);
    std::vector<LocalTri> t = fan(n);
    add_random_rest(rng, n, p, t);
    std::vector<std::uint8_t> group(t.size(), 0);
    if (fan_certainly_embedded(p.data(), t.data(), n)) {
      std::fill(group.begin(), group.begin() + static_cast<std::ptrdiff_t>(n), std::uint8_t{1});
      ++grouped;
    }
    const std::size_t exact = exact_pairs(p, t);
    ASSERT_EQ(intersecting_pairs(p.data(), t.data(), group.data(), t.size(), ~std::size_t{0}), exact) << trial;
    ASSERT_EQ(intersecting_pairs(p.data(), t.data(), group.data(), t.size(), 1), std::min<std::size_t>(exact, 1));
    with_crossings += exact > 0;
  }
  EXPECT_GT(grouped, 1500);
  EXPECT_GT(with_crossings, 100);
}

// Triangle k = (c, v[k+1], v[k]) for k < n over loop ids 0..n: the shape of an open fan, the
// apex c = kCentre standing for the disc's vertex the tables fan from.
std::vector<LocalTri> open_fan(std::size_t n) {
  std::vector<LocalTri> t(n);
  for (std::size_t k = 0; k < n; ++k)
    t[k] = {kCentre, static_cast<std::uint8_t>(k + 1), static_cast<std::uint8_t>(k)};
  return t;
}

TEST(OpenFanCertificate, CertifiesOnlyFansWithoutAnIntersectingPair) {
  // The positions of the closed fans' trials over n + 1 loop vertices: kind 0 then spans less
  // than a full turn, kind 5 two or three turns (a spiral, folded onto itself when flat).
  std::mt19937 rng(1415);
  std::uniform_int_distribution<int> size(1, 11);
  long certified[6] = {0, 0, 0, 0, 0, 0}, tried[6] = {0, 0, 0, 0, 0, 0}, crossing[6] = {0, 0, 0, 0, 0, 0};
  for (int trial = 0; trial < 12000; ++trial) {
    const int kind = trial % 6;
    const auto n = static_cast<std::size_t>(size(rng));
    const auto p = positions(rng, kind, n + 1);
    const auto t = open_fan(n);
    ++tried[kind];
    const std::size_t exact = exact_pairs(p, t);
    crossing[kind] += exact > 0;
    if (!open_fan_certainly_embedded(p.data(), t.data(), n)) continue;
    ++certified[kind];
    ASSERT_EQ(exact, 0u) << "kind " << kind << " n " << n << " trial " << trial;
  }
  EXPECT_GT(certified[0], tried[0] * 9 / 10);
  EXPECT_GT(certified[3], tried[3] / 2);
  EXPECT_GT(certified[4], tried[4] / 2);
  EXPECT_GT(certified[1], 0);
  // The trials hold fans that do cross, which a wrong certificate would pass.
  EXPECT_GT(crossing[5], tried[5] / 10);
  EXPECT_GT(crossing[1], tried[1] / 10);
}

TEST(OpenFanCertificate, NeverCertifiesAFlatFanOfAFullTurnOrMore) {
  // Flat open fans whose wedges (each under pi) add up to 2 pi exactly — the last spoke on the
  // first one's ray, farther out, so the first and last triangles overlap along it — or more.
  for (const auto& [n, total] : std::vector<std::pair<std::size_t, double>>{{3, 1.0}, {4, 1.0}, {5, 1.0}, {3, 1.2}, {6, 1.7}, {9, 2.5}}) {
    std::vector<Vec3f> p(kCentre + 1, Vec3f{0, 0, 0});
    for (std::size_t k = 0; k <= n; ++k) {
      const double a = 2 * std::numbers::pi * total * double(k) / double(n);
      const double r = 1.0 + 0.5 * double(k) / double(n);
      // Exact multiples of a quarter turn where they fall on one (the closing ray of total 1).
      const double c = std::fmod(total * double(k) / double(n), 1.0) == 0.0 ? 1.0 : std::cos(a);
      const double s = std::fmod(total * double(k) / double(n), 1.0) == 0.0 ? 0.0 : std::sin(a);
      p[k] = {static_cast<float>(r * c), static_cast<float>(r * s), 0.0f};
    }
    const auto t = open_fan(n);
    ASSERT_GT(exact_pairs(p, t), 0u) << n << " " << total;
    EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), n)) << n << " " << total;
  }
}

TEST(OpenFanCertificate, TakesOnlyTheShapeOfAnOpenFan) {
  std::mt19937 rng(8);
  const std::size_t n = 4;
  std::vector<Vec3f> p;
  do p = positions(rng, 0, n + 1);
  while (!open_fan_certainly_embedded(p.data(), open_fan(n).data(), n));
  auto t = open_fan(n);
  t[2][0] = 3;  // a triangle not on the apex
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), n));
  t = open_fan(n);
  t[1][1] = 4;  // the chain broken
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), n));
  t = open_fan(n);
  t[3] = {kCentre, 0, 3};  // the last vertex is the first: a closed fan, not an open one
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), n));
  t = open_fan(n);
  t[3] = {kCentre, kCentre, 3};  // the apex as a loop vertex
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), n));
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), t.data(), 0));
  p[kCentre] = p[2];  // collapsed: the apex on a loop vertex
  EXPECT_FALSE(open_fan_certainly_embedded(p.data(), open_fan(n).data(), n));
}

TEST(OpenFanCertificate, GroupedPairsCountWhatTheExactTestOfEveryPairCounts) {
  std::mt19937 rng(2025);
  std::uniform_int_distribution<int> size(1, 8);
  long grouped = 0, with_crossings = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const auto n = static_cast<std::size_t>(size(rng));
    auto p = positions(rng, trial % 5 == 1 ? 1 : trial % 5 == 2 ? 5 : 0, n + 1);
    std::vector<LocalTri> t = open_fan(n);
    add_random_rest(rng, n + 1, p, t);
    std::vector<std::uint8_t> group(t.size(), 0);
    if (open_fan_certainly_embedded(p.data(), t.data(), n)) {
      std::fill(group.begin(), group.begin() + static_cast<std::ptrdiff_t>(n), std::uint8_t{1});
      ++grouped;
    }
    const std::size_t exact = exact_pairs(p, t);
    ASSERT_EQ(intersecting_pairs(p.data(), t.data(), group.data(), t.size(), ~std::size_t{0}), exact) << trial;
    with_crossings += exact > 0;
  }
  EXPECT_GT(grouped, 1500);
  EXPECT_GT(with_crossings, 100);
}

}  // namespace
}  // namespace saddle::topology

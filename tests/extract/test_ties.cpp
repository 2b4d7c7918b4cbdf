// Ties (docs/algorithms.md, "The colour rule and ties"): values on the threshold and face
// tests that are exactly zero. The convention is "t lowered by an infinitesimal": corners
// equal to t are black, a face whose two diagonal products are equal joins its black
// diagonal. Whatever the cell, the output has no holes, no duplicate faces, no non-manifold
// edges and no zero-area triangles, alone and embedded in a closed grid, and neighbouring
// cells agree.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "cells_file.hpp"
#include "hygiene.hpp"
#include "mesh_topology.hpp"
#include "saddle/extract.hpp"
#include "volumes.hpp"

namespace saddle {
namespace {

Volume embed(const std::array<double, 8>& v, double iso) {
  Volume vol({4, 4, 4}, ScalarType::f64);
  for (std::uint64_t i = 0; i < 64; ++i) vol.set_value(i, iso - 1.0);
  for (int n = 0; n < 8; ++n)
    vol.set_value(vol.linear_index(1 + (n & 1), 1 + ((n >> 1) & 1), 1 + ((n >> 2) & 1)), v[static_cast<std::size_t>(n)]);
  return vol;
}

std::uint64_t duplicate_triangles(const Mesh& m) {
  std::set<std::array<std::uint32_t, 3>> seen;
  std::uint64_t dups = 0;
  for (auto t : m.triangles) {
    std::sort(t.begin(), t.end());
    dups += !seen.insert(t).second;
  }
  return dups;
}

void expect_clean(const Mesh& m, const Volume& v, const std::string& what) {
  const auto h = testing::check_hygiene(m, v);
  EXPECT_TRUE(h.clean()) << what << ": open " << h.interior_open_edges << " nm-edges " << h.non_manifold_edges
                         << " misoriented " << h.misoriented_edges << " nm-vertices " << h.non_manifold_vertices
                         << " zero-area " << h.zero_area << " duplicate positions " << h.duplicate_positions;
  EXPECT_EQ(duplicate_triangles(m), 0u) << what;
}

TEST(Ties, DegenerateCellsAreCleanAloneAndEmbedded) {
  const auto cells = testing::read_cells(SADDLE_TEST_DATA "/cases/degenerate.txt");
  ASSERT_EQ(cells.size(), testing::kDegenerateTxtRecords);
  for (const auto& c : cells) {
    for (Method m : {Method::saddle, Method::greedy}) {
      ExtractOptions o;
      o.method = m;
      Volume single({2, 2, 2}, ScalarType::f64);
      for (int n = 0; n < 8; ++n) single.set_value(static_cast<std::uint64_t>(n), c.v[static_cast<std::size_t>(n)]);
      expect_clean(extract(single, c.iso, o), single, c.name);
      const Volume closed = embed(c.v, c.iso);
      const Mesh mesh = extract(closed, c.iso, o);
      expect_clean(mesh, closed, c.name + " embedded");
      EXPECT_EQ(testing::measure(mesh).boundary_edges, 0) << c.name;
    }
  }
}

TEST(Ties, CornersOnTheThresholdAreBlack) {
  // One corner exactly at t, the rest below: a small triangle cuts off that corner (it is
  // black), offset from it by the edge clamp so that nothing collapses.
  std::array<double, 8> v{5, 1, 1, 1, 1, 1, 1, 1};
  Volume vol({2, 2, 2}, ScalarType::f64);
  for (int n = 0; n < 8; ++n) vol.set_value(static_cast<std::uint64_t>(n), v[static_cast<std::size_t>(n)]);
  const Mesh m = extract(vol, 5.0);
  ASSERT_EQ(m.triangle_count(), 1u);
  for (const auto& p : m.positions) {
    const double d = double(p[0]) + p[1] + p[2];
    EXPECT_GT(d, 0.0);
    EXPECT_LT(d, 0.01);
  }
}

TEST(Ties, ExactlyZeroFaceTestJoinsTheBlackDiagonal) {
  // Face z=0 with values 1, -1, 1, -1 at t = 0: A'C' = B'D'. Black diagonal joined: one
  // piece separating the two white corners (two loops would mean the whites were joined).
  Volume vol({2, 2, 2}, ScalarType::f64);
  const double v[8] = {1, -1, -1, 1, -3, -3, -3, -3};
  for (int n = 0; n < 8; ++n) vol.set_value(static_cast<std::uint64_t>(n), v[n]);
  const auto topo = testing::measure(extract(vol, 0.0));
  EXPECT_EQ(topo.components, 1);
  EXPECT_EQ(topo.boundary_loops, 1);
}

TEST(Ties, IntegerVolumesWithIntegerThresholdsAreClean) {
  // The everyday CT case: small integer ranges, thresholds equal to sample values.
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    const Volume u8 = testing::make_volume({24, 20, 22}, ScalarType::u8, [&](auto, auto, auto) { return double(rng() % 3); });
    const Volume i16 = testing::make_volume({24, 20, 22}, ScalarType::i16, [&](auto x, auto y, auto z) {
      return double((x + 2 * y + 3 * z) % 5) - 2.0;
    });
    for (double iso : {0.0, 1.0, 2.0}) {
      expect_clean(extract(u8, iso), u8, "u8 iso " + std::to_string(iso));
      expect_clean(extract(i16, iso - 1.0), i16, "i16 iso " + std::to_string(iso - 1.0));
    }
  }
}

}  // namespace
}  // namespace saddle

// The published single-cell test vectors (tests/data/cases/cells.txt): each cell alone must have
// the listed components, boundary loops and Euler characteristic, and embedded in a closed
// grid it must come out watertight, manifold and oriented from black toward white.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include "cells_file.hpp"
#include "mesh_topology.hpp"
#include "saddle/extract.hpp"
#include "volumes.hpp"

namespace saddle {
namespace {

using testing::cell_volume;

// The cell at the centre of a 4x4x4 grid whose outer samples are white.
Volume closed_volume(const std::array<double, 8>& v, double iso) {
  Volume vol({4, 4, 4}, ScalarType::f64);
  double lo = iso;
  for (double x : v) lo = std::min(lo, x);
  const double outside = lo - 1.0 - std::abs(iso);
  for (std::uint64_t i = 0; i < 64; ++i) vol.set_value(i, outside);
  for (int n = 0; n < 8; ++n)
    vol.set_value(vol.linear_index(1 + (n & 1), 1 + ((n >> 1) & 1), 1 + ((n >> 2) & 1)), v[static_cast<std::size_t>(n)]);
  return vol;
}

double signed_volume(const Mesh& m) {
  double s = 0;
  for (const auto& t : m.triangles) {
    const auto& a = m.positions[t[0]];
    const auto& b = m.positions[t[1]];
    const auto& c = m.positions[t[2]];
    s += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) - double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
          double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) / 6.0;
  }
  return s;
}

TEST(PublishedCells, SaddleMatchesTrueTopologyOfEveryCell) {
  const auto cells = testing::read_cells(SADDLE_TEST_DATA "/cases/cells.txt");
  ASSERT_EQ(cells.size(), testing::kCellsTxtRecords);
  for (const auto& cell : cells) {
    SCOPED_TRACE(cell.name + " (MC33 " + cell.subcase + ")");
    ASSERT_TRUE(cell.c.has_value());
    const Mesh m = extract(cell_volume(cell.v), cell.iso);
    const auto topo = testing::measure(m);
    EXPECT_EQ(topo.components, *cell.c);
    EXPECT_EQ(topo.boundary_loops, *cell.l);
    EXPECT_EQ(topo.euler, *cell.chi);
    EXPECT_EQ(topo.non_manifold_edges, 0);
    EXPECT_EQ(topo.misoriented_edges, 0);
    EXPECT_EQ(topo.degenerate_triangles, 0);
  }
}

TEST(PublishedCells, EmbeddedInClosedGridAreWatertightManifoldOriented) {
  const auto cells = testing::read_cells(SADDLE_TEST_DATA "/cases/cells.txt");
  ASSERT_EQ(cells.size(), testing::kCellsTxtRecords);
  std::size_t embedded = 0;
  for (const auto& cell : cells) {
    ASSERT_TRUE(cell.c.has_value()) << cell.name;
    if (*cell.c == 0) continue;
    ++embedded;
    SCOPED_TRACE(cell.name);
    const Mesh m = extract(closed_volume(cell.v, cell.iso), cell.iso);
    const auto topo = testing::measure(m);
    EXPECT_EQ(topo.boundary_edges, 0);
    EXPECT_EQ(topo.non_manifold_edges, 0);
    EXPECT_EQ(topo.non_manifold_vertices, 0);
    EXPECT_EQ(topo.misoriented_edges, 0);
    EXPECT_EQ(topo.degenerate_triangles, 0);
    EXPECT_GT(signed_volume(m), 0.0) << "normals must point from black (inside) toward white";
  }
  EXPECT_EQ(embedded, testing::kCellsTxtRecords - 1) << "every cell but the one without a surface";
}

}  // namespace
}  // namespace saddle

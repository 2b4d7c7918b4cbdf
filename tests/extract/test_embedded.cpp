// Embedded meshes: no two triangles of a saddle mesh intersect except at shared vertices and
// edges, counted with exact predicates on the float positions as written
// (tests/extract/embedding.hpp). Covers the cell of the issue, every published cell, random
// values of every configuration (as tests/topology/test_exhaustive.cpp draws them) and
// near-degenerate ones, and whole volumes, synthetic and real, at several thresholds.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <random>

#include "cells_file.hpp"
#include "embedding.hpp"
#include "mesh_topology.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "topology/critical_values.hpp"
#include "volumes.hpp"

namespace saddle {
namespace {

using testing::cell_volume;

std::uint64_t cell_pairs(const std::array<double, 8>& v, double iso, std::size_t* triangles = nullptr) {
  const Volume vol = cell_volume(v);
  ExtractOptions o;
  o.threads = 1;
  const Mesh m = extract(vol, iso, o);
  if (triangles) *triangles = m.triangle_count();
  return testing::embedding_report(m, vol).pairs;
}

TEST(Embedded, TheCellOfTheIssueHasNoCrossingTriangles) {
  const std::array<double, 8> v{0.1286, 0.7971, 0.3533, 0.9283, 0.3951, 0.7204, 0.6903, 0.1523};
  std::size_t tris = 0;
  EXPECT_EQ(cell_pairs(v, 0.5, &tris), 0u);
  EXPECT_LE(tris, 24u);
}

TEST(Embedded, RandomValuesOfEveryColouring) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::map<unsigned, std::uint64_t> bad;
  std::uint64_t pairs = 0, cells = 0;
  std::string first;
  constexpr int kPerColouring = 1000;
  for (unsigned c = 0; c < 256; ++c)
    for (int r = 0; r < kPerColouring; ++r) {
      std::array<double, 8> v;
      for (int n = 0; n < 8; ++n) {
        const double x = u(rng);
        const double scale = (r % 4 == 0 && (n & 1)) ? 0.05 : 1.0;
        v[static_cast<std::size_t>(n)] = ((c >> n) & 1u) ? scale * (1.0 - x) + 1e-9 : -scale * (x + 1e-9);
      }
      const std::uint64_t p = cell_pairs(v, 0.0);
      pairs += p;
      if (p) {
        ++cells;
        ++bad[c];
        if (first.empty()) first = fmt::format("case {} values {}", c, fmt::join(v, " "));
      }
    }
  std::string per_case;
  for (const auto& [c, n] : bad) per_case += fmt::format(" {}:{}", c, n);
  std::cout << fmt::format("random cells: {} pairs in {} cells; by colouring:{}\n", pairs, cells, per_case);
  EXPECT_EQ(pairs, 0u) << first;
}

// Every published cell, the MC33 subcases with tunnels and several sheets among them.
TEST(Embedded, EveryPublishedCell) {
  const auto cells = testing::read_cells(SADDLE_TEST_DATA "/cases/cells.txt");
  ASSERT_GT(cells.size(), 80u);
  int multi = 0;
  for (const auto& c : cells) {
    std::size_t tris = 0;
    EXPECT_EQ(cell_pairs(c.v, c.iso, &tris), 0u) << c.name << " MC33 " << c.subcase;
    EXPECT_LE(tris, 24u) << c.name;
    multi += c.c.value_or(0) > 1 || c.l.value_or(0) > c.c.value_or(0);
  }
  EXPECT_GT(multi, 30);  // the sheets and tunnels are well represented
}

// Threshold within 1e-6 of a face saddle or an interior critical value (as in
// tests/topology/test_exhaustive.cpp): sheets and tunnel walls nearly touch.
TEST(Embedded, NearDegenerateCells) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uint64_t pairs = 0, cells = 0;
  std::string first;
  int made = 0;
  while (made < 20000) {
    std::array<double, 8> v;
    for (auto& x : v) x = u(rng);
    const std::vector<double> crit = testing::critical_values(v);
    if (crit.empty()) continue;
    const double target = crit[static_cast<std::size_t>(rng() % crit.size())];
    const double iso = target + (rng() % 2 ? 1e-6 : -1e-6) * 2.0;
    ++made;
    const std::uint64_t p = cell_pairs(v, iso);
    pairs += p;
    cells += p > 0;
    if (p && first.empty()) first = fmt::format("values {} iso {}", fmt::join(v, " "), iso);
  }
  std::cout << fmt::format("near-degenerate cells: {} pairs in {} cells\n", pairs, cells);
  EXPECT_EQ(pairs, 0u) << first;
}

void expect_embedded(const Volume& v, double iso, const std::string& what, bool neighbours = false) {
  ExtractOptions o;
  ExtractStats st;
  const Mesh m = extract(v, iso, o, &st);
  const auto r = testing::embedding_report(m, v, neighbours);
  std::cout << fmt::format("{} @ {}: {} triangles, {} crossed cells, max {} per cell, {} intersecting pairs\n", what,
                           iso, m.triangle_count(), st.crossed_cells, st.max_triangles_per_cell, r.pairs);
  EXPECT_EQ(r.pairs, 0u) << what << " @ " << iso << ": " << r.first;
  EXPECT_LE(st.max_triangles_per_cell, 24u) << what;
}

// White noise is the hardest volume: a third of its cells are ambiguous. Pairs between
// neighbouring cells are tested too, which checks the per-cell argument on it.
TEST(Embedded, WhiteNoiseVolume) {
  const Volume v = testing::white_noise(48, 1);
  for (double iso : {0.5, 0.0}) expect_embedded(v, iso, "white noise 48", iso == 0.5);
}

// Re-triangulated cells depend on their values only: any thread count gives the same mesh.
TEST(Embedded, ReTriangulatedMeshIsTheSameForAnyThreadCount) {
  const Volume v = testing::white_noise(48, 1);
  ExtractOptions one, two;
  one.threads = 1;
  two.threads = 2;
  one.normals = two.normals = true;
  const Mesh a = extract(v, 0.5, one), b = extract(v, 0.5, two);
  ASSERT_EQ(a.vertex_count(), b.vertex_count());
  ASSERT_EQ(a.triangle_count(), b.triangle_count());
  EXPECT_EQ(0, std::memcmp(a.positions.data(), b.positions.data(), a.vertex_count() * sizeof(Vec3f)));
  EXPECT_EQ(0, std::memcmp(a.normals.data(), b.normals.data(), a.vertex_count() * sizeof(Vec3f)));
  EXPECT_EQ(0, std::memcmp(a.triangles.data(), b.triangles.data(), a.triangle_count() * sizeof(Triangle)));
}

// A mirroring direction matrix (det < 0) reverses every triangle's vertex order in the world
// frame, the re-triangulated cells' included: the world mesh is the axis-aligned one with each
// triangle reversed, and it passes verify (orientation, self-intersections) in its own frame.
TEST(Embedded, MirroredObliqueFrameReversesReTriangulatedCellsToo) {
  Volume v = testing::white_noise(32, 3);
  const double c = std::cos(0.3), s = std::sin(0.3);
  // A rotation about z followed by a mirror of x: columns (c, s, 0), (-s, c, 0), (0, 0, -1).
  v.set_direction({c, -s, 0, s, c, 0, 0, 0, -1});
  v.set_spacing({0.5, 0.75, 1.25});
  v.set_origin({-10, 4, 2.5});
  ExtractOptions world, axis;
  axis.frame = Frame::axis_aligned;
  ExtractStats st;
  const Mesh w = extract(v, 0.5, world, &st), a = extract(v, 0.5, axis);
  ASSERT_GT(st.ambiguous_cells, 0u);
  ASSERT_EQ(w.triangle_count(), a.triangle_count());
  for (std::size_t n = 0; n < w.triangle_count(); ++n) {
    const Triangle& tw = w.triangles[n];
    const Triangle& ta = a.triangles[n];
    ASSERT_EQ(tw, (Triangle{ta[0], ta[2], ta[1]})) << "triangle " << n;
  }
  const VerifyReport r = verify_mesh(v, 0.5, w, VerifyOptions{});
  EXPECT_TRUE(r.passed()) << r.text();
}

TEST(Embedded, SmoothedNoiseAndGyroid) {
  expect_embedded(testing::smoothed_noise(64), 0.0, "smoothed noise 64", true);
  expect_embedded(testing::smoothed_noise(64), 0.05, "smoothed noise 64");
  expect_embedded(testing::gyroid(64), 0.0, "gyroid 64");
  expect_embedded(testing::gyroid(64), 0.7, "gyroid 64");
}

// Every real volume of tests/data/real at three thresholds: an integer one and fractional
// ones, spread over the value range.
TEST(Embedded, RealVolumes) {
  const std::string root = SADDLE_TEST_DATA "/real/";
  VolumeLayout bucky;
  bucky.dims = Index3{32, 32, 32};
  bucky.type = ScalarType::u8;
  const std::vector<std::pair<std::string, VolumeLayout>> files = {
      {"bucky/Bucky.raw", bucky},
      {"nucleon/nucleon.nrrd", {}},
      {"headsq/quarter.nhdr", {}},
      {"HeadMRVolume/HeadMRVolume.mhd", {}},
      {"ironProt/ironProt.vtk", {}},
      {"carotid/carotid.vtk", {}},
      {"hydrogen/hydrogen.vti", {}},
      {"avg152T1/avg152T1_RL_nifti.nii.gz", {}},
      {"frogtissue/frogtissue.mhd", {}},
  };
  for (const auto& [file, layout] : files) {
    const Volume v = read_volume(root + file, layout);
    // Quantiles of the samples above the minimum (the background), from at most ~1M of them.
    double lo = v.value(std::uint64_t{0});
    for (std::uint64_t i = 0; i < v.sample_count(); ++i) lo = std::min(lo, v.value(i));
    std::vector<double> sample;
    const std::uint64_t step = std::max<std::uint64_t>(1, v.sample_count() / 1000000);
    for (std::uint64_t i = 0; i < v.sample_count(); i += step)
      if (v.value(i) > lo) sample.push_back(v.value(i));
    ASSERT_FALSE(sample.empty()) << file;
    std::sort(sample.begin(), sample.end());
    auto q = [&](double f) { return sample[static_cast<std::size_t>(f * double(sample.size() - 1))]; };
    const bool integral = v.type() != ScalarType::f32 && v.type() != ScalarType::f64;
    const std::vector<double> isos = integral ? std::vector<double>{std::round(q(0.3)), std::floor(q(0.6)) + 0.5,
                                                                    std::floor(q(0.9)) + 0.25}
                                              : std::vector<double>{q(0.3), q(0.6), q(0.9)};
    for (double iso : isos)
      expect_embedded(v, iso, file);
  }
}

}  // namespace
}  // namespace saddle

// The octree's row summary (accel/minmax_octree.hpp): inside the bricks a query marks, the
// cell rows whose 8-bit codes bracket the threshold's. It may keep rows without a crossed
// cell (the codes are coarse) but never drops one that has one, so an Extractor's mesh is the
// plain scan's byte for byte — checked here on smooth, noisy, tied and real volumes, at
// thresholds between and equal to sample values, for every method and thread count.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "accel/minmax_octree.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "mesh_bytes.hpp"

namespace saddle {
namespace {

using accel::CellRows;
using accel::kBrick;
using accel::MinMaxOctree;

// Whether cell row (j, k) has a cell with a corner >= t and one < t, by looking at every
// corner of every cell in x range [i0, i1).
bool row_crossed(const Volume& v, std::int64_t i0, std::int64_t i1, std::int64_t j, std::int64_t k, double t) {
  for (std::int64_t i = i0; i < i1; ++i) {
    bool black = false, white = false;
    for (int n = 0; n < 8; ++n)
      (v.value(v.linear_index(i + (n & 1), j + ((n >> 1) & 1), k + ((n >> 2) & 1))) >= t ? black : white) = true;
    if (black && white) return true;
  }
  return false;
}

// Integer-valued noise: many samples equal to integer thresholds.
Volume tied_noise(Index3 dims, std::uint32_t seed) {
  Volume v(dims, ScalarType::i16);
  std::mt19937 rng(seed);
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) v.set_value(i, double(rng() % 7));
  return v;
}

using test::expect_same_bytes;

TEST(RowSummary, KeepsEveryCellRowThatHoldsACrossedCell) {
  // Sides that are not multiples of a brick, so partial bricks and rows are covered.
  const Volume noise = tied_noise({29, 21, 19}, 3);
  const Volume sphere = testing::sphere(27, 9.3);
  for (const Volume* v : {&noise, &sphere})
    for (int threads : {1, 2}) {
      const MinMaxOctree octree(*v, threads);
      for (double t : {0.0, 1.0, 2.5, 3.0, 6.0, -3.0, 4.25}) {
        const CellRows rows = octree.cell_rows(t);
        const Index3 d = v->dims();
        for (std::int64_t k = 0; k + 1 < d[2]; ++k)
          for (std::int64_t j = 0; j + 1 < d[1]; ++j)
            for (std::int64_t bx = 0; bx * kBrick < d[0] - 1; ++bx) {
              const std::int64_t i0 = bx * kBrick, i1 = std::min(i0 + kBrick, d[0] - 1);
              if (row_crossed(*v, i0, i1, j, k, t)) {
                ASSERT_TRUE(rows.visits(bx, j, k)) << "t " << t << ", row " << j << " " << k << ", brick " << bx;
              }
            }
      }
    }
}

TEST(RowSummary, KeepsOnlyTheCrossedCellLayerOfAPlane) {
  // The plane z = 20.5: the query marks the 4 x 4 bricks of cell layer 20 (8,192 cells), the
  // row summary only that layer's 32 x 32 cells.
  Volume v({33, 33, 41}, ScalarType::f32);
  for (std::int64_t z = 0; z < 41; ++z)
    for (std::int64_t y = 0; y < 33; ++y)
      for (std::int64_t x = 0; x < 33; ++x) v.set_value(v.linear_index(x, y, z), 20.5 - double(z));
  const MinMaxOctree octree(v, 1);
  const CellRows rows = octree.cell_rows(0.0);
  EXPECT_EQ(rows.visited_bricks(), 16u);
  EXPECT_EQ(rows.visited_cells(), 32u * 32u);
  EXPECT_EQ(CellRows::all(v.dims()).visited_cells(), 32u * 32u * 40u);
  for (std::int64_t j = 0; j < 32; ++j)
    for (std::int64_t bx = 0; bx < 4; ++bx) {
      EXPECT_TRUE(rows.visits(bx, j, 20)) << j << " " << bx;
      EXPECT_FALSE(rows.visits(bx, j, 19)) << j << " " << bx;
      EXPECT_FALSE(rows.visits(bx, j, 21)) << j << " " << bx;
    }
}

TEST(RowSummary, CostsTwoBytesPerRowOfEightCells) {
  const Volume v = testing::sphere(65, 20.0);  // 8 x 8 x 8 bricks
  const MinMaxOctree octree(v, 0);
  // Levels of 8^3, 4^3, 2^3 and 1 nodes (two doubles each), then 64 rows of two codes per brick.
  EXPECT_EQ(octree.bytes(), (512u + 64u + 8u + 1u) * 16u + 512u * 128u);
}

// Thresholds for a volume: between samples, and equal to samples drawn from it (ties).
std::vector<double> thresholds(const Volume& v, std::vector<double> between, std::uint32_t seed) {
  std::mt19937 rng(seed);
  for (int i = 0; i < 3; ++i) between.push_back(v.value(rng() % v.sample_count()));
  return between;
}

void expect_extractor_is_plain_scan(const Volume& v, const std::vector<double>& isos, const std::string& name) {
  const Extractor extractor(v, 2);
  for (double iso : isos)
    for (Method m : {Method::saddle, Method::mc, Method::greedy})
      for (int threads : {1, 2}) {
        ExtractOptions o;
        o.method = m;
        o.threads = threads;
        o.normals = o.values = m == Method::saddle;
        ExtractStats plain_stats, rows_stats;
        const Mesh plain = extract(v, iso, o, &plain_stats);
        const Mesh rows = extractor.extract(iso, o, &rows_stats);
        const std::string what = name + " iso " + std::to_string(iso) + " " + std::string(method_name(m)) + " t" +
                                 std::to_string(threads);
        expect_same_bytes(plain, rows, what);
        EXPECT_EQ(plain_stats.crossed_cells, rows_stats.crossed_cells) << what;
        EXPECT_EQ(plain_stats.ambiguous_cells, rows_stats.ambiguous_cells) << what;
      }
}

TEST(RowSummary, ExtractorMeshIsThePlainScanByteForByteOnSyntheticVolumes) {
  const Volume sphere = testing::sphere(50, 17.0);
  expect_extractor_is_plain_scan(sphere, thresholds(sphere, {0.0, 3.5, -6.25}, 1), "sphere");
  const Volume gyroid = testing::gyroid(45, 3.0);
  expect_extractor_is_plain_scan(gyroid, thresholds(gyroid, {0.0, 0.7, -1.1}, 2), "gyroid");
  const Volume smooth = testing::smoothed_noise(37, 4);
  expect_extractor_is_plain_scan(smooth, thresholds(smooth, {0.0, 0.05, -0.1}, 3), "smoothed noise");
  const Volume white = testing::white_noise(26, 5);
  expect_extractor_is_plain_scan(white, thresholds(white, {0.0, 0.5}, 4), "white noise");
  const Volume tied = tied_noise({30, 23, 19}, 6);
  expect_extractor_is_plain_scan(tied, {0.0, 1.0, 3.0, 3.5, 6.0}, "tied noise");
}

TEST(RowSummary, ExtractorMeshIsThePlainScanByteForByteWithLongAndShortSpans) {
  // An ellipsoid in a wide box: rows along its top and bottom cross many bricks in a row (spans
  // longer than the bit-mask path takes), rows at its sides one or two.
  const Volume wide = testing::make_volume({150, 34, 30}, ScalarType::f32, [](auto x, auto y, auto z) {
    const double X = (double(x) - 74.5) / 70.0, Y = (double(y) - 16.5) / 14.0, Z = (double(z) - 14.5) / 12.0;
    return 1.0 - X * X - Y * Y - Z * Z;
  });
  const MinMaxOctree octree(wide, 1);
  bool long_span = false, short_span = false;
  const CellRows rows = octree.cell_rows(0.0);
  for (std::int64_t k = 0; k < 29; ++k)
    for (std::int64_t j = 0; j < 33; ++j)
      for (std::int64_t bx = 0, run = 0; bx <= 19; ++bx) {
        if (bx < 19 && rows.visits(bx, j, k)) {
          ++run;
          continue;
        }
        if (run) (run > 8 ? long_span : short_span) = true;  // over a whole 64-cell word, or a chunk or two
        run = 0;
      }
  EXPECT_TRUE(long_span && short_span) << "a weak test";
  expect_extractor_is_plain_scan(wide, thresholds(wide, {0.0, 0.4}, 8), "ellipsoid");
}

TEST(RowSummary, ExtractorMeshIsThePlainScanByteForByteOnARealVolume) {
  // 8-bit MR head, 48 x 62 x 42: flat background, integer thresholds equal to many samples.
  const Volume head = read_volume(SADDLE_TEST_DATA "/real/HeadMRVolume/HeadMRVolume.mhd");
  expect_extractor_is_plain_scan(head, thresholds(head, {40.0, 100.0, 100.5, 200.0}, 7), "HeadMRVolume");
}

TEST(RowSummary, SmoothedAndClosedMeshesThroughTheExtractorAreThePlainScans) {
  // A sphere cut by the box's faces, so that the closed solid has caps.
  const Volume v = testing::sphere(40, 23.0);
  const Extractor extractor(v, 1);
  ExtractOptions smooth;
  smooth.smooth = 3;
  expect_same_bytes(extract(v, 2.0, smooth), extractor.extract(2.0, smooth), "smoothed");
  ExtractOptions closed;
  closed.closed = true;
  const Mesh solid = extractor.extract(2.0, closed);
  EXPECT_GT(solid.triangle_count(), extractor.extract(2.0).triangle_count()) << "no caps: a weak test";
  expect_same_bytes(extract(v, 2.0, closed), solid, "closed");
}

}  // namespace
}  // namespace saddle

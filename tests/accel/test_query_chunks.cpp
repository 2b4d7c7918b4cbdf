// The counting pass visits chunks of 16 cells (two bricks) of the cell rows an octree query
// keeps, computes their sample rows' colour bits (SSE2 compares for contiguous float rows,
// colour bytes packed otherwise) and keeps them for the next cell row. Checked here where that
// can go wrong: visited bricks at the edges of bricks, chunks and 64-cell words, rows whose
// length is not a multiple of any of them, rows that visit nothing between rows that do, every
// sample type (float32 takes the compares, the others the bytes) and views whose x stride is
// not 1. The reference is independent of the pass: the crossed cells counted by looking at
// every corner of every cell, and the same samples in another type or layout giving the same
// bytes.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "accel/minmax_octree.hpp"
#include "extract/pipeline.hpp"
#include "extract/strided.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "mesh_bytes.hpp"

namespace saddle {
namespace {

using test::expect_same_bytes;

// Cells with a corner >= t and one < t, by looking at every corner of every cell.
std::uint64_t crossed_cells(const Volume& v, double t) {
  const Index3 d = v.dims();
  std::uint64_t n = 0;
  for (std::int64_t k = 0; k + 1 < d[2]; ++k)
    for (std::int64_t j = 0; j + 1 < d[1]; ++j)
      for (std::int64_t i = 0; i + 1 < d[0]; ++i) {
        int black = 0;
        for (int c = 0; c < 8; ++c)
          black += v.value(v.linear_index(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1))) >= t;
        n += black != 0 && black != 8;
      }
  return n;
}

// Integer samples 0..6 (exact in every type), 0 but for what each sample row holds: nothing,
// spikes at the edges of bricks, chunks and words (x = 7, 8, 15, 16, 31, 32, 63, 64, 65 and the
// last sample), spikes at random places, or noise; rows of one kind come in runs, so that a
// cell row's chunks are partly those of the row before.
Volume edge_spikes(std::int64_t nx, ScalarType type, std::uint32_t seed) {
  const std::int64_t ny = 13, nz = 11;
  Volume v({nx, ny, nz}, type);
  std::mt19937 rng(seed);
  const std::int64_t edges[] = {7, 8, 15, 16, 31, 32, 63, 64, 65, nx - 1};
  int kind = 0;
  for (std::int64_t z = 0; z < nz; ++z)
    for (std::int64_t y = 0; y < ny; ++y) {
      if (rng() % 3 == 0) kind = static_cast<int>(rng() % 4);
      std::vector<double> row(static_cast<std::size_t>(nx), 0.0);
      if (kind == 1)
        for (std::int64_t e : edges)
          if (e < nx && rng() % 2) row[static_cast<std::size_t>(e)] = double(3 + rng() % 4);
      if (kind == 2)
        for (int s = 0; s < 3; ++s) row[rng() % static_cast<std::size_t>(nx)] = double(rng() % 7);
      if (kind == 3)
        for (double& x : row) x = double(rng() % 7);
      for (std::int64_t x = 0; x < nx; ++x) v.set_value(v.linear_index(x, y, z), row[static_cast<std::size_t>(x)]);
    }
  return v;
}

TEST(QueryChunks, EdgesOfBricksChunksAndWordsGiveThePlainScanAndEveryCrossedCell) {
  for (std::int64_t nx : {2, 3, 9, 16, 17, 18, 33, 63, 64, 65, 66, 81, 129, 130, 131, 200}) {
    const Volume reference = edge_spikes(nx, ScalarType::f32, static_cast<std::uint32_t>(nx));
    const Extractor reference_extractor(reference, 1);
    for (double t : {2.5, 3.0}) {
      ExtractOptions o;
      o.normals = o.values = true;
      ExtractStats stats;
      const Mesh expected = extract(reference, t, o, &stats);
      const std::string at = "nx " + std::to_string(nx) + " t " + std::to_string(t);
      EXPECT_EQ(stats.crossed_cells, crossed_cells(reference, t)) << at;
      if (nx >= 16) EXPECT_GT(expected.triangle_count(), 0u) << at << ": a weak test";
      for (ScalarType type : {ScalarType::f32, ScalarType::f64, ScalarType::i16, ScalarType::u16, ScalarType::u8}) {
        const Volume v = type == ScalarType::f32 ? edge_spikes(nx, type, static_cast<std::uint32_t>(nx)) : [&] {
          Volume c(reference.dims(), type);
          for (std::uint64_t i = 0; i < c.sample_count(); ++i) c.set_value(i, reference.value(i));
          return c;
        }();
        const Extractor extractor(v, 2);
        for (int threads : {1, 2}) {
          o.threads = threads;
          const std::string what = at + " " + std::string(scalar_name(type)) + " t" + std::to_string(threads);
          ExtractStats plain_stats, query_stats;
          expect_same_bytes(extract(v, t, o, &plain_stats), expected, what + " plain");
          expect_same_bytes(extractor.extract(t, o, &query_stats), expected, what + " query");
          EXPECT_EQ(plain_stats.crossed_cells, stats.crossed_cells) << what;
          EXPECT_EQ(query_stats.crossed_cells, stats.crossed_cells) << what;
        }
      }
      expect_same_bytes(reference_extractor.extract(t, o), expected, at + " query of the first extractor");
    }
  }
}

TEST(QueryChunks, ViewsWhoseXStrideIsNotOneGiveTheContiguousMesh) {
  // Strides other than 1 along x take the colour bytes, whatever the type.
  for (std::int64_t nx : {17, 66, 131}) {
    const Volume v = edge_spikes(nx, ScalarType::f32, 7u + static_cast<std::uint32_t>(nx));
    const Extractor contiguous(v, 1);
    for (const testing::Layout& layout : testing::strided_layouts()) {
      const testing::StridedCopy copy(v, layout);
      const Extractor strided(copy.view(), 2);
      for (double t : {2.5, 3.0}) {
        ExtractOptions o;
        o.normals = true;
        const std::string what = layout.name + " nx " + std::to_string(nx) + " t " + std::to_string(t);
        const Mesh expected = extract(v, t, o);
        ASSERT_GT(expected.triangle_count(), 0u) << what << ": a weak test";
        expect_same_bytes(contiguous.extract(t, o), expected, what + " contiguous query");
        expect_same_bytes(extract(copy.view(), t, o), expected, what + " plain");
        expect_same_bytes(strided.extract(t, o), expected, what + " query");
      }
    }
  }
}

TEST(QueryChunks, RowsOfListedBricksGiveThePlainScan) {
  // pipeline::run over the bricks an octree query marks, every cell row of each (no row
  // summary): the chunks of whole bricks.
  const Volume v = testing::sphere(77, 21.5);
  const accel::MinMaxOctree octree(v, 1);
  for (double t : {0.0, 3.25, -9.0}) {
    std::vector<std::uint8_t> active;
    octree.query(t, active);
    const accel::CellRows rows = accel::CellRows::bricks(v.dims(), active);
    EXPECT_GT(rows.visited_cells(), octree.cell_rows(t).visited_cells()) << t;
    ExtractOptions o;
    o.normals = true;
    expect_same_bytes(pipeline::run(v.view(), t, o, rows, nullptr), extract(v, t, o), "t " + std::to_string(t));
  }
}

}  // namespace
}  // namespace saddle

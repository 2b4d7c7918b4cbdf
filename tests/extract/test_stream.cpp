// Out-of-core extraction: z-slabs from a SlabSource, meshes streamed to their files. Every file
// must be byte for byte the one write_mesh writes for extract()'s mesh, for every slab size
// (one layer, a few, more than the volume has), thread count, option and format.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "extract/pipeline.hpp"
#include "extract/view_slab_source.hpp"
#include "extract/scratch_dir.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "sanitized.hpp"

namespace saddle {
namespace {

using test::kSanitizedBuild;

namespace fs = std::filesystem;

using test::bytes_of;
using test::make_scratch_dir;

class Stream : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = make_scratch_dir("saddle-stream-");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    return names;
  }
  fs::path dir_;
};

struct Format {
  const char* name;
  MeshFormat format;
  bool ascii;
};
// Every streamable format; normals go only where the format stores them (as the CLI allows).
constexpr Format kFormats[] = {{"ply", MeshFormat::ply, false},
                               {"ascii.ply", MeshFormat::ply, true},
                               {"stl", MeshFormat::stl, false},
                               {"obj", MeshFormat::obj, false},
                               {"off", MeshFormat::off, false}};

// Streams `isos` into every format with the given slab size and threads, and compares each
// file with write_mesh of extract()'s mesh.
void expect_same_files(const fs::path& dir, const Volume& volume, const std::vector<double>& isos,
                       const ExtractOptions& options, const std::vector<std::int64_t>& slab_sizes,
                       const std::vector<int>& threads, const std::string& what) {
  std::vector<std::string> reference;
  for (double iso : isos) {
    const Mesh mesh = extract(volume, iso, options);
    for (const Format& f : kFormats) {
      const fs::path p = dir / ("reference." + std::string(f.name));
      MeshWriteOptions w;
      w.format = f.format;
      w.ascii = f.ascii;
      write_mesh(mesh, p, w);
      reference.push_back(bytes_of(p));
    }
  }
  for (int t : threads)
    for (std::int64_t slab : slab_sizes) {
      std::vector<StreamTarget> targets;
      for (std::size_t i = 0; i < isos.size(); ++i)
        for (const Format& f : kFormats) {
          StreamTarget target;
          target.iso = isos[i];
          target.path = dir / (std::to_string(i) + "." + f.name);
          target.write.format = f.format;
          target.write.ascii = f.ascii;
          targets.push_back(target);
        }
      ExtractOptions o = options;
      o.threads = t;
      StreamOptions so;
      so.slab_layers = slab;
      testing::VolumeSlabSource source(volume);
      const StreamStats st = extract_stream(source, targets, o, so);
      ASSERT_EQ(st.surfaces.size(), targets.size());
      // Layers shared by neighbouring slabs are read once.
      EXPECT_EQ(st.bytes_read, volume.byte_count()) << what;
      for (std::size_t n = 0; n < targets.size(); ++n)
        EXPECT_TRUE(bytes_of(targets[n].path) == reference[n])
            << what << ": " << targets[n].path.filename() << " differs with " << slab << "-layer slabs, " << t
            << " threads";
    }
}

const std::vector<std::int64_t> kSlabSizes = {1, 2, 3, 7, 1000};

TEST_F(Stream, SameBytesAsInMemoryForEverySlabSizeAndThreadCount) {
  const Volume volume = testing::smoothed_noise(22);
  ExtractOptions options;
  expect_same_files(dir_, volume, {0.0}, options, {1, 2, 3, 5, 20, 21, 22, 1000}, {1, 2}, "smoothed noise");
}

// The fill takes the interior vertices the embedding check placed while counting (kept per
// cell layer, released with it): out-of-core slabs and other thread counts write the bytes of
// the in-memory run where many cells hold interior vertices.
TEST_F(Stream, SameBytesWhereTheCheckPlacesInteriorVertices) {
  const Volume volume = testing::white_noise(20, 5);
  ExtractStats stats;
  const Mesh mesh = extract(volume, 0.0, ExtractOptions{}, &stats);
  ASSERT_GT(stats.interior_vertices, 200u) << "white noise 20: too few interior vertices to exercise the check";
  expect_same_files(dir_, volume, {0.0}, ExtractOptions{}, kSlabSizes, {1, 2}, "white noise");
}

TEST_F(Stream, SameBytesWithNormalsAndValues) {
  const Volume volume = testing::gyroid(20, 2.0);
  ExtractOptions options;
  options.normals = true;
  options.values = true;
  expect_same_files(dir_, volume, {0.1}, options, kSlabSizes, {1, 2}, "gyroid, normals and values");
}

TEST_F(Stream, SameBytesForEveryMethodFlippedAndInEveryFrame) {
  Volume volume = testing::smoothed_noise(16, 7);
  volume.set_spacing({0.5, 1.5, 2.0});
  volume.set_origin({10, -3, 7});
  volume.set_direction({0, 1, 0, -1, 0, 0, 0, 0, 1});
  for (Method m : {Method::mc, Method::greedy, Method::saddle})
    for (Frame frame : {Frame::world, Frame::index}) {
      ExtractOptions options;
      options.method = m;
      options.frame = frame;
      options.flip = m == Method::greedy;
      options.normals = true;
      expect_same_files(dir_, volume, {0.02}, options, {1, 4, 1000}, {2}, std::string(method_name(m)));
    }
}

TEST_F(Stream, SeveralThresholdsInOnePass) {
  const Volume volume = testing::smoothed_noise(18, 3);
  ExtractOptions options;
  options.normals = true;
  expect_same_files(dir_, volume, {-0.05, 0.0, 0.04}, options, {1, 6}, {2}, "three thresholds");
}

TEST_F(Stream, WhiteNoiseWithEmbeddedCells) {
  // Noise makes every kind of cell, including those the embedding re-triangulates.
  const Volume volume = testing::white_noise(14, 5);
  ExtractOptions options;
  options.normals = true;
  expect_same_files(dir_, volume, {0.0}, options, {1, 2, 13, 1000}, {1, 2}, "white noise");
}

struct RealVolume {
  const char* path;
  VolumeLayout layout;
  double iso;
};

TEST_F(Stream, SameBytesOnRealVolumes) {
  VolumeLayout bucky;
  bucky.dims = Index3{32, 32, 32};
  bucky.type = ScalarType::u8;
  const RealVolume volumes[] = {
      {"real/bucky/Bucky.raw", bucky, 100},
      {"real/headsq/quarter.nhdr", {}, 1200},
      {"real/HeadMRVolume/HeadMRVolume.mhd", {}, 80},
      {"real/carotid/carotid.vtk", {}, 150},
      {"real/hydrogen/hydrogen.vti", {}, 0.2},
  };
  for (const RealVolume& r : volumes) {
    const Volume volume = read_volume(std::string(SADDLE_TEST_DATA "/") + r.path, r.layout);
    for (bool normals : {false, true}) {
      ExtractOptions options;
      options.normals = normals;
      // Under a sanitizer one slab size of several per slab and one thread count.
      if (kSanitizedBuild) {
        expect_same_files(dir_, volume, {r.iso}, options, {5}, {2}, r.path);
      } else {
        expect_same_files(dir_, volume, {r.iso}, options, {1, 5, 1000}, {1, 2}, r.path);
      }
    }
  }
}

TEST_F(Stream, AMemoryLimitPicksSlabsThatFitAndKeepsTheBytes) {
  // Layers of 160 x 160 cells: 300 KiB of samples and (at most) records each.
  const Volume volume = testing::make_volume({160, 160, 48}, ScalarType::f32, [](auto x, auto y, auto z) {
    const double X = 0.1 * static_cast<double>(x), Y = 0.1 * static_cast<double>(y), Z = 0.1 * static_cast<double>(z);
    return std::sin(X) * std::cos(Y) + std::sin(Y) * std::cos(Z) + std::sin(Z) * std::cos(X);
  });
  ExtractOptions options;
  options.normals = true;
  StreamOptions so;
  so.memory_limit = 1;
  try {
    (void)plan_stream(volume.view(), 1, options, so);
    FAIL() << "a one-byte limit was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    EXPECT_NE(std::string(e.what()).find("cannot hold one slab of this 160 x 160 x 48 float32 volume: at least"),
              std::string::npos)
        << e.what();
  }
  const fs::path in_memory = dir_ / "a.ply", streamed = dir_ / "b.ply";
  write_mesh(extract(volume, 0.0, options), in_memory);
  // Some MiB above the minimum (what the process holds moves by a MiB or so between two
  // plans): slabs of some layers, the same file.
  StreamOptions probe;
  probe.memory_limit = std::uint64_t{1} << 40;
  so.memory_limit = plan_stream(volume.view(), 1, options, probe).minimum_limit + (std::uint64_t{6} << 20);
  testing::VolumeSlabSource source(volume);
  StreamTarget target;
  target.path = streamed;
  const StreamStats st = extract_stream(source, {target}, options, so);
  EXPECT_GE(st.plan.slab_layers, 1);
  EXPECT_LT(st.plan.slab_layers, 40);
  EXPECT_GT(st.slabs, 1);
  EXPECT_LE(st.plan.estimated_peak, so.memory_limit);
  EXPECT_EQ(bytes_of(streamed), bytes_of(in_memory));
}

// A cell layer whose mesh alone outgrows the room left for mesh arrays is refused, naming it.
TEST_F(Stream, ALayerTooLargeForTheOutputBudgetIsRefused) {
  const Volume volume = testing::gyroid(16, 2.0);
  struct Feed : pipeline::SlabFeed {
    const Volume& v;
    explicit Feed(const Volume& vol) : v(vol) {}
    const std::byte* layers(std::int64_t z0, std::int64_t) override {
      return v.bytes() + static_cast<std::size_t>(z0 * 16 * 16) * sizeof(float);
    }
    void emit(std::size_t, const Mesh&, std::uint64_t, std::size_t) override {}
  } feed(volume);
  pipeline::SlabPlan plan;
  plan.slab_layers = 4;
  plan.output_bytes = 100;
  try {
    (void)pipeline::run_slabs(volume.view(), {0.0}, {}, plan, feed);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    EXPECT_NE(std::string(e.what()).find("bytes of mesh in cell layer 0 alone, more than the 100 the memory limit leaves"),
              std::string::npos)
        << e.what();
  }
}

// What a distributed run does: each rank counts its range of cell layers, takes the exclusive
// prefix of the ranks' totals as its bases, and meshes its range. The ranks' parts, joined in
// rank order, are extract()'s mesh, for any rank count, more ranks than layers included.
TEST_F(Stream, LayerRangesWithPrefixBasesJoinToTheWholeMesh) {
  const Volume volume = testing::smoothed_noise(13, 4);
  ExtractOptions options;
  options.normals = true;
  options.values = true;
  const Mesh whole = extract(volume, 0.0, options);
  ASSERT_GT(whole.triangle_count(), 100u);
  struct Feed : pipeline::SlabFeed {
    const Volume& v;
    Mesh joined;
    explicit Feed(const Volume& vol) : v(vol) {}
    const std::byte* layers(std::int64_t z0, std::int64_t) override {
      return v.bytes() + static_cast<std::size_t>(z0 * 13 * 13) * sizeof(float);
    }
    void emit(std::size_t, const Mesh& part, std::uint64_t first_vertex, std::size_t vertices) override {
      EXPECT_EQ(first_vertex, joined.positions.size());
      joined.positions.insert(joined.positions.end(), part.positions.begin(), part.positions.begin() + static_cast<std::ptrdiff_t>(vertices));
      joined.normals.insert(joined.normals.end(), part.normals.begin(), part.normals.begin() + static_cast<std::ptrdiff_t>(vertices));
      joined.values.insert(joined.values.end(), part.values.begin(), part.values.begin() + static_cast<std::ptrdiff_t>(vertices));
      joined.triangles.insert(joined.triangles.end(), part.triangles.begin(), part.triangles.end());
    }
  };
  const std::int64_t layers = 12;
  for (int ranks : {1, 2, 3, 4, 5, 12, 17}) {
    std::vector<pipeline::SlabTotals> totals(static_cast<std::size_t>(ranks));
    auto range = [&](int r) { return std::pair{layers * r / ranks, layers * (r + 1) / ranks}; };
    for (int r = 0; r < ranks; ++r) {
      Feed counter(volume);
      pipeline::SlabPlan plan;
      plan.slab_layers = 2;
      std::tie(plan.first_layer, plan.end_layer) = range(r);
      plan.count_only = true;
      std::vector<pipeline::SlabTotals> t;
      (void)pipeline::run_slabs(volume.view(), {0.0}, options, plan, counter, {}, &t);
      ASSERT_EQ(t.size(), 1u);
      totals[static_cast<std::size_t>(r)] = t[0];
      EXPECT_TRUE(counter.joined.positions.empty());
    }
    Feed feed(volume);
    std::uint64_t vbase = 0, tbase = 0, crossed = 0;
    for (int r = 0; r < ranks; ++r) {
      pipeline::SlabPlan plan;
      plan.slab_layers = 3;
      plan.write_top = r % 2 == 1;
      std::tie(plan.first_layer, plan.end_layer) = range(r);
      plan.first_vertex = vbase;
      plan.first_triangle = tbase;
      crossed += pipeline::run_slabs(volume.view(), {0.0}, options, plan, feed)[0].crossed_cells;
      vbase += totals[static_cast<std::size_t>(r)].vertices;
      tbase += totals[static_cast<std::size_t>(r)].triangles;
    }
    EXPECT_EQ(vbase, whole.vertex_count()) << ranks;
    EXPECT_EQ(tbase, whole.triangle_count()) << ranks;
    ExtractStats all;
    (void)extract(volume, 0.0, options, &all);
    EXPECT_EQ(crossed, all.crossed_cells) << ranks << " ranks count every cell once";
    EXPECT_TRUE(feed.joined.positions == whole.positions) << ranks << " ranks";
    EXPECT_TRUE(feed.joined.normals == whole.normals) << ranks << " ranks";
    EXPECT_TRUE(feed.joined.values == whole.values) << ranks << " ranks";
    EXPECT_TRUE(feed.joined.triangles == whole.triangles) << ranks << " ranks";
  }
}

TEST_F(Stream, NonFiniteSamplesAreFoundAsSlabsArriveAndLeaveNoFile) {
  Volume volume = testing::gyroid(12, 1.0);
  volume.set_value(volume.linear_index(3, 4, 9), std::nan(""));
  std::string in_memory;
  try {
    (void)extract(volume, 0.0);
  } catch (const Error& e) {
    in_memory = e.what();
  }
  ASSERT_FALSE(in_memory.empty());
  testing::VolumeSlabSource source(volume);
  StreamTarget target;
  target.path = dir_ / "out.ply";
  StreamOptions so;
  so.slab_layers = 2;
  try {
    (void)extract_stream(source, {target}, {}, so);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(std::string(e.what()), in_memory);
  }
  EXPECT_TRUE(files().empty());
}

TEST_F(Stream, WholeMeshOptionsAndFormatsAreRefused) {
  const Volume volume = testing::gyroid(8, 1.0);
  testing::VolumeSlabSource source(volume);
  StreamTarget target;
  target.path = dir_ / "out.ply";
  const auto code_of = [&](const ExtractOptions& o, const StreamTarget& t) {
    try {
      (void)extract_stream(source, {t}, o);
    } catch (const Error& e) {
      return std::pair{e.code(), std::string(e.what())};
    }
    return std::pair{ErrorCode::internal, std::string("no error")};
  };
  ExtractOptions closed;
  closed.closed = true;
  EXPECT_EQ(code_of(closed, target).first, ErrorCode::usage) << code_of(closed, target).second;
  ExtractOptions smooth;
  smooth.smooth = 3;
  EXPECT_EQ(code_of(smooth, target).first, ErrorCode::usage);
  ExtractOptions smoothstep;
  smoothstep.interpolant = Interpolant::smoothstep;
  EXPECT_EQ(code_of(smoothstep, target).first, ErrorCode::usage);
  StreamTarget vtp = target;
  vtp.path = dir_ / "out.vtp";
  const auto refused = code_of({}, vtp);
  EXPECT_EQ(refused.first, ErrorCode::usage);
  EXPECT_NE(refused.second.find("VTP and GLB files cannot be written while the mesh is made in slabs"), std::string::npos)
      << refused.second;
  EXPECT_TRUE(files().empty());
}

TEST_F(Stream, AnUnwritableOutputFailsBeforeReadingAndLeavesNothing) {
  const Volume volume = testing::gyroid(8, 1.0);
  testing::VolumeSlabSource source(volume);
  StreamTarget good, bad;
  good.path = dir_ / "good.ply";
  bad.path = dir_ / "missing" / "bad.ply";
  try {
    (void)extract_stream(source, {good, bad});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
  }
  EXPECT_TRUE(source.reads.empty());
  EXPECT_TRUE(files().empty());
}

}  // namespace
}  // namespace saddle

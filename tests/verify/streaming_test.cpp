// Streamed verification (VerifyOptions::memory_limit, verify_streaming.cpp): the report of the
// checks run a slab of cell layers at a time is the in-memory report, bit for bit (text and
// JSON, seconds aside), for one slab, two and many, on passing meshes and on failing ones, with
// the volume in memory and read through a VerifySlabReader; a limit too small for one layer is
// Error(too_large) naming a minimum that works.
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "sanitized.hpp"
#include "verify/internal.hpp"
#include "verify/streamed_fixtures.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

TEST(StreamedVerify, ExtractedMeshesGiveTheInMemoryReport) {
  const std::vector<std::pair<std::string, Volume>> volumes = [] {
    std::vector<std::pair<std::string, Volume>> v;
    v.emplace_back("noise 12x11x10", noise_volume({12, 11, 10}, 3));
    v.emplace_back("noise 9x13x17", noise_volume({9, 13, 17}, 5));
    v.emplace_back("gyroid 20", gyroid_volume(20));
    v.emplace_back("demo 40", make_demo_volume(40));
    return v;
  }();
  for (const auto& [name, volume] : volumes) {
    const double iso = name.rfind("demo", 0) == 0 ? 0.0 : 0.1;
    const Mesh mesh = extract(volume, iso);
    ASSERT_GT(mesh.triangles.size(), 100u) << name;
    // The demo volume's world frame (spacing 2/39, origin -1) rounds some vertices a hair outside
    // their cells: its self-intersections are searched on a uniform grid, streamed as the pairs
    // of overlapping boxes each slab owns.
    const bool by_cell = verify_mesh(volume, iso, mesh).find("self_intersections")->summary.find("within a cell") !=
                         std::string::npos;
    EXPECT_EQ(by_cell, name.rfind("demo", 0) != 0) << name;
    expect_streamed_reports(volume, iso, mesh, {}, name);
    if (kSanitizedBuild) continue;  // the options below run the same slab code on other settings
    VerifyOptions index;
    index.frame = Frame::index;
    index.normals = NormalDirection::toward_increasing;  // fails the normals check
    // Read as indices, the demo's world positions put its cells at odds with the truth's
    // partition, which the slabs compare a cell layer at a time.
    expect_streamed_reports(volume, iso, mesh, index, name + ", index frame, wrong normals");
    VerifyOptions subset;
    subset.subset = true;
    subset.check_geometry = false;
    expect_streamed_reports(volume, iso, mesh, subset, name + ", subset");
    VerifyOptions no_pairs;
    no_pairs.check_self_intersections = false;
    expect_streamed_reports(volume, iso, mesh, no_pairs, name + ", no self-intersections");
  }
}

TEST(StreamedVerify, RealVolumesAndTheirMeshesGiveTheInMemoryReport) {
  const std::filesystem::path data = SADDLE_TEST_DATA;
  VolumeLayout bucky;
  bucky.dims = Index3{32, 32, 32};
  bucky.type = ScalarType::u8;
  const Volume b = read_volume(data / "real" / "bucky" / "Bucky.raw", bucky);
  expect_streamed_reports(b, 127.5, extract(b, 127.5), {}, "Bucky");
  ExtractOptions smooth;
  smooth.smooth = 3;
  VerifyOptions moved;
  moved.max_displacement = 0.05;  // the smoothed mesh fails it
  expect_streamed_reports(b, 127.5, extract(b, 127.5, smooth), moved, "Bucky smoothed");
}

TEST(StreamedVerify, FailingMeshesGiveTheInMemoryReport) {
  const Volume v = noise_volume({14, 12, 13}, 7);
  const double iso = 0.1;
  const Mesh good = extract(v, iso);
  {
    Mesh flipped = good;
    std::swap(flipped.triangles[flipped.triangles.size() / 2][0], flipped.triangles[flipped.triangles.size() / 2][1]);
    const VerifyReport r = verify_mesh(v, iso, flipped);
    EXPECT_FALSE(r.find("orientation")->passed) << r.text();
    expect_streamed_reports(v, iso, flipped, {}, "flipped triangle");
  }
  {
    Mesh duplicate = good;
    // A copy of a vertex, used by one of its triangles: the welded check fails, the rest holds.
    const std::uint32_t corner = duplicate.triangles[10][0];
    duplicate.positions.push_back(duplicate.positions[corner]);
    duplicate.triangles[10][0] = static_cast<std::uint32_t>(duplicate.positions.size() - 1);
    duplicate.positions.push_back({1.5f, 2.5f, 3.5f});  // and one vertex no triangle uses
    const VerifyReport r = verify_mesh(v, iso, duplicate);
    EXPECT_FALSE(r.find("welded")->passed) << r.text();
    EXPECT_TRUE(r.find("partition")->passed) << r.text();
    expect_streamed_reports(v, iso, duplicate, {}, "duplicate vertex");
  }
  {
    Mesh repeated = good;
    repeated.triangles.push_back(repeated.triangles[5]);  // a duplicate triangle
    repeated.triangles.push_back({repeated.triangles[7][0], repeated.triangles[7][0], repeated.triangles[7][1]});
    const VerifyReport r = verify_mesh(v, iso, repeated);
    EXPECT_FALSE(r.find("duplicate_triangles")->passed) << r.text();
    expect_streamed_reports(v, iso, repeated, {}, "duplicate and degenerate triangles");
  }
  {
    Mesh hole = good;
    hole.triangles.erase(hole.triangles.begin() + static_cast<std::ptrdiff_t>(hole.triangles.size() / 3));
    const VerifyReport r = verify_mesh(v, iso, hole);
    EXPECT_FALSE(r.find("holes")->passed) << r.text();
    expect_streamed_reports(v, iso, hole, {}, "hole");
  }
  {
    // Wrong topology: a face decided the other way in both its cells.
    // MC33 3.2 in cell (1,1,1) with its face y = 1 decided the other way (verify_mesh_test).
    const std::array<double, 8> case32{0.2334783673286438,  0.1304589807987213, 0.27774786949157715,
                                       -0.13188882172107697, 0.5567839741706848, 0.8361064791679382,
                                       -0.8398696184158325,  0.146814227104187};
    const Volume cell = embed_cell({4, 4, 6}, {1, 1, 1}, case32, 1.0);
    MesherOptions wrong;
    wrong.flipped_faces = {{1, 2, 1, 1}};
    const Mesh m = mesh_by_rule(cell, 0.0, wrong);
    const VerifyReport r = verify_mesh(cell, 0.0, m);
    EXPECT_FALSE(r.passed()) << r.text();
    expect_streamed_reports(cell, 0.0, m, {}, "wrong topology");
  }
}

TEST(StreamedVerify, IntersectingTrianglesAreListedAsInMemory) {
  // Two tilted copies of a mesh's triangles pushed into each other's cells, in several layers.
  const Volume v = noise_volume({10, 10, 12}, 9);
  Mesh m = extract(v, 0.1);
  const std::size_t n = m.triangles.size();
  for (std::size_t t = 0; t < n; t += n / 5) {
    const Triangle& tri = m.triangles[t];
    std::array<float, 3> c{};
    for (std::uint32_t k : tri)
      for (std::size_t a = 0; a < 3; ++a) c[a] += m.positions[k][a] / 3.0f;
    // A small triangle through the centroid, across the original.
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.push_back({c[0] - 0.01f, c[1] + 0.003f, c[2] - 0.02f});
    m.positions.push_back({c[0] + 0.01f, c[1] - 0.002f, c[2] + 0.02f});
    m.positions.push_back({c[0] + 0.001f, c[1] + 0.02f, c[2] + 0.001f});
    m.triangles.push_back({base, base + 1, base + 2});
  }
  const VerifyReport r = verify_mesh(v, 0.1, m);
  const VerifyCheck* self = r.find("self_intersections");
  ASSERT_NE(self, nullptr);
  EXPECT_FALSE(self->passed) << r.text();
  expect_streamed_reports(v, 0.1, m, {}, "intersecting triangles");
}

TEST(StreamedVerify, IntersectingPairsInManySlabsAreListedAsInMemory) {
  // The cell of issue 9 and the mesh saddle once made of it, whose triangles cross in 4 pairs
  // with every other check passing (tests/data/verify/self_intersections), stacked in z: cell k
  // is the cell mirrored about its bottom face when k is odd, its mesh mirrored alike (winding
  // reversed), the vertices on the shared faces merged.
  const std::filesystem::path dir = std::filesystem::path(SADDLE_TEST_DATA) / "verify" / "self_intersections";
  VolumeLayout layout;
  layout.dims = Index3{2, 2, 2};
  layout.type = ScalarType::f64;
  layout.endian = Endian::little;
  const Volume cell = read_volume(dir / "issue9_cell.f64", layout);
  const Mesh piece = read_mesh(dir / "issue9_cell.saddle.ply");
  constexpr std::int64_t kCells = 9;
  const Volume v = make_volume({2, 2, kCells + 1}, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return cell.data<double>()[i + 2 * j + 4 * (k % 2)];
  });
  Mesh m;
  std::map<std::array<float, 3>, std::uint32_t> index;
  for (std::int64_t k = 0; k < kCells; ++k) {
    std::vector<std::uint32_t> ids;
    for (std::array<float, 3> p : piece.positions) {
      p[2] = k % 2 == 0 ? p[2] + static_cast<float>(k) : static_cast<float>(k + 1) - p[2];
      const auto [it, added] = index.emplace(p, static_cast<std::uint32_t>(m.positions.size()));
      if (added) m.positions.push_back(p);
      ids.push_back(it->second);
    }
    for (const Triangle& t : piece.triangles)
      m.triangles.push_back(k % 2 == 0 ? Triangle{ids[t[0]], ids[t[1]], ids[t[2]]}
                                       : Triangle{ids[t[0]], ids[t[2]], ids[t[1]]});
  }
  const VerifyReport r = verify_mesh(v, 0.5, m);
  EXPECT_EQ(r.intersecting_pair_count, 4u * kCells) << r.text();
  for (const VerifyCheck& c : r.checks) {
    if (c.name != "self_intersections") {
      EXPECT_TRUE(c.passed) << c.name << ": " << c.summary;
    }
  }
  expect_streamed_reports(v, 0.5, m, {}, "issue 9 cells stacked");
  VerifyOptions few;
  few.max_listed_cells = 5;  // the first pairs and cells, in order, across slabs
  expect_streamed_reports(v, 0.5, m, few, "issue 9 cells stacked, 5 listed");
}

TEST(StreamedVerify, ALimitBelowTheInMemoryNeedStreamsWithTheSameReport) {
  const Volume v = gyroid_volume(48);
  const Mesh mesh = extract(v, 0.1);
  const std::string in_memory = full_report(verify_mesh(v, 0.1, mesh));
  const std::uint64_t whole = verify_memory_estimate(v.dims(), mesh.positions.size(), mesh.triangles.size());
  // The one-layer minimum is the fixed part of a slab's estimate plus a few layers' triangles.
  VerifyOptions options;
  options.memory_limit = whole - 1;
  verify_detail::streamed_slabs() = -1;
  EXPECT_EQ(full_report(verify_mesh(v, 0.1, mesh, options)), in_memory);
  EXPECT_GE(verify_detail::streamed_slabs(), 1);
}

TEST(StreamedVerify, ALimitTooSmallForOneLayerNamesAMinimumThatWorks) {
  const Volume v = gyroid_volume(24);
  const Mesh mesh = extract(v, 0.1);
  VerifyOptions options;
  options.memory_limit = 1 << 20;
  std::string minimum;
  try {
    verify_mesh(v, 0.1, mesh, options);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    EXPECT_EQ(e.context(), "verify");
    const std::string prefix = "a limit of at least ";
    ASSERT_EQ(e.hint().rfind(prefix, 0), 0u) << e.hint();
    minimum = e.hint().substr(prefix.size(), e.hint().size() - prefix.size() - std::string(" would do").size());
    EXPECT_EQ(e.problem(), "checking " + std::to_string(mesh.triangles.size()) + " triangles against a 24 x 25 x 26 "
                           "volume needs about " + minimum + " of working memory, over the limit of 1M");
  }
  ASSERT_EQ(minimum.back(), 'M') << minimum;
  options.memory_limit = std::stoull(minimum) << 20;
  EXPECT_TRUE(verify_mesh(v, 0.1, mesh, options).passed());
}

// A VerifySlabReader over a volume in memory, counting the samples it copies.
struct CountingReader {
  const Volume* volume;
  std::shared_ptr<std::uint64_t> samples = std::make_shared<std::uint64_t>(0);
  void operator()(std::int64_t k0, std::int64_t k1, void* out) const {
    const auto layer = static_cast<std::size_t>(volume->dims()[0] * volume->dims()[1]) * scalar_size(volume->type());
    std::memcpy(out, volume->bytes() + static_cast<std::size_t>(k0) * layer, static_cast<std::size_t>(k1 - k0) * layer);
    *samples += static_cast<std::uint64_t>(k1 - k0) * static_cast<std::uint64_t>(volume->dims()[0] * volume->dims()[1]);
  }
};

TEST(StreamedVerify, ASlabReaderGivesTheSameReport) {
  const Volume v = gyroid_volume(30);
  const Mesh mesh = extract(v, 0.1);
  const std::string in_memory = full_report(verify_mesh(v, 0.1, mesh));
  VolumeView geometry = v.view();
  geometry.data = nullptr;
  const CountingReader whole{&v};
  EXPECT_EQ(full_report(verify_mesh(geometry, whole, 0.1, mesh)), in_memory) << "no limit: read whole";
  EXPECT_EQ(*whole.samples, v.view().sample_count());
  for (const std::int64_t layers : {1, 4}) {
    const ForcedSlabs forced(layers);
    const CountingReader slabs{&v};
    EXPECT_EQ(full_report(verify_mesh(geometry, slabs, 0.1, mesh)), in_memory) << layers;
    EXPECT_GT(*slabs.samples, v.view().sample_count()) << "the slabs' margins overlap";
  }
  // Under a limit between the streamed minimum and the whole: streamed.
  VerifyOptions options;
  options.memory_limit = verify_streaming_minimum(geometry, mesh, options);
  EXPECT_LT(options.memory_limit, v.view().sample_count() * 8 +
                                      verify_memory_estimate(v.dims(), mesh.positions.size(), mesh.triangles.size()));
  verify_detail::streamed_slabs() = -1;
  const CountingReader limited{&v};
  EXPECT_EQ(full_report(verify_mesh(geometry, limited, 0.1, mesh, options)), in_memory);
  EXPECT_GE(verify_detail::streamed_slabs(), 1);
}

TEST(StreamedVerify, NonFiniteSamplesAreNamedByTheirPlaceInTheVolume) {
  Volume v = gyroid_volume(12);
  const Mesh mesh = extract(v, 0.1);
  v.data<double>()[5 + 12 * (3 + 13 * 9)] = std::nan("");
  std::string in_memory, streamed;
  try {
    verify_mesh(v, 0.1, mesh);
  } catch (const Error& e) {
    in_memory = e.what();
  }
  {
    const ForcedSlabs forced(2);
    VolumeView geometry = v.view();
    geometry.data = nullptr;
    try {
      verify_mesh(geometry, CountingReader{&v}, 0.1, mesh);
    } catch (const Error& e) {
      streamed = e.what();
    }
  }
  EXPECT_NE(in_memory.find("sample 1445 at index (i=5, j=3, k=9) is NaN"), std::string::npos) << in_memory;
  EXPECT_EQ(streamed, in_memory);
}

TEST(StreamedVerify, AStopRequestEndsTheStreamedChecks) {
  const Volume v = gyroid_volume(30);
  const Mesh mesh = extract(v, 0.1);
  const ForcedSlabs forced(3);
  VerifyOptions options;
  std::vector<double> seen;
  options.progress = [&](double f) {
    seen.push_back(f);
    return f < 0.5;
  };
  try {
    verify_mesh(v, 0.1, mesh, options);
    FAIL() << "not stopped";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::cancelled);
  }
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_GE(seen.back(), 0.5);
}

}  // namespace
}  // namespace saddle::test

namespace saddle::test {
namespace {

// A triangle across the whole volume makes the slabs that hold it read the point layers of its
// far vertices: the plan counts them, so the streamed minimum holds them, and the report is the
// in-memory one.
TEST(StreamedVerify, TheSlabsOfALongTriangleReadItsFarVerticesLayersWithinTheLimit) {
  const Volume v = gyroid_volume(40);
  Mesh mesh = extract(v, 0.1);
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  mesh.positions.push_back({1.2f, 1.3f, 0.5f});
  mesh.positions.push_back({1.4f, 1.2f, 38.5f});
  mesh.positions.push_back({1.6f, 1.5f, 20.5f});
  mesh.triangles.push_back({base, base + 1, base + 2});
  VolumeView geometry = v.view();
  geometry.data = nullptr;
  VerifyOptions options;
  options.memory_limit = verify_streaming_minimum(geometry, mesh, options);
  EXPECT_GT(options.memory_limit, verify_streaming_minimum(geometry, extract(v, 0.1), options) +
                                      static_cast<std::uint64_t>(30 * 41 * 41 * 8))
      << "the minimum counts the far vertices' layers";
  verify_detail::streamed_slabs() = -1;
  const CountingReader limited{&v};
  EXPECT_EQ(full_report(verify_mesh(geometry, limited, 0.1, mesh, options)), full_report(verify_mesh(v, 0.1, mesh)));
  EXPECT_GT(verify_detail::streamed_slabs(), 1);
}

}  // namespace
}  // namespace saddle::test

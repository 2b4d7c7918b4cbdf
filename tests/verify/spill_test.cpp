// A mesh verified from passes and spilled to disk (verify_mesh with VerifyMeshPasses,
// verify_spilled): the report is the in-memory one, bit for bit (text and JSON, seconds aside),
// for one slab, two and many, on passing and failing meshes, with the vertices and triangles
// handed out in chunks in either order; the mesh's errors are the in-memory ones; the spill
// file is unnamed (nothing is left in its directory after success, failure or cancellation);
// a full disk is Error(output) naming the directory; a limit too small is Error(too_large)
// naming a minimum that works.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "sanitized.hpp"
#include "verify/internal.hpp"
#include "verify/streamed_fixtures.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

// A fresh directory for the spill file, removed afterwards.
struct SpillDirectory {
  SpillDirectory() {
    path = std::filesystem::temp_directory_path() /
           ("saddle-spill-test-" + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(path);
  }
  ~SpillDirectory() { std::filesystem::remove_all(path); }
  bool empty() const { return std::filesystem::is_empty(path); }
  std::filesystem::path path;
};

// The mesh handed out as a file reader would: chunks of `chunk` vertices and triangles, the
// triangles first when `faces_first`.
VerifyMeshPasses passes_of(const Mesh& mesh, const std::string& directory, std::size_t chunk = 7,
                           bool faces_first = false) {
  VerifyMeshPasses p;
  p.vertices = mesh.positions.size();
  p.spill_directory = directory;
  p.read = [&mesh, chunk, faces_first](const VerifyMeshPasses::Vertices& vertices,
                                       const VerifyMeshPasses::Triangles& triangles) {
    auto all_vertices = [&] {
      for (std::size_t v = 0; v < mesh.positions.size(); v += chunk)
        vertices(v, mesh.positions.data() + v, std::min(chunk, mesh.positions.size() - v));
    };
    auto all_triangles = [&] {
      for (std::size_t t = 0; t < mesh.triangles.size(); t += chunk + 4)
        triangles(t, mesh.triangles.data() + t, std::min(chunk + 4, mesh.triangles.size() - t));
    };
    if (faces_first) {
      all_triangles();
      all_vertices();
    } else {
      all_vertices();
      all_triangles();
    }
  };
  p.read_whole = [&mesh] { return mesh; };
  return p;
}

// The volume read through a slab reader, as a file would be.
VerifySlabReader reader_of(const Volume& volume) {
  return [&volume](std::int64_t k0, std::int64_t k1, void* out) {
    const std::size_t layer = static_cast<std::size_t>(volume.dims()[0] * volume.dims()[1]) * scalar_size(volume.type());
    std::memcpy(out, volume.bytes() + static_cast<std::size_t>(k0) * layer,
                static_cast<std::size_t>(k1 - k0) * layer);
  };
}

VolumeView geometry_of(const Volume& volume) {
  VolumeView g = volume.view();
  g.data = nullptr;
  return g;
}

// Spills `mesh` with 1 layer per slab, 3 (its faces handed out before its vertices) and all in
// one, and expects the in-memory report each time, from the slabs.
void expect_same_reports(const Volume& volume, double iso, const Mesh& mesh, const VerifyOptions& options,
                         const std::string& what) {
  const std::string in_memory = full_report(verify_mesh(volume, iso, mesh, options));
  const SpillDirectory dir;
  for (const std::int64_t layers : {std::int64_t{1}, std::int64_t{2}, std::int64_t{3}, std::int64_t{7},
                                    volume.dims()[2]}) {
    {
      const bool faces_first = layers == 3;
      const ForcedSlabs forced(layers);
      verify_detail::streamed_slabs() = -1;
      const std::string spilled = full_report(
          verify_mesh(geometry_of(volume), reader_of(volume), iso, passes_of(mesh, dir.path.string(), 7, faces_first),
                      options));
      EXPECT_EQ(spilled, in_memory) << what << ", " << layers << " layers per slab" << (faces_first ? ", faces first" : "");
      const std::int64_t cell_layers = volume.dims()[2] - 1;
      EXPECT_EQ(verify_detail::streamed_slabs(), (cell_layers + layers - 1) / layers) << what;
      EXPECT_EQ(verify_detail::fallback_reason(), nullptr) << what;
      EXPECT_GE(verify_detail::spilled_bytes(), 16 * (mesh.positions.size() + mesh.triangles.size())) << what;
      EXPECT_TRUE(dir.empty()) << what;
    }
  }
}

TEST(SpilledVerify, ExtractedMeshesGiveTheInMemoryReport) {
  const Volume noise = noise_volume({12, 11, 10}, 3);
  expect_same_reports(noise, 0.1, extract(noise, 0.1), {}, "noise");
  const Volume gyroid = gyroid_volume(18);
  const Mesh g = extract(gyroid, 0.1);
  expect_same_reports(gyroid, 0.1, g, {}, "gyroid");
  VerifyOptions index;
  index.frame = Frame::index;
  index.normals = NormalDirection::toward_increasing;  // fails the normals check
  expect_same_reports(gyroid, 0.1, g, index, "gyroid, index frame, wrong normals");
  // The demo's world frame: its self-intersections are searched on boxes.
  const Volume demo = make_demo_volume(30);
  expect_same_reports(demo, 0.0, extract(demo, 0.0), {}, "demo");
}

TEST(SpilledVerify, FailingMeshesGiveTheInMemoryReport) {
  const Volume v = noise_volume({14, 12, 13}, 7);
  const double iso = 0.1;
  const Mesh good = extract(v, iso);
  {
    Mesh flipped = good;
    for (std::size_t t = 0; t < flipped.triangles.size(); t += 40) std::swap(flipped.triangles[t][0], flipped.triangles[t][1]);
    const VerifyReport r = verify_mesh(v, iso, flipped);
    EXPECT_FALSE(r.find("orientation")->passed) << r.text();
    expect_same_reports(v, iso, flipped, {}, "flipped triangles");
  }
  {
    Mesh hole = good;
    hole.triangles.erase(hole.triangles.begin() + static_cast<std::ptrdiff_t>(hole.triangles.size() / 3));
    const VerifyReport r = verify_mesh(v, iso, hole);
    EXPECT_FALSE(r.find("holes")->passed) << r.text();
    expect_same_reports(v, iso, hole, {}, "hole");
  }
  {
    Mesh duplicate = good;
    const std::uint32_t corner = duplicate.triangles[10][0];
    duplicate.positions.push_back(duplicate.positions[corner]);
    duplicate.triangles[10][0] = static_cast<std::uint32_t>(duplicate.positions.size() - 1);
    duplicate.positions.push_back({1.5f, 2.5f, 3.5f});
    duplicate.triangles.push_back(duplicate.triangles[5]);
    const VerifyReport r = verify_mesh(v, iso, duplicate);
    EXPECT_FALSE(r.find("welded")->passed) << r.text();
    expect_same_reports(v, iso, duplicate, {}, "duplicate vertex and triangle");
  }
}

TEST(SpilledVerify, TrianglesAcrossManyLayersAreSpilledToEverySlabTheyMeet) {
  const Volume v = noise_volume({10, 10, 12}, 11);
  Mesh m = extract(v, 0.1);
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back({1.2f, 1.3f, 0.5f});
  m.positions.push_back({1.4f, 1.2f, 9.5f});
  m.positions.push_back({1.6f, 1.5f, 5.5f});
  m.triangles.push_back({base, base + 1, base + 2});
  // And one joining the mesh's lowest vertex to its highest (their slabs are far apart).
  std::uint32_t low = 0, high = 0;
  for (std::uint32_t i = 0; i < base; ++i) {
    if (m.positions[i][2] < m.positions[low][2]) low = i;
    if (m.positions[i][2] > m.positions[high][2]) high = i;
  }
  m.triangles.push_back({low, high, base + 2});
  expect_same_reports(v, 0.1, m, {}, "long triangles");
}

TEST(SpilledVerify, AMeshWhoseCellsDisagreeIsComparedSlabBySlab) {
  const Volume v = noise_volume({13, 12, 14}, 21);
  expect_same_reports(v, 0.1, extract(v, 0.25), {}, "a mesh of another threshold");
  const Mesh g = extract(v, 0.1);
  Mesh unused;  // the good mesh's vertices, none used
  for (const Vec3f& p : g.positions) unused.positions.push_back(p);
  expect_same_reports(v, 0.1, unused, {}, "the mesh's vertices without triangles");
}

// The Error a call throws, or none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return std::to_string(static_cast<int>(e.code())) + " " + e.what();
  }
  return "no error";
}

TEST(SpilledVerify, TheMeshsErrorsAreTheInMemoryOnes) {
  const Volume v = noise_volume({10, 9, 11}, 13);
  const Mesh good = extract(v, 0.1);
  const SpillDirectory dir;
  Mesh nan = good;
  nan.positions[nan.positions.size() / 2][2] = std::numeric_limits<float>::quiet_NaN();
  nan.positions[nan.positions.size() - 1][0] = std::numeric_limits<float>::infinity();
  Mesh bad_index = good;
  bad_index.triangles[good.triangles.size() / 3][1] = static_cast<std::uint32_t>(good.positions.size() + 5);
  for (const Mesh* m : {&nan, &bad_index}) {
    const std::string in_memory = error_of([&] { verify_mesh(v, 0.1, *m); });
    EXPECT_NE(in_memory, "no error");
    for (const std::int64_t layers : {std::int64_t{0}, std::int64_t{2}}) {
      const ForcedSlabs forced(layers);
      EXPECT_EQ(error_of([&] { verify_mesh(geometry_of(v), reader_of(v), 0.1, passes_of(*m, dir.path.string())); }),
                in_memory);
    }
  }
  // A NaN sample comes first, as in memory.
  Volume nan_volume = noise_volume({10, 9, 11}, 13);
  nan_volume.data<double>()[3 + 10 * (4 + 9 * 7)] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(error_of([&] {
              verify_mesh(geometry_of(nan_volume), reader_of(nan_volume), 0.1, passes_of(nan, dir.path.string()));
            }),
            error_of([&] { verify_mesh(nan_volume, 0.1, nan); }));
  EXPECT_TRUE(dir.empty());
}

TEST(SpilledVerify, ALimitTooSmallNamesAMinimumThatWorks) {
  const Volume v = gyroid_volume(16);
  const Mesh m = extract(v, 0.1);
  const SpillDirectory dir;
  VerifyMeshPasses passes = passes_of(m, dir.path.string(), 1000);
  passes.name = "g.ply";
  passes.held_elsewhere = std::uint64_t{36} << 20;
  VerifyOptions options;
  // Above the z and the slabs' fixed 64 MiB, below what one layer's slab needs besides.
  options.memory_limit = (std::uint64_t{64} << 20) + 4 * m.positions.size() + 1 + passes.held_elsewhere;
  std::string minimum;
  try {
    verify_mesh(geometry_of(v), reader_of(v), 0.1, passes, options);
    ADD_FAILURE() << "expected Error(too_large)";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::too_large);
    const std::string problem = e.problem();
    EXPECT_EQ(problem.rfind("verifying the mesh spilled to disk needs about ", 0), 0u) << problem;
    EXPECT_NE(problem.find(" vertices, 4 bytes each; "), std::string::npos) << problem;
    EXPECT_NE(problem.find("; 36M held besides), over the limit of "), std::string::npos) << problem;
    EXPECT_NE(problem.find("over the limit of " +
                           verify_detail::byte_size_text(options.memory_limit)),
              std::string::npos)
        << problem;
    const std::string hint = e.hint();
    ASSERT_EQ(hint.rfind("a limit of at least ", 0), 0u) << hint;
    minimum = hint.substr(20, hint.find(' ', 20) - 20);
  }
  ASSERT_EQ(minimum.back(), 'M');
  options.memory_limit = std::stoull(minimum.substr(0, minimum.size() - 1)) << 20;
  EXPECT_EQ(full_report(verify_mesh(geometry_of(v), reader_of(v), 0.1, passes, options)),
            full_report(verify_mesh(v, 0.1, m)));
  EXPECT_GT(verify_detail::spilled_bytes(), 0u);
}

TEST(SpilledVerify, AFullDiskIsAnOutputErrorAndLeavesNothing) {
  const Volume v = noise_volume({10, 10, 10}, 17);
  const Mesh m = extract(v, 0.1);
  const SpillDirectory dir;
  verify_detail::spill_capacity() = 1000;
  const std::string error =
      error_of([&] { verify_mesh(geometry_of(v), reader_of(v), 0.1, passes_of(m, dir.path.string())); });
  verify_detail::spill_capacity() = 0;
  EXPECT_EQ(error.rfind("3 " + dir.path.string() + ": the disk is full: spilling the mesh needs ", 0), 0u) << error;
  EXPECT_NE(error.find("(hint: set TMPDIR to a directory with that much free space)"), std::string::npos) << error;
  EXPECT_TRUE(dir.empty());
  // A directory that does not exist.
  const std::string missing = (dir.path / "missing").string();
  const std::string create =
      error_of([&] { verify_mesh(geometry_of(v), reader_of(v), 0.1, passes_of(m, missing)); });
  EXPECT_EQ(create.rfind("3 " + missing + ": cannot create the spill file for the mesh: ", 0), 0u) << create;
}

// Whether this process has a file open in `dir` that is already unlinked.
bool holds_unlinked_file_in(const std::filesystem::path& dir) {
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) {
    std::error_code ec;
    const std::string target = std::filesystem::read_symlink(entry.path(), ec).string();
    if (!ec && target.rfind(dir.string() + "/saddle-verify-spill-", 0) == 0 &&
        target.find("(deleted)") != std::string::npos)
      return true;
  }
  return false;
}

TEST(SpilledVerify, TheSpillFileIsUnnamedWhileItIsUsedAndGoneOnCancellation) {
  const Volume v = noise_volume({12, 12, 14}, 19);
  const Mesh m = extract(v, 0.1);
  const SpillDirectory dir;
  const ForcedSlabs forced(2);
  bool seen = false;
  int calls = 0;
  VerifyOptions options;
  options.progress = [&](double fraction) {
    if (fraction > 0.0 && fraction < 1.0 && holds_unlinked_file_in(dir.path)) seen = true;
    EXPECT_TRUE(dir.empty());
    return ++calls < 4;  // stop after a few slabs
  };
  const std::string error =
      error_of([&] { verify_mesh(geometry_of(v), reader_of(v), 0.1, passes_of(m, dir.path.string()), options); });
  EXPECT_EQ(error.rfind("6 ", 0), 0u) << error;
  EXPECT_TRUE(seen);
  EXPECT_TRUE(dir.empty());
  EXPECT_FALSE(holds_unlinked_file_in(dir.path));
}

}  // namespace
}  // namespace saddle::test

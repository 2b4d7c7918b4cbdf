// Streamed self-intersections on boxes (verify_streaming.cpp): a mesh whose triangles cannot be
// searched cell by cell — saddle's own demo mesh, whose world frame rounds vertices a hair
// outside their cells, with and without triangles that cross it (checked as a subset: the
// copies put their cells at odds with the truth's partition, compared in memory) — streams,
// and its report is the in-memory one (the uniform grid's pairs and count) for every slab
// size.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "verify/internal.hpp"
#include "verify/streamed_fixtures.hpp"

namespace saddle::test {
namespace {

// The in-memory report, and the streamed one with 1, 2, 3, 5 and 13 cell layers per slab, each
// streamed to the end (no fallback to the in-memory checks).
void expect_streamed_as_in_memory(const Volume& volume, double iso, const Mesh& mesh, const std::string& what,
                                  const VerifyOptions& options = {}) {
  const VerifyReport whole = verify_mesh(volume, iso, mesh, options);
  ASSERT_NE(whole.find("self_intersections")->summary.find("uniform grid"), std::string::npos) << what;
  const std::string in_memory = full_report(whole);
  for (const std::int64_t layers : {1, 2, 3, 5, 13}) {
    verify_detail::forced_slab_layers() = layers;
    verify_detail::streamed_slabs() = -1;
    const std::string streamed = full_report(verify_mesh(volume, iso, mesh, options));
    verify_detail::forced_slab_layers() = 0;
    EXPECT_EQ(streamed, in_memory) << what << ", " << layers << " layers per slab";
    EXPECT_EQ(verify_detail::streamed_slabs(), (volume.dims()[2] - 1 + layers - 1) / layers)
        << what << ", " << layers << ": "
        << (verify_detail::fallback_reason() ? verify_detail::fallback_reason() : "no fallback");
  }
}

TEST(StreamedBoxPairs, TheDemoMeshStreamsWithTheInMemoryReport) {
  const Volume demo = make_demo_volume(32);
  const Mesh mesh = extract(demo, 0.0);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  EXPECT_TRUE(verify_mesh(demo, 0.0, mesh).passed());
  expect_streamed_as_in_memory(demo, 0.0, mesh, "demo 32");
}

TEST(StreamedBoxPairs, CrossingTrianglesAreFoundAndCountedAsInMemory) {
  const Volume demo = make_demo_volume(32);
  Mesh mesh = extract(demo, 0.0);
  // Copies of triangles from the middle and near a slab boundary, moved a little along their
  // normal's way and back: each copy crosses its neighbours (an intersecting pair across cells
  // and slabs), and the copies add triangles the other checks fail on too.
  const std::size_t nt = mesh.triangles.size();
  for (const std::size_t t : {nt / 3, nt / 2, nt / 2 + 1, 2 * nt / 3}) {
    const Triangle tri = mesh.triangles[t];
    const auto first = static_cast<std::uint32_t>(mesh.positions.size());
    for (std::size_t c = 0; c < 3; ++c) {
      Vec3f p = mesh.positions[tri[c]];
      p[c] += c == 0 ? 0.01f : -0.01f;
      mesh.positions.push_back(p);
    }
    mesh.triangles.push_back({first, first + 1, first + 2});
  }
  // The copies change their cells' pieces, whose partitions the in-memory checks then compare
  // point by point; as a subset (the checks against the whole surface left out) the mesh
  // streams, the pairs searched on boxes.
  VerifyOptions subset;
  subset.subset = true;
  const VerifyReport r = verify_mesh(demo, 0.0, mesh, subset);
  EXPECT_FALSE(r.find("self_intersections")->passed) << r.text();
  EXPECT_GE(r.intersecting_pair_count, 4u);
  expect_streamed_as_in_memory(demo, 0.0, mesh, "demo 32 with crossing copies", subset);
}

}  // namespace
}  // namespace saddle::test

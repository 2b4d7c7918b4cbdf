// Streamed and spilled verification of broken meshes that the slabs once could not check and
// handed to the in-memory checks: a mesh whose cells disagree with the truth's partition (the
// two global partitions compared a cell layer at a time, PartitionCompare) and a triangle that
// spans more than two cell layers (in every slab its z range meets). The report is the
// in-memory one, text and JSON, for 1, 2, 3, 7 and all cell layers per slab, and no run falls
// back to the in-memory checks.
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "verify/internal.hpp"
#include "verify/streamed_fixtures.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

// `mesh` without the connected component (triangles sharing vertices) of triangle `t`.
Mesh without_component_of(const Mesh& mesh, std::size_t t) {
  std::vector<std::uint32_t> parent(mesh.positions.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Triangle& tri : mesh.triangles) {
    parent[find(tri[1])] = find(tri[0]);
    parent[find(tri[2])] = find(tri[0]);
  }
  Mesh out = mesh;
  const std::uint32_t gone = find(mesh.triangles[t][0]);
  std::erase_if(out.triangles, [&](const Triangle& tri) { return find(tri[0]) == gone; });
  return out;
}

// The text of the partition check.
std::string partition_summary(const Volume& volume, double iso, const Mesh& mesh) {
  return verify_mesh(volume, iso, mesh).find("partition")->summary;
}

TEST(StreamedBrokenMesh, AMeshOfAnotherThresholdSplitsAndMergesRegionsAsInMemory) {
  const Volume v = noise_volume({13, 12, 14}, 21);
  const Mesh other = extract(v, 0.25);
  const std::string summary = partition_summary(v, 0.1, other);
  EXPECT_NE(summary.find("sample points in a region the mesh splits"), std::string::npos) << summary;
  expect_streamed_reports(v, 0.1, other, {}, "noise, mesh of 0.25 verified at 0.1");
  // What the comparison held follows a z-layer of sample points (156 here), not the volume's 2,184.
  EXPECT_GT(verify_detail::peak_partition_bytes(), 0u);
  EXPECT_LT(verify_detail::peak_partition_bytes(), 256u * 13 * 12);
  expect_streamed_reports(v, 0.25, extract(v, 0.1), {}, "noise, mesh of 0.1 verified at 0.25");
}

TEST(StreamedBrokenMesh, AMeshMissingASurfaceComponentMergesRegionsAsInMemory) {
  const Volume g = gyroid_volume(16);
  const Mesh gyroid = extract(g, 0.6);  // many small components
  const Mesh missing = without_component_of(gyroid, gyroid.triangles.size() / 2);
  ASSERT_LT(missing.triangles.size(), gyroid.triangles.size());
  const std::string summary = partition_summary(g, 0.6, missing);
  EXPECT_NE(summary.find(", 0 sample points in a region the mesh splits"), std::string::npos) << summary;
  EXPECT_EQ(summary.find(", 0 in one it merges"), std::string::npos) << summary;
  expect_streamed_reports(g, 0.6, missing, {}, "gyroid without a component");
  const Volume n = noise_volume({11, 14, 12}, 4);
  const Mesh noise = extract(n, 0.1);
  expect_streamed_reports(n, 0.1, without_component_of(noise, 0), {}, "noise without its first component");
  // Every cell left without its mesh: one mesh region against all the true ones.
  expect_streamed_reports(n, 0.1, Mesh{}, {}, "noise, an empty mesh");
}

TEST(StreamedBrokenMesh, ForcedComparisonOfAnAgreeingMeshIsTheLayerCount) {
  // The comparison run on a mesh that agrees gives the one-partition count, word for word.
  const Volume v = noise_volume({12, 11, 10}, 3);
  const Mesh good = extract(v, 0.1);
  const std::string in_memory = full_report(verify_mesh(v, 0.1, good));
  verify_detail::always_full_partition_union_find() = true;
  for (const std::int64_t layers : {std::int64_t{1}, std::int64_t{4}}) {
    const ForcedSlabs forced(layers);
    EXPECT_EQ(full_report(verify_mesh(v, 0.1, good)), in_memory) << layers;
  }
  verify_detail::always_full_partition_union_find() = false;
}

TEST(StreamedBrokenMesh, TrianglesAcrossManyLayersAreCheckedInEverySlabTheyMeet) {
  const Volume v = noise_volume({10, 10, 12}, 11);
  Mesh m = extract(v, 0.1);
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back({1.2f, 1.3f, 0.5f});
  m.positions.push_back({1.4f, 1.2f, 9.5f});
  m.positions.push_back({1.6f, 1.5f, 5.5f});
  m.triangles.push_back({base, base + 1, base + 2});
  expect_streamed_reports(v, 0.1, m, {}, "a long triangle of its own vertices");
  // One that joins the mesh's own vertices, lowest to highest.
  Mesh joined = extract(v, 0.1);
  const auto by_z = [&](std::uint32_t a, std::uint32_t b) { return joined.positions[a][2] < joined.positions[b][2]; };
  std::vector<std::uint32_t> order(joined.positions.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), by_z);
  joined.triangles.push_back({order.front(), order[order.size() / 2], order.back()});
  joined.triangles.push_back({order[1], order.back(), order[order.size() - 2]});
  expect_streamed_reports(v, 0.1, joined, {}, "long triangles joining far vertices");
}

TEST(StreamedBrokenMesh, ADemoMeshReadInTheIndexFrame) {
  const Volume demo = make_demo_volume(40);
  VerifyOptions index;
  index.frame = Frame::index;
  expect_streamed_reports(demo, 0.0, extract(demo, 0.0), index, "demo 40, index frame");
}

}  // namespace
}  // namespace saddle::test

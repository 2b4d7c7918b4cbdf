// The mesh does not depend on how the layers are split among workers. The public API caps the
// workers at the hardware threads (two on a small machine), so the partition is forced here
// through the pipeline's internal hook: exactly N slabs on up to N workers.
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "accel/minmax_octree.hpp"
#include "extract/pipeline.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

template <class Array>
bool same_bytes(const Array& a, const Array& b) {
  return a.size() == b.size() && (a.size() == 0 || std::memcmp(a.data(), b.data(), a.size() * sizeof(*a.data())) == 0);
}

void expect_identical(const Mesh& a, const Mesh& b, int slabs) {
  EXPECT_TRUE(same_bytes(a.positions, b.positions)) << slabs << " slabs: positions";
  EXPECT_TRUE(same_bytes(a.triangles, b.triangles)) << slabs << " slabs: triangles";
  EXPECT_TRUE(same_bytes(a.normals, b.normals)) << slabs << " slabs: normals";
  EXPECT_TRUE(same_bytes(a.values, b.values)) << slabs << " slabs: values";
}

constexpr int kSlabs[] = {1, 2, 3, 8, 64};

TEST(Partition, SameMeshForAnySlabCountOnAPlainScan) {
  // 40 samples: 39 cell layers, so 64 slabs leaves some empty and 3 and 8 do not divide it.
  const Volume volume = testing::smoothed_noise(40);
  ExtractOptions options;
  options.normals = true;
  options.values = true;
  for (Method method : {Method::saddle, Method::mc}) {
    options.method = method;
    const Mesh reference = extract(volume, 0.0, options);
    ASSERT_GT(reference.triangle_count(), 1000u);
    for (int slabs : kSlabs) {
      const Mesh mesh = pipeline::run(volume, 0.0, options, nullptr, nullptr, pipeline::Partition{slabs});
      expect_identical(mesh, reference, slabs);
    }
  }
}

TEST(Partition, SameMeshForAnySlabCountOverTheOctreesBricks) {
  const Volume volume = make_demo_volume(72);
  const Extractor extractor(volume);
  const Mesh reference = extractor.extract(0.0);
  ASSERT_GT(reference.triangle_count(), 1000u);
  accel::MinMaxOctree octree(volume, 0);
  std::vector<std::uint8_t> active;
  octree.query(0.0, active);
  for (int slabs : kSlabs) {
    ExtractStats stats;
    const Mesh mesh = pipeline::run(volume, 0.0, {}, &active, &stats, pipeline::Partition{slabs});
    expect_identical(mesh, reference, slabs);
    EXPECT_LT(stats.visited_bricks, stats.total_bricks) << "the octree skipped nothing: a weak test";
  }
}

TEST(Partition, ForcedSlabsReportProgressMonotonically) {
  const Volume volume = testing::smoothed_noise(40);
  for (int slabs : kSlabs) {
    std::vector<double> calls;
    ExtractOptions options;
    options.progress = [&](double f) { calls.push_back(f); };
    pipeline::run(volume, 0.0, options, nullptr, nullptr, pipeline::Partition{slabs});
    ASSERT_FALSE(calls.empty());
    EXPECT_EQ(calls.back(), 1.0) << slabs;
    for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GE(calls[i], calls[i - 1]) << slabs;
  }
}

}  // namespace
}  // namespace saddle

// Working memory kept between extractions (saddle/extract.hpp, "Working memory kept between
// extractions"): reuse never changes a mesh — after any earlier call, on any thread count,
// after a larger volume, with calls running at once — and what is kept idle stays under the
// limit, follows the latest volume, is freed by a call that throws, and is given back on request.
#include <algorithm>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "extract/pipeline.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

template <class Array>
bool same_bytes(const Array& a, const Array& b) {
  return a.size() == b.size() && (a.size() == 0 || std::memcmp(a.data(), b.data(), a.size() * sizeof(*a.data())) == 0);
}

void expect_identical(const Mesh& a, const Mesh& b, const std::string& what) {
  EXPECT_TRUE(same_bytes(a.positions, b.positions)) << what << ": positions";
  EXPECT_TRUE(same_bytes(a.triangles, b.triangles)) << what << ": triangles";
  EXPECT_TRUE(same_bytes(a.normals, b.normals)) << what << ": normals";
  EXPECT_TRUE(same_bytes(a.values, b.values)) << what << ": values";
}

// The limit is process-wide: each test starts from nothing kept and leaves the default.
class WorkingMemory : public ::testing::Test {
 protected:
  void SetUp() override {
    set_working_memory_limit(kDefaultWorkingMemoryLimit);
    release_working_memory();
  }
  void TearDown() override {
    set_working_memory_limit(kDefaultWorkingMemoryLimit);
    release_working_memory();
  }
  // What a fresh process returns: no workspace to reuse.
  static Mesh fresh(const Volume& v, double iso, const ExtractOptions& o) {
    release_working_memory();
    return extract(v, iso, o);
  }
};

ExtractOptions with_attributes(Method method, int threads) {
  ExtractOptions o;
  o.method = method;
  o.normals = true;
  o.values = true;
  o.threads = threads;
  return o;
}

TEST_F(WorkingMemory, ReusedWorkspacesGiveTheBytesOfAFreshOne) {
  const Volume volume = testing::smoothed_noise(36);
  for (Method method : {Method::saddle, Method::mc}) {
    const ExtractOptions o = with_attributes(method, 1);
    const Mesh reference = fresh(volume, 0.0, o);
    ASSERT_GT(reference.triangle_count(), 1000u);
    for (int run = 0; run < 3; ++run) {
      const Mesh again = extract(volume, 0.0, o);
      EXPECT_GT(retained_working_memory(), 0u) << "nothing was kept: the test reuses nothing";
      expect_identical(again, reference, std::string(method_name(method)) + " run " + std::to_string(run));
    }
  }
}

TEST_F(WorkingMemory, SameBytesForEveryThreadCountAndPartitionWithReuse) {
  const Volume volume = testing::gyroid(40);
  const ExtractOptions one = with_attributes(Method::saddle, 1);
  const Mesh reference = fresh(volume, 0.1, one);
  // Workspaces sized for 1, 2, 3, 8 and 64 workers, taken in turn by each other's calls.
  for (int round = 0; round < 2; ++round) {
    for (int threads : {2, 1, 0}) {
      const Mesh mesh = extract(volume, 0.1, with_attributes(Method::saddle, threads));
      expect_identical(mesh, reference, "threads " + std::to_string(threads));
    }
    for (int slabs : {3, 64, 1, 8}) {
      const Mesh mesh = pipeline::run(volume, 0.1, one, nullptr, nullptr, pipeline::Partition{slabs});
      expect_identical(mesh, reference, "slabs " + std::to_string(slabs));
    }
  }
}

TEST_F(WorkingMemory, SameBytesAfterALargerThenASmallerVolume) {
  // Wider rows, more layers and far more crossed cells first (white noise), then smaller and
  // narrower volumes: the kept scratch holds longer rows and stale ids and colours.
  const Volume large = testing::white_noise(48);
  const Volume small[] = {testing::gyroid(21), testing::sphere(17, 6.0), testing::torus_anisotropic(),
                          testing::smoothed_noise(13)};
  const double isos[] = {0.0, 0.0, 0.0, 0.05};
  std::vector<Mesh> references;
  for (std::size_t i = 0; i < std::size(small); ++i)
    references.push_back(fresh(small[i], isos[i], with_attributes(Method::saddle, 0)));
  for (int threads : {1, 2}) {
    for (std::size_t i = 0; i < std::size(small); ++i) {
      (void)extract(large, 0.0, with_attributes(Method::saddle, threads));
      const Mesh mesh = extract(small[i], isos[i], with_attributes(Method::saddle, threads));
      expect_identical(mesh, references[i], "small volume " + std::to_string(i) + ", threads " + std::to_string(threads));
    }
  }
}

TEST_F(WorkingMemory, ConcurrentExtractionsFromSeveralThreadsEqualLoneCalls) {
  const Volume volumes[] = {testing::gyroid(30), testing::smoothed_noise(28), testing::white_noise(20)};
  const Extractor extractor(volumes[0]);
  std::vector<Mesh> alone, alone_octree;
  for (const Volume& v : volumes) alone.push_back(fresh(v, 0.0, with_attributes(Method::saddle, 2)));
  alone_octree.push_back(extractor.extract(0.2));
  // The most one call keeps, shared pool and Extractor together.
  std::uint64_t one_call = 0;
  for (const Volume& v : volumes) {
    release_working_memory();
    (void)extract(v, 0.0, with_attributes(Method::saddle, 2));
    (void)extractor.extract(0.2);
    one_call = std::max(one_call, retained_working_memory());
  }
  constexpr int kThreads = 4, kRounds = 12;
  std::vector<std::string> failures(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int r = 0; r < kRounds; ++r) {
        const std::size_t k = static_cast<std::size_t>(t + r) % std::size(volumes);
        const Mesh m = extract(volumes[k], 0.0, with_attributes(Method::saddle, 1 + (t + r) % 2));
        const Mesh e = extractor.extract(0.2, {});
        if (!same_bytes(m.positions, alone[k].positions) || !same_bytes(m.triangles, alone[k].triangles) ||
            !same_bytes(m.normals, alone[k].normals) || !same_bytes(m.values, alone[k].values))
          failures[static_cast<std::size_t>(t)] += "volume " + std::to_string(k) + " round " + std::to_string(r) + "; ";
        if (!same_bytes(e.positions, alone_octree[0].positions) || !same_bytes(e.triangles, alone_octree[0].triangles))
          failures[static_cast<std::size_t>(t)] += "extractor round " + std::to_string(r) + "; ";
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(failures[static_cast<std::size_t>(t)], "") << "thread " << t;
  EXPECT_LE(retained_working_memory(), working_memory_limit());
  // One workspace per call that ran at once (at most kThreads per pool), not one per call
  // made or per thread: 96 calls were made.
  EXPECT_LE(retained_working_memory(), kThreads * (one_call + one_call / 4));
}

TEST_F(WorkingMemory, IdleMemoryIsCountedAndReleasedOnRequest) {
  EXPECT_EQ(retained_working_memory(), 0u);
  const Volume volume = testing::gyroid(32);
  // One thread: with more, a workspace's scratch depends on how many workers joined the call.
  ExtractOptions one_thread;
  one_thread.threads = 1;
  (void)extract(volume, 0.0, one_thread);
  const std::uint64_t shared = retained_working_memory();
  // At least the records: 8 bytes per crossed cell.
  ExtractStats stats;
  (void)extract(volume, 0.0, one_thread, &stats);
  EXPECT_GE(shared, 8 * stats.crossed_cells);
  // A repeated call reuses the workspace (its records may grow by the reserve's slack).
  EXPECT_GE(retained_working_memory(), shared);
  EXPECT_LE(retained_working_memory(), shared + shared / 4);
  const std::uint64_t before = retained_working_memory();
  {
    const Extractor extractor(volume, 1);
    EXPECT_EQ(extractor.working_memory_bytes(), 0u);
    (void)extractor.extract(0.0, one_thread);
    EXPECT_GT(extractor.working_memory_bytes(), 0u);
    EXPECT_EQ(retained_working_memory(), before + extractor.working_memory_bytes());
  }
  EXPECT_EQ(retained_working_memory(), before) << "a destroyed Extractor frees its workspaces";
  const Extractor extractor(volume, 1);
  (void)extractor.extract(0.0, one_thread);
  const std::uint64_t total = retained_working_memory();
  EXPECT_EQ(release_working_memory(), total);
  EXPECT_EQ(retained_working_memory(), 0u);
  EXPECT_EQ(extractor.working_memory_bytes(), 0u);
  EXPECT_EQ(release_working_memory(), 0u);
}

TEST_F(WorkingMemory, NothingIsKeptOverTheLimit) {
  const Volume volume = testing::gyroid(32);
  // One thread: a workspace holds scratch for the workers that joined the call, so with more
  // threads its size depends on how many did.
  ExtractOptions one_thread;
  one_thread.threads = 1;
  (void)extract(volume, 0.0, one_thread);
  const std::uint64_t one = retained_working_memory();
  ASSERT_GT(one, 0u);
  // Lowering the limit under what is kept frees it at once; a call then keeps nothing.
  set_working_memory_limit(one - 1);
  EXPECT_EQ(retained_working_memory(), 0u);
  (void)extract(volume, 0.0, one_thread);
  EXPECT_EQ(retained_working_memory(), 0u);
  set_working_memory_limit(0);
  const Extractor extractor(volume, 1);
  (void)extractor.extract(0.0, one_thread);
  EXPECT_EQ(extractor.working_memory_bytes(), 0u);
  // Room for one workspace: the Extractor's call cannot keep a second one beside the shared
  // pool's, and the shared pool's next call replaces its own.
  set_working_memory_limit(one + one / 2);
  (void)extract(volume, 0.0, one_thread);
  const std::uint64_t kept = retained_working_memory();
  EXPECT_GE(kept, one);
  EXPECT_LE(kept, one + one / 2);
  (void)extractor.extract(0.0, one_thread);
  EXPECT_EQ(extractor.working_memory_bytes(), 0u);
  EXPECT_EQ(retained_working_memory(), kept);
  (void)extract(volume, 0.0, one_thread);
  EXPECT_GE(retained_working_memory(), one);
  EXPECT_LE(retained_working_memory(), one + one / 2);
}

TEST_F(WorkingMemory, ASmallerVolumeKeepsLessThanALargerOne) {
  (void)extract(testing::white_noise(64), 0.0);
  const std::uint64_t large = retained_working_memory();
  (void)extract(testing::gyroid(16), 0.0);
  const std::uint64_t small = retained_working_memory();
  EXPECT_LT(small, large / 4) << "kept " << small << " bytes after a 16^3 call, " << large << " after 64^3";
}

TEST_F(WorkingMemory, ACallThatThrowsFreesItsWorkspace) {
  ExtractOptions o;
  o.progress = [](double f) { return f < 0.3; };
  const Volume volume = testing::gyroid(48);
  EXPECT_THROW((void)extract(volume, 0.0, o), Error);
  EXPECT_EQ(retained_working_memory(), 0u);
  // A kept workspace taken by a call that throws is freed too.
  (void)extract(volume, 0.0);
  ASSERT_GT(retained_working_memory(), 0u);
  EXPECT_THROW((void)extract(volume, 0.0, o), Error);
  EXPECT_EQ(retained_working_memory(), 0u);
}

}  // namespace
}  // namespace saddle

// How often build_work_mesh polls for a stop request, counted rather than timed: a stop waits
// for the next poll, so the work between two polls bounds the delay. Every pass over the mesh
// polls at least once per 64 Ki items, including the passes over one weld group, which can
// hold most of the mesh (every vertex outside the volume falls into one group).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "saddle/progress.hpp"
#include "saddle/verify.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

constexpr std::int64_t kSide = 82;                 // 81^3 cells, one vertex in each of the first N
constexpr std::size_t kVertices = std::size_t{1} << 19;

// One vertex at the centre of each of the first kVertices cells, or (`outside`) as many along a
// line beyond the volume, three per triangle.
Mesh cell_centres(bool outside) {
  Mesh mesh;
  const std::int64_t cells = kSide - 1;
  for (std::size_t v = 0; v < kVertices; ++v) {
    const auto c = static_cast<std::int64_t>(v);
    if (outside)
      mesh.positions.push_back({1000.0f + 0.5f * static_cast<float>(v), 0.5f, 0.5f});
    else
      mesh.positions.push_back({static_cast<float>(c % cells) + 0.5f, static_cast<float>((c / cells) % cells) + 0.5f,
                                static_cast<float>(c / (cells * cells)) + 0.5f});
  }
  for (std::uint32_t v = 0; v + 2 < kVertices; v += 3) mesh.triangles.push_back({v, v + 1, v + 2});
  return mesh;
}

// The polls build_work_mesh makes on `mesh`, with a callback that never stops.
std::uint64_t polls_while_building(const Mesh& mesh) {
  Volume volume({kSide, kSide, kSide}, ScalarType::f32);
  std::memset(volume.bytes(), 0, static_cast<std::size_t>(volume.byte_count()));
  const VolumeView view = volume.view();
  const SampleGrid grid(view, 0.5);
  VerifyOptions options;
  options.frame = Frame::index;
  const Progress progress([](double) { return true; });
  ProgressPoll poll(progress);
  ProgressPoll* const previous = active_poll();
  active_poll() = &poll;
  const std::uint64_t before = polls_made();
  WeldResult weld;
  const WorkMesh work = build_work_mesh(grid, view, mesh, options, 1, weld);
  const std::uint64_t polls = polls_made() - before;
  active_poll() = previous;
  EXPECT_EQ(work.index_pos.size(), kVertices);
  return polls;
}

TEST(WorkMeshPolls, EveryPassOverTheVerticesPollsAtLeastOncePer64KiItems) {
  // Passes over all vertices or all triangles that poll every 64 Ki items: the index check
  // of the triangles, the finiteness check, the weld keys, the weld groups, the new ids, the
  // welded triangles and the unreferenced count.
  const std::uint64_t per_pass = kVertices / 65536;
  EXPECT_GE(polls_while_building(cell_centres(false)), 5 * per_pass);
}

TEST(WorkMeshPolls, OneWeldGroupHoldingTheWholeMeshIsPolledThroughout) {
  // Inside, every vertex is a group of its own; outside, all share one group, whose run of
  // keys is built, sorted and scanned for coincident pairs: each of those passes polls too,
  // so the whole-mesh group makes more polls, not none.
  const std::uint64_t inside = polls_while_building(cell_centres(false));
  const std::uint64_t outside = polls_while_building(cell_centres(true));
  EXPECT_GE(outside, inside + kVertices / 65536) << "inside " << inside << ", outside " << outside;
}

}  // namespace
}  // namespace saddle::verify_detail

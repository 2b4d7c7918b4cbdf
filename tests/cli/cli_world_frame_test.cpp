// The program's --frame option, world coordinates of a flipped real volume, the space `info`
// reports, and singular direction matrices refused with exit 2.
#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh.hpp"

namespace saddle::test {
namespace {

const std::string kAvg = SADDLE_TEST_DATA "/real/avg152T1/avg152T1_RL_nifti.nii.gz";

// avg152T1 (91 x 109 x 91, 2 mm, RAS origin -90 -126 -72) under a detached NRRD header that
// flips x into LPS: sample i sits at x = 90 - 2 i instead of -90 + 2 i.
std::string flipped_header() {
  return "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 91 109 91\n"
         "space directions: (-2,0,0) (0,2,0) (0,0,2)\nspace origin: (90,-126,-72)\nencoding: gzip\n"
         "byte skip: 352\ndata file: " + kAvg + "\n";
}

std::array<float, 6> bounds(const Mesh& mesh) {
  std::array<float, 6> b{};
  for (std::size_t a = 0; a < 3; ++a) {
    b[2 * a] = b[2 * a + 1] = mesh.positions.at(0)[a];
    for (const auto& p : mesh.positions) b[2 * a] = std::min(b[2 * a], p[a]), b[2 * a + 1] = std::max(b[2 * a + 1], p[a]);
  }
  return b;
}

class CliWorldFrame : public CliTest {};

TEST_F(CliWorldFrame, FlippedNrrdOverAvg152T1IsMirroredInXAndPassesVerify) {
  write_file(path("flip.nhdr"), flipped_header());
  ASSERT_EQ(run({"extract", "flip.nhdr", "--iso", "100", "-o", "flip.ply", "-q"}).status, 0);
  ASSERT_EQ(run({"extract", kAvg, "--iso", "100", "-o", "ras.ply", "-q"}).status, 0);
  const Mesh flip = read_mesh(path("flip.ply"));
  const Mesh ras = read_mesh(path("ras.ply"));
  ASSERT_EQ(flip.vertex_count(), ras.vertex_count());
  ASSERT_EQ(flip.triangle_count(), ras.triangle_count());
  // Same samples, same vertex order: x = 90 - 2i is minus x = -90 + 2i, y and z unchanged,
  // and the mirror reverses every triangle so that the normals still face outward.
  for (std::size_t v = 0; v < flip.vertex_count(); ++v) {
    ASSERT_EQ(flip.positions[v][0], -ras.positions[v][0]) << v;
    ASSERT_EQ(flip.positions[v][1], ras.positions[v][1]) << v;
    ASSERT_EQ(flip.positions[v][2], ras.positions[v][2]) << v;
  }
  for (std::size_t t = 0; t < flip.triangle_count(); ++t) {
    const Triangle& r = ras.triangles[t];
    ASSERT_EQ(flip.triangles[t], (Triangle{r[0], r[2], r[1]})) << t;
  }
  // The brain, not the 97 .. 264 that origin + index * spacing gave.
  const auto b = bounds(flip);
  EXPECT_GT(b[0], -90.0f);
  EXPECT_LT(b[0], -80.0f);
  EXPECT_GT(b[1], 80.0f);
  EXPECT_LT(b[1], 90.0f);

  const CliResult ok = run({"verify", "flip.nhdr", "flip.ply", "--iso", "100"});
  EXPECT_EQ(ok.status, 0) << ok.out;
  EXPECT_NE(ok.out.find("verdict: PASS"), std::string::npos) << ok.out;
  // Read in the frame it was not written in, the mesh is wrong.
  EXPECT_EQ(run({"verify", "flip.nhdr", "flip.ply", "--iso", "100", "--frame", "axis-aligned"}).status, 1);
}

TEST_F(CliWorldFrame, AxisAlignedFrameKeepsTheOldPositionsAndVerifiesInThatFrame) {
  write_file(path("flip.nhdr"), flipped_header());
  ASSERT_EQ(run({"extract", "flip.nhdr", "--iso", "100", "-o", "axis.ply", "-q", "--frame", "axis-aligned"}).status,
            0);
  const auto b = bounds(read_mesh(path("axis.ply")));
  EXPECT_GT(b[0], 90.0f) << "origin + index * spacing: x = 90 + 2 i";
  const CliResult r = run({"verify", "flip.nhdr", "axis.ply", "--iso", "100", "--frame", "axis-aligned"});
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(run({"extract", "flip.nhdr", "--iso", "100", "-o", "index.ply", "-q", "--frame", "index", "--verify"})
                .status,
            0);
  EXPECT_EQ(run({"verify", "flip.nhdr", "index.ply", "--iso", "100", "--index-coords"}).status, 0);
  EXPECT_EQ(run({"verify", "flip.nhdr", "index.ply", "--iso", "100", "--frame", "index"}).status, 0);
}

TEST_F(CliWorldFrame, ExtractVerifyChecksInTheFrameItWrote) {
  write_file(path("flip.nhdr"), flipped_header());
  for (const char* frame : {"world", "axis-aligned", "index"}) {
    const CliResult r = run({"extract", "flip.nhdr", "--iso", "100", "-o", "m.ply", "--frame", frame, "--verify"});
    EXPECT_EQ(r.status, 0) << frame << ": " << r.err;
    EXPECT_NE(r.err.find(", verified"), std::string::npos) << frame << ": " << r.err;
  }
}

TEST_F(CliWorldFrame, FrameOptionRejectsUnknownNamesAndConflicts) {
  const CliResult bad = run({"extract", kAvg, "--iso", "100", "--frame", "lps"});
  EXPECT_EQ(bad.status, 1) << bad.err;
  const CliResult both = run({"verify", kAvg, "m.ply", "--iso", "100", "--frame", "world", "--index-coords"});
  EXPECT_EQ(both.status, 1) << both.err;
  EXPECT_NE(both.err.find("--frame excludes --index-coords"), std::string::npos) << both.err;
}

TEST_F(CliWorldFrame, InfoNamesTheSpaceAndTheWorldBox) {
  write_file(path("flip.nhdr"), flipped_header());
  const CliResult r = run({"info", "flip.nhdr"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("space:       LPS (NRRD space left-posterior-superior)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("world box:   x -90 .. 90, y -126 .. 90, z -72 .. 108\n"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(run({"info", kAvg, "--json"}).out);
  EXPECT_EQ(j.at("space"), "RAS (NIfTI sform, code 4: MNI-152)");
  EXPECT_EQ(j.at("world_box"), nlohmann::json::parse("[[-90, -126, -72], [90, 90, 108]]"));
}

TEST_F(CliWorldFrame, SingularDirectionMatrixIsBadInputNamingTheFile) {
  write_file(path("colinear.nhdr"),
             "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\nsizes: 91 109 91\n"
             "space directions: (1,0,0) (2,0,0) (0,0,1)\nencoding: gzip\nbyte skip: 352\ndata file: " +
                 kAvg + "\n");
  const CliResult r = run({"extract", "colinear.nhdr", "--iso", "100", "-o", "m.ply"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "saddle: error: colinear.nhdr: the direction matrix is singular: the index axes x, y, z point along "
            "(1, 0, 0), (1, 0, 0), (0, 0, 1), which are colinear or coplanar (determinant 0) (hint: each index axis "
            "needs its own, independent world direction)\n");
  EXPECT_EQ(files(), std::vector<std::string>{"colinear.nhdr"});
}

}  // namespace
}  // namespace saddle::test

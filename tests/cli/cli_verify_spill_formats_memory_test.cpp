// saddle verify --memory-limit of OFF, OBJ, STL and VTP meshes larger than the limit allows to hold: a
// gyroid's mesh verified at another threshold (its cells disagree with the truth's partition
// everywhere) is spilled to disk and checked a z-slab at a time, with the peak resident memory
// (the kernel's ru_maxrss of the children of this test executable, which runs nothing else; for
// the STL, its weld on disk included)
// under the limit, and the report, text and JSON, is the in-memory one — as for PLY
// (cli_verify_broken_stream_test).
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"
#include "cli/cli_verify_support.hpp"
#include "cli/cli_volumes.hpp"

namespace saddle::test {
namespace {

using CliVerifySpillFormatsMemory = CliTest;

TEST_F(CliVerifySpillFormatsMemory, OffObjStlAndVtpMeshesAreCheckedSpilledWithinTheLimit) {
  if (kSanitizedBuild) GTEST_SKIP() << "peak resident memory is not the program's under a sanitizer";
  write_gyroid_in_layers(path("g.raw"), 128);
  const std::vector<std::string> volume{"g.raw", "--dims", "128", "128", "128", "--type", "uint8"};
  const std::vector<std::string> meshes{"g.off", "g.obj", "g.stl", "g.vtp"};
  for (const std::string& mesh : meshes) {
    // VTP is written from a held mesh only (its XML gives every array's offset first).
    const CliResult made = run(concat(concat({"extract"}, volume),
                                      mesh.ends_with(".vtp") ? std::vector<std::string>{"--iso", "127.5", "-o", mesh, "-q"}
                                                             : std::vector<std::string>{"--iso", "127.5", "-o", mesh,
                                                                                        "--memory-limit", "64M", "-q"}));
    ASSERT_EQ(made.status, 0) << made.err;
  }
  auto verify = [&](const std::string& mesh, std::vector<std::string> extra) {
    return run(concat(concat(concat({"verify"}, volume), {mesh, "--iso", "150"}), extra));
  };
  // The in-memory checks need about 190M; under 128M the mesh (23M of arrays) is spilled and
  // checked a slab at a time (an OBJ, which grows its arrays while read, before it is held; an
  // STL once its corners are welded on disk).
  std::filesystem::create_directories(path("tmp"));
  ::setenv("TMPDIR", path("tmp").c_str(), 1);
  std::vector<CliResult> limited;
  for (const std::string& mesh : meshes) limited.push_back(verify(mesh, {"--memory-limit", "128M", "--json", mesh + ".json"}));
  ::unsetenv("TMPDIR");
  EXPECT_LT(children_peak_rss(), std::uint64_t{128} << 20) << "ru_maxrss of the children";
  EXPECT_TRUE(std::filesystem::is_empty(path("tmp")));
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    ASSERT_EQ(limited[i].status, 1) << limited[i].out << limited[i].err;
    EXPECT_EQ(limited[i].err, "saddle: note: " + meshes[i] +
                                  ": the mesh (647430 vertices, 1284145 faces) is spilled to a temporary file in " +
                                  path("tmp").string() + " while it is checked, not held in memory\n");
    const CliResult plain = verify(meshes[i], {"--json", "plain.json"});
    ASSERT_EQ(plain.status, 1) << plain.err;
    EXPECT_NE(plain.out.find("sample points in a region the mesh splits"), std::string::npos) << plain.out;
    EXPECT_EQ(without_verdict(limited[i].out), without_verdict(plain.out)) << meshes[i];
    EXPECT_EQ(json_without_seconds(read_file(path(meshes[i] + ".json"))), json_without_seconds(read_file(path("plain.json"))))
        << meshes[i];
  }
}

}  // namespace
}  // namespace saddle::test

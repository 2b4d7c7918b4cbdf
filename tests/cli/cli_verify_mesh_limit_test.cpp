// saddle verify --memory-limit and the mesh: an STL mesh is read in chunks and held whole (12
// bytes per vertex and per triangle), so one whose arrays alone exceed the limit is refused with
// exit 4 naming its size (a PLY, OFF or OBJ that large is spilled to disk instead,
// cli_verify_spill_test, cli_verify_spill_formats_test); every mesh format that is read in
// chunks gives the in-memory report under a limit.
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

using CliVerifyMeshLimit = CliTest;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kLayout{"--dims", "32", "32", "32", "--type", "uint8", "--iso", "127.5"};

std::string without_verdict(const std::string& report) { return report.substr(0, report.find("verdict:")); }

TEST_F(CliVerifyMeshLimit, AMeshLargerThanTheLimitIsRefusedNamingItsSize) {
  // A PLY mesh that large is spilled to disk instead (cli_verify_spill_test); an STL one is held.
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q"}, kLayout)).status, 0);
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.stl", "-q"}, kLayout)).status, 0);
  const PlyHeader header = read_ply_header(path("b.ply"));
  const std::uint64_t mesh = 12 * (header.vertices + header.faces);
  ASSERT_GT(mesh, 65536u);
  const CliResult refused = run(concat({"verify", kBucky, "b.stl", "--memory-limit", "64K"}, kLayout));
  EXPECT_EQ(refused.status, 4);
  EXPECT_EQ(refused.out, "");
  // The arrays as allocated (STL grows them while welding), at least the 12 bytes per vertex and
  // per triangle; rounded up to whole KiB below 1 MiB.
  const std::string expected = "saddle: error: b.stl: the mesh is held whole while it is checked: " +
                               std::to_string(header.vertices) + " vertices and " + std::to_string(header.faces) +
                               " triangles take ";
  EXPECT_EQ(refused.err.substr(0, expected.size()), expected) << refused.err;
  std::smatch size;
  ASSERT_TRUE(std::regex_search(refused.err, size,
                                std::regex(R"(take (\d+)K \(12 bytes per vertex and per triangle, more with normals or )"
                                           R"(values\), over --memory-limit 64K \(hint: use --memory-limit )")))
      << refused.err;
  EXPECT_GE(std::stoull(size[1].str()) << 10, mesh);
  EXPECT_TRUE(std::regex_search(refused.err, std::regex(R"(use --memory-limit \d+M or more\)\n$)"))) << refused.err;
}

TEST_F(CliVerifyMeshLimit, EveryChunkedFormatGivesTheInMemoryReportUnderALimit) {
  for (const char* name : {"b.ply", "b.obj", "b.stl", "b.off"}) {
    ASSERT_EQ(run(concat({"extract", kBucky, "-o", name, "-q"}, kLayout)).status, 0) << name;
    const CliResult plain = run(concat({"verify", kBucky, name}, kLayout));
    ASSERT_EQ(plain.status, 0) << name << plain.err;
    const CliResult limited = run(concat({"verify", kBucky, name, "--memory-limit", "100M"}, kLayout));
    ASSERT_EQ(limited.status, 0) << name << limited.err;
    EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out)) << name;
  }
}

}  // namespace
}  // namespace saddle::test

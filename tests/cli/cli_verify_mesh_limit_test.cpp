// saddle verify --memory-limit and the mesh: the mesh is read in chunks and held whole (12 bytes
// per vertex and per triangle), so a mesh whose arrays alone exceed the limit is refused with
// exit 4 naming its size (from a PLY header, before it is read); every mesh format that is
// read in chunks gives the in-memory report under a limit.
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
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q"}, kLayout)).status, 0);
  const PlyHeader header = read_ply_header(path("b.ply"));
  const std::uint64_t mesh = 12 * (header.vertices + header.faces);
  ASSERT_GT(mesh, 65536u);
  const CliResult refused = run(concat({"verify", kBucky, "b.ply", "--memory-limit", "64K"}, kLayout));
  EXPECT_EQ(refused.status, 4);
  EXPECT_EQ(refused.out, "");
  // Rounded up to whole KiB below 1 MiB, to whole MiB above.
  const std::string size = mesh < (1u << 20) ? std::to_string((mesh + 1023) >> 10) + "K"
                                             : std::to_string((mesh + (1u << 20) - 1) >> 20) + "M";
  EXPECT_EQ(refused.err, "saddle: error: b.ply: the mesh is held whole while it is checked: " +
                             std::to_string(header.vertices) + " vertices and " + std::to_string(header.faces) +
                             " triangles take " + size +
                             " (12 bytes per vertex and per triangle, more with normals or values), over "
                             "--memory-limit 64K (hint: use --memory-limit " + size +
                             " or more; the checks' slabs come on top)\n");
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

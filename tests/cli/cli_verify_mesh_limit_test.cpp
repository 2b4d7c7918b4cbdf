// saddle verify --memory-limit and the mesh: a mesh of any format whose arrays exceed the limit
// is spilled to disk (cli_verify_spill_test, cli_verify_spill_formats_test), so a limit too small
// for it is exit 4 naming the spilled minimum, the same for every format; every mesh format
// gives the in-memory report under a limit.
#include <cstdlib>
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

TEST_F(CliVerifyMeshLimit, AMeshLargerThanTheLimitIsSpilledInEveryFormat) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q"}, kLayout)).status, 0);
  const PlyHeader header = read_ply_header(path("b.ply"));
  ASSERT_GT(12 * (header.vertices + header.faces), 65536u);
  const CliResult ply = run(concat({"verify", kBucky, "b.ply", "--memory-limit", "64K"}, kLayout));
  ASSERT_EQ(ply.status, 4) << ply.err;
  const std::string error = lines(ply.err).back();
  const char* tmp = std::getenv("TMPDIR");
  const std::string directory = tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
  for (const std::string name : {"b.stl", "b.vtp", "b.glb", "b.obj", "b.off"}) {
    ASSERT_EQ(run(concat({"extract", kBucky, "-o", name, "-q"}, kLayout)).status, 0);
    const CliResult refused = run(concat({"verify", kBucky, name, "--memory-limit", "64K"}, kLayout));
    EXPECT_EQ(refused.status, 4) << name;
    EXPECT_EQ(refused.out, "") << name;
    const std::vector<std::string> err = lines(refused.err);
    ASSERT_EQ(err.size(), 2u) << refused.err;
    EXPECT_EQ(err[0], "saddle: note: " + name + ": the mesh (" + std::to_string(header.vertices) + " vertices, " +
                          std::to_string(header.faces) + " faces) is spilled to a temporary file in " + directory +
                          " while it is checked, not held in memory")
        << refused.err;
    // PLY's error, the file named alike.
    EXPECT_EQ(err[1], std::regex_replace(error, std::regex("b\\.ply"), name)) << refused.err;
  }
}

TEST_F(CliVerifyMeshLimit, EveryChunkedFormatGivesTheInMemoryReportUnderALimit) {
  for (const char* name : {"b.ply", "b.obj", "b.stl", "b.off", "b.vtp", "b.glb"}) {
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

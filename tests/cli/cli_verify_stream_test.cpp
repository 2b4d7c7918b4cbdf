// saddle verify --memory-limit below what the in-memory checks need: the checks run a z-slab
// of the volume at a time, the process's peak resident memory (the kernel's ru_maxrss of the
// children of this test executable, which runs nothing else) stays under the limit, and the
// report, text and JSON, is the in-memory one. A limit too small for one slab is exit 4 naming
// a minimum that works.
#include <cmath>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "cli/cli_verify_support.hpp"
#include "cli/cli_volumes.hpp"

namespace saddle::test {
namespace {

constexpr int kN = 160;

using CliVerifyStream = CliTest;

TEST_F(CliVerifyStream, UnderALimitBelowTheInMemoryNeedTheSameReportWithinTheLimit) {
  // Its peak-memory assertion does not apply under a sanitizer, and the equal reports are
  // StreamedVerify's (tests/verify/streaming_test.cpp), which runs there.
  if (kSanitizedBuild) GTEST_SKIP() << "peak resident memory is not the program's under a sanitizer";
  write_gyroid_in_layers(path("g.raw"), kN);
  const std::vector<std::string> volume{"g.raw", "--dims", "160", "160", "160", "--type", "uint8"};
  // The mesh comes from extraction in slabs too, so that no child ever held much. The slab
  // plan counts the program's resident memory at its start, which a sanitizer's runtime makes
  // larger than 64M.
  std::vector<std::string> extract{"extract"};
  extract.insert(extract.end(), volume.begin(), volume.end());
  const char* extract_limit = kSanitizedBuild ? "512M" : "64M";
  for (const char* a : {"--iso", "127.5", "-o", "g.ply", "--memory-limit", extract_limit, "-q"}) extract.push_back(a);
  const CliResult made = run(extract);
  ASSERT_EQ(made.status, 0) << made.err;
  ASSERT_GT(read_ply_header(path("g.ply")).faces, 1'000'000u);

  auto verify = [&](std::vector<std::string> extra) {
    std::vector<std::string> args{"verify"};
    args.insert(args.end(), volume.begin(), volume.end());
    for (const char* a : {"g.ply", "--iso", "127.5"}) args.push_back(a);
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  };
  const CliResult limited = verify({"--memory-limit", "192M", "--json", "limited.json"});
  ASSERT_EQ(limited.status, 0) << limited.out << limited.err;
  if (!kSanitizedBuild) {
    EXPECT_LT(children_peak_rss(), std::uint64_t{192} << 20) << "ru_maxrss of the children";
  }

  // The in-memory checks need more than the limit: a limit that covers them is over 192M. Under
  // 64M the mesh's arrays (45M) take more than half the limit: it is spilled to disk, and the
  // spilled checks' minimum is named.
  const CliResult refused = verify({"--memory-limit", "64M"});
  EXPECT_EQ(refused.status, 4) << refused.err;
  const std::regex message(
      "saddle: note: g\\.ply: the mesh \\(1266069 vertices, 2518383 faces\\) is spilled to a temporary file in "
      "[^\n]* while it is checked, not held in memory\n"
      "saddle: error: g\\.ply: verifying the mesh spilled to disk needs about ([0-9]+M) of memory \\([0-9]+M for the "
      "z of its 1266069 vertices, 4 bytes each; [0-9]+M for the checks of one slab; [0-9]+M held besides\\), over "
      "the limit of 64M \\(hint: a limit of at least ([0-9]+M) would do\\)\n");
  std::smatch m;
  ASSERT_TRUE(std::regex_match(refused.err, m, message)) << refused.err;
  EXPECT_EQ(m[1].str(), m[2].str());
  EXPECT_LE(std::stoull(m[1].str()), 192u) << "the minimum is below the limit that streamed";

  const CliResult plain = verify({"--json", "plain.json"});
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out));
  EXPECT_EQ(json_without_seconds(read_file(path("limited.json"))), json_without_seconds(read_file(path("plain.json"))));

  const CliResult at_minimum = verify({"--memory-limit", m[1].str()});
  EXPECT_EQ(at_minimum.status, 0) << at_minimum.err;
  EXPECT_EQ(without_verdict(at_minimum.out), without_verdict(plain.out));
}

}  // namespace
}  // namespace saddle::test

namespace saddle::test {
namespace {

// After the test above (this executable's children's peak is its business).
TEST_F(CliVerifyStream, AClosedSolidIsCheckedInMemoryUnderTheLimit) {
  const std::string bucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
  const std::vector<std::string> layout{"--dims", "32", "32", "32", "--type", "uint8", "--iso", "127.5"};
  std::vector<std::string> extract{"extract", bucky, "--closed", "-o", "solid.ply", "-q"};
  extract.insert(extract.end(), layout.begin(), layout.end());
  ASSERT_EQ(run(extract).status, 0);
  std::vector<std::string> verify{"verify", bucky, "solid.ply", "--closed"};
  verify.insert(verify.end(), layout.begin(), layout.end());
  const CliResult plain = run(verify);
  ASSERT_EQ(plain.status, 0) << plain.err;
  verify.push_back("--memory-limit");
  verify.push_back("1M");
  const CliResult refused = run(verify);
  EXPECT_EQ(refused.status, 4) << refused.err;
  const std::regex message(
      "saddle: error: solid\\.ply: verifying needs about ([0-9]+M) of memory \\(volume, mesh and checks\\), over "
      "--memory-limit 1M \\(hint: use --memory-limit ([0-9]+M) or more\\)\n");
  std::smatch m;
  ASSERT_TRUE(std::regex_match(refused.err, m, message)) << refused.err;
  verify.back() = m[2].str();
  const CliResult limited = run(verify);
  EXPECT_EQ(limited.status, 0) << limited.err;
  EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out));
}

}  // namespace
}  // namespace saddle::test

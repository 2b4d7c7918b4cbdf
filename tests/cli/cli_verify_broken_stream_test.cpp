// saddle verify --memory-limit of a wrong mesh: a gyroid's mesh verified at another threshold,
// so that its cells disagree with the truth's partition everywhere, is checked a z-slab at a
// time (the mesh spilled to disk), with the peak resident memory (the kernel's ru_maxrss of the
// children of this test executable, which runs nothing else) under the limit, and the report,
// text and JSON, is the in-memory one.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "cli/cli_verify_support.hpp"
#include "cli/cli_volumes.hpp"

namespace saddle::test {
namespace {

constexpr int kN = 128;

using CliVerifyBrokenStream = CliTest;

TEST_F(CliVerifyBrokenStream, AMeshOfAnotherThresholdIsCheckedInSlabsWithinTheLimit) {
  if (kSanitizedBuild) GTEST_SKIP() << "peak resident memory is not the program's under a sanitizer";
  write_gyroid_in_layers(path("g.raw"), kN);
  const std::vector<std::string> volume{"g.raw", "--dims", "128", "128", "128", "--type", "uint8"};
  std::vector<std::string> extract{"extract"};
  extract.insert(extract.end(), volume.begin(), volume.end());
  for (const char* a : {"--iso", "127.5", "-o", "g.ply", "--memory-limit", "64M", "-q"}) extract.push_back(a);
  const CliResult made = run(extract);
  ASSERT_EQ(made.status, 0) << made.err;
  auto verify = [&](std::vector<std::string> extra) {
    std::vector<std::string> args{"verify"};
    args.insert(args.end(), volume.begin(), volume.end());
    for (const char* a : {"g.ply", "--iso", "150"}) args.push_back(a);
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  };
  // The in-memory checks need about 190M; under 128M the mesh is spilled to disk (its arrays
  // take more than what the limit leaves beside one slab) and checked a slab at a time.
  std::filesystem::create_directories(path("tmp"));
  ::setenv("TMPDIR", path("tmp").c_str(), 1);
  const CliResult limited = verify({"--memory-limit", "128M", "--json", "limited.json"});
  ::unsetenv("TMPDIR");
  ASSERT_EQ(limited.status, 1) << limited.out << limited.err;
  EXPECT_NE(limited.err.find("is spilled to a temporary file"), std::string::npos) << limited.err;
  EXPECT_LT(children_peak_rss(), std::uint64_t{128} << 20) << "ru_maxrss of the children";
  EXPECT_TRUE(std::filesystem::is_empty(path("tmp")));

  const CliResult plain = verify({"--json", "plain.json"});
  ASSERT_EQ(plain.status, 1) << plain.err;
  EXPECT_NE(plain.out.find("sample points in a region the mesh splits"), std::string::npos) << plain.out;
  EXPECT_GT(children_peak_rss(), std::uint64_t{128} << 20) << "the in-memory checks do not fit the limit";
  EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out));
  EXPECT_EQ(json_without_seconds(read_file(path("limited.json"))), json_without_seconds(read_file(path("plain.json"))));
}

}  // namespace
}  // namespace saddle::test

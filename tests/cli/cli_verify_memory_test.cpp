// saddle verify --memory-limit: a limit that covers the need changes nothing in the report; one
// that does not is exit 4 before anything is checked or written, naming a minimum that works.
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};
const std::string kIso = "127.5";

// The report without the verdict line, which carries the seconds.
std::string without_verdict(const std::string& report) { return report.substr(0, report.find("verdict:")); }

class CliVerifyMemory : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    for (const char* name : {"good.ply", "good.obj", "good.stl"}) {
      const CliResult r = run(concat({"extract", kBucky, "--iso", kIso, "-o", name, "--quiet"}, kBuckyLayout));
      ASSERT_EQ(r.status, 0) << r.err;
    }
  }
  CliResult verify(const std::string& mesh, std::vector<std::string> extra = {}) const {
    return run(concat(concat({"verify", kBucky, "--iso", kIso, mesh}, kBuckyLayout), extra));
  }
};

TEST_F(CliVerifyMemory, AGenerousLimitGivesTheSameReport) {
  const CliResult plain = verify("good.ply");
  const CliResult limited = verify("good.ply", {"--memory-limit", "2G"});
  EXPECT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(limited.status, 0) << limited.err;
  EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out));
  EXPECT_NE(without_verdict(limited.out).find("PASS partition"), std::string::npos) << limited.out;
}

TEST_F(CliVerifyMemory, AFailingMeshFailsAlikeUnderALimit) {
  // Our mesh judged against the opposite normal direction fails the normals check.
  const CliResult plain = verify("good.ply", {"--normals", "increasing"});
  const CliResult limited = verify("good.ply", {"--normals", "increasing", "--memory-limit", "1G"});
  EXPECT_EQ(plain.status, 1);
  EXPECT_EQ(limited.status, 1) << limited.err;
  EXPECT_EQ(without_verdict(limited.out), without_verdict(plain.out));
}

TEST_F(CliVerifyMemory, ATooSmallLimitIsExit4NamingAMinimumThatWorks) {
  // Every mesh format that does not fit held is spilled (an STL welded on disk first:
  // cli_verify_spill_test, cli_verify_spill_formats_test): the minimum named is the spilled one.
  const CliResult r = verify("good.stl", {"--memory-limit", "1M", "--json", "report.json"});
  EXPECT_EQ(r.status, 4) << r.out << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_EQ(lines(r.err).size(), 2u) << r.err;
  EXPECT_EQ(lines(r.err)[0].rfind("saddle: note: good.stl: the mesh (5648 vertices, 10970 faces) is spilled", 0), 0u)
      << r.err;
  const std::regex message(
      "saddle: error: good\\.stl: verifying the mesh spilled to disk needs about ([0-9]+M) of memory \\(.*\\), over "
      "the limit of 1M \\(hint: a limit of ([0-9]+M) is the least that could do; the mesh's slabs come on top\\)");
  std::smatch m;
  const std::string second = lines(r.err)[1];
  ASSERT_TRUE(std::regex_match(second, m, message)) << r.err;
  EXPECT_EQ(m[1].str(), m[2].str());
  EXPECT_FALSE(std::filesystem::exists(path("report.json"))) << "nothing is written";

  const CliResult again = verify("good.stl", {"--memory-limit", m[2].str()});
  EXPECT_EQ(again.status, 0) << again.err;
}

TEST_F(CliVerifyMemory, AnObjMeshIsCountedBeforeItIsHeld) {
  // OBJ has no counts up front: one pass over it counts them, and it is then judged by the
  // same rule as OFF (whose header has them): both are spilled under 1M, with one minimum.
  ASSERT_EQ(run(concat({"extract", kBucky, "--iso", kIso, "-o", "good.off", "--quiet"}, kBuckyLayout)).status, 0);
  const CliResult off = verify("good.off", {"--memory-limit", "1M"});
  const CliResult obj = verify("good.obj", {"--memory-limit", "1M"});
  EXPECT_EQ(obj.status, 4) << obj.err;
  EXPECT_EQ(off.status, 4) << off.err;
  ASSERT_EQ(lines(obj.err).size(), 2u) << obj.err;
  ASSERT_EQ(lines(off.err).size(), 2u) << off.err;
  EXPECT_NE(obj.err.find("verifying the mesh spilled to disk needs"), std::string::npos) << obj.err;
  EXPECT_EQ(lines(obj.err)[1].substr(lines(obj.err)[1].find(": verifying")),
            lines(off.err)[1].substr(lines(off.err)[1].find(": verifying")));
}

TEST_F(CliVerifyMemory, AMalformedSizeIsAUsageError) {
  for (const char* size : {"2x", "G", "-1G", "0"}) {
    const CliResult r = verify("good.ply", {"--memory-limit", size});
    EXPECT_EQ(r.status, 1) << size;
    EXPECT_EQ(r.err, "saddle: error: --memory-limit: '" + std::string(size) +
                         "' is not a memory size (hint: give bytes, or a number with K, M, G or T for powers of "
                         "1024, e.g. 2G)\n")
        << size;
  }
}

TEST_F(CliVerifyMemory, SizesTakeBinaryUnits) {
  EXPECT_EQ(verify("good.ply", {"--memory-limit", "1.5GiB"}).status, 0);
  EXPECT_EQ(verify("good.ply", {"--memory-limit", "2048MB"}).status, 0);
  EXPECT_EQ(verify("good.ply", {"--memory-limit", "1048576"}).status, 4) << "1 MiB in bytes";
}

}  // namespace
}  // namespace saddle::test

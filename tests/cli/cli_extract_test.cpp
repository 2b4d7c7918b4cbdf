// saddle extract: files written, names chosen, statistics, and every failure's exit status.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::string kNucleon = SADDLE_TEST_DATA "/real/nucleon/nucleon.nrrd";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};

// A little-endian float32 volume of 5 x 6 x 7 samples with NaN at (3, 4, 5).
void write_float_volume_with_nan(const fs::path& path) {
  std::vector<float> samples(5 * 6 * 7);
  for (std::size_t n = 0; n < samples.size(); ++n) samples[n] = static_cast<float>(n % 11);
  samples[3 + 5 * (4 + 6 * 5)] = std::numeric_limits<float>::quiet_NaN();
  std::string bytes(samples.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  write_file(path, bytes);
}

using CliExtract = CliTest;

TEST_F(CliExtract, DemoVolumeWritesANonEmptyPlyAndASummary) {
  const CliResult r = run({"extract", "-o", "demo.ply"});
  ASSERT_EQ(r.status, 0) << r.err;
  const PlyHeader ply = read_ply_header(path("demo.ply"));
  EXPECT_GT(ply.vertices, 0u);
  EXPECT_GT(ply.faces, 0u);
  EXPECT_FALSE(ply.ascii) << "binary is the default";
  EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("vertices"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(saddle, iso 0) -> demo.ply"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no progress bar when stderr is a pipe";
  EXPECT_TRUE(r.out.empty()) << "stdout stays free for data";
}

TEST_F(CliExtract, DefaultOutputIsIsosurfacePlyInTheWorkingDirectory) {
  const CliResult r = run({"extract", "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "--quiet prints nothing: " << r.err;
  EXPECT_EQ(files(), std::vector<std::string>{"isosurface.ply"});
}

TEST_F(CliExtract, BuckyRawWithLayoutFlags) {
  const CliResult r =
      run(concat({"extract", kBucky, "--iso", "128", "-o", "bucky.ply"}, kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  const PlyHeader ply = read_ply_header(path("bucky.ply"));
  EXPECT_GT(ply.vertices, 100u);
  EXPECT_GT(ply.faces, ply.vertices) << "a closed surface has about twice as many faces";
}

TEST_F(CliExtract, NucleonNrrdNeedsNoLayoutFlags) {
  const CliResult r = run({"extract", kNucleon, "--iso", "100", "-o", "nucleon.ply", "--normals",
                           "--values", "--ascii"});
  ASSERT_EQ(r.status, 0) << r.err;
  const PlyHeader ply = read_ply_header(path("nucleon.ply"));
  EXPECT_TRUE(ply.ascii);
  EXPECT_GT(ply.vertices, 0u);
  EXPECT_GT(ply.faces, 0u);
  EXPECT_GE(ply.vertex_properties.size(), 7u) << "x y z, normal and value";
}

TEST_F(CliExtract, OutputIsTheSameForEveryThreadCount) {
  const auto args = concat({"extract", kBucky, "--iso", "100", "--quiet"}, kBuckyLayout);
  ASSERT_EQ(run(concat(args, {"--threads", "1", "-o", "one.ply"})).status, 0);
  ASSERT_EQ(run(concat(args, {"--threads", "2", "-o", "two.ply"})).status, 0);
  ASSERT_EQ(run(concat(args, {"--threads", "0", "-o", "all.ply"})).status, 0);
  const std::string one = read_file(path("one.ply"));
  EXPECT_EQ(one, read_file(path("two.ply")));
  EXPECT_EQ(one, read_file(path("all.ply")));
}

TEST_F(CliExtract, SeveralThresholdsGetOneFileEachNamedAfterTheThreshold) {
  CliResult r = run(
      concat({"extract", kBucky, "--iso", "64", "--iso", "128.5", "-o", "surf.ply"}, kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(files(), (std::vector<std::string>{"surf-iso128.5.ply", "surf-iso64.ply"}));
  EXPECT_EQ(lines(r.err).size(), 2u) << "one summary per threshold: " << r.err;

  fs::remove(path("surf-iso64.ply"));
  fs::remove(path("surf-iso128.5.ply"));
  r = run(
      concat({"extract", kBucky, "--iso", "64", "--iso", "200", "-o", "level_{iso}.obj", "--quiet"},
             kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(files(), (std::vector<std::string>{"level_200.obj", "level_64.obj"}));
}

TEST_F(CliExtract, StatsFileHoldsTimingsCountsAndPeakMemory) {
  const CliResult r = run(concat({"extract", kBucky, "--iso", "128", "-o", "b.ply", "--stats",
                                  "stats.json", "--quiet", "--threads", "2"},
                                 kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json stats = nlohmann::json::parse(read_file(path("stats.json")));
  ASSERT_TRUE(stats.is_object()) << stats.dump();
  for (const char* key :
       {"read_seconds", "octree_build_seconds", "extract_seconds", "write_seconds"}) {
    ASSERT_TRUE(stats.contains(key)) << key;
    EXPECT_GE(stats[key].get<double>(), 0.0) << key;
  }
  EXPECT_GT(stats.at("vertices").get<std::uint64_t>(), 0u);
  EXPECT_GT(stats.at("triangles").get<std::uint64_t>(), 0u);
  EXPECT_GT(stats.at("crossed_cells").get<std::uint64_t>(), 0u);
  EXPECT_GT(stats.at("max_triangles_per_cell").get<std::uint32_t>(), 0u);
  EXPECT_LE(stats.at("max_triangles_per_cell").get<std::uint32_t>(), 16u);
  EXPECT_GT(stats.at("peak_rss_bytes").get<std::uint64_t>(), 1u << 20);
  EXPECT_EQ(stats.at("method"), "saddle");
  EXPECT_EQ(stats.at("iso").get<double>(), 128.0);
  EXPECT_EQ(stats.at("threads").get<int>(), 2);
  EXPECT_EQ(read_ply_header(path("b.ply")).faces, stats.at("triangles").get<std::size_t>());
}

TEST_F(CliExtract, StatsFileIsAnArrayWhenThereAreSeveralThresholds) {
  const CliResult r = run(concat({"extract", kBucky, "--iso", "64", "--iso", "128", "--method",
                                  "mc", "--stats", "stats.json", "--quiet"},
                                 kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json stats = nlohmann::json::parse(read_file(path("stats.json")));
  ASSERT_TRUE(stats.is_array());
  ASSERT_EQ(stats.size(), 2u);
  EXPECT_EQ(stats[0].at("iso").get<double>(), 64.0);
  EXPECT_EQ(stats[1].at("iso").get<double>(), 128.0);
  EXPECT_EQ(stats[1].at("method"), "mc");
  EXPECT_EQ(stats[1].at("output"), "isosurface-iso128.ply");
}

TEST_F(CliExtract, ObliqueVolumeWarnsOnlyWhenTheAxisAlignedFrameDropsItsRotation) {
  const CliResult world = run({"extract", SADDLE_TEST_DATA "/cli/oblique.nrrd", "--iso", "35"});
  ASSERT_EQ(world.status, 0) << world.err;
  EXPECT_EQ(world.err.find("warning: "), std::string::npos) << world.err;
  const CliResult r = run({"extract", SADDLE_TEST_DATA "/cli/oblique.nrrd", "--iso", "35", "--frame", "axis-aligned"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("saddle: warning: " SADDLE_TEST_DATA "/cli/oblique.nrrd has a direction matrix that --frame "
                       "axis-aligned ignores"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(run({"extract", SADDLE_TEST_DATA "/cli/oblique.nrrd", "--iso", "35", "--frame", "axis-aligned", "-q"})
                  .err.empty());
}

// --- failures: exit status, one line on stderr, and no file left behind -----------------------

// Expects `status`, exactly one line on stderr naming `words`, and no file other than the
// test's own inputs.
class CliExtractFailure : public CliTest {
 protected:
  void expect(const CliResult& r, int status, const std::string& words) {
    EXPECT_EQ(r.status, status) << r.err;
    EXPECT_EQ(lines(r.err).size(), 1u) << "exactly one line: " << r.err;
    EXPECT_EQ(r.err.rfind("saddle: error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(words), std::string::npos) << "'" << words << "' not in: " << r.err;
    EXPECT_EQ(files(), inputs_) << "output left behind";
  }
  std::vector<std::string> inputs_;
};

TEST_F(CliExtractFailure, MissingInputFileIsBadInputAndNamesTheFile) {
  expect(run({"extract", "no-such-volume.nrrd", "--iso", "1"}), 2, "no-such-volume.nrrd");
}

TEST_F(CliExtractFailure, RawFileOfTheWrongSizeIsBadInput) {
  expect(run({"extract", kBucky, "--iso", "128", "--dims", "33", "32", "32", "--type", "uint8"}), 2,
         "Bucky.raw");
  expect(run({"extract", kBucky, "--iso", "128", "--dims", "32", "32", "32", "--type", "uint16"}),
         2, "Bucky.raw");
}

TEST_F(CliExtractFailure, UnknownMethodIsAUsageError) {
  expect(run({"extract", "--method", "dual"}), 1, "dual");
}

TEST_F(CliExtractFailure, NanOrInfiniteThresholdIsAUsageError) {
  expect(run(concat({"extract", kBucky, "--iso", "nan"}, kBuckyLayout)), 1, "--iso");
  expect(run({"extract", "--iso", "inf"}), 1, "--iso");
  expect(run({"extract", "--iso", "1", "--iso", "NaN"}), 1, "--iso");
}

TEST_F(CliExtractFailure, ThresholdIsRequiredWithAnInputFile) {
  expect(run(concat({"extract", kBucky}, kBuckyLayout)), 1, "--iso");
}

TEST_F(CliExtractFailure, RepeatedThresholdIsAUsageError) {
  expect(run({"extract", "--iso", "0.5", "--iso", "0.5"}), 1, "0.5");
}

TEST_F(CliExtractFailure, LayoutFlagsWithoutInputAreAUsageError) {
  expect(run({"extract", "--dims", "4", "4", "4"}), 1, "INPUT");
}

TEST_F(CliExtractFailure, UnknownOutputExtensionIsAUsageError) {
  expect(run({"extract", "-o", "mesh.vrml"}), 1, "mesh.vrml");
  expect(run({"extract", "-o", "mesh.stl", "--ascii"}), 1, "--ascii");
}

TEST_F(CliExtractFailure, NanSampleIsBadInputAndNamesItsIndex) {
  write_float_volume_with_nan(path("nan.raw"));
  inputs_ = {"nan.raw"};
  const CliResult r =
      run({"extract", "nan.raw", "--dims", "5", "6", "7", "--type", "float32", "--iso", "1"});
  expect(r, 2, "nan.raw");
  const std::regex index_3_4_5(R"((^|\D)3\D{1,3}4\D{1,3}5(\D|$))");
  EXPECT_TRUE(std::regex_search(r.err, index_3_4_5) || r.err.find("173") != std::string::npos)
      << "the first bad sample (3, 4, 5) = linear 173 is not named: " << r.err;
}

TEST_F(CliExtractFailure, UnwritableOutputIsAnOutputFailureAndLeavesNothing) {
  expect(run({"extract", "-o", "missing-dir/out.ply"}), 3, "missing-dir");
  write_file(path("plain-file"), "x");
  inputs_ = {"plain-file"};
  expect(run({"extract", "-o", "plain-file/out.ply"}), 3, "plain-file");
  expect(run({"extract", "--stats", "missing-dir/stats.json"}), 3, "missing-dir");
  fs::create_directory(path("dir.ply"));
  inputs_ = {"dir.ply", "plain-file"};
  expect(run({"extract", "-o", "dir.ply"}), 3, "dir.ply");
}

}  // namespace
}  // namespace saddle::test

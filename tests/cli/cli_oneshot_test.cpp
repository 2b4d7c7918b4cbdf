// saddle extract with one threshold scans the volume plainly; with several it builds the
// min-max octree once. Both paths must write the same bytes, whatever the format or options.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::string kNucleon = SADDLE_TEST_DATA "/real/nucleon/nucleon.nrrd";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};

class CliOneShot : public CliTest {
 protected:
  // The same threshold, once alone (plain scan) and once next to a second one (octree): the
  // files must be byte for byte the same, for each method, format and option set.
  void expect_same_bytes_both_paths(const std::string& input, const std::vector<std::string>& layout,
                                    const std::string& iso, const std::string& other,
                                    const std::vector<std::string>& options, const std::string& extension) const {
    const std::string alone = "alone." + extension;
    CliResult r = run(concat(concat({"extract", input, "--iso", iso, "-o", alone, "--quiet"}, layout), options));
    ASSERT_EQ(r.status, 0) << r.err;
    r = run(concat(concat({"extract", input, "--iso", iso, "--iso", other, "-o", "pair-{iso}." + extension,
                           "--quiet"},
                          layout),
                   options));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string scanned = read_file(path(alone));
    const std::string queried = read_file(path("pair-" + iso + "." + extension));
    EXPECT_GT(scanned.size(), 1000u) << "a weak test: almost no surface";
    EXPECT_TRUE(scanned == queried) << "plain scan and octree differ for iso " << iso << " ("
                                    << scanned.size() << " against " << queried.size() << " bytes)";
  }
};

TEST_F(CliOneShot, OneThresholdWritesTheSameBytesAsTheOctreePath) {
  for (const char* method : {"saddle", "greedy", "mc"}) {
    SCOPED_TRACE(method);
    expect_same_bytes_both_paths(kBucky, kBuckyLayout, "128", "64", {"--method", method, "--threads", "2"},
                                 "ply");
  }
  expect_same_bytes_both_paths(kNucleon, {}, "100", "20", {"--normals", "--values"}, "ply");
  expect_same_bytes_both_paths(kNucleon, {}, "100", "20", {"--ascii"}, "ply");
  expect_same_bytes_both_paths(kBucky, kBuckyLayout, "128", "64", {"--closed", "--components"}, "ply");
  expect_same_bytes_both_paths(kBucky, kBuckyLayout, "128", "64", {"--smooth", "2"}, "ply");
  for (const char* extension : {"stl", "obj", "off"}) {
    SCOPED_TRACE(extension);
    expect_same_bytes_both_paths(kNucleon, {}, "100", "20", {"--threads", "1"}, extension);
  }
}

TEST_F(CliOneShot, OneThresholdBuildsNoOctreeAndSeveralShareOne) {
  CliResult r = run(concat({"extract", kBucky, "--iso", "128", "-o", "b.ply", "--stats", "one.json", "--quiet"},
                           kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json one = nlohmann::json::parse(read_file(path("one.json")));
  EXPECT_EQ(one.at("octree_bytes").get<std::uint64_t>(), 0u);
  EXPECT_EQ(one.at("octree_build_seconds").get<double>(), 0.0);
  EXPECT_EQ(one.at("visited_bricks"), one.at("total_bricks")) << "a plain scan visits every brick";

  r = run(concat({"extract", kBucky, "--iso", "128", "--iso", "200", "-o", "b{iso}.ply", "--stats", "two.json",
                  "--quiet"},
                 kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json two = nlohmann::json::parse(read_file(path("two.json")));
  ASSERT_EQ(two.size(), 2u);
  EXPECT_GT(two[0].at("octree_bytes").get<std::uint64_t>(), 0u);
  EXPECT_EQ(two[0].at("octree_bytes"), two[1].at("octree_bytes")) << "one octree for both thresholds";
  EXPECT_LT(two[1].at("visited_bricks").get<std::uint64_t>(), two[1].at("total_bricks").get<std::uint64_t>());
}

// Without the octree the plain scan finds NaN/Inf samples; the message still names the file,
// and nothing is written.
TEST_F(CliOneShot, OneThresholdNamesTheInputForNanSamples) {
  std::vector<float> samples(5 * 6 * 7, 1.0f);
  samples[3 + 5 * (4 + 6 * 5)] = std::numeric_limits<float>::infinity();
  std::string bytes(samples.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  write_file(path("inf.raw"), bytes);
  for (const std::vector<std::string>& isos :
       {std::vector<std::string>{"--iso", "1"}, std::vector<std::string>{"--iso", "1", "--iso", "2"}}) {
    const CliResult r = run(concat({"extract", "inf.raw", "--dims", "5", "6", "7", "--type", "float32", "-o",
                                    "m{iso}.ply", "--quiet"},
                                   isos));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(r.err,
              "saddle: error: inf.raw: sample 173 at index (i=3, j=4, k=5) is infinite; isosurfaces need finite "
              "samples (hint: replace non-finite values (e.g. with the background value) before extracting)\n");
    EXPECT_EQ(files(), std::vector<std::string>{"inf.raw"}) << r.err;
  }
}

// A mesh file of 8 MiB or more is encoded on the extracting thread while a thread of its own
// makes the write calls: the bytes are those of every thread count and of standard output,
// and a write error is still one line and exit 3 with nothing left behind.
TEST_F(CliOneShot, LargeMeshWrittenInTheBackgroundIsTheSameEverywhere) {
  constexpr int n = 128;  // bench/oneshot_bench.py's gyroid, smaller: 8 periods, 128 + 80 g
  std::string bytes(static_cast<std::size_t>(n) * n * n, '\0');
  const double f = 2 * 3.14159265358979 * 8 / n;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double g = std::sin(x * f) * std::cos(y * f) + std::sin(y * f) * std::cos(z * f) +
                         std::sin(z * f) * std::cos(x * f);
        bytes[static_cast<std::size_t>(x + n * (y + n * z))] = static_cast<char>(static_cast<unsigned char>(
            std::clamp(128 + 80 * g, 0.0, 255.0)));
      }
  write_file(path("g.raw"), bytes);
  const std::vector<std::string> layout{"--dims", "128", "128", "128", "--type", "uint8", "--iso", "128", "--quiet"};
  std::string first;
  for (const char* threads : {"1", "2", "3"}) {
    const CliResult r = run(concat({"extract", "g.raw", "-o", std::string("t") + threads + ".ply", "--threads", threads},
                                   layout));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string mesh = read_file(path(std::string("t") + threads + ".ply"));
    if (first.empty()) first = mesh;
    EXPECT_TRUE(mesh == first) << threads << " threads";
  }
  ASSERT_GT(first.size(), std::size_t{8} << 20) << "too small to be written in the background";
  const CliResult piped = run(concat({"extract", "g.raw", "-o", "-", "--format", "ply"}, layout));
  ASSERT_EQ(piped.status, 0) << piped.err;
  EXPECT_TRUE(piped.out == first) << piped.out.size() << " bytes on standard output";
  if (std::filesystem::exists("/dev/full")) {
    const CliResult full = run(concat({"extract", "g.raw", "-o", "/dev/full", "--format", "ply"}, layout));
    EXPECT_EQ(full.status, 3);
    EXPECT_EQ(full.err,
              "saddle: error: /dev/full: writing failed after 0 bytes: No space left on device (hint: check that "
              "the directory exists, that you may write to it, and that the disk has space)\n");
  }
  EXPECT_EQ(files(), (std::vector<std::string>{"g.raw", "t1.ply", "t2.ply", "t3.ply"}));
}

}  // namespace
}  // namespace saddle::test

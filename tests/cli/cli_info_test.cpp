// saddle info: the facts a user needs before choosing a threshold, as text and as JSON.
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
const std::string kNucleonSamples = SADDLE_TEST_DATA "/real/nucleon/nucleon.raw";
const std::string kOblique = SADDLE_TEST_DATA "/cli/oblique.nrrd";

// The value range computed here, independently of the library, from the uint8 sample bytes.
std::pair<double, double> byte_range(const std::string& samples_path) {
  const std::string bytes = read_file(samples_path);
  const auto [lo, hi] = std::minmax_element(bytes.begin(), bytes.end(), [](char a, char b) {
    return static_cast<unsigned char>(a) < static_cast<unsigned char>(b);
  });
  return {static_cast<unsigned char>(*lo), static_cast<unsigned char>(*hi)};
}

nlohmann::json info_json(const CliResult& r) {
  EXPECT_EQ(r.status, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

using CliInfo = CliTest;

TEST_F(CliInfo, JsonDescribesBuckyRaw) {
  const nlohmann::json j =
      info_json(run({"info", kBucky, "--dims", "32", "32", "32", "--type", "uint8", "--json"}));
  EXPECT_EQ(j.at("dims"), nlohmann::json({32, 32, 32}));
  EXPECT_EQ(j.at("type"), "uint8");
  EXPECT_EQ(j.at("spacing"), nlohmann::json({1.0, 1.0, 1.0}));
  EXPECT_EQ(j.at("origin"), nlohmann::json({0.0, 0.0, 0.0}));
  EXPECT_EQ(j.at("format"), "raw");
  const auto [lo, hi] = byte_range(kBucky);
  EXPECT_EQ(j.at("min").get<double>(), lo);
  EXPECT_EQ(j.at("max").get<double>(), hi);
  EXPECT_EQ(j.at("nan_count"), 0);
  EXPECT_EQ(j.at("inf_count"), 0);
  std::uint64_t total = 0;
  for (const auto& count : j.at("histogram").at("counts")) total += count.get<std::uint64_t>();
  EXPECT_EQ(total, 32u * 32u * 32u) << "every sample falls in one bin";
}

TEST_F(CliInfo, JsonDescribesNucleonNrrdAndHonoursOverrides) {
  nlohmann::json j = info_json(run({"info", kNucleon, "--json"}));
  EXPECT_EQ(j.at("dims"), nlohmann::json({41, 41, 41}));
  EXPECT_EQ(j.at("type"), "uint8");
  EXPECT_EQ(j.at("spacing"), nlohmann::json({1.0, 1.0, 1.0}));
  EXPECT_EQ(j.at("origin"), nlohmann::json({0.0, 0.0, 0.0}));
  EXPECT_EQ(j.at("format"), "nrrd");
  const auto [lo, hi] = byte_range(kNucleonSamples);
  EXPECT_EQ(j.at("min").get<double>(), lo);
  EXPECT_EQ(j.at("max").get<double>(), hi);

  j = info_json(run(
      {"info", kNucleon, "--json", "--spacing", "0.5", "2", "3", "--origin", "-1", "0", "1.5"}));
  EXPECT_EQ(j.at("spacing"), nlohmann::json({0.5, 2.0, 3.0}));
  EXPECT_EQ(j.at("origin"), nlohmann::json({-1.0, 0.0, 1.5}));
}

TEST_F(CliInfo, TextShowsLayoutRangeAndHistogram) {
  const CliResult r = run({"info", kNucleon, "--bins", "8"});
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* word : {"format:", "nrrd", "dims:", "41 x 41 x 41", "uint8", "spacing:",
                           "origin:", "direction:", "identity", "range:", "histogram:"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from\n" << r.out;
  }
  const std::vector<std::string> text = lines(r.out);
  const auto histogram = std::find_if(text.begin(), text.end(), [](const std::string& line) {
    return line.rfind("histogram:", 0) == 0;
  });
  ASSERT_NE(histogram, text.end());
  EXPECT_EQ(text.end() - histogram - 1, 8) << "one line per bin";
}

TEST_F(CliInfo, ObliqueOrientationIsReportedClearly) {
  const CliResult text = run({"info", kOblique});
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("OBLIQUE"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("world box:"), std::string::npos) << text.out;

  const nlohmann::json j = info_json(run({"info", kOblique, "--json"}));
  EXPECT_FALSE(j.at("axis_aligned").get<bool>());
  const auto direction = j.at("direction").get<std::vector<double>>();
  ASSERT_EQ(direction.size(), 9u);
  EXPECT_NEAR(direction[0], std::sqrt(0.5), 1e-12) << "column 0 is the x index axis";
  EXPECT_NEAR(direction[3], std::sqrt(0.5), 1e-12);
  EXPECT_EQ(j.at("spacing").get<std::vector<double>>()[2], 2.0);
  EXPECT_EQ(j.at("origin"), nlohmann::json({10.0, 20.0, 30.0}));
}

TEST_F(CliInfo, CountsNonFiniteSamplesInsteadOfFailing) {
  std::vector<float> samples(3 * 3 * 3, 1.0f);
  samples[1 + 3 * (2 + 3 * 1)] = std::numeric_limits<float>::quiet_NaN();
  samples[20] = std::numeric_limits<float>::infinity();
  samples[26] = 5.0f;
  std::string bytes(samples.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), samples.data(), bytes.size());
  write_file(path("f.raw"), bytes);
  const nlohmann::json j =
      info_json(run({"info", "f.raw", "--dims", "3", "3", "3", "--type", "float32", "--json"}));
  EXPECT_EQ(j.at("nan_count"), 1);
  EXPECT_EQ(j.at("inf_count"), 1);
  EXPECT_EQ(j.at("first_nonfinite"), nlohmann::json({1, 2, 1}));
  EXPECT_EQ(j.at("min").get<double>(), 1.0);
  EXPECT_EQ(j.at("max").get<double>(), 5.0);
}

TEST_F(CliInfo, MissingFileIsBadInput) {
  const CliResult r = run({"info", "absent.nrrd"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("absent.nrrd"), std::string::npos) << r.err;
}

TEST_F(CliInfo, RawFileWithoutLayoutIsBadInputWithAHint) {
  const CliResult r = run({"info", kBucky});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("Bucky.raw"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace saddle::test

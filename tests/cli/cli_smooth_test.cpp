// saddle extract --smooth / --interpolant and saddle verify --max-displacement, run as a user
// runs them: the smoothed label map passes verify, the bytes do not depend on threads, and bad
// values are one-line usage errors.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

// A 24^3 0/1 label map of a ball (uint8 raw), the staircase case.
class CliSmooth : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    std::string bytes(24 * 24 * 24, '\0');
    for (int z = 0; z < 24; ++z)
      for (int y = 0; y < 24; ++y)
        for (int x = 0; x < 24; ++x) {
          const double dx = x - 11.5, dy = y - 11.5, dz = z - 11.5;
          bytes[static_cast<std::size_t>(x + 24 * (y + 24 * z))] = dx * dx + dy * dy + dz * dz <= 8.3 * 8.3 ? 1 : 0;
        }
    write_file(path("ball.raw"), bytes);
  }
  std::vector<std::string> with_layout(std::vector<std::string> args) const {
    for (const char* a : {"--dims", "24", "24", "24", "--type", "uint8", "--iso", "0.5"}) args.emplace_back(a);
    return args;
  }
};

TEST_F(CliSmooth, SmoothedLabelMapIsVerifiedAndStatsSayHowItWasSmoothed) {
  const CliResult r = run(with_layout({"extract", "ball.raw", "--smooth", "10", "--verify", "--stats", "stats.json",
                                       "-o", "ball.ply"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find(", verified"), std::string::npos) << r.err;
  const auto stats = nlohmann::json::parse(read_file(path("stats.json")));
  EXPECT_EQ(stats.at("smooth_iterations").get<int>(), 10);
  EXPECT_EQ(stats.at("interpolant").get<std::string>(), "trilinear");
  EXPECT_EQ(stats.at("held_vertices").get<int>(), 0);
  EXPECT_GT(stats.at("smooth_seconds").get<double>(), 0.0);

  const CliResult v = run(with_layout({"verify", "ball.raw", "ball.ply"}));
  ASSERT_EQ(v.status, 0) << v.out;
  EXPECT_NE(v.out.find("largest vertex displacement 0."), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("verdict: PASS"), std::string::npos) << v.out;
  const CliResult j = run(with_layout({"verify", "ball.raw", "ball.ply", "--json", "-"}));
  const auto report = nlohmann::json::parse(j.out);
  EXPECT_GT(report.at("max_displacement").get<double>(), 0.1);
  EXPECT_LT(report.at("max_displacement").get<double>(), 0.5);
}

TEST_F(CliSmooth, MaxDisplacementFailsTheGeometryCheckOnly) {
  ASSERT_EQ(run(with_layout({"extract", "ball.raw", "--smooth", "10", "-q", "-o", "ball.ply"})).status, 0);
  const CliResult v = run(with_layout({"verify", "ball.raw", "ball.ply", "--max-displacement", "0.01"}));
  EXPECT_EQ(v.status, 1);
  EXPECT_NE(v.out.find("FAIL geometry"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("PASS topology"), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("vertices beyond 0.01)"), std::string::npos) << v.out;
  ASSERT_EQ(run(with_layout({"extract", "ball.raw", "-q", "-o", "plain.ply"})).status, 0);
  // The unsmoothed label-map mesh has every vertex at its crossing, the midpoint.
  EXPECT_EQ(run(with_layout({"verify", "ball.raw", "plain.ply", "--max-displacement", "0"})).status, 0);
}

TEST_F(CliSmooth, SameBytesForAnyThreadCount) {
  for (const char* threads : {"1", "2", "0"})
    ASSERT_EQ(run(with_layout({"extract", "ball.raw", "--smooth", "6", "--normals", "--interpolant", "smoothstep",
                               "--threads", threads, "-q", "-o", std::string("t") + threads + ".ply"}))
                  .status,
              0);
  EXPECT_EQ(read_file(path("t1.ply")), read_file(path("t2.ply")));
  EXPECT_EQ(read_file(path("t1.ply")), read_file(path("t0.ply")));
  EXPECT_NE(read_file(path("t1.ply")), std::string());
}

TEST_F(CliSmooth, SmoothstepMeshIsVerified) {
  const CliResult r = run(with_layout({"extract", "ball.raw", "--interpolant", "smoothstep", "--verify", "-o", "s.ply"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find(", verified"), std::string::npos) << r.err;
}

TEST_F(CliSmooth, BadValuesAreOneLineUsageErrors) {
  const CliResult negative = run(with_layout({"extract", "ball.raw", "--smooth", "-1", "-o", "x.ply"}));
  EXPECT_EQ(negative.status, 1);
  EXPECT_EQ(negative.err, "saddle: error: --smooth: -1 is not a number >= 0 (hint: see 'saddle extract --help')\n");
  const CliResult unknown = run(with_layout({"extract", "ball.raw", "--interpolant", "cubic", "-o", "x.ply"}));
  EXPECT_EQ(unknown.status, 1);
  EXPECT_EQ(unknown.err,
            "saddle: error: --interpolant: cubic not in {trilinear,smoothstep} (hint: see 'saddle extract --help')\n");
  const CliResult displacement = run(with_layout({"verify", "ball.raw", "x.ply", "--max-displacement", "-1"}));
  EXPECT_EQ(displacement.status, 1);
  EXPECT_EQ(lines(displacement.err).size(), 1u) << displacement.err;
  EXPECT_NE(displacement.err.find("--max-displacement"), std::string::npos) << displacement.err;
}

}  // namespace
}  // namespace saddle::test

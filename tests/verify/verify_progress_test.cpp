// verify_mesh's progress option, and its answer to an empty (default-constructed) volume.
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"

namespace saddle {
namespace {

TEST(VerifyProgress, RunsFromZeroToOneMonotonicallyOnTheCallingThread) {
  const Volume volume = make_demo_volume(48);
  const Mesh mesh = extract(volume, 0.0);
  for (bool geometry : {true, false}) {
    std::vector<double> calls;
    const auto caller = std::this_thread::get_id();
    bool other_thread = false;
    VerifyOptions options;
    options.check_geometry = geometry;
    options.progress = [&](double f) {
      other_thread |= std::this_thread::get_id() != caller;
      calls.push_back(f);
    };
    const VerifyReport report = verify_mesh(volume, 0.0, mesh, options);
    EXPECT_TRUE(report.passed());
    ASSERT_GE(calls.size(), 5u) << "one call per stage";
    EXPECT_EQ(calls.front(), 0.0);
    EXPECT_EQ(calls.back(), 1.0);
    EXPECT_FALSE(other_thread);
    for (std::size_t i = 1; i < calls.size(); ++i) {
      EXPECT_GT(calls[i], calls[i - 1]) << "call " << i;
      EXPECT_LE(calls[i], 1.0);
    }
  }
}

TEST(VerifyProgress, ReportIsTheSameWithAndWithoutProgress) {
  const Volume volume = make_demo_volume(40);
  const Mesh mesh = extract(volume, 0.0);
  VerifyOptions options;
  const std::string plain = verify_mesh(volume, 0.0, mesh, options).json();
  options.progress = [](double) {};
  std::string with = verify_mesh(volume, 0.0, mesh, options).json();
  // Only the timing may differ.
  auto strip_seconds = [](std::string s) {
    const auto at = s.find("\"seconds\"");
    if (at != std::string::npos) s.erase(at, s.find_first_of(",}", at) - at);
    return s;
  };
  EXPECT_EQ(strip_seconds(with), strip_seconds(plain));
}

TEST(VerifyContracts, DefaultConstructedVolumeIsBadInput) {
  const Volume empty;
  const Mesh mesh;
  try {
    verify_mesh(empty, 0.0, mesh);
    ADD_FAILURE() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.problem(), "volume dimension 0 is below 2");
  }
}

}  // namespace
}  // namespace saddle

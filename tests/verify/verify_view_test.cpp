// verify_mesh on a VolumeView reads the samples through its strides and reports exactly what
// it reports for a contiguous copy; its progress callback can stop it (Error(cancelled)).
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "extract/strided.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"

namespace saddle {
namespace {

std::string strip_seconds(std::string s) {
  const auto at = s.find("\"seconds\"");
  if (at != std::string::npos) s.erase(at, s.find_first_of(",}", at) - at);
  return s;
}

TEST(VerifyViews, ReportOnAStridedViewIsTheReportOnTheCopy) {
  Volume volume = testing::smoothed_noise(20);
  volume.set_spacing({1.0, 0.5, 2.0});
  volume.set_direction({0, 0, 1, 0, 1, 0, 1, 0, 0});
  for (Method method : {Method::saddle, Method::mc}) {
    ExtractOptions eo;
    eo.method = method;
    const Mesh mesh = extract(volume, 0.0, eo);
    const VerifyReport expected = verify_mesh(volume, 0.0, mesh);
    // mc's cracks and wrong tunnels make failing checks and offending cells to compare too.
    EXPECT_EQ(expected.passed(), method == Method::saddle);
    for (const testing::Layout& layout : testing::strided_layouts()) {
      const testing::StridedCopy copy(volume, layout);
      for (int threads : {1, 2}) {
        VerifyOptions options;
        options.threads = threads;
        EXPECT_EQ(strip_seconds(verify_mesh(copy.view(), 0.0, mesh, options).json()), strip_seconds(expected.json()))
            << layout.name << " " << method_name(method) << " threads " << threads;
      }
    }
  }
}

TEST(VerifyCancel, StopAtTheFirstOrALaterCallThrowsCancelledAndCallsNoMore) {
  const Volume volume = testing::white_noise(40);
  const Mesh mesh = extract(volume, 0.0);
  for (int stop_at : {1, 3}) {
    for (int threads : {1, 2}) {
      int calls = 0;
      VerifyOptions options;
      options.threads = threads;
      options.progress = [&](double) { return ++calls < stop_at; };
      try {
        verify_mesh(volume, 0.0, mesh, options);
        ADD_FAILURE() << "no error";
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::cancelled);
        EXPECT_EQ(e.context(), "verify");
      }
      EXPECT_EQ(calls, stop_at) << "threads " << threads;
    }
  }
}

TEST(VerifyCancel, CallbackThatNeverStopsGetsTheSameReport) {
  const Volume volume = testing::white_noise(24);
  const Mesh mesh = extract(volume, 0.0);
  VerifyOptions options;
  std::vector<double> calls;
  options.progress = [&](double f) {
    calls.push_back(f);
    return true;
  };
  const std::string with = verify_mesh(volume, 0.0, mesh, options).json();
  options.progress = {};
  EXPECT_EQ(strip_seconds(with), strip_seconds(verify_mesh(volume, 0.0, mesh, options).json()));
  ASSERT_GE(calls.size(), 2u);
  EXPECT_EQ(calls.back(), 1.0);
  for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GT(calls[i], calls[i - 1]) << i;
}

}  // namespace
}  // namespace saddle

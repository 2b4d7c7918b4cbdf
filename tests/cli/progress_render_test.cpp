// The progress bar's frames (tools/progress.cpp): what a terminal receives.
#include <string>

#include <gtest/gtest.h>

#include "progress.hpp"

namespace saddle::cli {
namespace {

TEST(ProgressRender, FrameShowsLabelBarAndPercent) {
  // 80 columns, a label of 12: the bar would be 80 - 12 - 8 - 1 = 59 wide, capped at 50.
  EXPECT_EQ(render_progress("saddle: read", 0.0, 80), "\rsaddle: read [" + std::string(50, ' ') + "]   0%");
  EXPECT_EQ(render_progress("saddle: read", 0.5, 80),
            "\rsaddle: read [" + std::string(25, '#') + std::string(25, ' ') + "]  50%");
  EXPECT_EQ(render_progress("saddle: read", 1.0, 80), "\rsaddle: read [" + std::string(50, '#') + "] 100%");
}

TEST(ProgressRender, PercentRoundsDownSoHundredMeansDone) {
  EXPECT_EQ(render_progress("x", 0.999, 80).substr(render_progress("x", 0.999, 80).size() - 4), " 99%");
}

TEST(ProgressRender, OutOfRangeAndNanAreClamped) {
  EXPECT_EQ(render_progress("x", -3.0, 80), render_progress("x", 0.0, 80));
  EXPECT_EQ(render_progress("x", 7.0, 80), render_progress("x", 1.0, 80));
  EXPECT_EQ(render_progress("x", std::nan(""), 80), render_progress("x", 0.0, 80));
}

TEST(ProgressRender, FrameFitsANarrowTerminalLine) {
  const std::string label = "saddle: iso 100: extracting";
  for (int columns : {30, 40, 50, 60, 80, 200}) {
    const std::string frame = render_progress(label, 0.3, columns);
    const std::size_t visible = frame.size() - 1;  // without the leading '\r'
    EXPECT_LT(visible, static_cast<std::size_t>(columns)) << columns;
    EXPECT_NE(frame.find("]  30%"), std::string::npos) << frame;
  }
}

TEST(ProgressRender, LongLabelKeepsItsEnd) {
  const std::string label = "saddle: reading /data/scans/2024/patient-0042/series-7/head-ct-full-resolution.nrrd";
  const std::string frame = render_progress(label, 0.5, 60);
  EXPECT_EQ(frame.size() - 1, 59u);
  EXPECT_EQ(frame.substr(0, 4), "\r...");
  EXPECT_NE(frame.find("full-resolution.nrrd ["), std::string::npos) << frame;
}

}  // namespace
}  // namespace saddle::cli

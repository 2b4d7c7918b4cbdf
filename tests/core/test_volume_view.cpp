// VolumeView's validation (each refusal with its code and message), and the statistics and
// NaN/Inf scan read through strides: the same answers as on a contiguous copy, with the
// linear index i + nx*(j + ny*k) of the logical sample, never one the view does not reach.
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "extract/strided.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/progress.hpp"
#include "saddle/volume.hpp"

namespace saddle {
namespace {

void expect_refused(const VolumeView& v, ErrorCode code, const std::string& problem) {
  try {
    require_valid_view(v, "array");
    ADD_FAILURE() << "accepted: " << problem;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << problem;
    EXPECT_EQ(e.context(), "array");
    EXPECT_EQ(e.problem(), problem);
  }
}

TEST(VolumeView, ValidationRefusesWhatCannotBeReadNamingTheProblem) {
  std::vector<float> samples(3 * 4 * 5, 0.0f);
  const VolumeView good = VolumeView::contiguous(samples.data(), {3, 4, 5});
  EXPECT_NO_THROW(require_valid_view(good, "array"));
  EXPECT_EQ(good.strides, (std::array<std::int64_t, 3>{1, 3, 12}));
  EXPECT_EQ(good.type, ScalarType::f32);

  VolumeView v = good;
  v.data = nullptr;
  expect_refused(v, ErrorCode::bad_input, "the volume view has no data (a null pointer)");
  v = good;
  v.dims[1] = 1;
  expect_refused(v, ErrorCode::bad_input, "dimension y is 1; every dimension must be at least 2");
  v = good;
  v.strides[2] = 0;
  expect_refused(v, ErrorCode::bad_input,
                 "the stride of axis z is 0; every stride must be non-zero (a broadcast axis repeats one sample)");
  v = good;
  v.strides = {std::int64_t{1} << 61, 3, 12};
  expect_refused(v, ErrorCode::too_large, "strides 2305843009213693952 3 12 over 3 x 4 x 5 samples overflow a 64-bit offset");
  v = good;
  v.dims = {std::int64_t{1} << 40, std::int64_t{1} << 30, 2};
  expect_refused(v, ErrorCode::too_large, "dimensions 1099511627776 x 1073741824 x 2 overflow a 64-bit sample count");
  v = good;
  v.spacing = {1.0, 0.0, 1.0};
  expect_refused(v, ErrorCode::bad_input, "spacing 1 0 1 is invalid; each spacing must be finite and > 0");
  v = good;
  v.origin = {0.0, std::nan(""), 0.0};
  expect_refused(v, ErrorCode::bad_input, "origin 0 nan 0 is not finite");
  v = good;
  v.direction = {1, 0, 0, 1, 0, 0, 0, 0, 1};  // x and y along the same world axis
  try {
    require_valid_view(v, "array");
    ADD_FAILURE() << "a singular direction was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_NE(e.problem().find("the direction matrix is singular"), std::string::npos) << e.problem();
  }
  v = good;
  v.strides = {-12, 1, -3};  // any sign, any order
  EXPECT_NO_THROW(require_valid_view(v, "array"));
}

Volume with_nonfinite() {
  Volume v = testing::make_volume({7, 5, 6}, ScalarType::f32, [](auto x, auto y, auto z) {
    return double(x) * 0.5 - double(y) + 0.25 * double(z * z);
  });
  v.set_value(v.linear_index(4, 2, 3), std::numeric_limits<double>::infinity());
  v.set_value(v.linear_index(1, 3, 4), std::nan(""));
  v.set_value(v.linear_index(5, 1, 5), std::nan(""));
  return v;
}

TEST(VolumeView, StatisticsThroughStridesEqualTheCopys) {
  const Volume volume = with_nonfinite();
  const VolumeStats expected = compute_stats(volume, 8);
  EXPECT_EQ(expected.nan_count, 2u);
  EXPECT_EQ(expected.inf_count, 1u);
  EXPECT_EQ(expected.first_nonfinite, volume.linear_index(4, 2, 3));
  // The unreached slots of every layout hold NaN: counting one of them would show.
  for (const testing::Layout& layout : testing::strided_layouts()) {
    const testing::StridedCopy copy(volume, layout);
    const VolumeStats s = compute_stats(copy.view(), 8);
    EXPECT_EQ(s.min, expected.min) << layout.name;
    EXPECT_EQ(s.max, expected.max) << layout.name;
    EXPECT_EQ(s.nan_count, expected.nan_count) << layout.name;
    EXPECT_EQ(s.inf_count, expected.inf_count) << layout.name;
    EXPECT_EQ(s.first_nonfinite, expected.first_nonfinite) << layout.name;
    EXPECT_EQ(s.histogram, expected.histogram) << layout.name;
  }
}

TEST(VolumeView, NonFiniteScanNamesTheSameSampleAsOnTheCopy) {
  const Volume volume = with_nonfinite();
  std::string expected;
  try {
    require_finite(volume, "scan.nrrd");
  } catch (const Error& e) {
    expected = e.problem();
  }
  EXPECT_EQ(expected, "sample 123 at index (i=4, j=2, k=3) is infinite; isosurfaces need finite samples");
  for (const testing::Layout& layout : testing::strided_layouts()) {
    const testing::StridedCopy copy(volume, layout);
    try {
      require_finite(copy.view(), "scan.nrrd");
      ADD_FAILURE() << layout.name << ": no error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::bad_input);
      EXPECT_EQ(e.problem(), expected) << layout.name;
    }
  }
  // A finite volume seen through a stepped view passes, although its gaps hold NaN.
  const Volume finite = testing::gyroid(12);
  const testing::StridedCopy stepped(finite, testing::strided_layouts()[0]);
  EXPECT_NO_THROW(require_finite(stepped.view(), "gyroid"));
}

TEST(VolumeView, PollingScanStopsWhenTheCallbackSaysSo) {
  const Volume volume = testing::make_volume({256, 256, 20}, ScalarType::f32, [](auto x, auto, auto) { return double(x); });
  int calls = 0;
  const Progress stop = [&](double) {
    ++calls;
    return false;
  };
  ProgressPoll poll(stop);
  try {
    require_finite(volume.view(), "big", poll);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::cancelled);
    EXPECT_EQ(e.context(), "big");
  }
  EXPECT_EQ(calls, 1);
  const Progress go = [](double) { return true; };
  ProgressPoll fine(go);
  EXPECT_NO_THROW(require_finite(volume.view(), "big", fine));
}

}  // namespace
}  // namespace saddle

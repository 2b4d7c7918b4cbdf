// Helpers of the TIFF, HDF5, NIfTI-2/Analyze and standard-input tests: the real source volumes
// the converted fixtures were made from (tests/data/volumes/make_volfmt_fixtures.py), an exact
// sample-by-sample comparison, and an error assertion whose context may differ from the path
// given (an HDF5 dataset names its file, a stack the slice at fault).
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "io/test_volume_support.hpp"

namespace saddle::test {

inline std::string format_fixture(std::string_view relative) { return volume_fixture(relative); }

inline Volume bucky() {
  VolumeLayout layout;
  layout.dims = Index3{32, 32, 32};
  layout.type = ScalarType::u8;
  return read_volume(shared_volume("bucky/Bucky.raw"), layout);
}

inline Volume head_mr() { return read_volume(shared_volume("HeadMRVolume/HeadMRVolume.mhd")); }

// Every sample of `v` equals f(sample of `source`), in `type`, on the same grid.
inline ::testing::AssertionResult samples_are(const Volume& v, ScalarType type, const Volume& source,
                                              const std::function<double(double)>& f) {
  if (v.dims() != source.dims()) {
    return ::testing::AssertionFailure() << "dims " << v.dims()[0] << " " << v.dims()[1] << " " << v.dims()[2];
  }
  if (v.type() != type) {
    return ::testing::AssertionFailure() << "type " << scalar_name(v.type()) << ", expected " << scalar_name(type);
  }
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) {
    const double expected = f(source.value(i));
    if (v.value(i) != expected) {
      return ::testing::AssertionFailure() << "sample " << i << " is " << v.value(i) << ", expected " << expected;
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace saddle::test

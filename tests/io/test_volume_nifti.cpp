// NIfTI-1: byte order from sizeof_hdr, qform and sform, scaling applied, gzip
// (multi-member too), and one clear error for each malformed fixture.
#include <gtest/gtest.h>

#include <cmath>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

TEST(NiftiReader, ReadsLittleEndianWithQformAndAppliesScaling) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nifti/ramp_le.nii"), {}, &info);
  ASSERT_EQ(v.type(), ScalarType::f32);  // int16 * 2 + 1: a slope other than 1 gives float32
  for (int i = 0; i < 12; ++i) EXPECT_EQ(v.value(static_cast<std::uint64_t>(i)), 2 * ramp_value(ScalarType::i16, i) + 1);
  EXPECT_EQ(info.encoding, "raw");
  EXPECT_EQ(v.spacing(), (Vec3d{1.5, 2, 2.5}));
  EXPECT_EQ(v.origin(), (Vec3d{10, 20, 30}));
  // Quaternion (0, 0, sin 45°): 90° about z, x axis -> +y, y axis -> -x.
  EXPECT_NEAR(v.direction()[3], 1, 1e-6);
  EXPECT_NEAR(v.direction()[1], -1, 1e-6);
  EXPECT_NEAR(v.direction()[8], 1, 1e-6);
  EXPECT_NE(info.notes.find("value = 2 * stored + 1"), std::string::npos) << info.notes;
  EXPECT_NE(info.notes.find("stored int16, read as float32"), std::string::npos) << info.notes;
  ASSERT_TRUE(info.rescale.has_value());
  EXPECT_EQ(info.rescale->slope, 2.0);
  EXPECT_EQ(info.rescale->intercept, 1.0);
}

TEST(NiftiReader, ReadsBigEndianGzipWithFlippedSform) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nifti/ramp_be.nii.gz"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::f32));
  EXPECT_EQ(info.encoding, "gzip");
  EXPECT_EQ(v.spacing(), (Vec3d{2, 3, 4}));
  EXPECT_EQ(v.origin(), (Vec3d{5, 6, 7}));
  EXPECT_EQ(v.direction(), (std::array<double, 9>{-1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_NE(info.notes.find("Index axis x points along negative world axes"), std::string::npos) << info.notes;
}

TEST(NiftiReader, AcceptsTrailingUnitDimensionsAndMultiMemberGzip) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nifti/ramp_5d.nii")), ScalarType::u8));
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nifti/ramp_members.nii.gz")), ScalarType::u16));
}

TEST(NiftiReader, RejectsEachMalformedFixtureWithItsProblem) {
  const BadFixture cases[] = {
      {"nifti/bad_sizeof.nii", ErrorCode::bad_input, {"sizeof_hdr is 100"}},
      {"nifti/nifti2.nii", ErrorCode::bad_input, {"NIfTI-2"}},
      {"nifti/ni1.nii", ErrorCode::bad_input, {".hdr/.img pair"}},
      {"nifti/analyze.nii", ErrorCode::bad_input, {"magic", "Analyze"}},
      {"nifti/dim4.nii", ErrorCode::bad_input, {"dim[4] is 2"}},
      {"nifti/dim2.nii", ErrorCode::bad_input, {"dim[0] is 2"}},
      {"nifti/rgb.nii", ErrorCode::bad_input, {"datatype 128 (RGB24) is not supported"}},
      {"nifti/int64.nii", ErrorCode::bad_input, {"datatype 1024 (int64) is not supported"}},
      {"nifti/bad_datatype.nii", ErrorCode::bad_input, {"datatype 3 is not a NIfTI-1 data type"}},
      {"nifti/bitpix.nii", ErrorCode::bad_input, {"bitpix is 8", "16 bits"}},
      {"nifti/truncated.nii", ErrorCode::bad_input, {"header says 24 bytes of data", "file has 10"}},
      {"nifti/truncated.nii.gz", ErrorCode::bad_input, {"truncated"}},
      {"nifti/corrupt.nii.gz", ErrorCode::bad_input, {"corrupt compressed data"}},
      {"nifti/voxoffset.nii", ErrorCode::bad_input, {"file has 0 after vox_offset 1000000000"}},
      {"nifti/voxoffset_fraction.nii", ErrorCode::bad_input, {"vox_offset 352.5 is not a whole number"}},
      {"nifti/pixdim0.nii", ErrorCode::bad_input, {"pixdim[2] is 0"}},
      {"nifti/absurd.nii", ErrorCode::too_large, {"header says 281449207693304 bytes of data"}},
      {"nifti/header_short.nii", ErrorCode::bad_input, {"truncated", "NIfTI header needs 348 bytes"}},
      {"nifti/dim_negative.nii", ErrorCode::bad_input, {"-2 samples along y"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
}

TEST(NiftiReader, CallerOffsetReplacesVoxOffset) {
  VolumeLayout layout;
  layout.header_skip = 352;
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nifti/voxoffset.nii"), layout, &info), ScalarType::i16));
  EXPECT_FALSE(info.rescale.has_value());
  EXPECT_NE(info.notes.find("replaces vox_offset"), std::string::npos) << info.notes;
}

}  // namespace
}  // namespace saddle::test

// NIfTI-2, .hdr/.img pairs (NIfTI-1 "ni1", NIfTI-2 "ni2", plain Analyze 7.5) and the rescale
// rule: files converted from real volumes by make_volfmt_fixtures.py, each sample checked
// against the source volume with the header's map computed here.
#include <gtest/gtest.h>

#include "io/test_volume_formats_support.hpp"
#include "io/volume_readers.hpp"

namespace saddle::test {
namespace {

std::string n2(std::string_view name) { return format_fixture(std::string("nifti2/") + std::string(name)); }

TEST(Nifti2Reader, ReadsGzipNifti2AndKeepsInt16WhenTheShiftFits) {
  VolumeInfo info;
  const Volume v = read_volume(n2("headmr_n2.nii.gz"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::i16, head_mr(), [](double x) { return x - 1024; }));
  ASSERT_TRUE(info.rescale.has_value());
  EXPECT_EQ(info.rescale->slope, 1.0);
  EXPECT_EQ(info.rescale->intercept, -1024.0);
  EXPECT_EQ(info.rescale->stored_type, ScalarType::i16);
  EXPECT_EQ(info.rescale->source, "NIfTI scl_slope, scl_inter");
  EXPECT_EQ(v.spacing(), (Vec3d{4, 4, 4}));
  EXPECT_EQ(v.origin(), (Vec3d{90, -120, -80}));
  EXPECT_EQ(v.direction(), (std::array<double, 9>{-1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_EQ(info.space, "RAS (NIfTI sform, code 1: scanner)");
  EXPECT_NE(info.notes.find("NIfTI-2 single file"), std::string::npos) << info.notes;
  EXPECT_NE(info.notes.find("value = 1 * stored - 1024"), std::string::npos) << info.notes;
}

TEST(Nifti2Reader, ReadsBigEndianNifti2WithFractionalSlopeAsFloat32) {
  VolumeInfo info;
  const Volume v = read_volume(n2("bucky_n2_be.nii"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::f32, bucky(), [](double x) { return static_cast<float>(0.5 * x + 3); }));
  EXPECT_EQ(v.spacing(), (Vec3d{1, 2, 3}));
  ASSERT_TRUE(info.rescale.has_value());
  EXPECT_EQ(info.rescale->stored_type, ScalarType::u8);
}

TEST(Nifti2Reader, ReadsNifti1PairByEitherNameAndWidensANegativeShift) {
  for (const char* name : {"bucky_ni1.hdr", "bucky_ni1.img"}) {
    SCOPED_TRACE(name);
    VolumeInfo info;
    const Volume v = read_volume(n2(name), {}, &info);
    EXPECT_TRUE(samples_are(v, ScalarType::i16, bucky(), [](double x) { return x - 10; }));  // uint8 cannot hold -10
    EXPECT_EQ(v.spacing(), (Vec3d{1.5, 1.5, 1.5}));
    EXPECT_NE(info.notes.find("NIfTI-1 header with its .img file"), std::string::npos) << info.notes;
    EXPECT_NE(info.notes.find("stored uint8, read as int16"), std::string::npos) << info.notes;
  }
}

TEST(Nifti2Reader, ReadsAnalyzePairAsStored) {
  VolumeInfo info;
  const Volume v = read_volume(n2("headmr_analyze.hdr"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::u8, head_mr(), [](double x) { return x; }));
  EXPECT_EQ(v.spacing(), (Vec3d{4, 4, 4}));
  EXPECT_FALSE(info.rescale.has_value());
  EXPECT_EQ(info.space, "none (Analyze 7.5 names no world space: index coordinates times pixdim)");
}

TEST(Nifti2Reader, ReadsNifti2PairWithGzipImage) {
  VolumeInfo info;
  const Volume v = read_volume(n2("headmr_ni2.hdr"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::i16, head_mr(), [](double x) { return x + 10; }));  // 255 + 10 > 255
  EXPECT_EQ(info.encoding, "gzip");
}

TEST(Nifti2Reader, RejectsEachMalformedHeaderOrPair) {
  EXPECT_TRUE(read_fails(n2("bad_magic.nii"), ErrorCode::bad_input, {"the NIfTI-2 magic at byte 4"}));
  EXPECT_TRUE(read_fails(n2("short.nii"), ErrorCode::bad_input, {"truncated", "NIfTI-2 header needs 540 bytes"}));
  EXPECT_TRUE(read_fails(n2("ni2_as_nii.nii"), ErrorCode::bad_input, {"header of a .hdr/.img pair", "not named .hdr"}));
  EXPECT_TRUE(read_fails(n2("orphan.hdr"), ErrorCode::bad_input, {"image file", "orphan.img"}));
  EXPECT_TRUE(read_fails_naming(n2("pair_short.hdr"), n2("pair_short.img"), ErrorCode::bad_input,
                                {"header says 64 bytes of data, file has 60"}));
}

TEST(Rescale, KeepsIntegersWhereTheResultsFitAndWidensOtherwise) {
  using io_detail::rescaled_type;
  EXPECT_EQ(rescaled_type(ScalarType::i16, 1, -1024, 0, 4095), ScalarType::i16);   // CT in HU
  EXPECT_EQ(rescaled_type(ScalarType::u16, 1, -1024, 0, 4095), ScalarType::i16);   // unsigned CT
  EXPECT_EQ(rescaled_type(ScalarType::u16, 1, -1024, 0, 65535), ScalarType::i32);
  EXPECT_EQ(rescaled_type(ScalarType::u8, 1, 10, 0, 245), ScalarType::u8);
  EXPECT_EQ(rescaled_type(ScalarType::u8, 1, 10, 0, 246), ScalarType::i16);
  EXPECT_EQ(rescaled_type(ScalarType::u32, 1, -1, 0, 4e9), ScalarType::f64);
  EXPECT_EQ(rescaled_type(ScalarType::i16, 2, 0, -5, 5), ScalarType::f32);
  EXPECT_EQ(rescaled_type(ScalarType::i16, 1, 0.5, -5, 5), ScalarType::f32);
  EXPECT_EQ(rescaled_type(ScalarType::i32, 0.5, 0, -5, 5), ScalarType::f64);
  EXPECT_EQ(rescaled_type(ScalarType::f32, 2, 1, -5, 5), ScalarType::f32);
  EXPECT_EQ(rescaled_type(ScalarType::f64, 2, 1, -5, 5), ScalarType::f64);
}

}  // namespace
}  // namespace saddle::test

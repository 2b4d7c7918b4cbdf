// MetaImage: attached and detached data, byte order, zlib, ASCII, HeaderSize, file lists,
// orientation, and one clear error for each malformed fixture.
#include <gtest/gtest.h>

#include <cmath>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

TEST(MetaImageReader, ReadsLocalDataWithSpacingAndOffset) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("metaimage/ramp_local.mha"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::i16));
  EXPECT_EQ(info.format, VolumeFormat::metaimage);
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 1, 2}));
  EXPECT_EQ(v.origin(), (Vec3d{-1, -2, -3}));
}

TEST(MetaImageReader, ReadsMsbZlibAsciiAndUint32) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/ramp_msb.mha")), ScalarType::u16));
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/ramp_zlib.mha"), {}, &info), ScalarType::f32));
  EXPECT_EQ(info.encoding, "zlib");
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/ramp_ascii.mha"), {}, &info), ScalarType::f64));
  EXPECT_EQ(info.encoding, "ascii");
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/uint32.mha")), ScalarType::u32));
}

TEST(MetaImageReader, SkipsHeaderSizeAndReadsDataAtTheEndForMinusOne) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/headersize.mhd")), ScalarType::u8));
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/headersize_end.mhd")), ScalarType::i8));
}

TEST(MetaImageReader, ReadsFileListsAndNumberedSeries) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/list.mhd")), ScalarType::u8));
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("metaimage/pattern.mhd")), ScalarType::u8));
}

TEST(MetaImageReader, UsesElementSizeWithoutElementSpacing) {
  EXPECT_EQ(read_volume(volume_fixture("metaimage/elementsize.mha")).spacing(), (Vec3d{3, 4, 5}));
}

TEST(MetaImageReader, ReadsTransformMatrixAsDirectionAndNotesIt) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("metaimage/oblique.mha"), {}, &info);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  EXPECT_NEAR(v.direction()[0], c, 1e-12);  // x axis (c, s, 0)
  EXPECT_NEAR(v.direction()[3], s, 1e-12);
  EXPECT_NEAR(v.direction()[1], -s, 1e-12);  // y axis (-s, c, 0)
  EXPECT_NEAR(v.direction()[4], c, 1e-12);
  EXPECT_NEAR(v.spacing()[0], 2, 1e-12);
  EXPECT_NE(info.notes.find("Oblique orientation"), std::string::npos) << info.notes;
}

TEST(MetaImageReader, CallerSpacingOverridesElementSpacing) {
  VolumeLayout layout;
  layout.spacing = Vec3d{1, 1, 1};
  EXPECT_EQ(read_volume(volume_fixture("metaimage/ramp_local.mha"), layout).spacing(), (Vec3d{1, 1, 1}));
}

TEST(MetaImageReader, RejectsEachMalformedFixtureWithItsProblem) {
  const BadFixture cases[] = {
      {"metaimage/no_ndims.mha", ErrorCode::bad_input, {"no NDims"}},
      {"metaimage/ndims2.mha", ErrorCode::bad_input, {"NDims is '2'", "3D"}},
      {"metaimage/bad_dimsize.mha", ErrorCode::bad_input, {"DimSize (line 2)", "expected 3 sizes"}},
      {"metaimage/element_type_bad.mha", ErrorCode::bad_input, {"unknown element type 'MET_FOO'"}},
      {"metaimage/long_long.mha", ErrorCode::bad_input, {"64-bit integer"}},
      {"metaimage/array.mha", ErrorCode::bad_input, {"several values per sample"}},
      {"metaimage/channels.mha", ErrorCode::bad_input, {"'3' channels"}},
      {"metaimage/no_datafile.mha", ErrorCode::bad_input, {"no ElementDataFile"}},
      {"metaimage/missing_file.mhd", ErrorCode::bad_input, {"absent.raw", "does not exist"}},
      {"metaimage/truncated.mha", ErrorCode::bad_input, {"header says 12 bytes of data", "has 7"}},
      {"metaimage/corrupt_zlib.mha", ErrorCode::bad_input, {"corrupt compressed data"}},
      {"metaimage/contradict_msb.mha", ErrorCode::bad_input, {"BinaryDataByteOrderMSB", "ElementByteOrderMSB",
                                                              "contradict"}},
      {"metaimage/contradict_origin.mha", ErrorCode::bad_input, {"Offset", "Origin", "contradict"}},
      {"metaimage/bad_bool.mha", ErrorCode::bad_input, {"'Maybe' is not True or False"}},
      {"metaimage/bad_spacing.mha", ErrorCode::bad_input, {"ElementSpacing", "'nan' is not a finite number"}},
      {"metaimage/headersize_past.mhd", ErrorCode::bad_input, {"HeaderSize 5000 is past the end"}},
      {"metaimage/objecttype.mha", ErrorCode::bad_input, {"ObjectType is 'Mesh'"}},
      {"metaimage/absurd.mha", ErrorCode::too_large, {"header says 1000000000000000 bytes of data"}},
      {"metaimage/overflow.mha", ErrorCode::too_large, {"overflow"}},
      {"metaimage/no_equals.mha", ErrorCode::bad_input, {"line 4", "not 'Key = Value'"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
}

}  // namespace
}  // namespace saddle::test

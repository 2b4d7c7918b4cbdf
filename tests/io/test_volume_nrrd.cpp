// NRRD: encodings, detached and multi-file data, skips, orientation, layout overrides, and one
// clear error for each malformed fixture.
#include <gtest/gtest.h>

#include <cmath>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

TEST(NrrdReader, ReadsAttachedGzipWithSpacings) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nrrd/ramp_gzip.nrrd"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::i16));
  EXPECT_EQ(info.encoding, "gzip");
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 1.5, 2.5}));
}

TEST(NrrdReader, ReadsAsciiHexAndBigEndianRaw) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/ramp_ascii.nrrd"), {}, &info), ScalarType::f32));
  EXPECT_EQ(info.encoding, "ascii");
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/ramp_hex.nrrd"), {}, &info), ScalarType::u16));
  EXPECT_EQ(info.encoding, "hex");
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/ramp_big.nrrd"), {}, &info), ScalarType::i32));
}

TEST(NrrdReader, ReadsVersion1SpellingOfDataFile) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/old_spellings.nrrd")), ScalarType::u8));
}

TEST(NrrdReader, ReadsDataFileListAndDescendingPattern) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/list.nhdr"), {}, &info), ScalarType::u8));
  EXPECT_NE(info.notes.find("2 files"), std::string::npos);
  // "slice%03d.raw 2 1 -1": slice002.raw holds the first slice.
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/pattern.nhdr"), {}, &info), ScalarType::u8));
  EXPECT_NE(info.notes.find("slice002.raw to slice001.raw"), std::string::npos) << info.notes;
}

TEST(NrrdReader, AppliesLineSkipByteSkipAndDataAtTheEnd) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/lineskip.nhdr")), ScalarType::u8));
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/byteskip_end.nhdr")), ScalarType::i16));
  // For gzip the byte skip applies to the decompressed bytes.
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/gzip_byteskip.nhdr")), ScalarType::u8));
}

TEST(NrrdReader, KeepsSpacingPositiveAndRecordsFlippedAxesInDirection) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nrrd/directions_negative.nrrd"), {}, &info);
  EXPECT_EQ(v.spacing(), (Vec3d{2, 3, 4}));
  EXPECT_EQ(v.origin(), (Vec3d{1, 2, 3}));
  EXPECT_EQ(v.direction(), (std::array<double, 9>{-1, 0, 0, 0, 1, 0, 0, 0, -1}));
  EXPECT_TRUE(v.axis_aligned());
  EXPECT_NE(info.notes.find("Index axis x, z points along negative world axes"), std::string::npos) << info.notes;
}

TEST(NrrdReader, ReadsObliqueDirectionsAndSaysSo) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nrrd/directions_oblique.nrrd"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::u8));
  EXPECT_NEAR(v.spacing()[0], 2.0, 1e-12);
  EXPECT_NEAR(v.spacing()[1], 1.0, 1e-12);
  const double h = std::sqrt(0.5);
  EXPECT_NEAR(v.direction()[0], h, 1e-12);   // x axis: (h, h, 0)
  EXPECT_NEAR(v.direction()[3], h, 1e-12);
  EXPECT_NEAR(v.direction()[1], -h, 1e-12);  // y axis: (-h, h, 0)
  EXPECT_FALSE(v.axis_aligned());
  EXPECT_NE(info.notes.find("Oblique orientation"), std::string::npos) << info.notes;
}

TEST(NrrdReader, PlacesCellCenteredAxisMins) {
  const Volume v = read_volume(volume_fixture("nrrd/axis_mins.nrrd"));
  EXPECT_EQ(v.origin(), (Vec3d{11, 21, 31}));
  EXPECT_EQ(v.spacing(), (Vec3d{2, 2, 2}));
}

TEST(NrrdReader, CallerLayoutOverridesTheHeader) {
  VolumeLayout layout;
  layout.spacing = Vec3d{7, 8, 9};
  layout.origin = Vec3d{1, 1, 1};
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("nrrd/ramp_gzip.nrrd"), layout, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::i16));
  EXPECT_EQ(v.spacing(), (Vec3d{7, 8, 9}));
  EXPECT_EQ(v.origin(), (Vec3d{1, 1, 1}));
  EXPECT_NE(info.notes.find("Spacing 7 8 9 given by the caller replaces the header's 0.5 1.5 2.5"), std::string::npos)
      << info.notes;
  // An endian override fixes a header that lacks the field.
  VolumeLayout endian;
  endian.endian = Endian::little;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nrrd/no_endian.nrrd"), endian), ScalarType::i16));
  // A type override re-reads the same bytes: 24 bytes of int16 are 12 uint16 values.
  VolumeLayout type;
  type.type = ScalarType::u16;
  const Volume u = read_volume(volume_fixture("nrrd/ramp_gzip.nrrd"), type);
  EXPECT_EQ(u.type(), ScalarType::u16);
  EXPECT_EQ(u.value(std::uint64_t{0}), 65536.0 - 5000.0);
}

TEST(NrrdReader, CallerSpacingStandsInForNanSpacings) {
  const std::string path = volume_fixture("nrrd/nan_spacings.nrrd");
  EXPECT_TRUE(read_fails(path, ErrorCode::bad_input, {"spacing nan for axis x"}));
  VolumeLayout layout;
  layout.spacing = Vec3d{1, 2, 3};
  EXPECT_EQ(read_volume(path, layout).spacing(), (Vec3d{1, 2, 3}));
}

TEST(NrrdReader, RejectsEachMalformedFixtureWithItsProblem) {
  const BadFixture cases[] = {
      {"nrrd/not_nrrd.nrrd", ErrorCode::bad_input, {"not a NRRD file", "NRRX0004"}},
      {"nrrd/no_type.nrrd", ErrorCode::bad_input, {"no 'type' field"}},
      {"nrrd/bad_type.nrrd", ErrorCode::bad_input, {"unknown type 'quaternion'", "line 2"}},
      {"nrrd/int64.nrrd", ErrorCode::bad_input, {"64-bit integer"}},
      {"nrrd/bad_encoding.nrrd", ErrorCode::bad_input, {"unknown encoding 'zip'"}},
      {"nrrd/bzip2.nrrd", ErrorCode::bad_input, {"bzip2 encoding is not supported"}},
      {"nrrd/dim2.nrrd", ErrorCode::bad_input, {"dimension is 2", "3D"}},
      {"nrrd/sizes_count.nrrd", ErrorCode::bad_input, {"expected 3 sizes", "found 2"}},
      {"nrrd/sizes_bad.nrrd", ErrorCode::bad_input, {"'x' is not an integer"}},
      {"nrrd/size_one.nrrd", ErrorCode::bad_input, {"1 samples along z", "at least 2"}},
      {"nrrd/overflow.nrrd", ErrorCode::too_large, {"overflow"}},
      {"nrrd/absurd.nrrd", ErrorCode::too_large, {"header says 1000000000000000 bytes of data", "has 12"}},
      {"nrrd/absurd_gzip.nrrd", ErrorCode::too_large, {"header says 1000000000000000 bytes", "compressed bytes"}},
      {"nrrd/truncated.nrrd", ErrorCode::bad_input, {"header says 12 bytes of data", "has 5"}},
      {"nrrd/truncated_gzip.nrrd", ErrorCode::bad_input, {"truncated", "compressed stream"}},
      {"nrrd/corrupt_gzip.nrrd", ErrorCode::bad_input, {"corrupt compressed data"}},
      {"nrrd/missing_datafile.nhdr", ErrorCode::bad_input, {"data file", "nothere.raw", "does not exist"}},
      {"nrrd/duplicate.nrrd", ErrorCode::bad_input, {"'type' is given twice", "lines 2 and 6"}},
      {"nrrd/no_endian.nrrd", ErrorCode::bad_input, {"no 'endian' field"}},
      {"nrrd/bad_endian.nrrd", ErrorCode::bad_input, {"'little' or 'big'", "'middle'"}},
      {"nrrd/both_spacing.nrrd", ErrorCode::bad_input, {"both 'spacings'", "'space directions'"}},
      {"nrrd/bad_spacing.nrrd", ErrorCode::bad_input, {"'abc' is not a number"}},
      {"nrrd/zero_spacing.nrrd", ErrorCode::bad_input, {"spacing 0 for axis y"}},
      {"nrrd/none_direction.nrrd", ErrorCode::bad_input, {"axis x is 'none'"}},
      {"nrrd/bad_vector.nrrd", ErrorCode::bad_input, {"3 components"}},
      {"nrrd/zero_direction.nrrd", ErrorCode::bad_input, {"axis x", "no usable length"}},
      {"nrrd/space_time.nrrd", ErrorCode::bad_input, {"space has dimension 4"}},
      {"nrrd/pattern_bad.nhdr", ErrorCode::bad_input, {"'slice%s' is not a file name pattern"}},
      {"nrrd/pattern_missing.nhdr", ErrorCode::bad_input, {"slice003.raw", "does not exist"}},
      {"nrrd/pattern_step.nhdr", ErrorCode::bad_input, {"the step is 0"}},
      {"nrrd/list_count.nhdr", ErrorCode::bad_input, {"3 data files cannot each hold 2-dimensional pieces"}},
      {"nrrd/byteskip_past.nhdr", ErrorCode::bad_input, {"byte skip 1000 is past the end"}},
      {"nrrd/lineskip_past.nhdr", ErrorCode::bad_input, {"line skip 5", "has only 3 lines"}},
      {"nrrd/ascii_bad.nrrd", ErrorCode::bad_input, {"sample 4", "'abc'", "float32"}},
      {"nrrd/ascii_range.nrrd", ErrorCode::bad_input, {"sample 3", "'300'", "uint8"}},
      {"nrrd/ascii_short.nrrd", ErrorCode::bad_input, {"ends after 10 of 12 samples"}},
      {"nrrd/ascii_capacity.nrrd", ErrorCode::bad_input, {"header says 12 samples", "20 bytes of ascii text"}},
      {"nrrd/no_blank_line.nrrd", ErrorCode::bad_input, {"no 'data file' field and no blank line"}},
      {"nrrd/kinds_rgb.nrrd", ErrorCode::bad_input, {"'RGB-color' is not a spatial axis"}},
      {"nrrd/bad_line.nrrd", ErrorCode::bad_input, {"line 6", "not 'field: value'"}},
      {"nrrd/byteskip_gzip_end.nrrd", ErrorCode::bad_input, {"byte skip -1", "only with raw encoding"}},
      {"nrrd/hex_bad.nrrd", ErrorCode::bad_input, {"'z' is not a hex digit"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
}

}  // namespace
}  // namespace saddle::test

// VTK legacy STRUCTURED_POINTS and VTK XML ImageData (.vti): the attribute and array layouts
// each reader must find its way through, and one clear error for each malformed fixture.
#include <gtest/gtest.h>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

TEST(VtkLegacyReader, ReadsAsciiScalarsAfterFieldCellDataAndVectors) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("vtk/ramp_ascii.vtk"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::i16));
  EXPECT_EQ(info.encoding, "ascii");
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 1, 2}));
  EXPECT_EQ(v.origin(), (Vec3d{10, 20, 30}));
  EXPECT_NE(info.notes.find("'ramp'"), std::string::npos) << info.notes;
}

TEST(VtkLegacyReader, ReadsBinaryScalarsAfterColorScalarsAndTextureCoordinates) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vtk/ramp_binary.vtk")), ScalarType::i16));
}

TEST(VtkLegacyReader, SkipsMultiComponentScalarsAndMetadataForTheFirstScalarArray) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vtk/ramp_multicomp.vtk")), ScalarType::f64));
}

TEST(VtkLegacyReader, ReadsVersion5FieldArraysWithMetadata) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vtk/ramp_v5.vtk")), ScalarType::u8));
}

TEST(VtkLegacyReader, RejectsEachMalformedFixtureWithItsProblem) {
  const BadFixture cases[] = {
      {"vtk/not_vtk.vtk", ErrorCode::bad_input, {"not a VTK legacy file"}},
      {"vtk/version9.vtk", ErrorCode::bad_input, {"version '9.0'"}},
      {"vtk/polydata.vtk", ErrorCode::bad_input, {"dataset type 'POLYDATA' is not supported"}},
      {"vtk/no_dims.vtk", ErrorCode::bad_input, {"line 5", "POINT_DATA comes before DIMENSIONS"}},
      {"vtk/point_mismatch.vtk", ErrorCode::bad_input, {"POINT_DATA 10 does not match DIMENSIONS 3 x 2 x 2"}},
      {"vtk/no_scalars.vtk", ErrorCode::bad_input, {"no one-component SCALARS"}},
      {"vtk/multicomp_only.vtk", ErrorCode::bad_input, {"'rgb' has several components"}},
      {"vtk/bad_type.vtk", ErrorCode::bad_input, {"unknown data type 'complex'"}},
      {"vtk/long_type.vtk", ErrorCode::bad_input, {"type 'vtktypeint64'", "does not read"}},
      {"vtk/truncated_binary.vtk", ErrorCode::bad_input, {"header says 48 bytes of data", "file has 20"}},
      {"vtk/ascii_bad.vtk", ErrorCode::bad_input, {"sample 8", "'x'"}},
      {"vtk/bad_mode.vtk", ErrorCode::bad_input, {"line 3", "ASCII or BINARY", "'TEXT'"}},
      {"vtk/unknown_keyword.vtk", ErrorCode::bad_input, {"unknown keyword 'WIBBLE'"}},
      {"vtk/dims_one.vtk", ErrorCode::bad_input, {"DIMENSIONS (line 5)", "along z"}},
      {"vtk/bad_spacing.vtk", ErrorCode::bad_input, {"spacing along y is 0"}},
      {"vtk/duplicate_origin.vtk", ErrorCode::bad_input, {"line 8", "ORIGIN contradicts line 7"}},
      {"vtk/absurd.vtk", ErrorCode::too_large, {"header says 1000000000000000 bytes of data"}},
      {"vtk/vectors_truncated.vtk", ErrorCode::bad_input, {"truncated", "VECTORS needs 288 bytes"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
}

TEST(VtiReader, ReadsAsciiAndUncompressedBase64) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vti/ramp_ascii.vti"), {}, &info), ScalarType::i16));
  EXPECT_EQ(info.encoding, "ascii");
  const Volume v = read_volume(volume_fixture("vti/ramp_binary.vti"), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::f32));
  EXPECT_EQ(info.encoding, "base64");
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 0.25, 2}));
  EXPECT_EQ(v.origin(), (Vec3d{1, 2, 3}));
}

TEST(VtiReader, ReadsNamedScalarsFromRawAppendedZlibWithUInt64Headers) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vti/ramp_appended_raw.vti"), {}, &info), ScalarType::f64));
  EXPECT_EQ(info.encoding, "appended raw zlib");
}

TEST(VtiReader, ReadsBase64AppendedDataAtTheArrayOffset) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vti/ramp_appended_base64.vti"), {}, &info), ScalarType::i32));
  EXPECT_EQ(info.encoding, "appended base64");
}

TEST(VtiReader, ReadsBigEndianZlibBlocksWithAShortLastBlock) {
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("vti/ramp_bigendian.vti")), ScalarType::u16));
}

TEST(VtiReader, PlacesTheOriginAtTheExtentStart) {
  const Volume v = read_volume(volume_fixture("vti/ramp_extent.vti"));
  EXPECT_TRUE(is_ramp(v, ScalarType::u8));
  EXPECT_EQ(v.origin(), (Vec3d{5, 1, 11}));
}

TEST(VtiReader, KeepsTheDirectionMatrixAndNotesIt) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("vti/direction.vti"), {}, &info);
  EXPECT_EQ(v.direction(), (std::array<double, 9>{0, -1, 0, 1, 0, 0, 0, 0, 1}));
  EXPECT_NE(info.notes.find("Permuted orientation"), std::string::npos) << info.notes;
}

TEST(VtiReader, RejectsEachMalformedFixtureWithItsProblem) {
  const BadFixture cases[] = {
      {"vti/not_imagedata.vti", ErrorCode::bad_input, {"<VTKFile type='PolyData'> is not ImageData"}},
      {"vti/bad_xml.vti", ErrorCode::bad_input, {"XML error"}},
      {"vti/multipiece.vti", ErrorCode::bad_input, {"2 pieces"}},
      {"vti/no_array.vti", ErrorCode::bad_input, {"cell data but no one-component point DataArray"}},
      {"vti/int64.vti", ErrorCode::bad_input, {"Int64", "64-bit"}},
      {"vti/lz4.vti", ErrorCode::bad_input, {"'vtkLZ4DataCompressor' is not supported"}},
      {"vti/bad_base64.vti", ErrorCode::bad_input, {"invalid base64 character '$'"}},
      {"vti/size_mismatch.vti", ErrorCode::bad_input, {"holds 10 bytes", "need 12"}},
      {"vti/truncated_appended.vti", ErrorCode::bad_input, {"header says 96 bytes of data"}},
      {"vti/corrupt_zlib.vti", ErrorCode::bad_input, {"corrupt compressed data", "block 0"}},
      {"vti/bad_extent.vti", ErrorCode::bad_input, {"WholeExtent", "expected 6"}},
      {"vti/flat_extent.vti", ErrorCode::bad_input, {"WholeExtent", "along z"}},
      {"vti/header_type.vti", ErrorCode::bad_input, {"header_type='UInt16'"}},
      {"vti/multicomp.vti", ErrorCode::bad_input, {"no one-component point DataArray"}},
      {"vti/offset_past.vti", ErrorCode::bad_input, {"offset 999 is past the end"}},
      {"vti/absurd_blocks.vti",
       ErrorCode::bad_input,
       {"compressed block sizes need 1000000 values", "more than the array's data holds"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
}

}  // namespace
}  // namespace saddle::test

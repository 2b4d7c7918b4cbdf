// Raw volumes (every scalar type, byte order, header skip, size checks) and read_volume's
// format detection by extension and by magic bytes.
#include <gtest/gtest.h>

#include <filesystem>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

VolumeLayout ramp_layout(ScalarType type) {
  VolumeLayout layout;
  layout.dims = Index3{3, 2, 2};
  layout.type = type;
  return layout;
}

TEST(RawReader, ReadsEveryScalarTypeInItsOwnType) {
  for (ScalarType type : {ScalarType::u8, ScalarType::i8, ScalarType::u16, ScalarType::i16, ScalarType::u32,
                          ScalarType::i32, ScalarType::f32, ScalarType::f64}) {
    SCOPED_TRACE(std::string(scalar_name(type)));
    VolumeInfo info;
    const Volume v =
        read_volume(volume_fixture("raw/ramp_" + std::string(scalar_name(type)) + "_le.raw"), ramp_layout(type), &info);
    EXPECT_TRUE(is_ramp(v, type));
    EXPECT_EQ(v.byte_count(), 12 * scalar_size(type));
    EXPECT_EQ(info.format, VolumeFormat::raw);
    EXPECT_TRUE(info.notes.empty()) << info.notes;
  }
}

TEST(RawReader, SwapsBigEndianSamplesToHostOrder) {
  VolumeLayout layout = ramp_layout(ScalarType::i16);
  layout.endian = Endian::big;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("raw/ramp_int16_be.raw"), layout), ScalarType::i16));
}

TEST(RawReader, SkipsHeaderBytes) {
  VolumeLayout layout = ramp_layout(ScalarType::f32);
  layout.header_skip = 16;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("raw/ramp_float32_skip16.raw"), layout), ScalarType::f32));
}

TEST(RawReader, AppliesCallerSpacingAndOrigin) {
  VolumeLayout layout = ramp_layout(ScalarType::u8);
  layout.spacing = Vec3d{0.5, 2, 3};
  layout.origin = Vec3d{-1, 0, 7};
  const Volume v = read_volume(volume_fixture("raw/ramp_uint8_le.raw"), layout);
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 2, 3}));
  EXPECT_EQ(v.origin(), (Vec3d{-1, 0, 7}));
}

// docs/formats.md, "Data beyond the samples": a raw file must be exactly its layout.
TEST(RawReader, RejectsBytesLeftAfterTheSamples) {
  EXPECT_TRUE(read_fails(volume_fixture("raw/ramp_uint8_trailing.raw"), ErrorCode::bad_input,
                         {"dims 3 x 2 x 2 of uint8 say 12 bytes of data, file has 15: 3 bytes beyond the samples"},
                         ramp_layout(ScalarType::u8)));
}

TEST(RawReader, NeedsDimsAndTypeAndSaysWhichAreMissing) {
  const std::string path = volume_fixture("raw/ramp_uint8_le.raw");
  EXPECT_TRUE(read_fails(path, ErrorCode::bad_input, {"dimensions and sample type must be given"}));
  VolumeLayout dims_only;
  dims_only.dims = Index3{3, 2, 2};
  EXPECT_TRUE(read_fails(path, ErrorCode::bad_input, {"its sample type must be given"}, dims_only));
  VolumeLayout type_only;
  type_only.type = ScalarType::u8;
  EXPECT_TRUE(read_fails(path, ErrorCode::bad_input, {"its dimensions must be given"}, type_only));
  try {
    read_volume(path);
  } catch (const Error& e) {
    EXPECT_NE(e.hint().find("--dims"), std::string::npos);
  }
}

TEST(RawReader, RejectsDimsBelowTwo) {
  VolumeLayout layout = ramp_layout(ScalarType::u8);
  layout.dims = Index3{12, 1, 1};
  EXPECT_TRUE(read_fails(volume_fixture("raw/ramp_uint8_le.raw"), ErrorCode::bad_input, {"along y", "at least 2"},
                         layout));
}

TEST(RawReader, RejectsDimsWhoseByteCountOverflows) {
  VolumeLayout layout = ramp_layout(ScalarType::f64);
  layout.dims = Index3{std::int64_t{1} << 30, std::int64_t{1} << 30, std::int64_t{1} << 30};
  EXPECT_TRUE(read_fails(volume_fixture("raw/ramp_uint8_le.raw"), ErrorCode::too_large, {"overflow"}, layout));
}

TEST(RawReader, RejectsTruncatedData) {
  EXPECT_TRUE(read_fails(volume_fixture("raw/short.raw"), ErrorCode::bad_input, {"12 bytes of data", "file has 5"},
                         ramp_layout(ScalarType::u8)));
}

TEST(RawReader, RefusesAbsurdSizesBeforeAllocating) {
  VolumeLayout layout = ramp_layout(ScalarType::u8);
  layout.dims = Index3{100000, 100000, 100000};
  EXPECT_TRUE(read_fails(volume_fixture("raw/short.raw"), ErrorCode::too_large,
                         {"1000000000000000 bytes of data", "file has 5"}, layout));
}

TEST(RawReader, RejectsHeaderSkipPastTheEnd) {
  VolumeLayout layout = ramp_layout(ScalarType::u8);
  layout.header_skip = 100;
  EXPECT_TRUE(read_fails(volume_fixture("raw/short.raw"), ErrorCode::bad_input, {"header skip of 100", "past the end"},
                         layout));
}

TEST(VolumeReader, ReportsAMissingFile) {
  EXPECT_TRUE(read_fails(volume_fixture("raw/no_such_file.raw"), ErrorCode::bad_input, {"does not exist"}));
}

TEST(VolumeReader, RejectsADirectory) {
  EXPECT_TRUE(read_fails(volume_fixture("raw"), ErrorCode::bad_input, {"not a regular file"}));
}

TEST(VolumeReader, UnknownFormatHintsAtRawDims) {
  const std::string path = volume_fixture("raw/unknown.volume");
  EXPECT_TRUE(read_fails(path, ErrorCode::bad_input, {"unknown volume format"}));
  try {
    read_volume(path);
  } catch (const Error& e) {
    EXPECT_EQ(e.hint(), "give --dims and --type to read it as raw");
  }
}

TEST(VolumeReader, ReadsAHeaderlessFileAsRawWhenGivenDimsAndType) {
  VolumeInfo info;
  const Volume v = read_volume(volume_fixture("dispatch/headerless.volume"), ramp_layout(ScalarType::u8), &info);
  EXPECT_EQ(info.format, VolumeFormat::raw);
  EXPECT_TRUE(is_ramp(v, ScalarType::u8));
}

TEST(VolumeReader, DetectsFormatsByMagicBytes) {
  const struct {
    const char* file;
    VolumeFormat format;
    ScalarType type;
  } cases[] = {
      {"dispatch/nrrd.volume", VolumeFormat::nrrd, ScalarType::i32},
      {"dispatch/mha.volume", VolumeFormat::metaimage, ScalarType::i16},
      {"dispatch/vtk.volume", VolumeFormat::vtk_legacy, ScalarType::i16},
      {"dispatch/vti.volume", VolumeFormat::vtk_xml, ScalarType::f32},
      {"dispatch/nii.volume", VolumeFormat::nifti, ScalarType::i16},
      {"dispatch/niigz.volume", VolumeFormat::nifti, ScalarType::f32},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    VolumeInfo info;
    const Volume v = read_volume(volume_fixture(c.file), {}, &info);
    EXPECT_EQ(info.format, c.format);
    EXPECT_TRUE(is_ramp(v, c.type));
  }
}

TEST(VolumeReader, MatchesExtensionsCaseInsensitively) {
  VolumeInfo info;
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("dispatch/RAMP.NRRD"), {}, &info), ScalarType::i32));
  EXPECT_EQ(info.format, VolumeFormat::nrrd);
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("dispatch/ramp.Nii.Gz"), {}, &info), ScalarType::f32));
  EXPECT_EQ(info.format, VolumeFormat::nifti);
  EXPECT_TRUE(is_ramp(read_volume(volume_fixture("nifti/ramp.NII"), {}, &info), ScalarType::f64));
}

TEST(VolumeReader, TreatsGzipWithoutANiftiHeaderAsUnknown) {
  EXPECT_TRUE(read_fails(volume_fixture("dispatch/random.gz"), ErrorCode::bad_input, {"unknown volume format"}));
}

TEST(VolumeFormatName, NamesEveryFormat) {
  EXPECT_EQ(volume_format_name(VolumeFormat::raw), "raw");
  EXPECT_EQ(volume_format_name(VolumeFormat::nrrd), "nrrd");
  EXPECT_EQ(volume_format_name(VolumeFormat::metaimage), "metaimage");
  EXPECT_EQ(volume_format_name(VolumeFormat::vtk_legacy), "vtk_legacy");
  EXPECT_EQ(volume_format_name(VolumeFormat::vtk_xml), "vtk_xml");
  EXPECT_EQ(volume_format_name(VolumeFormat::nifti), "nifti");
}

}  // namespace
}  // namespace saddle::test

// TIFF: real files from scikit-image, multi-page files and stacks converted from Bucky by
// tifffile, every sample type and compression written here with libtiff from a real volume,
// ImageJ spacing, and one clear error per malformed input.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "io/test_volume_formats_support.hpp"

namespace saddle::test {
namespace {

std::string real_tiff(std::string_view name) { return shared_volume(std::string("skimage/") + std::string(name)); }
std::string tiff(std::string_view name) { return format_fixture(std::string("tiff/") + std::string(name)); }

// The checksums below were computed from tifffile's decoding of the same files
// (tifffile.imread, samples little-endian, FNV-1a 64 as fnv1a()).
TEST(TiffReader, ReadsRealImageJStackAsTifffileDecodesIt) {
  VolumeInfo info;
  const Volume v = read_volume(real_tiff("_blobs_3d_fiji_skeleton.tif"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::tiff);
  EXPECT_EQ(v.dims(), (Index3{32, 32, 30}));
  EXPECT_EQ(v.type(), ScalarType::u8);
  EXPECT_EQ(fnv1a(v), 0x0a7c22a492799c0eull);
  EXPECT_EQ(sample_sum(v), 1020765);
  EXPECT_EQ(v.spacing(), (Vec3d{1, 1, 1}));  // XResolution 1, no spacing=
  EXPECT_NE(info.notes.find("from ImageJ metadata"), std::string::npos) << info.notes;
}

TEST(TiffReader, ReadsRealTwoPageFile) {
  const Volume v = read_volume(real_tiff("multipage.tif"));
  EXPECT_EQ(v.dims(), (Index3{10, 15, 2}));
  EXPECT_EQ(fnv1a(v), 0x366365bc7f124d5dull);
  EXPECT_EQ(sample_sum(v), 38144);
}

TEST(TiffReader, ReadsRealLittleAndBigEndianSlicesAsOneStack) {
  VolumeInfo info;
  const Volume v = read_volume(real_tiff("chessboard"), {}, &info);
  EXPECT_EQ(v.dims(), (Index3{200, 200, 2}));
  EXPECT_EQ(v.type(), ScalarType::u16);
  EXPECT_EQ(fnv1a(v), 0xcaaab27905979465ull);
  for (std::uint64_t i = 0; i < 200 * 200; ++i) ASSERT_EQ(v.value(i), v.value(i + 200 * 200)) << i;
  ASSERT_EQ(info.files.size(), 2u);
  EXPECT_EQ(info.files[0].filename(), "chessboard_GRAY_U16.tif");
}

TEST(TiffReader, ReadsEachConvertedBuckyFileSampleForSample) {
  const Volume b = bucky();
  EXPECT_TRUE(samples_are(read_volume(tiff("bucky_i16_tiled_lzma.tif")), ScalarType::i16, b,
                          [](double x) { return (x - 128) * 100; }));
  EXPECT_TRUE(samples_are(read_volume(tiff("bucky_u32_zlib.tif")), ScalarType::u32, b,
                          [](double x) { return x * 1000003; }));
  EXPECT_TRUE(samples_are(read_volume(tiff("bucky_i8.tif")), ScalarType::i8, b, [](double x) { return x - 128; }));
  EXPECT_TRUE(samples_are(read_volume(tiff("bucky_f64.tif")), ScalarType::f64, b, [](double x) { return x / 8; }));
}

TEST(TiffReader, TakesSpacingFromImageJMetadataUnlessGiven) {
  VolumeInfo info;
  const Volume v = read_volume(tiff("bucky_f32_imagej.tif"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::f32, bucky(), [](double x) { return (x - 100) / 4; }));
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 0.25, 2}));
  EXPECT_NE(info.notes.find("unit 'micron'"), std::string::npos) << info.notes;
  VolumeLayout layout;
  layout.spacing = Vec3d{3, 3, 3};
  layout.origin = Vec3d{1, 2, 3};
  const Volume w = read_volume(tiff("bucky_f32_imagej.tif"), layout);
  EXPECT_EQ(w.spacing(), (Vec3d{3, 3, 3}));
  EXPECT_EQ(w.origin(), (Vec3d{1, 2, 3}));
}

TEST(TiffReader, ReadsDirectoryInNaturalOrderAndPatternFromOne) {
  const Volume b = bucky();
  VolumeInfo info;
  const Volume dir = read_volume(tiff("stack"), {}, &info);
  EXPECT_TRUE(samples_are(dir, ScalarType::u8, b, [](double x) { return x; }));  // bucky_2 before bucky_10
  ASSERT_EQ(info.files.size(), 32u);
  EXPECT_EQ(info.files[9].filename(), "bucky_10.tif");
  VolumeInfo pinfo;
  const Volume pattern = read_volume(tiff("stack/bucky_%d.tif"), {}, &pinfo);
  EXPECT_TRUE(samples_are(pattern, ScalarType::u8, b, [](double x) { return x; }));
  EXPECT_NE(pinfo.notes.find("32 TIFF files numbered 1 to 32"), std::string::npos) << pinfo.notes;
}

// Writes `v` as a multi-page TIFF with libtiff: one page per z, in strips of 7 rows or tiles
// of 16 x 16, with the given compression.
void write_tiff(const std::filesystem::path& path, const Volume& v, std::uint16_t compression, bool tiled) {
  TIFF* t = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(t, nullptr);
  const auto w = static_cast<std::uint32_t>(v.dims()[0]), h = static_cast<std::uint32_t>(v.dims()[1]);
  const std::size_t bps = scalar_size(v.type());
  const std::uint16_t format = is_floating(v.type()) ? SAMPLEFORMAT_IEEEFP
                               : (v.type() == ScalarType::i8 || v.type() == ScalarType::i16 ||
                                  v.type() == ScalarType::i32)
                                   ? SAMPLEFORMAT_INT
                                   : SAMPLEFORMAT_UINT;
  for (std::int64_t z = 0; z < v.dims()[2]; ++z) {
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, static_cast<int>(8 * bps));
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, format);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_COMPRESSION, compression);
    if (compression == COMPRESSION_LZW || compression == COMPRESSION_ADOBE_DEFLATE) {
      TIFFSetField(t, TIFFTAG_PREDICTOR, is_floating(v.type()) ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL);
    }
    TIFFSetField(t, TIFFTAG_SUBFILETYPE, FILETYPE_PAGE);
    const std::byte* page = v.bytes() + static_cast<std::size_t>(z) * w * h * bps;
    if (tiled) {
      TIFFSetField(t, TIFFTAG_TILEWIDTH, 16);
      TIFFSetField(t, TIFFTAG_TILELENGTH, 16);
      std::vector<std::byte> tile(16 * 16 * bps);
      for (std::uint32_t y0 = 0; y0 < h; y0 += 16) {
        for (std::uint32_t x0 = 0; x0 < w; x0 += 16) {
          std::fill(tile.begin(), tile.end(), std::byte{0});
          for (std::uint32_t y = y0; y < std::min(h, y0 + 16); ++y) {
            for (std::uint32_t x = x0; x < std::min(w, x0 + 16); ++x) {
              std::memcpy(tile.data() + ((y - y0) * 16 + (x - x0)) * bps, page + (std::size_t{y} * w + x) * bps, bps);
            }
          }
          ASSERT_GE(TIFFWriteTile(t, tile.data(), x0, y0, 0, 0), 0);
        }
      }
    } else {
      TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 7);
      for (std::uint32_t y = 0; y < h; ++y) {
        std::vector<std::byte> row(page + std::size_t{y} * w * bps, page + (std::size_t{y} + 1) * w * bps);
        ASSERT_EQ(TIFFWriteScanline(t, row.data(), y, 0), 1);
      }
    }
    ASSERT_EQ(TIFFWriteDirectory(t), 1);
  }
  TIFFClose(t);
}

// Slices 20..22 of HeadMRVolume (48 x 62, so that 16 x 16 tiles overhang both edges) as every
// sample type; three slices keep the 96 files of the matrix quick.
Volume head_mr_as(ScalarType type) {
  const Volume full = head_mr();
  Volume src(Index3{48, 62, 3}, ScalarType::u8);
  for (std::uint64_t i = 0; i < src.sample_count(); ++i) src.set_value(i, full.value(i + 20 * 48 * 62));
  Volume v(src.dims(), type);
  const bool is_signed = type == ScalarType::i8 || type == ScalarType::i16 || type == ScalarType::i32;
  const double scale = type == ScalarType::u32 || type == ScalarType::i32 ? 1000003 : type == ScalarType::u16 ? 257
                       : type == ScalarType::i16                           ? 100 : 1;
  for (std::uint64_t i = 0; i < src.sample_count(); ++i) {
    double x = src.value(i);
    if (is_floating(type)) x = (x - 100) / 8;
    else x = ((is_signed ? x - 128 : x) * scale);
    v.set_value(i, x);
  }
  return v;
}

TEST(TiffReader, ReadsEveryTypeAndCompressionLibtiffWrites) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("saddle_tiff_matrix_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  struct Codec {
    std::uint16_t code;
    const char* name;
  };
  std::vector<Codec> codecs = {{COMPRESSION_NONE, "none"}, {COMPRESSION_LZW, "lzw"},
                               {COMPRESSION_ADOBE_DEFLATE, "deflate"}, {COMPRESSION_PACKBITS, "packbits"}};
  // Debian's libtiff also has these; the test names what it covered.
  for (Codec c : {Codec{COMPRESSION_LZMA, "lzma"}, Codec{COMPRESSION_ZSTD, "zstd"}}) {
    if (TIFFIsCODECConfigured(c.code)) codecs.push_back(c);
  }
  EXPECT_EQ(codecs.size(), 6u) << "Debian 12's libtiff has LZMA and ZSTD";
  for (ScalarType type : {ScalarType::u8, ScalarType::i8, ScalarType::u16, ScalarType::i16, ScalarType::u32,
                          ScalarType::i32, ScalarType::f32, ScalarType::f64}) {
    const Volume expected = head_mr_as(type);
    for (const Codec& c : codecs) {
      for (bool tiled : {false, true}) {
        SCOPED_TRACE(std::string(scalar_name(type)) + " " + c.name + (tiled ? " tiles" : " strips"));
        const auto path = dir / fmt::format("{}_{}_{}.tif", scalar_name(type), c.name, tiled ? "tiles" : "strips");
        write_tiff(path, expected, c.code, tiled);
        const Volume v = read_volume(path);
        EXPECT_TRUE(samples_are(v, type, expected, [](double x) { return x; }));
      }
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(TiffReader, RejectsEachMalformedFileNamingItAndThePage) {
  const BadFixture cases[] = {
      {"tiff/truncated.tif", ErrorCode::bad_input, {"cannot be decoded"}},
      {"tiff/not_a_tiff.tif", ErrorCode::bad_input, {"not a readable TIFF file", "bad magic number"}},
      {"tiff/mismatch.tif", ErrorCode::bad_input, {"page 2 of 2 is 32 x 16 uint8, but page 1 is 32 x 32 uint8"}},
      {"tiff/mixed_types.tif", ErrorCode::bad_input, {"page 2 of 2 is 32 x 32 uint16, but page 1 is 32 x 32 uint8"}},
      {"tiff/int64.tif", ErrorCode::bad_input, {"page 1 of 2 has 64-bit signed integer samples"}},
      {"tiff/hyperstack.tif", ErrorCode::bad_input, {"ImageJ hyperstack with 2 channels"}},
      {"tiff/palette.tif", ErrorCode::bad_input, {"page 1 of 2 is a palette (indexed colour) image"}},
      {"tiff/bilevel.tif", ErrorCode::bad_input, {"page 1 of 2 has 1-bit unsigned integer samples"}},
      {"tiff/imagej_contiguous.tif", ErrorCode::bad_input, {"ImageJ says 5 images but the file has 2 pages"}},
      {"tiff/absurd_deflate.tif", ErrorCode::bad_input,
       {"header says 18000000 bytes of data, a 246-byte TIFF decodes to at most 16121856"}},
      {"tiff/absurd_none.tif", ErrorCode::bad_input, {"header says 9000000 bytes of data, the uncompressed file has 246"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    EXPECT_TRUE(read_fails(volume_fixture(c.file), c.code, c.phrases));
  }
  EXPECT_TRUE(read_fails(real_tiff("multipage_rgb.tif"), ErrorCode::bad_input,
                         {"page 1 of 2 has 3 samples per pixel (RGB or several channels)"}));
  EXPECT_TRUE(read_fails(real_tiff("chessboard/chessboard_GRAY_U16.tif"), ErrorCode::bad_input,
                         {"the TIFF has one page: a 2D image"}));
}

TEST(TiffReader, RejectsBadStacksNamingTheSliceAtFault) {
  EXPECT_TRUE(read_fails_naming(tiff("stack_mismatch"), tiff("stack_mismatch") + "/a2.tif", ErrorCode::bad_input,
                                {"the slice is 20 x 32 uint8, but the first (a1.tif) is 32 x 32 uint8"}));
  EXPECT_TRUE(read_fails_naming(tiff("stack_multipage"), tiff("stack_multipage") + "/a2.tif", ErrorCode::bad_input,
                                {"the file has 2 pages; each file of a stack holds one 2D slice"}));
  EXPECT_TRUE(read_fails(tiff("stack/bucky_%d_%d.tif"), ErrorCode::bad_input, {"the file pattern"}));
  EXPECT_TRUE(read_fails(tiff("stack/slice_%03d.tif"), ErrorCode::bad_input,
                         {"no file matches the pattern: neither 'slice_000.tif' nor 'slice_001.tif' exists"}));
  VolumeLayout layout;
  layout.dims = Index3{32, 32, 32};
  EXPECT_TRUE(read_fails(tiff("bucky_i8.tif"), ErrorCode::usage, {"a TIFF states its own layout"}, layout));
}

}  // namespace
}  // namespace saddle::test

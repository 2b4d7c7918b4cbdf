// Where a volume's data ends (docs/formats.md, "Data beyond the samples"): one rule for every
// reader, and decompression that stops once the samples are complete instead of inflating
// whatever a stream still holds.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "missing fixture " << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Reading `path` must throw one saddle::Error with exactly this code, context and problem.
::testing::AssertionResult fails_exactly(const fs::path& path, ErrorCode code, std::string_view problem,
                                         const VolumeLayout& layout = {}) {
  try {
    read_volume(path, layout);
  } catch (const Error& e) {
    if (e.code() != code || e.context() != path.string() || e.problem() != problem) {
      return ::testing::AssertionFailure() << "code " << static_cast<int>(e.code()) << ", message: " << e.what();
    }
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "read succeeded";
}

// ---- compressed streams with a long run of zeros after the samples ---------------------------

constexpr std::size_t kZeroChunk = std::size_t{16} << 20;  // 16 MiB

struct Deflated {
  std::string raw;  // raw deflate (RFC 1951), no wrapper
  uLong crc = 0;    // CRC-32 of everything it inflates to
  uLong adler = 1;  // Adler-32 of the same
  std::uint64_t size = 0;
};

std::string deflate_step(z_stream& z, const void* in, std::size_t n, int flush) {
  std::string out(n + n / 100 + 4096, '\0');
  z.next_in = static_cast<Bytef*>(const_cast<void*>(in));
  z.avail_in = static_cast<uInt>(n);
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_NE(deflate(&z, flush), Z_STREAM_ERROR);
  EXPECT_EQ(z.avail_in, 0u);
  EXPECT_GT(z.avail_out, 0u);
  out.resize(out.size() - z.avail_out);
  return out;
}

// `data` followed by `zero_chunks` x 16 MiB of zeros, deflated. The zeros are compressed once:
// after Z_FULL_FLUSH the compressor keeps no history, so each chunk of zeros compresses to the
// same bytes, and repeating those bytes is the stream a compressor would write. (The checksums
// are combined the same way.) 256 chunks: 4 GiB of zeros in about 4 MB, which takes seconds of
// CPU to inflate — a reader that inflated it all would make these tests obviously slow.
Deflated deflate_with_zeros(std::string_view data, std::size_t zero_chunks) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 9, Z_DEFLATED, -15, 9, Z_DEFAULT_STRATEGY), Z_OK);
  Deflated d;
  d.raw = deflate_step(z, data.data(), data.size(), Z_FULL_FLUSH);
  d.crc = crc32(0, reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size()));
  d.adler = adler32(1, reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size()));
  d.size = data.size();
  if (zero_chunks > 0) {
    const std::vector<char> zeros(kZeroChunk, 0);
    const std::string chunk = deflate_step(z, zeros.data(), zeros.size(), Z_FULL_FLUSH);
    const uLong chunk_crc = crc32(0, reinterpret_cast<const Bytef*>(zeros.data()), static_cast<uInt>(zeros.size()));
    const uLong chunk_adler =
        adler32(1, reinterpret_cast<const Bytef*>(zeros.data()), static_cast<uInt>(zeros.size()));
    for (std::size_t i = 0; i < zero_chunks; ++i) {
      d.raw += chunk;
      d.crc = crc32_combine(d.crc, chunk_crc, static_cast<z_off_t>(kZeroChunk));
      d.adler = adler32_combine(d.adler, chunk_adler, static_cast<z_off_t>(kZeroChunk));
      d.size += kZeroChunk;
    }
  }
  d.raw += deflate_step(z, nullptr, 0, Z_FINISH);
  deflateEnd(&z);
  return d;
}

void put_le32(std::string& s, std::uint64_t v) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
}

std::string gzip_of(const Deflated& d) {
  std::string s("\x1f\x8b\x08\x00\x00\x00\x00\x00\x02\x03", 10);
  s += d.raw;
  put_le32(s, d.crc);
  put_le32(s, d.size & 0xffffffffu);
  return s;
}

std::string zlib_of(const Deflated& d) {
  std::string s("\x78\xda", 2);
  s += d.raw;
  for (int i = 3; i >= 0; --i) s += static_cast<char>((d.adler >> (8 * i)) & 0xff);
  return s;
}

// 2 KB of samples, 16 x 16 x 8 uint8, with a recognisable pattern.
std::string samples_2k() {
  std::string s(2048, '\0');
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<char>(i * 7 % 251);
  return s;
}

class DataEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("saddle_data_end_" + std::to_string(::getpid()) + "_" + test->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& bytes) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p;
  }
  // A copy of a shipped fixture with `extra` appended.
  fs::path with_extra(const std::string& fixture, const std::string& name, const std::string& extra) const {
    return write(name, slurp(volume_fixture(fixture)) + extra);
  }

  fs::path dir_;
};

const std::string kNrrdGzipHeader =
    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 8\nencoding: gzip\n\n";
const std::string kMhaZlibHeader =
    "ObjectType = Image\nNDims = 3\nDimSize = 16 16 8\nElementType = MET_UCHAR\nCompressedData = True\n"
    "ElementDataFile = LOCAL\n";

// The generator itself: a stream with one chunk of zeros inflates to the samples and then the
// zeros, so the refusals below are about the data's end and not a broken fixture.
TEST_F(DataEnd, TheZeroPaddedStreamIsAValidStream) {
  const std::string data = samples_2k();
  const fs::path p = write("one_chunk.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 65544\n"
                                             "encoding: gzip\n\n" + gzip_of(deflate_with_zeros(data, 1)));
  const Volume v = read_volume(p);
  ASSERT_EQ(v.dims(), (Index3{16, 16, 65544}));
  EXPECT_EQ(v.value(1000), static_cast<double>(static_cast<unsigned char>(data[1000])));
  EXPECT_EQ(v.value(v.sample_count() - 1), 0.0);
  const Volume plain = read_volume(write("no_zeros.nrrd", kNrrdGzipHeader + gzip_of(deflate_with_zeros(data, 0))));
  EXPECT_EQ(plain.value(2047), static_cast<double>(static_cast<unsigned char>(data[2047])));
}

TEST_F(DataEnd, NrrdGzipStopsInflatingAfterTheSamples) {
  const fs::path p = write("zeros.nrrd", kNrrdGzipHeader + gzip_of(deflate_with_zeros(samples_2k(), 256)));
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "data beyond the samples: the compressed stream holds more than the 2048 bytes the header "
                            "describes"));
}

TEST_F(DataEnd, MetaImageZlibStopsInflatingAfterTheSamples) {
  const fs::path p = write("zeros.mha", kMhaZlibHeader + zlib_of(deflate_with_zeros(samples_2k(), 256)));
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "data beyond the samples: the compressed stream holds more than the 2048 bytes the header "
                            "describes"));
}

TEST_F(DataEnd, NiftiGzipStopsInflatingAfterTheSamples) {
  // The whole .nii (348-byte header, 4 extension bytes, 24 bytes of samples) starts the stream.
  const std::string nii = slurp(volume_fixture("nifti/ramp_le.nii"));
  const fs::path p = write("zeros.nii.gz", gzip_of(deflate_with_zeros(nii, 256)));
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "data beyond the samples: the compressed stream holds more than the 376 bytes the header "
                            "describes"));
}

TEST_F(DataEnd, VtiZlibBlockStopsInflatingAtItsDeclaredSize) {
  const std::string block = zlib_of(deflate_with_zeros(samples_2k(), 256));
  std::string header;
  for (std::uint64_t v : {std::uint64_t{1}, std::uint64_t{2048}, std::uint64_t{2048}, std::uint64_t{block.size()}}) {
    for (int i = 0; i < 8; ++i) header += static_cast<char>((v >> (8 * i)) & 0xff);
  }
  const std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\" "
      "compressor=\"vtkZLibDataCompressor\">\n"
      "  <ImageData WholeExtent=\"0 15 0 15 0 7\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n"
      "  <Piece Extent=\"0 15 0 15 0 7\">\n"
      "    <PointData><DataArray type=\"UInt8\" Name=\"s\" format=\"appended\" offset=\"0\"/></PointData>\n"
      "  </Piece>\n"
      "  </ImageData>\n"
      "  <AppendedData encoding=\"raw\">\n   _" +
      header + block + "\n  </AppendedData>\n</VTKFile>\n";
  const fs::path p = write("zeros.vti", xml);
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "data beyond the samples: compressed block 0 holds more than the 2048 bytes the header "
                            "describes"));
}

// ---- bytes after the samples, per format --------------------------------------------------------

TEST_F(DataEnd, RawRejectsBytesAfterTheLayout) {
  VolumeLayout layout;
  layout.dims = Index3{3, 2, 2};
  layout.type = ScalarType::u8;
  const fs::path p = with_extra("raw/ramp_uint8_le.raw", "ramp.raw", "x");
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "dims 3 x 2 x 2 of uint8 say 12 bytes of data, file has 13: 1 byte beyond the samples",
                            layout));
  layout.header_skip = 1;
  EXPECT_TRUE(read_volume(p, layout).dims() == (Index3{3, 2, 2})) << "a skipped leading byte is the header's";
}

TEST_F(DataEnd, NrrdRawRejectsBytesAfterTheSamples) {
  const fs::path p = with_extra("nrrd/ramp_big.nrrd", "ramp.nrrd", "xy");
  EXPECT_TRUE(fails_exactly(p, ErrorCode::bad_input,
                            "header says 48 bytes of data, the attached data has 50: 2 bytes beyond the samples"));
}

TEST_F(DataEnd, NrrdGzipRejectsBytesAfterTheStream) {
  const fs::path p = with_extra("nrrd/ramp_gzip.nrrd", "ramp.nrrd", std::string(5, '\0'));
  try {
    read_volume(p);
    FAIL() << "read succeeded";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), p.string());
    EXPECT_TRUE(e.problem().starts_with("data beyond the samples: 5 bytes follow the end of the compressed stream "
                                        "at byte "))
        << e.problem();
  }
}

TEST_F(DataEnd, NrrdTextEncodingsRejectMoreValuesButNotTrailingWhitespace) {
  const fs::path more = with_extra("nrrd/ramp_ascii.nrrd", "more.nrrd", " 7\n");
  try {
    read_volume(more);
    FAIL() << "read succeeded";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_TRUE(e.problem().starts_with("data beyond the samples: more text follows the 12 samples, at byte "))
        << e.problem();
  }
  EXPECT_EQ(read_volume(with_extra("nrrd/ramp_ascii.nrrd", "space.nrrd", " \n\n\t\r\n")).dims(), (Index3{3, 2, 2}));
  EXPECT_TRUE(read_fails(with_extra("nrrd/ramp_hex.nrrd", "more_hex.nrrd", "ff\n").string(), ErrorCode::bad_input,
                         {"data beyond the samples: more text follows the 12 samples, at byte "}));
}

TEST_F(DataEnd, NrrdDataAtTheEndOfTheFileKeepsItsLeadingBytes) {
  // byte skip: -1 means the samples are the file's last bytes: whatever precedes them is skipped.
  EXPECT_EQ(read_volume(volume_fixture("nrrd/byteskip_end.nhdr")).dims(), (Index3{3, 2, 2}));
}

TEST_F(DataEnd, MetaImageRejectsBytesAfterTheSamples) {
  const fs::path raw = with_extra("metaimage/ramp_local.mha", "ramp.mha", "x");
  EXPECT_TRUE(read_fails(raw.string(), ErrorCode::bad_input, {"header says 24 bytes of data, the file has 25: 1 byte beyond the samples"}));
  const fs::path zlib = with_extra("metaimage/ramp_zlib.mha", "ramp_zlib.mha", "xyz");
  EXPECT_TRUE(read_fails(zlib.string(), ErrorCode::bad_input,
                         {"data beyond the samples: 3 bytes follow the end of the compressed stream"}));
  const fs::path ascii = with_extra("metaimage/ramp_ascii.mha", "ramp_ascii.mha", "1\n");
  EXPECT_TRUE(read_fails(ascii.string(), ErrorCode::bad_input,
                         {"data beyond the samples: more text follows the 12 samples"}));
}

TEST_F(DataEnd, NiftiRejectsBytesAfterTheSamples) {
  const fs::path nii = with_extra("nifti/ramp_le.nii", "ramp.nii", "x");
  EXPECT_TRUE(fails_exactly(nii, ErrorCode::bad_input,
                            "header says 24 bytes of data, file has 25 after vox_offset 352: 1 byte beyond the "
                            "samples"));
  const fs::path gz = with_extra("nifti/ramp_be.nii.gz", "ramp.nii.gz", "x");
  EXPECT_TRUE(read_fails(gz.string(), ErrorCode::bad_input,
                         {"data beyond the samples: 1 byte follows the end of the compressed stream"}));
  // Further gzip members are part of the stream (as gunzip reads them), not data after it.
  EXPECT_EQ(read_volume(volume_fixture("nifti/ramp_members.nii.gz")).dims(), (Index3{3, 2, 2}));
}

TEST_F(DataEnd, VtkLegacyAllowsWhatTheFormatPutsAfterTheScalars) {
  // Further arrays and sections follow the scalars by design; the reader stops at the first.
  const fs::path p = with_extra("vtk/ramp_binary.vtk", "ramp.vtk", "\nFIELD more 0\nanything at all\n");
  EXPECT_EQ(read_volume(p).dims(), (Index3{3, 2, 2}));
}

TEST_F(DataEnd, VtiRejectsAnArrayLongerThanItsSamples) {
  EXPECT_TRUE(read_fails(volume_fixture("vti/size_mismatch.vti"), ErrorCode::bad_input, {"holds", "need"}));
}

// CompressedDataSize is informative (docs/formats.md): the zlib stream's own end decides, and a
// value that disagrees is a note, whether it is smaller or larger than the stream.
TEST_F(DataEnd, MetaImageCompressedDataSizeThatDisagreesIsANote) {
  const std::string data = samples_2k();
  const std::string stream = zlib_of(deflate_with_zeros(data, 0));
  for (const std::size_t declared : {stream.size() - 10, stream.size() + 1000}) {
    const fs::path p = write("sized.mha", "ObjectType = Image\nNDims = 3\nDimSize = 16 16 8\nElementType = MET_UCHAR\n"
                                          "CompressedData = True\nCompressedDataSize = " +
                                              std::to_string(declared) + "\nElementDataFile = LOCAL\n" + stream);
    VolumeInfo info;
    const Volume v = read_volume(p, {}, &info);
    EXPECT_EQ(v.value(2047), static_cast<double>(static_cast<unsigned char>(data[2047])));
    EXPECT_NE(info.notes.find(fmt::format("CompressedDataSize says {} bytes, the data after the header is {}; all "
                                          "of it was read.", declared, stream.size())),
              std::string::npos)
        << info.notes;
  }
}

}  // namespace
}  // namespace saddle::test

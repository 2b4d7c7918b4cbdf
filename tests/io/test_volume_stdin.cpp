// Volumes from a pipe ("-" on the command line): raw samples with the layout flags, NRRD with
// attached data, and one clear refusal for everything that would need to seek.
#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <iterator>
#include <thread>

#include "io/test_volume_formats_support.hpp"
#include "io/volume_readers.hpp"

namespace saddle::test {
namespace {

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Reads `bytes` through a real pipe, written by another thread in small pieces, so that the
// reader sees short reads and cannot seek.
Volume read_piped(const std::string& bytes, const VolumeLayout& layout, VolumeInfo* info = nullptr) {
  std::signal(SIGPIPE, SIG_IGN);  // the reader may stop before the writer is done
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  std::thread writer([&] {
    for (std::size_t at = 0; at < bytes.size();) {
      const ssize_t n = write(fds[1], bytes.data() + at, std::min<std::size_t>(4093, bytes.size() - at));
      if (n <= 0) break;
      at += static_cast<std::size_t>(n);
    }
    close(fds[1]);
  });
  VolumeInfo local;
  try {
    Volume v = io_detail::read_volume_stream(fds[0], "standard input", layout, info ? *info : local);
    writer.join();
    close(fds[0]);
    return v;
  } catch (...) {
    close(fds[0]);
    writer.join();
    throw;
  }
}

VolumeLayout bucky_layout() {
  VolumeLayout layout;
  layout.dims = Index3{32, 32, 32};
  layout.type = ScalarType::u8;
  return layout;
}

::testing::AssertionResult pipe_fails(const std::string& bytes, const VolumeLayout& layout,
                                      const std::vector<std::string_view>& phrases) {
  try {
    read_piped(bytes, layout);
  } catch (const Error& e) {
    if (e.code() != ErrorCode::bad_input || e.context() != "standard input") {
      return ::testing::AssertionFailure() << e.what();
    }
    for (std::string_view p : phrases) {
      if (e.problem().find(p) == std::string::npos) return ::testing::AssertionFailure() << e.problem();
    }
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "read succeeded";
}

TEST(StdinReader, ReadsRawSamplesWithTheLayoutFlags) {
  const std::string raw = file_bytes(shared_volume("bucky/Bucky.raw"));
  VolumeInfo info;
  VolumeLayout layout = bucky_layout();
  layout.spacing = Vec3d{2, 2, 2};
  const Volume v = read_piped(raw, layout, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::u8, bucky(), [](double x) { return x; }));
  EXPECT_EQ(v.spacing(), (Vec3d{2, 2, 2}));
  EXPECT_EQ(info.format, VolumeFormat::raw);
  layout.header_skip = 100;
  EXPECT_TRUE(samples_are(read_piped(std::string(100, 'x') + raw, layout), ScalarType::u8, bucky(),
                          [](double x) { return x; }));
}

TEST(StdinReader, ReadsBigEndianRawAsRawReaderDoes) {
  VolumeLayout layout;
  layout.dims = Index3{3, 2, 2};
  layout.type = ScalarType::i16;
  layout.endian = Endian::big;
  std::string bytes;
  for (int i = 0; i < 12; ++i) {
    const auto v = static_cast<std::uint16_t>(static_cast<std::int16_t>(ramp_value(ScalarType::i16, i)));
    bytes += static_cast<char>(v >> 8);
    bytes += static_cast<char>(v & 0xff);
  }
  EXPECT_TRUE(is_ramp(read_piped(bytes, layout), ScalarType::i16));
}

TEST(StdinReader, ReadsNrrdWithAttachedGzipData) {
  VolumeInfo info;
  const Volume v = read_piped(file_bytes(volume_fixture("nrrd/ramp_gzip.nrrd")), {}, &info);
  EXPECT_TRUE(is_ramp(v, ScalarType::i16));
  EXPECT_EQ(info.format, VolumeFormat::nrrd);
  EXPECT_EQ(info.encoding, "gzip");
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 1.5, 2.5}));
}

TEST(StdinReader, RefusesShortLongAndSeekingStreamsInOneLine) {
  const std::string raw = file_bytes(shared_volume("bucky/Bucky.raw"));
  EXPECT_TRUE(pipe_fails(raw.substr(0, 1000), bucky_layout(),
                         {"dims 32 x 32 x 32 of uint8 say 32768 bytes of data, the stream has 1000"}));
  EXPECT_TRUE(pipe_fails(raw + "x", bucky_layout(), {"the stream has more: data beyond the samples"}));
  VolumeLayout skip = bucky_layout();
  skip.header_skip = 5;
  EXPECT_TRUE(pipe_fails("abc", skip, {"the stream ended after 3 bytes, inside the 5-byte header skip"}));
  EXPECT_TRUE(pipe_fails(raw, {}, {"no NRRD header; raw samples on standard input need --dims and --type"}));
  EXPECT_TRUE(pipe_fails(file_bytes(format_fixture("tiff/bucky_i8.tif")), {}, {"the stream is TIFF"}));
  EXPECT_TRUE(pipe_fails(file_bytes(format_fixture("hdf5/single.h5")), {}, {"the stream is HDF5", "need to seek"}));
  EXPECT_TRUE(pipe_fails(file_bytes(volume_fixture("nifti/ramp_le.nii")), {}, {"the stream is NIfTI"}));
  // The real nucleon.nrrd names a detached data file, which a stream cannot open.
  EXPECT_TRUE(pipe_fails(file_bytes(shared_volume("nucleon/nucleon.nrrd")), {}, {"nucleon.raw", "cannot be opened"}));
}

}  // namespace
}  // namespace saddle::test

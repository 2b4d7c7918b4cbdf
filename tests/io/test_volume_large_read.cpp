// Large stored-sample reads: read straight into the volume's buffer in 16 MiB pieces, with
// huge pages advised on the whole 2 MiB blocks inside it. Every byte must arrive where the
// layout puts it, whatever the buffer's alignment against those blocks and pieces.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

// A sample pattern that differs between neighbouring bytes, pieces and pages.
std::uint8_t pattern(std::uint64_t i) { return static_cast<std::uint8_t>((i * 2654435761u) >> 13); }

void expect_raw_reads_back(const Index3& dims, std::size_t header_skip) {
  const fs::path path = fs::temp_directory_path() / ("saddle-large-read-" + std::to_string(::getpid()) + ".raw");
  const std::uint64_t n = static_cast<std::uint64_t>(dims[0] * dims[1] * dims[2]);
  {
    std::string bytes(header_skip + n, '\0');
    for (std::uint64_t i = 0; i < n; ++i) bytes[header_skip + i] = static_cast<char>(pattern(i));
    std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  VolumeLayout layout;
  layout.dims = dims;
  layout.type = ScalarType::u8;
  layout.header_skip = header_skip;
  const Volume v = read_volume(path.string(), layout);
  fs::remove(path);
  ASSERT_EQ(v.sample_count(), n);
  const std::uint8_t* samples = v.data<std::uint8_t>();
  std::uint64_t wrong = 0, first_wrong = n;
  for (std::uint64_t i = 0; i < n; ++i) {
    if (samples[i] != pattern(i)) {
      if (wrong++ == 0) first_wrong = i;
    }
  }
  EXPECT_EQ(wrong, 0u) << "first wrong sample " << first_wrong;
}

TEST(LargeRead, JustAboveTheHugePageThresholdReadsEveryByte) {
  expect_raw_reads_back(Index3{130, 128, 253}, 3);  // 4.2 MB: two 2 MiB blocks at most
}

TEST(LargeRead, SeveralPiecesReadEveryByteInOrder) {
  expect_raw_reads_back(Index3{301, 256, 257}, 17);  // 19.8 MB: two 16 MiB pieces
}

}  // namespace
}  // namespace saddle::test

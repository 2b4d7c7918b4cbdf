// libFuzzer target for the TIFF reader: the input is a .tif file, opened by libtiff through
// TIFFClientOpenExt over the memory buffer (the same path as files), with libtiff's messages
// captured and its single allocations capped by the reader.
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.tif");
}

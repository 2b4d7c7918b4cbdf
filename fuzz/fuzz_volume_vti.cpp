// libFuzzer target for the vti volume reader: each input is one file named "fuzz.vti".
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.vti");
}

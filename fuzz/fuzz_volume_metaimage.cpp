// libFuzzer target for the metaimage volume reader: each input is one file named "fuzz.mha".
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.mha");
}

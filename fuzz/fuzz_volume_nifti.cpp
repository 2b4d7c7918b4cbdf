// libFuzzer target for the NIfTI-1 reader: the input is a .nii file, or, when it starts with the
// gzip magic, a .nii.gz stream (the reader decides by content; the name only selects NIfTI).
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.nii");
}

// libFuzzer target for the .hdr side of NIfTI-1/NIfTI-2/Analyze pairs: every header check runs
// on the input; a header that passes them asks for its .img, which a memory buffer cannot open
// (a clean Error). NIfTI-2 single files go through fuzz_volume_nifti (sizeof_hdr 540).
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.hdr");
}

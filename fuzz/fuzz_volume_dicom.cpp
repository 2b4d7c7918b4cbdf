// libFuzzer target for the DICOM reader: the input is one DICOM file (named .dcm, so the
// dispatcher picks DICOM whatever its first bytes). GDCM itself runs in a child process per
// read (see src/io/volume_dicom.cpp), so a GDCM assertion must come back as Error(bad_input),
// never as a crash of this process.
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.dcm");
}

// libFuzzer target for the HDF5 reader: the input is an .h5 file image, opened by libhdf5's
// core driver from memory (H5Pset_file_image), the only 3D dataset read. HDF5 itself is not
// hardened against hostile files (its own bugs are reported upstream, not here); what this
// target holds saddle to is turning every failure HDF5 reports into one saddle::Error.
#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return saddle::fuzz::read_volume_bytes(data, size, "fuzz.h5");
}

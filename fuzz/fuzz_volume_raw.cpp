// libFuzzer target for raw volumes and format detection by magic bytes. The first 8 bytes of
// the input choose a layout (dims, type, byte order, header skip); the rest is the file, read
// under a name without a known extension, so that read_volume must sniff it: any header it
// recognises goes to that reader, anything else is read as raw.
#include <cstring>

#include "fuzz_volume_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  saddle::VolumeLayout layout;
  layout.dims = saddle::Index3{data[0] % 9, data[1] % 9, data[2] % 9};
  layout.type = static_cast<saddle::ScalarType>(data[3] % 8);
  layout.endian = data[4] & 1 ? saddle::Endian::big : saddle::Endian::little;
  if (data[4] & 2) layout.header_skip = data[5];
  if (data[4] & 4) layout.spacing = saddle::Vec3d{data[6] / 16.0, 1.0, 2.0};
  if (data[4] & 8) layout.origin = saddle::Vec3d{data[7] - 128.0, 0.0, 0.0};
  return saddle::fuzz::read_volume_bytes(data + 8, size - 8, "fuzz.volume", layout);
}

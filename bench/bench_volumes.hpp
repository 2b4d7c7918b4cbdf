// The benchmarks' volumes by name: a synthetic volume of tests/extract/volumes.hpp at n³, or
// else a file (Bucky.raw, which has no header, as 32³ uint8).
#pragma once

#include <cstdint>
#include <string>

#include "extract/volumes.hpp"
#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::bench {

inline Volume named_volume(const std::string& name, std::int64_t n) {
  using namespace saddle::testing;
  if (name == "gyroid") return gyroid(n, 8.0 * static_cast<double>(n) / 256.0);
  if (name == "sphere") return sphere(n, 0.4 * static_cast<double>(n));
  if (name == "marschner-lobb") return marschner_lobb(n);
  if (name == "smoothed-noise") return smoothed_noise(n);
  if (name == "white-noise") return white_noise(n);
  VolumeLayout layout;
  if (name.size() >= 4 && name.substr(name.size() - 4) == ".raw") {
    layout.dims = Index3{32, 32, 32};
    layout.type = ScalarType::u8;
  }
  return read_volume(name, layout);
}

}  // namespace saddle::bench

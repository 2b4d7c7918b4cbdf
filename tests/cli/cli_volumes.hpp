// Volumes the CLI tests write for themselves.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {

// A uint8 gyroid of nx x ny x nz samples, x fastest, of periods about 30 samples.
inline void write_gyroid(const std::filesystem::path& path, int nx, int ny, int nz) {
  std::string bytes(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) * static_cast<std::size_t>(nz), '\0');
  std::size_t n = 0;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const double X = 0.21 * x, Y = 0.23 * y, Z = 0.19 * z;
        const double g = std::sin(X) * std::cos(Y) + std::sin(Y) * std::cos(Z) + std::sin(Z) * std::cos(X);
        bytes[n++] = static_cast<char>(static_cast<unsigned char>(std::lround((g + 1.5) / 3.0 * 255.0)));
      }
  write_file(path, bytes);
}

// An n³ gyroid of period 16 samples, uint8. Written a layer at a time: a child started by
// posix_spawn inherits its parent's peak resident memory in ru_maxrss, so the test process must
// never hold much.
inline void write_gyroid_in_layers(const std::filesystem::path& path, int n) {
  std::ofstream out(path, std::ios::binary);
  std::string layer(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), '\0');
  const double w = 2.0 * M_PI / 16.0;
  for (int z = 0; z < n; ++z) {
    std::size_t i = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double g = std::sin(w * x) * std::cos(w * y) + std::sin(w * y) * std::cos(w * z) +
                         std::sin(w * z) * std::cos(w * x);
        layer[i++] = static_cast<char>(static_cast<int>(std::lround(127.5 + 80.0 * g)));
      }
    out.write(layer.data(), static_cast<std::streamsize>(layer.size()));
  }
  ASSERT_TRUE(out.good());
}

}  // namespace saddle::test

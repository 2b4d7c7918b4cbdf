// The built-in volume `saddle extract` uses when no input file is given: a thickened gyroid
// sheet clipped by a ball, so the surface at iso 0 has many handles and tunnels, some of them
// thinner than a cell (ambiguous faces and interiors at the default size).
#include <cmath>
#include <numbers>

#include "saddle/volume.hpp"

namespace saddle {

Volume make_demo_volume(std::int64_t n) {
  Volume v({n, n, n}, ScalarType::f32, "built-in demo volume");
  const double h = 2.0 / static_cast<double>(n - 1);
  v.set_spacing({h, h, h});
  v.set_origin({-1.0, -1.0, -1.0});
  const double k = 2.0 * std::numbers::pi * 1.75;  // 3.5 gyroid periods across the box
  float* out = v.data<float>();
  std::uint64_t idx = 0;
  for (std::int64_t z = 0; z < n; ++z)
    for (std::int64_t y = 0; y < n; ++y)
      for (std::int64_t x = 0; x < n; ++x) {
        const double px = -1.0 + h * static_cast<double>(x), py = -1.0 + h * static_cast<double>(y),
                     pz = -1.0 + h * static_cast<double>(z);
        const double g = std::sin(k * px) * std::cos(k * py) + std::sin(k * py) * std::cos(k * pz) +
                         std::sin(k * pz) * std::cos(k * px);
        const double sheet = 0.45 - std::abs(g);
        const double ball = 0.92 - std::sqrt(px * px + py * py + pz * pz);
        out[idx++] = static_cast<float>(std::min(sheet, ball));
      }
  return v;
}

}  // namespace saddle

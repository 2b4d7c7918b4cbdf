// Synthetic volumes for the whole-volume tests and benchmarks.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>

#include "saddle/volume.hpp"

namespace saddle::testing {

template <class F>
Volume make_volume(Index3 dims, ScalarType type, F&& f) {
  Volume v(dims, type);
  std::uint64_t idx = 0;
  for (std::int64_t z = 0; z < dims[2]; ++z)
    for (std::int64_t y = 0; y < dims[1]; ++y)
      for (std::int64_t x = 0; x < dims[0]; ++x) v.set_value(idx++, f(x, y, z));
  return v;
}

// One cell: corner values v[n], n = x + 2y + 4z (cases/cube.hpp).
inline Volume cell_volume(const std::array<double, 8>& v) {
  Volume vol({2, 2, 2}, ScalarType::f64);
  for (int n = 0; n < 8; ++n) vol.set_value(static_cast<std::uint64_t>(n), v[static_cast<std::size_t>(n)]);
  return vol;
}

inline Volume white_noise(std::int64_t n, std::uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  return make_volume({n, n, n}, ScalarType::f32, [&](auto, auto, auto) { return static_cast<double>(u(rng)); });
}

// White noise blurred by a few box passes: smooth but with many small features.
inline Volume smoothed_noise(std::int64_t n, std::uint32_t seed = 2) {
  Volume v = white_noise(n, seed);
  float* p = v.data<float>();
  const std::int64_t stride[3] = {1, n, n * n};
  std::vector<float> tmp(static_cast<std::size_t>(n * n * n));
  for (int pass = 0; pass < 3; ++pass)
    for (int a = 0; a < 3; ++a) {
      for (std::int64_t z = 0; z < n; ++z)
        for (std::int64_t y = 0; y < n; ++y)
          for (std::int64_t x = 0; x < n; ++x) {
            const std::int64_t c[3] = {x, y, z}, i = x + n * (y + n * z);
            float s = p[i];
            if (c[a] > 0) s += p[i - stride[a]];
            if (c[a] + 1 < n) s += p[i + stride[a]];
            tmp[static_cast<std::size_t>(i)] = s / 3.0f;
          }
      std::copy(tmp.begin(), tmp.end(), p);
    }
  return v;
}

inline Volume gyroid(std::int64_t n, double periods = 4.0) {
  const double k = 2.0 * M_PI * periods / static_cast<double>(n - 1);
  return make_volume({n, n, n}, ScalarType::f32, [&](auto x, auto y, auto z) {
    const double X = k * static_cast<double>(x), Y = k * static_cast<double>(y), Z = k * static_cast<double>(z);
    return std::sin(X) * std::cos(Y) + std::sin(Y) * std::cos(Z) + std::sin(Z) * std::cos(X);
  });
}

// Distance-like field, positive inside a sphere of radius r (in samples) at the centre.
inline Volume sphere(std::int64_t n, double r) {
  const double c = 0.5 * static_cast<double>(n - 1);
  return make_volume({n, n, n}, ScalarType::f32, [&](auto x, auto y, auto z) {
    const double dx = static_cast<double>(x) - c, dy = static_cast<double>(y) - c, dz = static_cast<double>(z) - c;
    return r - std::sqrt(dx * dx + dy * dy + dz * dz);
  });
}

// Marschner-Lobb test signal (1994) on [-1,1]^3, alpha 0.25, f_M 6.
inline Volume marschner_lobb(std::int64_t n) {
  const double h = 2.0 / static_cast<double>(n - 1);
  return make_volume({n, n, n}, ScalarType::f32, [&](auto x, auto y, auto z) {
    const double X = -1 + h * static_cast<double>(x), Y = -1 + h * static_cast<double>(y), Z = -1 + h * static_cast<double>(z);
    const double r = std::sqrt(X * X + Y * Y);
    const double rho = std::cos(2 * M_PI * 6.0 * std::cos(M_PI * r / 2));
    return (1 - std::sin(M_PI * Z / 2) + 0.25 * (1 + rho)) / (2 * (1 + 0.25));
  });
}

// A torus sampled with anisotropic spacing (1, 2, 0.5) and an origin away from zero; the
// field is a distance in world units, positive inside the tube.
inline Volume torus_anisotropic() {
  Volume torus = make_volume({60, 30, 90}, ScalarType::f64, [&](auto x, auto y, auto z) {
    const double X = (double(x) - 29.5) * 1.0, Y = (double(y) - 14.5) * 2.0, Z = (double(z) - 44.5) * 0.5;
    const double q = std::sqrt(X * X + Z * Z) - 16.0;
    return 7.0 - std::sqrt(q * q + Y * Y);
  });
  torus.set_spacing({1.0, 2.0, 0.5});
  torus.set_origin({-3.0, 5.0, 100.0});
  return torus;
}

}  // namespace saddle::testing

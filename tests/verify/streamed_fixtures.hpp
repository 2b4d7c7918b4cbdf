// What the streamed and spilled verification tests share: the report compared whole, a
// forced slab size, and the volumes they check.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "saddle/verify.hpp"
#include "verify/internal.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {

// The report with its timing zeroed, as text and JSON.
inline std::string full_report(VerifyReport r) {
  r.seconds = 0.0;
  return r.text() + r.json();
}

// Forces the streamed path with `layers` cell layers per slab for the object's lifetime.
struct ForcedSlabs {
  explicit ForcedSlabs(std::int64_t layers) { verify_detail::forced_slab_layers() = layers; }
  ~ForcedSlabs() { verify_detail::forced_slab_layers() = 0; }
  ForcedSlabs(const ForcedSlabs&) = delete;
  ForcedSlabs& operator=(const ForcedSlabs&) = delete;
};

inline Volume noise_volume(const Index3& dims, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  return make_volume(dims, [&](std::int64_t, std::int64_t, std::int64_t) { return noise(rng); });
}

inline Volume gyroid_volume(std::int64_t n) {
  return make_volume({n, n + 1, n + 2}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
    const double x = 0.5 * static_cast<double>(i), y = 0.5 * static_cast<double>(j), z = 0.5 * static_cast<double>(k);
    return std::sin(x) * std::cos(y) + std::sin(y) * std::cos(z) + std::sin(z) * std::cos(x);
  });
}

}  // namespace saddle::test

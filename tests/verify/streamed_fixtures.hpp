// What the streamed and spilled verification tests share: the report compared whole, a
// forced slab size, and the volumes they check.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include <gtest/gtest.h>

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

// The lines of `b` that differ from `a`'s, for a readable failure.
inline std::string first_difference(const std::string& a, const std::string& b) {
  std::size_t at = 0;
  while (at < a.size() && at < b.size() && a[at] == b[at]) ++at;
  const std::size_t from = a.rfind('\n', at) == std::string::npos ? 0 : a.rfind('\n', at) + 1;
  return "in memory: " + a.substr(from, a.find('\n', at) - from) + "\nstreamed:  " +
         b.substr(from, b.find('\n', at) - from);
}

// Streams `mesh` with 1 layer per slab, 2, 3, 7 and all layers in one, and expects the in-memory
// report each time, from the slabs (no mesh needs the in-memory checks), naming the first line
// that differs.
inline void expect_streamed_reports(const Volume& volume, double iso, const Mesh& mesh, const VerifyOptions& options,
                                    const std::string& what) {
  const std::string in_memory = full_report(verify_mesh(volume, iso, mesh, options));
  for (const std::int64_t layers : {std::int64_t{1}, std::int64_t{2}, std::int64_t{3}, std::int64_t{7},
                                    volume.dims()[2]}) {
    const ForcedSlabs forced(layers);
    verify_detail::streamed_slabs() = -1;
    const std::string streamed = full_report(verify_mesh(volume, iso, mesh, options));
    EXPECT_TRUE(streamed == in_memory) << what << ", " << layers << " layers per slab\n"
                                       << first_difference(in_memory, streamed);
    const std::int64_t cell_layers = volume.dims()[2] - 1;
    EXPECT_EQ(verify_detail::streamed_slabs(), (cell_layers + layers - 1) / layers) << what << ", " << layers;
    EXPECT_EQ(verify_detail::fallback_reason(), nullptr) << what;
  }
}

}  // namespace saddle::test

// Extracts a sphere through the installed headers and library; exits non-zero unless the result
// is a closed surface of genus 0 (every edge in two triangles, V - E + F = 2).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

int main() {
  try {
    constexpr std::int64_t n = 24;
    saddle::Volume volume({n, n, n}, saddle::ScalarType::f32, "sphere");
    const double centre = (n - 1) / 2.0;
    for (std::int64_t k = 0; k < n; ++k) {
      for (std::int64_t j = 0; j < n; ++j) {
        for (std::int64_t i = 0; i < n; ++i) {
          const double r = std::hypot(i - centre, j - centre, k - centre);
          volume.set_value(volume.linear_index(i, j, k), 8.0 - r);  // positive inside
        }
      }
    }
    const saddle::Mesh mesh = saddle::extract(volume, 0.0);
    if (mesh.triangle_count() == 0) {
      std::fprintf(stderr, "consumer: the sphere produced no triangles\n");
      return 1;
    }
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edge_uses;
    for (const saddle::Triangle& t : mesh.triangles) {
      for (int corner = 0; corner < 3; ++corner) {
        const std::uint32_t a = t[corner], b = t[(corner + 1) % 3];
        if (a >= mesh.vertex_count()) {
          std::fprintf(stderr, "consumer: triangle index %u out of range\n", a);
          return 1;
        }
        ++edge_uses[{std::min(a, b), std::max(a, b)}];
      }
    }
    for (const auto& [edge, uses] : edge_uses) {
      if (uses != 2) {
        std::fprintf(stderr, "consumer: edge %u-%u has %d triangles, not 2\n", edge.first,
                     edge.second, uses);
        return 1;
      }
    }
    const long euler = static_cast<long>(mesh.vertex_count()) -
                       static_cast<long>(edge_uses.size()) +
                       static_cast<long>(mesh.triangle_count());
    if (euler != 2) {
      std::fprintf(stderr, "consumer: Euler characteristic %ld, a sphere has 2\n", euler);
      return 1;
    }
    std::printf("consumer: sphere with %zu vertices and %zu triangles\n", mesh.vertex_count(),
                mesh.triangle_count());
    return 0;
  } catch (const saddle::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}

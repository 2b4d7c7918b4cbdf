// See brute_force.hpp. Deliberately shares nothing with src/verify.
#include "verify/brute_force.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace saddle::test {
namespace {

struct Sets {
  std::vector<std::uint32_t> parent;
  explicit Sets(std::size_t n) : parent(n) {
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

int distinct(std::array<std::uint32_t, 8> roots) {
  std::sort(roots.begin(), roots.end());
  return static_cast<int>(std::unique(roots.begin(), roots.end()) - roots.begin());
}

}  // namespace

BruteForce brute_force(const std::array<double, 8>& v, double iso, int n) {
  const int m = n + 1;
  const auto size = static_cast<std::size_t>(m) * static_cast<std::size_t>(m) * static_cast<std::size_t>(m);
  std::vector<std::uint8_t> black(size);
  auto id = [&](int i, int j, int k) { return static_cast<std::uint32_t>(i + m * (j + m * k)); };
  for (int k = 0; k < m; ++k) {
    const double z = static_cast<double>(k) / n;
    const double a00 = v[0] + (v[4] - v[0]) * z, a10 = v[1] + (v[5] - v[1]) * z;
    const double a01 = v[2] + (v[6] - v[2]) * z, a11 = v[3] + (v[7] - v[3]) * z;
    for (int j = 0; j < m; ++j) {
      const double y = static_cast<double>(j) / n;
      const double b0 = a00 + (a01 - a00) * y, b1 = a10 + (a11 - a10) * y;
      for (int i = 0; i < m; ++i) black[id(i, j, k)] = b0 + (b1 - b0) * (static_cast<double>(i) / n) >= iso;
    }
  }
  Sets cell(size), surface(size);
  auto on_boundary = [&](int c) { return c == 0 || c == n; };
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const std::array<int, 3> c{i, j, k};
        const std::uint32_t a = id(i, j, k);
        for (int axis = 0; axis < 3; ++axis) {
          if (c[static_cast<std::size_t>(axis)] == n) continue;
          std::array<int, 3> d = c;
          ++d[static_cast<std::size_t>(axis)];
          const std::uint32_t b = id(d[0], d[1], d[2]);
          if (black[a] != black[b]) continue;
          cell.join(a, b);
          // The segment lies on the cell surface iff both ends share a boundary plane.
          bool on_surface = false;
          for (int other = 0; other < 3; ++other)
            if (other != axis && on_boundary(c[static_cast<std::size_t>(other)])) on_surface = true;
          if (on_surface) surface.join(a, b);
        }
      }
  BruteForce r;
  std::array<std::uint32_t, 8> cell_roots{}, surface_roots{};
  for (int q = 0; q < 8; ++q) {
    const std::uint32_t p = id((q & 1) * n, ((q >> 1) & 1) * n, ((q >> 2) & 1) * n);
    cell_roots[static_cast<std::size_t>(q)] = cell.find(p);
    surface_roots[static_cast<std::size_t>(q)] = surface.find(p);
  }
  for (std::size_t q = 0; q < 8; ++q) r.cell_label[q] = static_cast<int>(cell_roots[q]);
  r.cell_regions = distinct(cell_roots);
  r.surface_regions = distinct(surface_roots);
  return r;
}

double cell_margin(const std::array<double, 8>& v, double t) {
  const double lo = *std::min_element(v.begin(), v.end()), hi = *std::max_element(v.begin(), v.end());
  const double range = hi - lo;
  if (!(range > 0.0)) return 0.0;
  double m = INFINITY;
  for (double x : v) m = std::min(m, std::abs(x - t));
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      auto at = [&](int a, int b) { return v[static_cast<std::size_t>((side << axis) | (a << u) | (b << w))]; };
      const double q00 = at(0, 0), cu = at(1, 0) - q00, cv = at(0, 1) - q00, cuv = at(1, 1) - at(1, 0) - at(0, 1) + q00;
      if (cuv == 0.0) continue;
      const double us = -cv / cuv, ws = -cu / cuv;
      if (us < 0 || us > 1 || ws < 0 || ws > 1) continue;
      m = std::min(m, std::abs(q00 + cu * us + cv * ws + cuv * us * ws - t));
    }
  }
  // docs/algorithms.md: monomial coefficients and critical points.
  const double h = v[0], e = v[1] - v[0], f = v[2] - v[0], g = v[4] - v[0];
  const double b = v[3] - v[1] - v[2] + v[0], c = v[6] - v[2] - v[4] + v[0], d = v[5] - v[1] - v[4] + v[0];
  const double a = v[7] - v[3] - v[5] - v[6] + v[1] + v[2] + v[4] - v[0];
  auto F = [&](double x, double y, double z) { return a * x * y * z + b * x * y + c * y * z + d * z * x + e * x + f * y + g * z + h; };
  auto consider = [&](double x, double y, double z) {
    if (x >= 0 && x <= 1 && y >= 0 && y <= 1 && z >= 0 && z <= 1) m = std::min(m, std::abs(F(x, y, z) - t));
  };
  if (a != 0.0) {
    // With u = ax + c, v = ay + d, w = az + b: vw = bd - ae, uw = bc - af, uv = cd - ag.
    const double den = a * e - b * d;
    if (den != 0.0) {
      const double s = (b * c - a * f) * (a * g - c * d) / den;
      if (s > 0.0) {
        for (double u : {std::sqrt(s), -std::sqrt(s)}) {
          const double vv = (c * d - a * g) / u, ww = (b * c - a * f) / u;
          consider((u - c) / a, (vv - d) / a, (ww - b) / a);
        }
      }
    }
  } else if (b != 0.0 && c != 0.0 && d != 0.0) {
    consider((e * c - d * f - b * g) / (2 * b * d), (-e * c + d * f - b * g) / (2 * b * c),
             (-e * c - d * f + b * g) / (2 * c * d));
  }
  return m / range;
}

}  // namespace saddle::test

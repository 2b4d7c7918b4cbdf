// The critical values of one trilinear cell (corner order n = x + 2y + 4z): the saddle value of
// every face whose bilinear has one, and the value at each interior critical point of the
// cell (closed form of docs/algorithms.md, "Critical points of the interpolant", for a != 0).
// A threshold next to one of them makes the hardest cells for any decision procedure: sheets
// and tunnel walls nearly touch.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

namespace saddle::testing {

inline std::vector<double> critical_values(const std::array<double, 8>& v) {
  std::vector<double> crit;
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2, side = f % 2, ua = (axis + 1) % 3, wa = (axis + 2) % 3;
    const int uw[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    double q[4];
    for (int i = 0; i < 4; ++i) {
      int p[3];
      p[axis] = side;
      p[ua] = uw[i][0];
      p[wa] = uw[i][1];
      q[i] = v[static_cast<std::size_t>(p[0] + 2 * p[1] + 4 * p[2])];
    }
    const double d = q[0] - q[1] + q[2] - q[3];
    if (d != 0) crit.push_back((q[0] * q[2] - q[1] * q[3]) / d);
  }
  const double h = v[0], e = v[1] - v[0], f = v[2] - v[0], g = v[4] - v[0];
  const double b = v[3] - v[1] - v[2] + v[0], cc = v[6] - v[2] - v[4] + v[0], d = v[5] - v[1] - v[4] + v[0];
  const double a = v[7] - v[3] - v[5] - v[6] + v[1] + v[2] + v[4] - v[0];
  if (a != 0) {
    const double disc = (b * cc - a * f) * (a * g - cc * d) / (a * e - b * d);
    if (disc > 0)
      for (double sign : {-1.0, 1.0}) {
        const double x = (-cc + sign * std::sqrt(disc)) / a;
        const double y = -(d * x + g) / (a * x + cc);
        const double z = -(b * y + e) / (a * y + d);
        if (x > 0 && x < 1 && y > 0 && y < 1 && z > 0 && z < 1)
          crit.push_back(a * x * y * z + b * x * y + cc * y * z + d * z * x + e * x + f * y + g * z + h);
      }
  }
  return crit;
}

}  // namespace saddle::testing

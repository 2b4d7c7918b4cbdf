// The trilinear interpolant of one cell in the monomial form of docs/algorithms.md ("Corner
// order and the interpolant"), and the Newton projection onto its zero set that places
// interior vertices. Inputs are shifted values s[n] = F[n] - t, corner order of
// cases/cube.hpp; points are cell coordinates in [0, 1]^3.
//
// One definition for the pipeline's interior vertices and for the re-triangulation's
// (topology/embed.hpp): the embedding check must test the positions the pipeline writes, so the
// two must compute them with the same arithmetic, bit for bit.
#pragma once

#include <algorithm>
#include <cmath>

namespace saddle::topology {

struct Trilinear {
  // F(x, y, z) - t = h + e x + f y + g z + b xy + c yz + d zx + a xyz.
  double h, e, f, g, b, c, d, a;

  explicit Trilinear(const double* s)
      : h(s[0]),
        e(s[1] - s[0]),
        f(s[2] - s[0]),
        g(s[4] - s[0]),
        b(s[3] - s[1] - s[2] + s[0]),
        c(s[6] - s[2] - s[4] + s[0]),
        d(s[5] - s[1] - s[4] + s[0]),
        a(s[7] - s[3] - s[5] - s[6] + s[1] + s[2] + s[4] - s[0]) {}

  // The value at q, and the gradient there in `grad`.
  double value_and_gradient(const double* q, double* grad) const {
    const double x = q[0], y = q[1], z = q[2];
    grad[0] = e + b * y + d * z + a * y * z;
    grad[1] = f + b * x + c * z + a * x * z;
    grad[2] = g + c * y + d * x + a * x * y;
    return h + e * x + f * y + g * z + b * x * y + c * y * z + d * z * x + a * x * y * z;
  }
};

// Moves p toward {F = t} by at most `steps` Newton steps along the gradient, each kept inside
// [clamp, 1 - clamp]^3, stopping once |F - t| is within rounding of the values (1e-12 of the
// largest |s|) or the gradient vanishes.
inline void newton_to_surface(const Trilinear& trilinear, const double* s, double clamp, int steps, double* p) {
  double scale = 0;
  for (int n = 0; n < 8; ++n) scale = std::max(scale, std::abs(s[n]));
  double grad[3];
  for (int it = 0; it < steps; ++it) {
    const double value = trilinear.value_and_gradient(p, grad);
    const double gg = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2];
    if (!(gg > 0.0) || std::abs(value) <= 1e-12 * scale) break;
    for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a] - value * grad[a] / gg, clamp, 1.0 - clamp);
  }
}

}  // namespace saddle::topology

// Weights of trimonotonic interpolants (Natarajan 1991, last section; docs/algorithms.md,
// "Trimonotonic interpolants"). A weight w is a strictly increasing bijection of [0, 1] onto
// itself; the interpolant of a cell is the trilinear one in reparametrised coordinates,
//   G(x, y, z) = F(w(x), w(y), w(z)),
// so W = (w, w, w) maps the zero set of G onto that of F, face onto face and edge onto edge.
// Everything the extractor decides from the corner values (colours, face decisions, interior
// connections) is therefore the same for G as for F; only positions differ: a point p of the
// trilinear surface corresponds to W^-1(p) on G's.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace saddle::topology {

enum class Weight : std::uint8_t {
  linear,      // w(u) = u: the trilinear interpolant
  smoothstep,  // w(u) = 3u^2 - 2u^3: w' = 6u(1 - u) > 0 inside, 0 at the ends (C^1 across cells)
};

inline double weight(Weight w, double u) {
  switch (w) {
    case Weight::linear: return u;
    case Weight::smoothstep: return u * u * (3.0 - 2.0 * u);
  }
  return u;
}

inline double weight_derivative(Weight w, double u) {
  switch (w) {
    case Weight::linear: return 1.0;
    case Weight::smoothstep: return 6.0 * u * (1.0 - u);
  }
  return 1.0;
}

// The u in [0, 1] with w(u) = v, for v in [0, 1] (0 at or below 0, 1 at or above 1). Smoothstep's inverse
// in closed form, u = 1/2 - sin(asin(1 - 2v) / 3) (the cubic's trigonometric root in [0, 1]),
// then one Newton step, which brings it to rounding where w' is not tiny.
inline double weight_inverse(Weight w, double v) {
  if (!(v > 0.0)) return 0.0;
  if (v >= 1.0) return 1.0;
  switch (w) {
    case Weight::linear: return v;
    case Weight::smoothstep: {
      double u = 0.5 - std::sin(std::asin(1.0 - 2.0 * v) / 3.0);
      const double d = weight_derivative(w, u);
      if (d > 1e-8) u -= (weight(w, u) - v) / d;
      return std::clamp(u, 0.0, 1.0);
    }
  }
  return v;
}

}  // namespace saddle::topology

// Exact topology of the trilinear isosurface inside one cell: analyze_cell().
//
// Follows docs/algorithms.md (corner order, face saddles, interior, ties) and the exact interior
// argument of docs/algorithms.md: F is linear along every x-parallel line, so inside the cell
//     {F >= t} = union of x-segments anchored on the faces x = 0 and x = 1.
// It is an independent derivation, not a port of the extractor's decision code.
//
// Notation: g = F - t; g0(y,z) = g(0,y,z) and g1(y,z) = g(1,y,z) are the bilinear functions on
// the two x-faces; D(y,z) = g1 - g0 = dF/dx (independent of t). A = {g0 >= 0}, B = {g1 >= 0}.
//
// 1. Colours. Black = g >= 0 (ties black: the t⁻ convention).
// 2. Faces. On each face the black (white) set has one component per group of corners joined
//    along an edge of equal colour (F is linear on edges), and on an ambiguous face the diagonal
//    A'C' >= B'D' (black diagonal product against white diagonal product) is joined: that is
//    the sign of the face saddle value (A'C' - B'D')/delta with delta > 0, ties black.
//    Every component on a face contains a corner (a bilinear function has no interior extremum),
//    so a union-find over corners is exact. Faces alone give the boundary loops:
//        L = (black components of the cell surface) + (white ones) - 1
//    because L disjoint circles cut the sphere into L + 1 discs-with-holes, alternating colour.
// 3. Interior. Each black point lies on a black x-segment reaching x = 0 or x = 1, so the black
//    set deformation-retracts onto A ∪ B glued along A ∩ B: two face components P ⊂ A, Q ⊂ B
//    are joined in the cell iff some component K of A ∩ B lies in both. If K touches the
//    boundary of the (y,z) square, that point is a black x-segment on a side face and step 2
//    already joined P and Q. Otherwise K lies inside the square, and the maximum of min(g0, g1)
//    over K is attained where g0 = g1 (a bilinear function has no interior local maximum), i.e.
//    on the curve {D = 0}, with g0 >= 0. Along a branch of {D = 0} the events are the common
//    zeros of g0 and g1 (at most two: the roots of a quadratic), so K contains a common zero or
//    a sub-arc between two of them. The white set is the same with strict inequalities (the
//    minimum of max(g0, g1) over a component of {g0 < 0} ∩ {g1 < 0}). So the interior joins are
//    found by sampling {D = 0} at the common zeros (black: closed sets touching there join,
//    which is the t⁻ rule for a body saddle exactly at t) and at the midpoint between two
//    common zeros on the same branch (black or white by the sign of g0 there). Any point on
//    {D = 0} is a valid sample (there g0 = g1, so its x-segment has one colour); the argument
//    above says these samples suffice.
// 4. Counting. Inside the ball-shaped cell every isosurface component separates the cell and the
//    region-adjacency graph is a tree (the cell is simply connected), and no component is closed
//    (F is harmonic: no interior extremum), so
//        C = (black regions) + (white regions) - 1,    chi = 2C - L  (genus 0 pieces).
//
// Degenerate data: if D vanishes identically (F independent of x), or g0 and D share a factor
// (the isosurface contains a planar or ruled strip reaching the boundary), the common zeros are
// whole arcs ending on the square's boundary, so the faces make every join and step 3 is skipped.
// Floating point: the face test is exactly the documented convention; the interior roots are
// computed in double (the better-conditioned of the two resultants, in y or in z), so cells
// within rounding of a topology change (margin ~1e-12 of the value range) may be misjudged.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "saddle/verify.hpp"
#include "verify/internal.hpp"

namespace saddle {
namespace {

using verify_detail::CornerSets;

// A cell face: its normal axis, side, and its 4 corners in cyclic order.
struct Face {
  int axis = 0;
  int side = 0;
  std::array<int, 4> corner{};
};

constexpr std::array<Face, 6> make_faces() {
  std::array<Face, 6> faces{};
  constexpr std::array<std::array<int, 2>, 4> cycle{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0;      // the two other axes, u < v
    const int v = axis == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      Face& f = faces[static_cast<std::size_t>(2 * axis + side)];
      f.axis = axis;
      f.side = side;
      for (std::size_t i = 0; i < 4; ++i)
        f.corner[i] = (side << axis) | (cycle[i][0] << u) | (cycle[i][1] << v);
    }
  }
  return faces;
}
constexpr std::array<Face, 6> kFaces = make_faces();

// How a face's corners split: `ambiguous` when the colours alternate around it; then
// `black_joined` says which diagonal is connected on the face.
struct FaceSplit {
  bool ambiguous = false;
  bool black_joined = false;
};

FaceSplit join_on_face(const std::array<double, 8>& g, const Face& face, CornerSets& black,
                       CornerSets& white) {
  std::array<bool, 4> is_black{};
  for (std::size_t i = 0; i < 4; ++i) is_black[i] = g[static_cast<std::size_t>(face.corner[i])] >= 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const std::size_t j = (i + 1) % 4;
    if (is_black[i] != is_black[j]) continue;
    (is_black[i] ? black : white).join(face.corner[i], face.corner[j]);
  }
  FaceSplit split;
  if (is_black[0] == is_black[2] && is_black[1] == is_black[3] && is_black[0] != is_black[1]) {
    split.ambiguous = true;
    // Each diagonal product is formed from that diagonal's two values only (commutative), so
    // every cell sharing the face computes the same two numbers.
    const double p02 = g[static_cast<std::size_t>(face.corner[0])] * g[static_cast<std::size_t>(face.corner[2])];
    const double p13 = g[static_cast<std::size_t>(face.corner[1])] * g[static_cast<std::size_t>(face.corner[3])];
    const double black_product = is_black[0] ? p02 : p13;
    const double white_product = is_black[0] ? p13 : p02;
    split.black_joined = black_product >= white_product;
    if (split.black_joined) {
      const std::size_t a = is_black[0] ? 0 : 1;
      black.join(face.corner[a], face.corner[a + 2]);
    } else {
      const std::size_t a = is_black[0] ? 1 : 0;
      white.join(face.corner[a], face.corner[a + 2]);
    }
  }
  return split;
}

// q(u,v) = c0 + cu*u + cv*v + cuv*u*v on the unit square.
struct Bilinear {
  double c0 = 0, cu = 0, cv = 0, cuv = 0;
  double operator()(double u, double v) const { return c0 + cu * u + (cv + cuv * u) * v; }
};
Bilinear bilinear(double q00, double q10, double q01, double q11) {
  return {q00, q10 - q00, q01 - q00, q11 - q10 - q01 + q00};
}

// Real roots of a*s^2 + b*s + c (a may be 0), stable form; returns the count.
int solve_quadratic(double a, double b, double c, std::array<double, 2>& roots) {
  if (a == 0.0) {
    if (b == 0.0) return 0;
    roots[0] = -c / b;
    return 1;
  }
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return 0;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  if (q == 0.0) {  // b == 0 and disc == 0: c == 0, double root at 0
    roots[0] = roots[1] = 0.0;
    return 2;
  }
  roots[0] = q / a;
  roots[1] = c / q;
  return 2;
}

struct Point2 {
  double y = 0, z = 0;
};

// The corner of face x = side that represents the region of colour `want_black` containing
// point (y, z) of that face; -1 if the face has no corner of that colour.
int region_corner(const std::array<double, 8>& g, int side, bool want_black, const FaceSplit& split,
                  Point2 p) {
  int first = -1;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j) {
      const int n = side + 2 * j + 4 * k;
      if ((g[static_cast<std::size_t>(n)] >= 0.0) == want_black && first < 0) first = n;
    }
  if (first < 0) return -1;
  const bool separated = split.ambiguous && split.black_joined != want_black;
  if (!separated) return first;
  // Two diagonal corners of this colour, each in its own quadrant around the face saddle: the
  // level set is the two branches of a hyperbola centred on the saddle. Decide by the
  // coordinate farther from the saddle (the better-conditioned comparison).
  const auto s = static_cast<std::size_t>(side);
  const Bilinear q = bilinear(g[s], g[s + 2], g[s + 4], g[s + 6]);
  const double ys = -q.cv / q.cuv;
  const double zs = -q.cu / q.cuv;
  const bool by_y = std::abs(p.y - ys) >= std::abs(p.z - zs);
  const int want = by_y ? (p.y > ys ? 1 : 0) : (p.z > zs ? 1 : 0);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j) {
      const int n = side + 2 * j + 4 * k;
      if ((g[static_cast<std::size_t>(n)] >= 0.0) == want_black && (by_y ? j : k) == want) return n;
    }
  return first;
}

// Step 3 of the file comment: joins through the cell interior.
void join_through_interior(const std::array<double, 8>& v, const std::array<double, 8>& g,
                           const FaceSplit& face_x0, const FaceSplit& face_x1, CornerSets& black,
                           CornerSets& white) {
  // D from the raw values (exact differences of the samples, independent of t).
  const double d00 = v[1] - v[0], d10 = v[3] - v[2], d01 = v[5] - v[4], d11 = v[7] - v[6];
  if (d00 == 0.0 && d10 == 0.0 && d01 == 0.0 && d11 == 0.0) return;
  const Bilinear D = bilinear(d00, d10, d01, d11);  // alpha + beta*y + gamma*z + eta*y*z
  const Bilinear G = bilinear(g[0], g[2], g[4], g[6]);
  const double al = D.c0, be = D.cu, ga = D.cv, et = D.cuv;
  const double p0 = G.c0, p1 = G.cu, p2 = G.cv, p3 = G.cuv;

  // Resultants of {g0 = 0, D = 0}: eliminating z gives a quadratic in y, eliminating y one in z.
  const double ay = p1 * et - be * p3, by = p0 * et + p1 * ga - al * p3 - be * p2, cy = p0 * ga - al * p2;
  const double az = p2 * et - ga * p3, bz = p0 * et + p2 * be - al * p3 - ga * p1, cz = p0 * be - al * p1;
  if ((ay == 0.0 && by == 0.0 && cy == 0.0) || (az == 0.0 && bz == 0.0 && cz == 0.0)) return;

  std::array<double, 2> ry{}, rz{};
  const int ny = solve_quadratic(ay, by, cy, ry);
  const int nz = solve_quadratic(az, bz, cz, rz);
  const double spread_y = ny == 2 ? std::abs(ry[0] - ry[1]) : 0.0;
  const double spread_z = nz == 2 ? std::abs(rz[0] - rz[1]) : 0.0;
  const bool use_y = ny > nz || (ny == nz && spread_y >= spread_z);

  // Common zeros inside the closed square (a hair of slack for roots computed on its boundary).
  constexpr double slack = 1e-12;
  constexpr double kResidual = 1e-8;  // relative to the largest corner magnitude of each function
  const double scale_g = std::max({std::abs(g[0]), std::abs(g[2]), std::abs(g[4]), std::abs(g[6])});
  const double scale_d = std::max({std::abs(d00), std::abs(d10), std::abs(d01), std::abs(d11)});
  std::array<Point2, 2> zeros{};
  int zero_count = 0;
  const int n = use_y ? ny : nz;
  for (int r = 0; r < n; ++r) {
    Point2 p;
    if (use_y) {
      p.y = ry[static_cast<std::size_t>(r)];
      const double dd = ga + et * p.y, dg = p2 + p3 * p.y;
      if (dd == 0.0 && dg == 0.0) continue;
      p.z = std::abs(dd) >= std::abs(dg) ? -(al + be * p.y) / dd : -(p0 + p1 * p.y) / dg;
    } else {
      p.z = rz[static_cast<std::size_t>(r)];
      const double dd = be + et * p.z, dg = p1 + p3 * p.z;
      if (dd == 0.0 && dg == 0.0) continue;
      p.y = std::abs(dd) >= std::abs(dg) ? -(al + ga * p.z) / dd : -(p0 + p2 * p.z) / dg;
    }
    if (!(p.y >= -slack && p.y <= 1.0 + slack && p.z >= -slack && p.z <= 1.0 + slack)) continue;
    p.y = std::clamp(p.y, 0.0, 1.0);
    p.z = std::clamp(p.z, 0.0, 1.0);
    // A resultant also vanishes where one equation degenerates along a whole line (its
    // coefficient of the eliminated variable and its constant both zero): such roots are not
    // common zeros. Keep only points where both functions vanish to rounding.
    if (std::abs(G(p.y, p.z)) > kResidual * scale_g || std::abs(D(p.y, p.z)) > kResidual * scale_d) continue;
    zeros[static_cast<std::size_t>(zero_count++)] = p;
  }

  // One sample of {D = 0}: joins the x = 0 and x = 1 face regions of the point's colour.
  // A value within rounding of the threshold is a tie, and ties are black (t⁻): this keeps the
  // midpoint of a double root (two coincident common zeros) from inventing a white join.
  auto sample = [&](Point2 p, bool forced_black) {
    const bool is_black = forced_black || G(p.y, p.z) >= -kResidual * scale_g;
    CornerSets& sets = is_black ? black : white;
    const int c0 = region_corner(g, 0, is_black, face_x0, p);
    const int c1 = region_corner(g, 1, is_black, face_x1, p);
    if (c0 >= 0 && c1 >= 0) sets.join(c0, c1);
  };
  // The point of {D = 0} between two of its points p, q on one monotone branch.
  auto midpoint = [&](Point2 p, Point2 q, bool& ok) {
    Point2 m;
    ok = true;
    if (std::abs(p.y - q.y) >= std::abs(p.z - q.z)) {
      m.y = 0.5 * (p.y + q.y);
      const double den = ga + et * m.y;
      if (den == 0.0) { ok = false; return m; }
      m.z = -(al + be * m.y) / den;
    } else {
      m.z = 0.5 * (p.z + q.z);
      const double den = be + et * m.z;
      if (den == 0.0) { ok = false; return m; }
      m.y = -(al + ga * m.z) / den;
    }
    return m;
  };

  for (int r = 0; r < zero_count; ++r) sample(zeros[static_cast<std::size_t>(r)], true);

  const bool crossing_lines = et != 0.0 && al * et == be * ga;
  if (crossing_lines) {
    // {D = 0} is the pair of lines y = yc and z = zc. Events on each line: its common zeros and
    // the crossing point; sample the crossing and between consecutive events.
    const Point2 c{-ga / et, -be / et};
    const bool c_inside = c.y >= 0.0 && c.y <= 1.0 && c.z >= 0.0 && c.z <= 1.0;
    if (c_inside) sample(c, false);
    for (int line = 0; line < 2; ++line) {  // 0: y = yc (along z), 1: z = zc (along y)
      std::array<double, 3> params{};
      int count = 0;
      for (int r = 0; r < zero_count; ++r) {
        const Point2 p = zeros[static_cast<std::size_t>(r)];
        const bool on_vertical = std::abs(p.y - c.y) <= std::abs(p.z - c.z);
        if (on_vertical == (line == 0)) params[static_cast<std::size_t>(count++)] = line == 0 ? p.z : p.y;
      }
      if (c_inside) params[static_cast<std::size_t>(count++)] = line == 0 ? c.z : c.y;
      verify_detail::sort_small(params.data(), count);
      for (int e = 0; e + 1 < count; ++e) {
        const double mid = 0.5 * (params[static_cast<std::size_t>(e)] + params[static_cast<std::size_t>(e + 1)]);
        sample(line == 0 ? Point2{c.y, mid} : Point2{mid, c.z}, false);
      }
    }
    return;
  }
  if (zero_count < 2) return;
  // Same branch? A line (eta == 0) has one; a hyperbola's branches lie on either side of its
  // asymptotes: (gamma + eta*y)(beta + eta*z) = beta*gamma - alpha*eta on the curve.
  const Point2 p = zeros[0], q = zeros[1];
  bool same_branch = true;
  if (et != 0.0) {
    const double k = be * ga - al * et;
    auto branch = [&](Point2 s) {
      const double s1 = ga + et * s.y, s2 = be + et * s.z;
      return std::abs(s1) >= std::abs(s2) ? (s1 > 0.0) : ((s2 > 0.0) == (k > 0.0));
    };
    same_branch = branch(p) == branch(q);
  }
  if (!same_branch) return;
  bool ok = false;
  const Point2 m = midpoint(p, q, ok);
  if (ok) sample(m, false);
}

}  // namespace

namespace verify_detail {

std::array<std::uint8_t, 8> canonical_labels(const std::array<std::uint8_t, 8>& labels) {
  std::array<std::uint8_t, 8> out{};
  std::uint8_t next = 0;
  for (std::size_t i = 0; i < 8; ++i) {
    std::size_t first = i;
    for (std::size_t j = 0; j < i; ++j)
      if (labels[j] == labels[i]) {
        first = j;
        break;
      }
    out[i] = first == i ? next++ : out[first];
  }
  return out;
}

}  // namespace verify_detail

CellTopology analyze_cell(const std::array<double, 8>& values, double iso) {
  std::array<double, 8> g{};
  for (std::size_t n = 0; n < 8; ++n) g[n] = values[n] - iso;

  CornerSets black, white;
  std::array<FaceSplit, 6> split{};
  for (std::size_t f = 0; f < 6; ++f) split[f] = join_on_face(g, kFaces[f], black, white);

  auto count_regions = [&](CornerSets& sets, bool want_black) {
    int regions = 0;
    for (int n = 0; n < 8; ++n)
      if ((g[static_cast<std::size_t>(n)] >= 0.0) == want_black && sets.find(n) == n) ++regions;
    return regions;
  };
  const int surface_regions = count_regions(black, true) + count_regions(white, false);

  join_through_interior(values, g, split[0], split[1], black, white);
  const int cell_regions = count_regions(black, true) + count_regions(white, false);

  CellTopology t;
  t.loops = surface_regions - 1;
  t.components = cell_regions - 1;
  t.euler = 2 * t.components - t.loops;
  std::array<std::uint8_t, 8> roots{};
  for (int n = 0; n < 8; ++n) {
    const bool b = g[static_cast<std::size_t>(n)] >= 0.0;
    // Black and white roots are distinct corners, so one label space serves both colours.
    roots[static_cast<std::size_t>(n)] = static_cast<std::uint8_t>(b ? black.find(n) : white.find(n));
  }
  t.corner_region = verify_detail::canonical_labels(roots);
  return t;
}

}  // namespace saddle

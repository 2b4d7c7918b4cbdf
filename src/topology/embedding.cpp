// The only translation unit that includes CGAL (see embedding.hpp).
#include "topology/embedding.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include <algorithm>
#include <bit>
#include <cmath>

namespace saddle::topology {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P = K::Point_3;

// float -> double is exact, so the predicates see the written positions exactly.
P point(const Vec3f& v) { return P(double(v[0]), double(v[1]), double(v[2])); }

// A segment meets a triangle (either may be degenerate: a degenerate triangle is treated as
// the segments of its sides, so that a collapsed triangle still counts where it touches).
bool seg_tri(const P& s0, const P& s1, const P& a, const P& b, const P& c) {
  if (s0 == s1) {
    if (CGAL::collinear(a, b, c))
      return K::Segment_3(a, b).has_on(s0) || K::Segment_3(b, c).has_on(s0) || K::Segment_3(a, c).has_on(s0);
    return K::Triangle_3(a, b, c).has_on(s0);
  }
  const K::Segment_3 s(s0, s1);
  if (CGAL::collinear(a, b, c)) {
    const P* v[3] = {&a, &b, &c};
    for (int i = 0; i < 3; ++i) {
      const P& p = *v[i];
      const P& q = *v[(i + 1) % 3];
      if (p == q) {
        if (s.has_on(p)) return true;
      } else if (CGAL::do_intersect(s, K::Segment_3(p, q))) {
        return true;
      }
    }
    return false;
  }
  return CGAL::do_intersect(s, K::Triangle_3(a, b, c));
}

// The sign of an orientation determinant `det` computed in double from float input, when
// Shewchuk's static error bound for orient3d certifies it against the determinant's
// `permanent` (the same sum with every product taken in absolute value); 0 when it cannot.
// Far from underflow the bound is rigorous; near it, the sign is left to the exact test.
int certified_sign(double det, double permanent) {
  constexpr double eps = 0x1p-53;
  constexpr double bound = (7.0 + 56.0 * eps) * eps;
  if (!(permanent > 0x1p-900)) return 0;
  if (det > bound * permanent) return 1;
  if (-det > bound * permanent) return -1;
  return 0;
}

// Sign of the orientation determinant of (a, b, c, d) when plain double arithmetic
// certifies it (Shewchuk's static error bound for orient3d, on double input: float positions
// convert exactly), 0 when it cannot: the caller then asks the exact predicates. Most pairs of
// a cell are decided here, an order of magnitude faster than the interval filter.
int certain_orientation(const Vec3f& a, const Vec3f& b, const Vec3f& c, const Vec3f& d) {
  const double adx = double(a[0]) - d[0], bdx = double(b[0]) - d[0], cdx = double(c[0]) - d[0];
  const double ady = double(a[1]) - d[1], bdy = double(b[1]) - d[1], cdy = double(c[1]) - d[1];
  const double adz = double(a[2]) - d[2], bdz = double(b[2]) - d[2], cdz = double(c[2]) - d[2];
  const double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy, cdxady = cdx * ady, adxcdy = adx * cdy;
  const double adxbdy = adx * bdy, bdxady = bdx * ady;
  const double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
  const double permanent = (std::abs(bdxcdy) + std::abs(cdxbdy)) * std::abs(adz) +
                           (std::abs(cdxady) + std::abs(adxcdy)) * std::abs(bdz) +
                           (std::abs(adxbdy) + std::abs(bdxady)) * std::abs(cdz);
  return certified_sign(det, permanent);
}

// True when the vertices of `q` other than those shared with `p` lie certainly, strictly on
// one side of the plane of `p`: the triangles then meet at most in their shared vertices.
template <class Id>
bool certainly_separated(const Vec3f* pos, const std::array<Id, 3>& p, const std::array<Id, 3>& q) {
  int side = 0;
  for (const Id v : q) {
    if (v == p[0] || v == p[1] || v == p[2]) continue;
    const int o = certain_orientation(pos[p[0]], pos[p[1]], pos[p[2]], pos[v]);
    if (o == 0 || (side != 0 && o != side)) return false;
    side = o;
  }
  return side != 0;
}

template <class Id>
bool intersect(const Vec3f* pos, const std::array<Id, 3>& ta, const std::array<Id, 3>& tb) {
  int shared = 0;
  int ia[3] = {-1, -1, -1};  // position in tb of each vertex of ta, or -1
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (ta[static_cast<std::size_t>(i)] == tb[static_cast<std::size_t>(j)]) {
        ia[i] = j;
        ++shared;
      }
  if (shared < 2 && (certainly_separated(pos, ta, tb) || certainly_separated(pos, tb, ta))) return false;
  if (shared == 2) {
    // Two triangles on a common edge that are certainly not coplanar meet only in it.
    Id x = ta[0], y = tb[0];
    for (int i = 0; i < 3; ++i) {
      if (ia[i] < 0) x = ta[static_cast<std::size_t>(i)];
      const Id w = tb[static_cast<std::size_t>(i)];
      if (w != ta[0] && w != ta[1] && w != ta[2]) y = w;
    }
    if (certain_orientation(pos[ta[0]], pos[ta[1]], pos[ta[2]], pos[y]) != 0 && x != y) return false;
  }
  const P a[3] = {point(pos[ta[0]]), point(pos[ta[1]]), point(pos[ta[2]])};
  const P b[3] = {point(pos[tb[0]]), point(pos[tb[1]]), point(pos[tb[2]])};
  if (shared == 3) return true;
  if (shared == 2) {
    // Common edge (v, w), apexes x (of a) and y (of b): they overlap beyond the edge only when
    // coplanar with the apexes on the same side of the edge's line.
    int i_other = 0;
    while (ia[i_other] >= 0) ++i_other;
    bool in_a[3] = {false, false, false};
    for (int i = 0; i < 3; ++i)
      if (ia[i] >= 0) in_a[ia[i]] = true;
    int j_other = 0;
    while (in_a[j_other]) ++j_other;
    const P& v = a[(i_other + 1) % 3];
    const P& w = a[(i_other + 2) % 3];
    const P& x = a[i_other];
    const P& y = b[j_other];
    // A collapsed triangle on a common edge is a defect in itself: report it.
    if (CGAL::collinear(v, w, x) || CGAL::collinear(v, w, y)) return true;
    if (!CGAL::coplanar(v, w, x, y)) return false;
    return CGAL::coplanar_orientation(v, w, x, y) == CGAL::POSITIVE;
  }
  if (shared == 1) {
    // Common vertex: the triangles meet beyond it iff the side opposite to it in one of them
    // meets the other (the intersection, a convex set through the common vertex, leaves it
    // along a segment that ends on such a side).
    int i = 0;
    while (ia[i] < 0) ++i;
    const int j = ia[i];
    const P& a1 = a[(i + 1) % 3];
    const P& a2 = a[(i + 2) % 3];
    const P& b1 = b[(j + 1) % 3];
    const P& b2 = b[(j + 2) % 3];
    return seg_tri(a1, a2, b[0], b[1], b[2]) || seg_tri(b1, b2, a[0], a[1], a[2]);
  }
  const bool da = CGAL::collinear(a[0], a[1], a[2]), db = CGAL::collinear(b[0], b[1], b[2]);
  if (!da && !db) return CGAL::do_intersect(K::Triangle_3(a[0], a[1], a[2]), K::Triangle_3(b[0], b[1], b[2]));
  const P* t = da ? b : a;
  const P* d = da ? a : b;
  for (int k = 0; k < 3; ++k)
    if (seg_tri(d[k], d[(k + 1) % 3], t[0], t[1], t[2])) return true;
  return false;
}

}  // namespace

bool triangles_intersect(const Vec3f* positions, const LocalTri& a, const LocalTri& b) {
  return intersect(positions, a, b);
}
bool triangles_intersect(const Vec3f* positions, const Triangle& a, const Triangle& b) {
  return intersect(positions, a, b);
}

namespace {

// Sign of the orientation of q against the filter's triangle when the static bound certifies
// it, 0 when it cannot (as certain_orientation). The determinant is expanded along the query
// point's differences, (q - a) . minors of (b - a, c - a): Shewchuk's expression for the
// transposed matrix of differences with its columns rotated (an even permutation), the same
// nine rounded differences, products, minors and sums, so the same static bound holds.
int certain_side(const TriangleFilter& f, const Vec3f& q) {
  const double dx = double(q[0]) - f.a[0], dy = double(q[1]) - f.a[1], dz = double(q[2]) - f.a[2];
  const double det = dx * f.m[0] + dy * f.m[1] + dz * f.m[2];
  const double permanent = f.pm[0] * std::abs(dx) + f.pm[1] * std::abs(dy) + f.pm[2] * std::abs(dz);
  return certified_sign(det, permanent);
}

// Does segment (p, q) certainly miss triangle t? sp and sq are the certain sides of p and q
// against t's plane (certain_side; 0 when uncertain). Ends strictly on one side: it misses.
// Ends strictly on both sides: it crosses the plane at one point, which lies in the closed
// triangle iff the line's orientations against t's three edges share a sign; two of them
// certainly of opposite signs put it outside.
bool segment_misses(const Vec3f* pos, int sp, int sq, const Vec3f& p, const Vec3f& q, const LocalTri& t) {
  if (sp == 0 || sq == 0) return false;
  if (sp == sq) return true;
  bool positive = false, negative = false;
  for (std::size_t k = 0; k < 3; ++k) {
    const int o = certain_orientation(p, q, pos[t[k]], pos[t[(k + 1) % 3]]);
    positive |= o > 0;
    negative |= o < 0;
    if (positive && negative) return true;
  }
  return false;
}

}  // namespace

TriangleFilter triangle_filter(const Vec3f* pos, const LocalTri& t) {
  TriangleFilter f;
  f.box = box_of(pos[t[0]], pos[t[1]], pos[t[2]]);
  double u[3], v[3];
  for (std::size_t k = 0; k < 3; ++k) {
    f.a[k] = double(pos[t[0]][k]);
    u[k] = double(pos[t[1]][k]) - f.a[k];
    v[k] = double(pos[t[2]][k]) - f.a[k];
  }
  const double yz = u[1] * v[2], zy = v[1] * u[2];
  const double zx = u[2] * v[0], xz = v[2] * u[0];
  const double xy = u[0] * v[1], yx = v[0] * u[1];
  f.m[0] = yz - zy;
  f.m[1] = zx - xz;
  f.m[2] = xy - yx;
  f.pm[0] = std::abs(yz) + std::abs(zy);
  f.pm[1] = std::abs(zx) + std::abs(xz);
  f.pm[2] = std::abs(xy) + std::abs(yx);
  const bool plain = t[0] < 32 && t[1] < 32 && t[2] < 32 && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
  f.mask = plain ? (1u << t[0]) | (1u << t[1]) | (1u << t[2]) : 0u;
  return f;
}

bool certainly_apart(const Vec3f* pos, const LocalTri& a, const TriangleFilter& fa, const LocalTri& b,
                     const TriangleFilter& fb) {
  if (fa.mask == 0 || fb.mask == 0) return false;
  // Corners of b among a's (no popcount: the portable x86-64 target calls libgcc for it).
  const unsigned in0 = (fa.mask >> b[0]) & 1u, in1 = (fa.mask >> b[1]) & 1u, in2 = (fa.mask >> b[2]) & 1u;
  const unsigned shared = in0 + in1 + in2;
  if (shared == 2) {
    const std::uint8_t y = !in0 ? b[0] : !in1 ? b[1] : b[2];
    return certain_side(fa, pos[y]) != 0;
  }
  if (shared == 3) return false;
  // Certain sides of each triangle's corners against the other's plane (common corners: 0,
  // unused). All the unshared corners of one strictly on one side: apart.
  int side_a[3] = {0, 0, 0}, side_b[3] = {0, 0, 0};
  auto one_side = [](const int* sides, const LocalTri& t, std::uint32_t other_mask) {
    int side = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      if ((other_mask >> t[k]) & 1u) continue;
      if (sides[k] == 0 || (side != 0 && sides[k] != side)) return false;
      side = sides[k];
    }
    return side != 0;
  };
  for (std::size_t k = 0; k < 3; ++k)
    if (!((fa.mask >> b[k]) & 1u)) side_b[k] = certain_side(fa, pos[b[k]]);
  if (one_side(side_b, b, fa.mask)) return true;
  for (std::size_t k = 0; k < 3; ++k)
    if (!((fb.mask >> a[k]) & 1u)) side_a[k] = certain_side(fb, pos[a[k]]);
  if (one_side(side_a, a, fb.mask)) return true;
  // Closed triangles meet iff a side of one meets the other (their intersection is convex and
  // its extreme points lie on sides); with a common vertex v only the sides opposite to v can
  // meet the other triangle beyond v (intersect's own criterion). Each such side certainly
  // missing the other triangle certifies the pair.
  auto sides_miss = [&](const LocalTri& t, const int* sides, const LocalTri& other, std::uint32_t other_mask) {
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint8_t p = t[k], q = t[(k + 1) % 3];
      // With one common vertex, the sides through it end in the other triangle: not tested
      // (the criterion is the opposite side only).
      if (shared == 1 && (((other_mask >> p) & 1u) != 0 || ((other_mask >> q) & 1u) != 0)) continue;
      if (!segment_misses(pos, sides[k], sides[(k + 1) % 3], pos[p], pos[q], other)) return false;
    }
    return true;
  };
  return sides_miss(a, side_a, b, fb.mask) && sides_miss(b, side_b, a, fa.mask);
}

namespace {

// fan_certainly_embedded (closed) and open_fan_certainly_embedded: `n` triangles, and for an
// open fan n + 1 loop vertices v[0..n] and n wedges (v[k], v[k+1]); for a closed one n of each,
// the last wedge (v[n-1], v[0]).
bool fan_certified(const Vec3f* pos, const LocalTri* tris, std::size_t n, bool closed) {
  constexpr std::size_t kMaxFan = 32;
  if (n < (closed ? 3u : 1u) || n > kMaxFan) return false;
  // The shape: triangle k = (c, v[k+1], v[k]), the v distinct and other than c.
  const std::uint8_t c = tris[0][0];
  std::uint8_t v[kMaxFan + 1];
  if (c >= 64) return false;
  std::uint64_t seen = std::uint64_t{1} << c;
  for (std::size_t k = 0; k < n; ++k) {
    const LocalTri& t = tris[k];
    const bool chained = closed ? t[1] == tris[(k + 1) % n][2] : (k + 1 == n || t[1] == tris[k + 1][2]);
    if (t[0] != c || !chained || t[2] >= 64) return false;
    const std::uint64_t bit = std::uint64_t{1} << t[2];
    if (seen & bit) return false;
    seen |= bit;
    v[k] = t[2];
  }
  const std::size_t loop = closed ? n : n + 1;  // loop vertices
  if (!closed) {
    const std::uint8_t last = tris[n - 1][1];
    if (last >= 64 || (seen & (std::uint64_t{1} << last))) return false;
    v[n] = last;
  }
  // Project along the fan's normal (the sum of its wedges' cross products, as computed: any
  // direction is sound, this one is the likeliest to certify). Each wedge's cross product is
  // kept with its terms' magnitudes for the wedge's own test below.
  const Vec3f& pc = pos[c];
  double d[kMaxFan + 1][3];
  for (std::size_t k = 0; k < loop; ++k)
    for (std::size_t a = 0; a < 3; ++a) d[k][a] = double(pos[v[k]][a]) - pc[a];
  double cross[kMaxFan][3], magnitude[kMaxFan][3];
  double normal[3] = {0, 0, 0};
  auto minors = [](const double* p, const double* q, double* m, double* pm) {
    const double yz = p[1] * q[2], zy = p[2] * q[1], zx = p[2] * q[0], xz = p[0] * q[2], xy = p[0] * q[1],
                 yx = p[1] * q[0];
    m[0] = yz - zy;
    m[1] = zx - xz;
    m[2] = xy - yx;
    pm[0] = std::abs(yz) + std::abs(zy);
    pm[1] = std::abs(zx) + std::abs(xz);
    pm[2] = std::abs(xy) + std::abs(yx);
  };
  for (std::size_t k = 0; k < n; ++k) {
    minors(d[k], d[(k + 1) % loop], cross[k], magnitude[k]);
    for (std::size_t a = 0; a < 3; ++a) normal[a] += cross[k][a];
  }
  // Orientation of (c, p, q) seen along the normal: the sign of normal . ((p - c) x (q - c)),
  // Shewchuk's orient3d expression with the normal as its exact fourth column, so its static
  // bound holds.
  auto sign_of = [&](const double* m, const double* pm) {
    const double det = normal[0] * m[0] + normal[1] * m[1] + normal[2] * m[2];
    const double permanent = std::abs(normal[0]) * pm[0] + std::abs(normal[1]) * pm[1] + std::abs(normal[2]) * pm[2];
    return certified_sign(det, permanent);
  };
  auto turn_of = [&](std::size_t p, std::size_t q) {
    double m[3], pm[3];
    minors(d[p], d[q], m, pm);
    return sign_of(m, pm);
  };
  // Every wedge (c, v[k], v[k+1]) turns the same way, strictly: each projected triangle is
  // proper, its angle at c in (0, pi).
  const int turn = sign_of(cross[0], magnitude[0]);
  if (turn == 0) return false;
  for (std::size_t k = 1; k < n; ++k)
    if (sign_of(cross[k], magnitude[k]) != turn) return false;
  // They wind once: were the angles to add up to 2 pi m with m >= 2, the direction of v[0] would
  // lie in a closed wedge k in [1, n - 2], and wedges 1 and n - 2 cannot hold it (v[0] is on the
  // wrong side of their spoke to v[1], v[n-1], by wedges 0 and n - 1). Wedge k holds it iff
  // orient(c, v[k], v[0]) and orient(c, v[0], v[k+1]) are both of `turn`'s sign or zero.
  // Open: the angles add up to less than 2 pi unless the direction of v[0] lies in a closed
  // wedge k in [2, n - 1] (wedges 0 and 1 end before 2 pi, each angle being below pi).
  const std::size_t end = closed ? n - 2 : n;
  for (std::size_t k = 2; k < end; ++k) {
    const bool outside = turn_of(k, 0) == -turn || turn_of(0, k + 1) == -turn;
    if (!outside) return false;
  }
  return true;
}

}  // namespace

bool fan_certainly_embedded(const Vec3f* pos, const LocalTri* tris, std::size_t n) {
  return fan_certified(pos, tris, n, true);
}

bool open_fan_certainly_embedded(const Vec3f* pos, const LocalTri* tris, std::size_t n) {
  return fan_certified(pos, tris, n, false);
}

std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, std::size_t count, std::size_t limit) {
  return intersecting_pairs(positions, tris, nullptr, count, limit);
}

std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, const std::uint8_t* group,
                               std::size_t count, std::size_t limit) {
  return intersecting_pairs(positions, tris, group, nullptr, count, limit);
}

std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, const std::uint8_t* group,
                               const std::uint16_t* apart, std::size_t count, std::size_t limit) {
  std::size_t pairs = 0;
  constexpr std::size_t kFiltered = 64;
  if (count > kFiltered) {
    for (std::size_t i = 0; i < count; ++i)
      for (std::size_t j = i + 1; j < count; ++j)
        if (intersect(positions, tris[i], tris[j]) && ++pairs >= limit) return pairs;
    return pairs;
  }
  // The pairs to test, as masks: per triangle i, the later triangles j that are neither in its
  // certified group nor known apart from it. Often none are left, or few triangles have any.
  std::uint64_t need[kFiltered];
  {
    std::uint8_t ids[kFiltered];
    std::uint64_t members[kFiltered];
    std::size_t slot[kFiltered], groups = 0;
    if (group)
      for (std::size_t i = 0; i < count; ++i) {
        if (group[i] == 0) continue;
        std::size_t k = 0;
        while (k < groups && ids[k] != group[i]) ++k;
        if (k == groups) {
          ids[groups] = group[i];
          members[groups++] = 0;
        }
        members[k] |= std::uint64_t{1} << i;
        slot[i] = k;
      }
    const std::uint64_t all = count == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << count) - 1;
    for (std::size_t i = 0; i < count; ++i) {
      std::uint64_t later = all & ~((std::uint64_t{2} << i) - 1);
      if (group && group[i] != 0) later &= ~members[slot[i]];
      if (apart) later &= ~std::uint64_t{apart[i]};  // bits 0..15 only
      need[i] = later;
    }
  }
  std::uint64_t involved = 0;
  for (std::size_t i = 0; i < count; ++i)
    if (need[i]) involved |= need[i] | std::uint64_t{1} << i;
  if (involved == 0) return 0;
  // Boxes first; a triangle's plane only once one of its pairs gets past the boxes (many
  // never do).
  TriangleFilter filters[kFiltered];
  std::uint64_t planes = 0;  // bit i: filters[i] complete
  for (std::uint64_t m = involved; m; m &= m - 1) {
    const auto i = static_cast<std::size_t>(std::countr_zero(m));
    filters[i].box = box_of(positions[tris[i][0]], positions[tris[i][1]], positions[tris[i][2]]);
  }
  auto filter = [&](std::size_t i) -> const TriangleFilter& {
    if (!((planes >> i) & 1u)) {
      filters[i] = triangle_filter(positions, tris[i]);
      planes |= std::uint64_t{1} << i;
    }
    return filters[i];
  };
  for (std::size_t i = 0; i < count; ++i)
    for (std::uint64_t m = need[i]; m; m &= m - 1) {
      const auto j = static_cast<std::size_t>(std::countr_zero(m));
      if (!boxes_overlap(filters[i].box, filters[j].box)) continue;
      if (certainly_apart(positions, tris[i], filter(i), tris[j], filter(j))) continue;
      if (intersect(positions, tris[i], tris[j]) && ++pairs >= limit) return pairs;
    }
  return pairs;
}

bool apart_margin_holds(const double* offset, const double* scale, const std::int64_t* extent) {
  // Per axis, the written coordinate float(o + x s) differs from the exact o + x s by at most
  // 2^-23 (|o| + |s| X) + 2^-140 for x in [0, X]: the double product and sum err by 2^-53 of
  // their magnitudes each, the conversion to float by 2^-24 of its result (2^-150 below the
  // normal range). In index units that is that bound divided by |s|; a direction with
  // coefficients in {-1, 0, 1} adds at most the three. The test keeps a factor 2 to the
  // half-gap 1/512, so the rounding of this sum itself cannot matter.
  double along = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double o = std::abs(offset[a]), s = std::abs(scale[a]), x = static_cast<double>(extent[a]);
    if (!std::isfinite(o) || !std::isfinite(s) || !(s > 0.0) || !(x >= 0.0)) return false;
    along += (0x1p-23 * (o + s * x) + 0x1p-140) / s;
  }
  return along <= 1.0 / 1024.0;
}

}  // namespace saddle::topology

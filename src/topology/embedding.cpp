// The only translation unit that includes CGAL (see embedding.hpp).
#include "topology/embedding.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include <algorithm>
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
  constexpr double eps = 0x1p-53;
  constexpr double bound = (7.0 + 56.0 * eps) * eps;
  // Far from underflow the bound is rigorous; near it, leave the sign to the exact test.
  if (!(permanent > 0x1p-900)) return 0;
  if (det > bound * permanent) return 1;
  if (-det > bound * permanent) return -1;
  return 0;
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

Box box_of(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  Box r;
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    r.lo[i] = std::min({a[k], b[k], c[k]});
    r.hi[i] = std::max({a[k], b[k], c[k]});
  }
  return r;
}

bool triangles_intersect(const Vec3f* positions, const LocalTri& a, const LocalTri& b) {
  return intersect(positions, a, b);
}
bool triangles_intersect(const Vec3f* positions, const Triangle& a, const Triangle& b) {
  return intersect(positions, a, b);
}

std::size_t intersecting_pairs(const Vec3f* positions, const LocalTri* tris, std::size_t count, std::size_t limit) {
  std::size_t pairs = 0;
  Box boxes[64];
  const bool boxed = count <= 64;
  if (boxed)
    for (std::size_t i = 0; i < count; ++i)
      boxes[i] = box_of(positions[tris[i][0]], positions[tris[i][1]], positions[tris[i][2]]);
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t j = i + 1; j < count; ++j) {
      if (boxed && !boxes_overlap(boxes[i], boxes[j])) continue;
      if (intersect(positions, tris[i], tris[j]) && ++pairs >= limit) return pairs;
    }
  return pairs;
}

}  // namespace saddle::topology

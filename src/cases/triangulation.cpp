// Generates the case tables (see triangulation.hpp for the derivation).
//
// Follows Natarajan 1991 (Propositions 1-3) for the decisions, Chernyaev's MC33 (1995) for
// the list of configurations it must reproduce (checked by tests, not used here), and the
// orientation convention of docs/algorithms.md: triangles face from black toward white.
#include "cases/triangulation.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <functional>
#include <limits>
#include <mutex>
#include <utility>

#include "cases/cube.hpp"

namespace saddle::cases {
namespace {

using cube::kFaceTable;

struct UnionFind {
  std::array<int, 8> parent{0, 1, 2, 3, 4, 5, 6, 7};
  int find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

bool is_black(unsigned mask, int c) { return (mask >> c) & 1u; }

// Nominal vertex positions (edge midpoints) used only to choose among combinatorially
// equivalent triangulations; the tables must not depend on values.
// Local ids >= kInterior name interior vertices; their nominal position is the centroid of
// their mask's edge midpoints (the masks of the configuration being built).
thread_local const std::vector<std::uint16_t>* g_interior = nullptr;

std::array<double, 3> edge_midpoint(int e) {
  const auto c = cube::edge_corners(e);
  const auto p = cube::corner_position(c[0]), q = cube::corner_position(c[1]);
  return {0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])};
}
std::array<double, 3> midpoint(int v) {
  if (v < kInterior) return edge_midpoint(v);
  const std::uint16_t mask = (*g_interior)[static_cast<std::size_t>(v - kInterior)];
  std::array<double, 3> p{0, 0, 0};
  int n = 0;
  for (int e = 0; e < 12; ++e)
    if ((mask >> e) & 1u) {
      const auto q = edge_midpoint(e);
      for (int a = 0; a < 3; ++a) p[static_cast<std::size_t>(a)] += q[static_cast<std::size_t>(a)];
      ++n;
    }
  for (auto& c : p) c /= n;
  return p;
}
double dist2(int e0, int e1) {
  const auto a = midpoint(e0), b = midpoint(e1);
  return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]);
}
// Two vertices on one face that are not joined by a contour segment: an edge between them
// would lie in the face, where the neighbouring cell may use the same edge (a non-manifold
// edge) or overlap it. Triangulations use no such chord.
bool chord(int a, int b) { return a < kInterior && b < kInterior && cube::edges_share_face(a, b); }

using Tri = std::array<std::uint8_t, 3>;
Tri tri(int a, int b, int c) {
  return {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b), static_cast<std::uint8_t>(c)};
}

// Loop vertices are in loop order (black on the left seen from outside); a triangle
// (v0, v[k+1], v[k]) then faces from black toward white.
bool triangulate_disc(const std::vector<int>& v, std::vector<Tri>& out, std::vector<std::uint16_t>& interior) {
  const int n = static_cast<int>(v.size());
  auto at = [&](int i) { return v[static_cast<std::size_t>(((i % n) + n) % n)]; };
  if (n == 3) {
    out.push_back(tri(v[0], v[2], v[1]));
    return true;
  }
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  if (n <= 6) {
    for (int a = 0; a < n; ++a) {
      bool ok = true;
      double score = 0;
      for (int k = 2; k + 1 < n && ok; ++k) ok = !chord(at(a), at(a + k));
      for (int k = 2; k + 1 < n; ++k) score += dist2(at(a), at(a + k));
      if (ok && score < best_score - 1e-12) {
        best = a;
        best_score = score;
      }
    }
  }
  if (best >= 0) {
    for (int k = 1; k + 1 < n; ++k) out.push_back(tri(at(best), at(best + k + 1), at(best + k)));
    return true;
  }
  // A centre vertex: needed by MC33's 6.2, 7.3, 10.2, 12.2, 12.3, 13.3, 13.4, and the fallback
  // whenever every fan would need a chord of a face.
  if (interior.size() >= kMaxInterior) return false;
  const int c = kInterior + static_cast<int>(interior.size());
  std::uint16_t mask = 0;
  for (int k = 0; k < n; ++k) {
    out.push_back(tri(c, at(k + 1), at(k)));
    mask = static_cast<std::uint16_t>(mask | (1u << at(k)));
  }
  interior.push_back(mask);
  return true;
}

// Zips an annulus between loops a and b. Loop a is walked forward, loop b backward; at state
// (i, j) the diagonal a[i]-b[j] is open; an a-step emits (a[i+1], a[i], b[j]) and a b-step
// (b[j], b[j-1], a[i]). Every interior diagonal is then used once in each direction. Among
// all starts and step orders whose diagonals are no face chords (at most 12 steps: an exhaustive search
// at table-build time), the one with the shortest diagonals wins.
bool zip(const std::vector<int>& a, const std::vector<int>& b, std::vector<Tri>& out) {
  const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
  auto A = [&](int i) { return a[static_cast<std::size_t>(((i % na) + na) % na)]; };
  auto B = [&](int j) { return b[static_cast<std::size_t>(((j % nb) + nb) % nb)]; };
  std::vector<Tri> best, path;
  double best_score = std::numeric_limits<double>::infinity();
  // A diagonal may be opened only once: walking all of one loop around a single vertex of
  // the other would reopen a diagonal and give its edge four triangles.
  std::vector<bool> open_before(static_cast<std::size_t>(na * nb), false);
  auto diag = [&](int i, int j) { return static_cast<std::size_t>((((i % na) + na) % na) * nb + (((j % nb) + nb) % nb)); };
  std::function<void(int, int, int, int, double)> search = [&](int i, int j, int sa, int sb, double score) {
    if (score >= best_score - 1e-12) return;
    if (sa == na && sb == nb) {
      best = path;
      best_score = score;
      return;
    }
    const bool last = sa + sb + 1 == na + nb;  // the last step closes onto the first diagonal
    if (sa < na && (last || (!chord(A(i + 1), B(j)) && !open_before[diag(i + 1, j)]))) {
      path.push_back(tri(A(i + 1), A(i), B(j)));
      open_before[diag(i + 1, j)] = true;
      search(i + 1, j, sa + 1, sb, score + dist2(A(i + 1), B(j)));
      if (!last) open_before[diag(i + 1, j)] = false;
      path.pop_back();
    }
    if (sb < nb && (last || (!chord(A(i), B(j - 1)) && !open_before[diag(i, j - 1)]))) {
      path.push_back(tri(B(j), B(j - 1), A(i)));
      open_before[diag(i, j - 1)] = true;
      search(i, j - 1, sa, sb + 1, score + dist2(A(i), B(j - 1)));
      if (!last) open_before[diag(i, j - 1)] = false;
      path.pop_back();
    }
  };
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (!chord(A(i), B(j))) {
        std::fill(open_before.begin(), open_before.end(), false);
        open_before[diag(i, j)] = true;
        search(i, j, 0, 0, dist2(A(i), B(j)));
      }
  if (best.empty()) return false;
  out.insert(out.end(), best.begin(), best.end());
  return true;
}

bool triangulate_tube(const std::vector<int>& a0, const std::vector<int>& b0, std::vector<Tri>& out,
                      std::vector<std::uint16_t>& interior) {
  if (zip(a0, b0, out)) return true;
  // A ring of interior vertices, one per vertex of the shorter loop, each halfway between
  // that vertex and the nearest vertex of the other loop. Ring ids are interior vertices, so
  // no edge to them is a chord.
  const bool swap = a0.size() > b0.size();
  const std::vector<int>& a = swap ? b0 : a0;
  const std::vector<int>& b = swap ? a0 : b0;
  const int n = static_cast<int>(a.size());
  if (interior.size() + a.size() > kMaxInterior) return false;
  std::vector<int> ring_forward;  // ring vertex of a[k], in a's order
  for (int k = 0; k < n; ++k) {
    int nearest = b[0];
    for (int e : b)
      if (dist2(a[static_cast<std::size_t>(k)], e) < dist2(a[static_cast<std::size_t>(k)], nearest) - 1e-12) nearest = e;
    ring_forward.push_back(kInterior + static_cast<int>(interior.size()));
    interior.push_back(static_cast<std::uint16_t>((1u << a[static_cast<std::size_t>(k)]) | (1u << nearest)));
  }
  // zip(a, ring) walks the ring backward, so it gets the ring in reverse order;
  // zip(ring, b) walks it forward.
  std::vector<int> ring_backward(ring_forward.rbegin(), ring_forward.rend());
  std::rotate(ring_backward.begin(), ring_backward.end() - 1, ring_backward.end());
  std::vector<Tri> tris;
  // Orientation: a tube zipped as (a, b) and as (b, a) faces the same way, so the swap of the
  // two loops needs no care.
  if (!zip(a, ring_backward, tris) || !zip(ring_forward, b, tris)) return false;
  out.insert(out.end(), tris.begin(), tris.end());
  return true;
}

}  // namespace

Analysis analyse(unsigned black_mask, unsigned face_join_black, unsigned interior, bool triangulate) {
  Analysis r;
  // 1. Oriented contour segments on the faces: next[e] is the edge that follows e in its loop.
  std::array<int, 12> next;
  next.fill(-1);
  auto add_segment = [&](const cube::Face& f, int i, int j) {
    // Corners in the counter-clockwise arc from edge i to edge j lie on the right of the
    // segment i -> j; the arc starts with corner ccw[i+1]. Black goes on the left.
    const int ei = f.ccw_edges[static_cast<std::size_t>(i)], ej = f.ccw_edges[static_cast<std::size_t>(j)];
    if (!is_black(black_mask, f.ccw[static_cast<std::size_t>((i + 1) % 4)]))
      next[static_cast<std::size_t>(ei)] = ej;
    else
      next[static_cast<std::size_t>(ej)] = ei;
  };
  for (int fi = 0; fi < 6; ++fi) {
    const auto& f = kFaceTable[static_cast<std::size_t>(fi)];
    int crossed[4], n = 0;
    for (int i = 0; i < 4; ++i)
      if (cube::edge_crossed(black_mask, f.ccw_edges[static_cast<std::size_t>(i)])) crossed[n++] = i;
    if (n == 2) {
      add_segment(f, crossed[0], crossed[1]);
    } else if (n == 4) {
      // Ambiguous: cut off the corners of the colour that is not joined. Corner ccw[k] lies
      // between edges k-1 and k.
      const bool join_black = (face_join_black >> fi) & 1u;
      for (int k = 0; k < 4; ++k) {
        const bool black = is_black(black_mask, f.ccw[static_cast<std::size_t>(k)]);
        if (black != join_black) add_segment(f, (k + 3) % 4, k);
      }
    }
  }
  // Loops: cycles of `next`, started from the smallest unvisited crossed edge.
  std::array<bool, 12> seen{};
  for (int e = 0; e < 12; ++e) {
    if (!cube::edge_crossed(black_mask, e) || seen[static_cast<std::size_t>(e)]) continue;
    std::vector<int> loop;
    int cur = e;
    while (cur >= 0 && !seen[static_cast<std::size_t>(cur)]) {
      seen[static_cast<std::size_t>(cur)] = true;
      loop.push_back(cur);
      cur = next[static_cast<std::size_t>(cur)];
    }
    if (cur != e) return r;  // not a closed cycle: cannot happen for a consistent colouring
    r.loops.push_back(std::move(loop));
  }

  // 2. Regions. Black: Proposition 1 along cube edges, Proposition 2 across faces, interior.
  UnionFind black, white;
  for (int e = 0; e < 12; ++e) {
    const auto c = cube::edge_corners(e);
    const bool b0 = is_black(black_mask, c[0]), b1 = is_black(black_mask, c[1]);
    if (b0 && b1) black.unite(c[0], c[1]);
    if (!b0 && !b1) white.unite(c[0], c[1]);
  }
  for (int fi = 0; fi < 6; ++fi) {
    if (!cube::face_ambiguous(black_mask, fi)) continue;
    const auto& c = kFaceTable[static_cast<std::size_t>(fi)].corners;
    const bool ac_black = is_black(black_mask, c[0]);
    const bool join_black = (face_join_black >> fi) & 1u;
    const int p = join_black == ac_black ? c[0] : c[1], q = join_black == ac_black ? c[2] : c[3];
    if (join_black) black.unite(p, q); else white.unite(p, q);
  }
  // Interior: x-edge q has corners 2q and 2q+1.
  auto corner_of = [&](int q, bool want_black) {
    for (int c = 2 * q; c <= 2 * q + 1; ++c)
      if (is_black(black_mask, c) == want_black) return c;
    return -1;
  };
  const std::array<std::array<int, 2>, 2> diagonals{{{0, 3}, {1, 2}}};
  for (int d = 0; d < 2; ++d) {
    const int q0 = diagonals[static_cast<std::size_t>(d)][0], q1 = diagonals[static_cast<std::size_t>(d)][1];
    if ((interior >> d) & 1u) {
      const int a = corner_of(q0, true), b = corner_of(q1, true);
      if (a >= 0 && b >= 0) black.unite(a, b);
    }
    if ((interior >> (2 + d)) & 1u) {
      const int a = corner_of(q0, false), b = corner_of(q1, false);
      if (a >= 0 && b >= 0) white.unite(a, b);
    }
  }
  // Number the regions: black first, then white, in order of their smallest corner.
  std::array<int, 8> label;
  label.fill(-1);
  int nb = 0, nw = 0;
  for (int c = 0; c < 8; ++c)
    if (is_black(black_mask, c) && label[static_cast<std::size_t>(black.find(c))] < 0) label[static_cast<std::size_t>(black.find(c))] = nb++;
  std::array<int, 8> wlabel;
  wlabel.fill(-1);
  for (int c = 0; c < 8; ++c)
    if (!is_black(black_mask, c) && wlabel[static_cast<std::size_t>(white.find(c))] < 0) wlabel[static_cast<std::size_t>(white.find(c))] = nw++;
  for (int c = 0; c < 8; ++c)
    r.corner_region[static_cast<std::size_t>(c)] = static_cast<std::uint8_t>(
        is_black(black_mask, c) ? label[static_cast<std::size_t>(black.find(c))]
                                : nb + wlabel[static_cast<std::size_t>(white.find(c))]);
  r.black_regions = nb;
  r.white_regions = nw;

  // 3. Components: loops grouped by the pair of regions they separate.
  std::vector<std::pair<int, int>> pair_of;
  for (const auto& loop : r.loops) {
    const auto c = cube::edge_corners(loop[0]);
    const int bc = is_black(black_mask, c[0]) ? c[0] : c[1], wc = bc == c[0] ? c[1] : c[0];
    const std::pair<int, int> p{r.corner_region[static_cast<std::size_t>(bc)], r.corner_region[static_cast<std::size_t>(wc)]};
    std::size_t k = 0;
    while (k < pair_of.size() && pair_of[k] != p) ++k;
    if (k == pair_of.size()) {
      pair_of.push_back(p);
      r.components.emplace_back();
    }
    r.components[k].push_back(static_cast<int>(&loop - r.loops.data()));
  }
  const int regions = nb + nw;
  if (!r.loops.empty()) {
    if (static_cast<int>(r.components.size()) != regions - 1) return r;
    UnionFind tree;  // regions <= 8
    for (const auto& p : pair_of) {
      if (tree.find(p.first) == tree.find(p.second)) return r;  // a cycle
      tree.unite(p.first, p.second);
    }
    for (const auto& comp : r.components)
      if (comp.size() > 2) return r;
  }

  // 4. Triangles.
  if (!triangulate) {
    r.valid = true;
    return r;
  }
  g_interior = &r.interior;
  for (const auto& comp : r.components) {
    const auto& first = r.loops[static_cast<std::size_t>(comp[0])];
    bool ok = comp.size() == 1 ? triangulate_disc(first, r.triangles, r.interior)
                               : triangulate_tube(first, r.loops[static_cast<std::size_t>(comp[1])], r.triangles, r.interior);
    if (!ok) return r;
  }
  r.valid = true;
  return r;
}

bool edge_triangles_apart(const std::array<std::uint8_t, 3>& a, const std::array<std::uint8_t, 3>& b) {
  // The vertices of a and b other than a common one (at most one), and the common one.
  std::uint8_t only_a[3], only_b[3];
  int na = 0, nb = 0, common = -1, shared = 0;
  for (const std::uint8_t v : a) {
    if (v >= cube::kEdges) return false;
    if (v == b[0] || v == b[1] || v == b[2]) {
      common = v;
      ++shared;
    } else {
      only_a[na++] = v;
    }
  }
  for (const std::uint8_t v : b) {
    if (v >= cube::kEdges) return false;
    if (v != a[0] && v != a[1] && v != a[2]) only_b[nb++] = v;
  }
  if (shared > 1 || na + shared != 3 || nb + shared != 3) return false;  // a common edge, or a repeated id
  // n . x, in units of 1/M (M = kEdgeMarginInverse), of the vertex on edge e at parameter
  // u in [1/M, 1 - 1/M]: M n . c0 + u M n_axis, so its range is M n . c0 plus the range of
  // {1, M - 1} n_axis.
  constexpr int M = kEdgeMarginInverse;
  struct Range {
    int lo, hi;
  };
  auto range = [](int e, const int* n) {
    const auto c0 = cube::corner_position(cube::edge_corners(e)[0]);
    const int base = M * (n[0] * c0[0] + n[1] * c0[1] + n[2] * c0[2]);
    const int m = n[cube::edge_axis(e)];
    return Range{base + std::min(m, (M - 1) * m), base + std::max(m, (M - 1) * m)};
  };
  for (int n0 = -1; n0 <= 1; ++n0)
    for (int n1 = -1; n1 <= 1; ++n1)
      for (int n2 = -1; n2 <= 1; ++n2) {
        const int n[3] = {n0, n1, n2};
        if (n0 == 0 && n1 == 0 && n2 == 0) continue;  // n and -n both tried: each order below
        int a_lo = std::numeric_limits<int>::max(), b_hi = std::numeric_limits<int>::min();
        for (int k = 0; k < na; ++k) a_lo = std::min(a_lo, range(only_a[k], n).lo);
        for (int k = 0; k < nb; ++k) b_hi = std::max(b_hi, range(only_b[k], n).hi);
        if (common < 0) {
          // Every vertex of b below every vertex of a, by at least one unit.
          if (b_hi < a_lo) return true;
        } else {
          // a's other vertices above the common one and b's below it, by a unit each.
          const Range c = range(common, n);
          if (c.hi < a_lo && b_hi < c.lo) return true;
        }
      }
  return false;
}

Analysis analyse_entry(unsigned black_mask, unsigned face_join_black, unsigned interior, bool triangulate) {
  Analysis a = analyse(black_mask, face_join_black, interior, triangulate);
  for (unsigned fallback : {interior & 3u, interior & 12u, 0u}) {
    if (a.valid) break;
    a = analyse(black_mask, face_join_black, fallback, triangulate);
  }
  return a;
}

TableData generate_tables() {
  TableData t;
  auto& info_ = t.info;
  auto& entries_ = t.entries;
  auto& pool_ = t.pool;
  auto& masks_ = t.masks;
  auto& mc_ = t.mc;
  auto& greedy_ = t.greedy;
  auto& fallbacks_ = t.fallbacks;
  auto store = [&](const Analysis& a) {
    Entry e;
    e.first = static_cast<std::uint32_t>(pool_.size() / 3);
    e.count = static_cast<std::uint8_t>(a.triangles.size());
    e.interior_count = static_cast<std::uint8_t>(a.interior.size());
    e.interior_first = static_cast<std::uint32_t>(masks_.size());
    // Nothing to check when every component is a corner triangle (a disc of three vertices
    // cuts off one corner, and two such corners are never adjacent; the corner tetrahedra of
    // two non-adjacent corners share at most a face diagonal that neither triangle reaches:
    // docs/algorithms.md, "Embedding").
    const bool corner_triangles_only =
        a.interior.empty() && std::all_of(a.components.begin(), a.components.end(), [&](const std::vector<int>& comp) {
          return comp.size() == 1 && a.loops[static_cast<std::size_t>(comp[0])].size() == 3;
        });
    e.check = static_cast<std::uint8_t>(!corner_triangles_only &&
                                        (a.components.size() > 1 || !a.interior.empty() ||
                                         std::any_of(a.components.begin(), a.components.end(),
                                                     [](const std::vector<int>& comp) { return comp.size() > 1; })));
    masks_.insert(masks_.end(), a.interior.begin(), a.interior.end());
    for (const auto& tri : a.triangles) pool_.insert(pool_.end(), tri.begin(), tri.end());
    for (std::size_t n = 0; n < a.triangles.size(); ++n) {
      std::uint16_t apart = 0;
      for (std::size_t m = n + 1; m < a.triangles.size() && m < 16; ++m)
        if (edge_triangles_apart(a.triangles[n], a.triangles[m])) apart = static_cast<std::uint16_t>(apart | (1u << m));
      t.apart.push_back(apart);
    }
    entries_.push_back(e);
  };
  for (unsigned c = 0; c < 256; ++c) {
    CaseInfo& ci = info_[c];
    ci.base = static_cast<std::uint32_t>(entries_.size());
    for (int f = 0; f < 6; ++f)
      if (cube::face_ambiguous(c, f)) ci.ambiguous = static_cast<std::uint8_t>(ci.ambiguous | (1u << f));
    ci.ambiguous_count = static_cast<std::uint8_t>(std::popcount(static_cast<unsigned>(ci.ambiguous)));
    const unsigned combos = 1u << ci.ambiguous_count;
    auto unpack = [&](unsigned packed) {
      unsigned mask = 0, bit = 0;
      for (unsigned f = 0; f < 6; ++f)
        if ((ci.ambiguous >> f) & 1u) mask |= ((packed >> bit++) & 1u) << f;
      return mask;
    };
    for (unsigned p = 0; p < combos && !ci.needs_interior; ++p) {
      const Analysis a = analyse(c, unpack(p), 0);
      ci.needs_interior = a.black_regions > 1 || a.white_regions > 1;
    }
    const unsigned interiors = ci.needs_interior ? 16u : 1u;
    for (unsigned p = 0; p < combos; ++p)
      for (unsigned in = 0; in < interiors; ++in) {
        Analysis a = analyse(c, unpack(p), in);
        // Inconsistent interior connections can only come from rounding in a near-degenerate
        // cell; drop white, then black, then all interior connections (always valid).
        if (!a.valid) ++fallbacks_;
        for (unsigned fallback : {in & 3u, in & 12u, 0u}) {
          if (a.valid) break;
          a = analyse(c, unpack(p), fallback);
        }
        store(a);
      }
    const unsigned popcount = static_cast<unsigned>(std::popcount(c));
    const unsigned mc_faces = popcount > 4 ? 0x3Fu : 0u;  // join the majority colour
    mc_[c] = ci.base + (ci.needs_interior ? pack_faces(ci, mc_faces) << 4 : pack_faces(ci, mc_faces));
    greedy_[c] = ci.base + (ci.needs_interior ? pack_faces(ci, 0u) << 4 : pack_faces(ci, 0u));
  }
  return t;
}

}  // namespace saddle::cases

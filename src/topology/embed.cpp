// Embedded re-triangulation of one cell (see embed.hpp).
#include "topology/embed.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "cases/cube.hpp"
#include "topology/embedding.hpp"
#include "topology/trilinear.hpp"

namespace saddle::topology {
using namespace saddle::cases;
namespace {

using P3 = std::array<double, 3>;

// Interior edge parameters and points keep this distance from the cell's boundary, as the
// pipeline's (docs/algorithms.md, "Ties").
constexpr double kClamp = 1.0 / 256.0;

// In a candidate, ids >= kOwn name the candidate's own interior vertices (renumbered when
// the candidate is chosen).
constexpr int kOwn = 100;

// Tests of triangle pairs one cell's search may spend. A bound keeps the worst cell cheap;
// being a count, not a time, it keeps the result a function of the values only.
constexpr long kBudget = 40000;

struct Candidate {
  std::vector<LocalTri> tris;
  std::vector<P3> interior;      // cell coordinates
  std::vector<Vec3f> positions;  // as written
  std::uint32_t key_base = 0;  // interior vertex k has key key_base + k (VertexKeys)
  double score = 0;
};

// Names for the points a cell's search places: an edge vertex is its id, and every interior
// vertex a Builder places gets a number of its own, kept by the copies of its candidate. Within
// one embed_cell call a key stands for one position, and within one combination for one id,
// so a pair's keys fix its positions and which vertices the two share, all that the pair
// tests look at (ids only compared with each other): its answer (PairMemo) is the same
// whatever ids the search gives it (an interior vertex's id depends on the components before).
// A candidate's interior vertices (at most kMaxInterior + 1: a centre and its ring) take
// consecutive keys from a block of their own.
struct VertexKeys {
  static constexpr std::uint32_t kBlock = 16;
  static_assert(kMaxInterior + 1 <= kBlock);
  std::uint32_t next = kInterior;
  // The key of c's next interior vertex.
  std::uint32_t take(Candidate& c) {
    if (c.interior.empty()) {
      c.key_base = next;
      next += kBlock;
    }
    return c.key_base + static_cast<std::uint32_t>(c.interior.size());
  }
};

// Three vertex keys of 21 bits each (kept below 2^21 by embed_cell).
using TriangleKey = std::uint64_t;
constexpr TriangleKey triangle_key(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  return TriangleKey{a} | TriangleKey{b} << 21 | TriangleKey{c} << 42;
}

// What the search has learnt of the pairs of triangles of one cell, by their keys: whether
// the two intersect. The search tries the same triangles in many combinations (the zips of a
// tube share most of their steps; each stage searches the earlier stages' candidates again;
// in white noise 48³ 22 k of its 52 k pair tests are distinct): each answer is computed once.
// Open addressing, doubled when half full; a key of 0 (no triangle has three equal vertices)
// marks an empty slot.
class PairMemo {
 public:
  // The cached answer for pair (a, b): 0 unknown, 1 apart, 2 intersecting.
  int find(TriangleKey a, TriangleKey b) const {
    if (pairs_.empty()) return 0;
    const std::size_t mask = pairs_.size() - 1;
    for (std::size_t at = slot(a, b) & mask;; at = (at + 1) & mask) {
      const Pair& p = pairs_[at];
      if (p.a == 0) return 0;
      if ((p.a & kKey) == a && p.b == b) return p.a >> 63 ? 2 : 1;
    }
  }
  // Records the answer for a pair find did not know.
  void store(TriangleKey a, TriangleKey b, bool intersect) {
    if (2 * (pair_count_ + 1) > pairs_.size()) grow(pairs_, [](const Pair& p) { return slot(p.a & kKey, p.b); });
    const std::size_t mask = pairs_.size() - 1;
    std::size_t at = slot(a, b) & mask;
    while (pairs_[at].a != 0) at = (at + 1) & mask;
    pairs_[at] = {a | (intersect ? ~kKey : 0), b};
    ++pair_count_;
  }
 private:
  static constexpr TriangleKey kKey = ~TriangleKey{0} >> 1;  // Pair::a: the key; bit 63, intersecting
  struct Pair {
    TriangleKey a = 0, b = 0;
  };
  static std::size_t slot(TriangleKey a, TriangleKey b) {
    const std::uint64_t h = (a * 0x9E3779B97F4A7C15ull) ^ (b * 0xC2B2AE3D27D4EB4Full);
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
  template <class Hash>
  static void grow(std::vector<Pair>& table, Hash hash) {
    std::vector<Pair> old(std::max<std::size_t>(64, 2 * table.size()));
    old.swap(table);
    const std::size_t mask = table.size() - 1;
    for (const Pair& e : old)
      if (e.a != 0) {
        std::size_t at = hash(e) & mask;
        while (table[at].a != 0) at = (at + 1) & mask;
        table[at] = e;
      }
  }

  std::vector<Pair> pairs_;
  std::size_t pair_count_ = 0;
};

// Bit b of kShareFace[a]: cell edges a and b lie on a common face (their segment is a chord).
constexpr std::array<std::uint16_t, 12> kShareFace = [] {
  std::array<std::uint16_t, 12> t{};
  for (int a = 0; a < 12; ++a)
    for (int b = 0; b < 12; ++b)
      if (cube::edges_share_face(a, b)) t[static_cast<std::size_t>(a)] = static_cast<std::uint16_t>(t[static_cast<std::size_t>(a)] | 1u << b);
  return t;
}();

bool chord(int a, int b) {
  return a < kInterior && b < kInterior && ((kShareFace[static_cast<std::size_t>(a)] >> b) & 1u) != 0;
}

double d2(const Vec3f& a, const Vec3f& b) {
  double s = 0;
  for (std::size_t k = 0; k < 3; ++k) s += (double(a[k]) - double(b[k])) * (double(a[k]) - double(b[k]));
  return s;
}

LocalTri tri(int a, int b, int c) {
  return {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b), static_cast<std::uint8_t>(c)};
}

class Builder {
 public:
  // merge_rings: a tube's ring drops a vertex that would end closer than
  // kInteriorSeparation to the ring vertex before it (a second try, for cells where no
  // candidate keeps its interior vertices apart).
  Builder(CellGeometry& g, bool merge_rings, VertexKeys& keys) : g_(g), merge_rings_(merge_rings), keys_(keys) {}

  // Position of a vertex id while building a candidate (edge vertex or own interior one).
  const Vec3f& pos(const Candidate& c, int id) const {
    return id >= kOwn ? c.positions[static_cast<std::size_t>(id - kOwn)] : g_.positions[static_cast<std::size_t>(id)];
  }
  P3 local(const Candidate& c, int id) const {
    return id >= kOwn ? c.interior[static_cast<std::size_t>(id - kOwn)] : g_.edge_local[static_cast<std::size_t>(id)];
  }
  int add_interior(Candidate& c, P3 p) const {
    project_to_surface(g_.s, kClamp, p.data());
    keys_.take(c);
    c.interior.push_back(p);
    c.positions.push_back(g_.world(p));
    return kOwn + static_cast<int>(c.interior.size()) - 1;
  }

  // Discs: every fan without a face chord (best score first), then a centre vertex.
  // Candidates come in stages, cheapest first, so that most cells never build the costly
  // ones: 0, no interior vertex; 1, centre vertices and one ring halfway; 2, three more
  // halfway rings; 3, rings a quarter and three quarters of the way.
  void disc(const std::vector<int>& v, std::vector<Candidate>& out, int stage) const {
    const int n = static_cast<int>(v.size());
    auto at = [&](int i) { return v[static_cast<std::size_t>(((i % n) + n) % n)]; };
    if (stage >= 2) return;
    if (stage == 1) {
      centres(v, out);
      return;
    }
    if (n == 3) {
      Candidate c;
      c.tris.push_back(tri(v[0], v[2], v[1]));
      out.push_back(std::move(c));
    }
    std::vector<Candidate> fans;
    for (int a = 0; a < n && n > 3; ++a) {
      bool ok = true;
      for (int k = 2; k + 1 < n && ok; ++k) ok = !chord(at(a), at(a + k));
      if (!ok) continue;
      Candidate c;
      for (int k = 1; k + 1 < n; ++k) {
        c.tris.push_back(tri(at(a), at(a + k + 1), at(a + k)));
        if (k >= 2) c.score += d2(g_.positions[static_cast<std::size_t>(at(a))], g_.positions[static_cast<std::size_t>(at(a + k))]);
      }
      fans.push_back(std::move(c));
    }
    std::stable_sort(fans.begin(), fans.end(), [](const Candidate& x, const Candidate& y) { return x.score < y.score; });
    for (auto& f : fans) out.push_back(std::move(f));
  }

  // Centre vertices on the surface, started at the loop's centroid and halfway from it toward
  // each loop vertex; then a centre with a ring halfway to the loop.
  void centres(const std::vector<int>& v, std::vector<Candidate>& out) const {
    const int n = static_cast<int>(v.size());
    auto at = [&](int i) { return v[static_cast<std::size_t>(((i % n) + n) % n)]; };
    P3 centroid{0, 0, 0};
    for (int e : v)
      for (std::size_t k = 0; k < 3; ++k) centroid[k] += g_.edge_local[static_cast<std::size_t>(e)][k] / n;
    std::vector<P3> starts{centroid};
    for (int e : v) {
      P3 q;
      for (std::size_t k = 0; k < 3; ++k) q[k] = 0.5 * (centroid[k] + g_.edge_local[static_cast<std::size_t>(e)][k]);
      starts.push_back(q);
    }
    for (const P3& st : starts) {
      Candidate c;
      const int centre = add_interior(c, st);
      for (int k = 0; k < n; ++k) c.tris.push_back(tri(centre, at(k + 1), at(k)));
      out.push_back(std::move(c));
    }
    // A centre with a ring halfway to the loop: the surface followed more closely.
    if (n + 1 <= kMaxInterior) {
      Candidate c;
      const int centre = add_interior(c, centroid);
      std::vector<int> ring;
      for (int e : v) {
        P3 q;
        const P3 cl = c.interior[0];
        for (std::size_t k = 0; k < 3; ++k) q[k] = 0.5 * (cl[k] + g_.edge_local[static_cast<std::size_t>(e)][k]);
        ring.push_back(add_interior(c, q));
      }
      const auto R = [&](int k) { return ring[static_cast<std::size_t>(((k % n) + n) % n)]; };
      for (int k = 0; k < n; ++k) {
        c.tris.push_back(tri(centre, R(k + 1), R(k)));
        c.tris.push_back(tri(R(k), R(k + 1), at(k)));
        c.tris.push_back(tri(at(k), R(k + 1), at(k + 1)));
      }
      out.push_back(std::move(c));
    }
  }

  // All zips of the annulus between loops a and b (a forward, b backward; see
  // triangulation.cpp), best score first, at most `keep`. The search walks indices i (up from
  // a start in [0, na)) and j (down from a start in [0, nb)); the diagonals' squared lengths
  // and whether a diagonal is a face chord are looked up in tables of the wrapped indices. A
  // path found is kept as its start and its steps (bit t set: step t advances i), and only the
  // zips attached to a candidate are spelt out as triangles.
  struct ZipSet {
    const std::vector<int>* a = nullptr;  // the loops, which outlive the set
    const std::vector<int>* b = nullptr;
    std::vector<double> scores;
    std::vector<std::uint32_t> starts;  // i * nb + j
    std::vector<std::uint32_t> steps;
    std::vector<std::size_t> order;  // best first
  };

  std::vector<Candidate> zips(const Candidate& base, const std::vector<int>& a, const std::vector<int>& b,
                              std::size_t keep, std::size_t cap) const {
    std::vector<Candidate> out;
    attach(base, zip_set(base, a, b, cap, keep), keep, out);
    return out;
  }

  // base followed by each of the first `keep` zips of `z`, appended to out.
  static void attach(const Candidate& base, const ZipSet& z, std::size_t keep, std::vector<Candidate>& out) {
    const std::vector<int>& a = *z.a;
    const std::vector<int>& b = *z.b;
    const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
    // i stays in [0, 2 na), j in [-nb, nb).
    auto A = [&](int i) { return a[static_cast<std::size_t>(i >= na ? i - na : i)]; };
    auto B = [&](int j) { return b[static_cast<std::size_t>(j < 0 ? j + nb : j)]; };
    LocalTri tris[2 * kInterior];
    for (std::size_t k = 0; k < z.order.size() && k < keep; ++k) {
      const std::size_t path = z.order[k];
      int i = static_cast<int>(z.starts[path]) / nb, j = static_cast<int>(z.starts[path]) % nb;
      for (int t = 0; t < na + nb; ++t)
        if ((z.steps[path] >> t) & 1u) {
          tris[t] = tri(A(i + 1), A(i), B(j));
          ++i;
        } else {
          tris[t] = tri(B(j), B(j - 1), A(i));
          --j;
        }
      Candidate c;
      c.tris.reserve(base.tris.size() + static_cast<std::size_t>(na + nb));  // one allocation
      c.tris = base.tris;
      c.tris.insert(c.tris.end(), tris, tris + na + nb);
      c.interior = base.interior;
      c.positions = base.positions;
      c.key_base = base.key_base;
      c.score = base.score + z.scores[path];
      out.push_back(std::move(c));
    }
  }

  // The depth-first walk of zip_set: from (i, j) after sa steps in a and sb in b, the path's
  // score so far and its steps.
  struct ZipWalk {
    int na, nb;
    const int* row_a;   // (i % na) * nb for i in [0, 2 na)
    const int* wrap_b;  // (j + nb) % nb for j + nb in [0, 2 nb)
    const double* length;
    const std::uint8_t* blocked;
    std::uint8_t* open;
    std::size_t cap, limit;    // paths, and steps explored: dead ends cost as much as paths
    std::size_t found = 0, explored = 0;
    std::uint32_t start = 0;
    ZipSet* z;

    bool spent() const { return found >= cap || explored >= limit; }
    // A step to (i, j): counted and followed unless the paths or the steps are spent; a
    // complete path is kept.
    [[gnu::always_inline]] void visit(int i, int j, int sa, int sb, double score, std::uint32_t steps) {
      if (found >= cap || ++explored > limit) return;
      if (sa == na && sb == nb) {
        z->scores.push_back(score);
        z->starts.push_back(start);
        z->steps.push_back(steps);
        ++found;
        return;
      }
      walk(i, j, sa, sb, score, steps);
    }
    void walk(int i, int j, int sa, int sb, double score, std::uint32_t steps) {
      const bool last = sa + sb + 1 == na + nb;
      if (sa < na) {
        const auto d = static_cast<std::size_t>(row_a[i + 1] + wrap_b[j + nb]);
        if (last || (!blocked[d] && !open[d])) {
          open[d] = 1;
          visit(i + 1, j, sa + 1, sb, score + length[d], steps | 1u << (sa + sb));
          if (!last) open[d] = 0;
        }
      }
      if (sb < nb) {
        const auto d = static_cast<std::size_t>(row_a[i] + wrap_b[j - 1 + nb]);
        if (last || (!blocked[d] && !open[d])) {
          open[d] = 1;
          visit(i, j - 1, sa, sb + 1, score + length[d], steps);
          if (!last) open[d] = 0;
        }
      }
    }
  };


  // The zips themselves, the best `keep` of the first `cap` found in order; `base` gives only
  // the positions of its interior vertices.
  ZipSet zip_set(const Candidate& base, const std::vector<int>& a, const std::vector<int>& b, std::size_t cap,
                 std::size_t keep) const {
    const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
    ZipSet z;
    z.a = &a;
    z.b = &b;
    // A loop holds at most the 12 edge vertices, a ring at most kMaxInterior vertices: a zip's
    // steps fit 32 bits, the wrapped indices the tables below.
    if (na > kInterior || nb > kInterior) return z;
    static_assert(2 * kInterior <= 32, "a zip's steps fit 32 bits");
    int row_a[2 * kInterior], wrap_b[2 * kInterior];
    for (int i = 0; i < 2 * na; ++i) row_a[i] = (i % na) * nb;
    for (int j = -nb; j < nb; ++j) wrap_b[j + nb] = (j + nb) % nb;
    const auto cells = static_cast<std::size_t>(na * nb);
    std::vector<double> length(cells);      // d2 of diagonal (A(i), B(j)), by wrapped (i, j)
    std::vector<std::uint8_t> blocked(cells);  // a face chord
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb; ++j) {
        const int va = a[static_cast<std::size_t>(i)], vb = b[static_cast<std::size_t>(j)];
        length[static_cast<std::size_t>(i * nb + j)] = d2(pos(base, va), pos(base, vb));
        blocked[static_cast<std::size_t>(i * nb + j)] = chord(va, vb);
      }
    std::vector<std::uint8_t> open(cells, 0);
    z.scores.reserve(cap);
    z.starts.reserve(cap);
    z.steps.reserve(cap);
    ZipWalk w{na, nb, row_a, wrap_b, length.data(), blocked.data(), open.data(), cap, 8 * cap, 0, 0, 0, &z};
    // Once the paths or the steps are spent every further start returns at once: stop there.
    for (int i = 0; i < na && !w.spent(); ++i)
      for (int j = 0; j < nb && !w.spent(); ++j)
        if (!blocked[static_cast<std::size_t>(i * nb + j)]) {
          std::fill(open.begin(), open.end(), std::uint8_t{0});
          open[static_cast<std::size_t>(i * nb + j)] = 1;
          w.start = static_cast<std::uint32_t>(i * nb + j);
          w.visit(i, j, 0, 0, length[static_cast<std::size_t>(i * nb + j)], 0);
        }
    // The first `keep` of a stable sort by score: ties in the order found.
    z.order.resize(z.scores.size());
    std::iota(z.order.begin(), z.order.end(), std::size_t{0});
    const std::size_t kept = std::min(keep, z.order.size());
    std::partial_sort(z.order.begin(), z.order.begin() + static_cast<std::ptrdiff_t>(kept), z.order.end(),
                      [&](std::size_t x, std::size_t y) {
                        return z.scores[x] < z.scores[y] || (z.scores[x] == z.scores[y] && x < y);
                      });
    z.order.resize(kept);
    return z;
  }

  // Tubes: the zips, then rings of interior vertices on the surface between the loops,
  // each zipped to both loops.
  void tube(const std::vector<int>& a0, const std::vector<int>& b0, std::vector<Candidate>& out, int stage) const {
    if (stage == 0) {
      for (auto& z : zips(Candidate{}, a0, b0, 32, 128)) out.push_back(std::move(z));
      return;
    }
    const int from = stage == 1 ? 0 : stage == 2 ? 1 : 4, to = stage == 1 ? 1 : stage == 2 ? 4 : 12;
    for (int variant = from; variant < to; ++variant) {
      // Ring on the shorter loop (even variants) or the longer one (odd); each ring vertex
      // starts on the way to the nearest vertex of the other loop (variants 0, 1 mod 4) or is
      // the loop vertex moved along the line between the loops' centroids (2, 3 mod 4);
      // halfway first, then a quarter and three quarters of the way (a tube near its pinch
      // has its waist off the middle).
      const double frac = variant < 4 ? 0.5 : variant < 8 ? 0.25 : 0.75;
      const bool on_shorter = variant % 2 == 0;
      const bool swap = (a0.size() > b0.size()) == on_shorter;
      const std::vector<int>& a = swap ? b0 : a0;
      const std::vector<int>& b = swap ? a0 : b0;
      const int n = static_cast<int>(a.size());
      if (n > kMaxInterior) continue;
      P3 ca{0, 0, 0}, cb{0, 0, 0};
      for (int e : a)
        for (std::size_t k = 0; k < 3; ++k) ca[k] += g_.edge_local[static_cast<std::size_t>(e)][k] / double(a.size());
      for (int e : b)
        for (std::size_t k = 0; k < 3; ++k) cb[k] += g_.edge_local[static_cast<std::size_t>(e)][k] / double(b.size());
      Candidate base;
      std::vector<int> ring_forward;
      std::vector<P3> ring_points;
      for (int k = 0; k < n; ++k) {
        const P3& pa = g_.edge_local[static_cast<std::size_t>(a[static_cast<std::size_t>(k)])];
        P3 q;
        if (variant % 4 < 2) {
          int nearest = b[0];
          double best = 1e300;
          for (int e : b) {
            const P3& pb = g_.edge_local[static_cast<std::size_t>(e)];
            const double d = (pa[0] - pb[0]) * (pa[0] - pb[0]) + (pa[1] - pb[1]) * (pa[1] - pb[1]) + (pa[2] - pb[2]) * (pa[2] - pb[2]);
            if (d < best) {
              best = d;
              nearest = e;
            }
          }
          const P3& pb = g_.edge_local[static_cast<std::size_t>(nearest)];
          for (std::size_t c = 0; c < 3; ++c) q[c] = pa[c] + frac * (pb[c] - pa[c]);
        } else {
          for (std::size_t c = 0; c < 3; ++c) q[c] = pa[c] + frac * (cb[c] - ca[c]);
        }
        if (!merge_rings_) {
          ring_forward.push_back(add_interior(base, q));
          continue;
        }
        project_to_surface(g_.s, kClamp, q.data());
        if (!ring_points.empty() && !interior_separated(q.data(), ring_points.back().data())) continue;
        ring_points.push_back(q);
      }
      if (merge_rings_) {
        if (ring_points.size() >= 2 && !interior_separated(ring_points.back().data(), ring_points.front().data()))
          ring_points.pop_back();
        if (ring_points.size() < 3 || ring_points.size() == static_cast<std::size_t>(n)) continue;
        for (const P3& q : ring_points) {
          keys_.take(base);
          base.interior.push_back(q);
          base.positions.push_back(g_.world(q));
          ring_forward.push_back(kOwn + static_cast<int>(base.interior.size()) - 1);
        }
      }
      std::vector<int> ring_backward(ring_forward.rbegin(), ring_forward.rend());
      std::rotate(ring_backward.begin(), ring_backward.end() - 1, ring_backward.end());
      const auto first = zips(base, a, ring_backward, 4, 64);
      if (first.empty()) continue;
      // The zips from the ring to b depend on the ring's positions only, which every candidate
      // of `first` shares with base: found once, attached to each.
      const ZipSet second = zip_set(base, ring_forward, b, 64, 4);
      for (const Candidate& f : first) attach(f, second, 4, out);
    }
  }

 private:
  CellGeometry& g_;
  bool merge_rings_;
  VertexKeys& keys_;
};

class Search {
 public:
  // Combinations whose interior vertices keep kInteriorSeparation are searched for; the first
  // embedded one that does not is kept in `fallback` (when `fallback_found` is still false)
  // and the search goes on.
  Search(CellGeometry& g, const std::vector<std::vector<Candidate>>& cands, long& budget, CellMesh& fallback,
         bool& fallback_found, PairMemo* memo)
      : g_(g), cands_(cands), budget_(budget), fallback_(fallback), fallback_found_(fallback_found), memo_(memo) {
    for (std::size_t id = 0; id < key_of_.size(); ++id) key_of_[id] = static_cast<std::uint32_t>(id);
    // A combination holds at most kMaxCellTriangles (dfs): no reallocation while searching.
    tris_.reserve(kMaxCellTriangles);
    filters_.reserve(kMaxCellTriangles);
    planes_.reserve(kMaxCellTriangles);
    keys_.reserve(kMaxCellTriangles);
  }

  bool run(CellMesh& out) {
    if (!dfs(0, true)) return false;
    store(out);
    return true;
  }

 private:
  void store(CellMesh& out) const {
    out.count = static_cast<std::uint8_t>(tris_.size());
    std::copy(tris_.begin(), tris_.end(), out.tris.begin());
    out.interior_count = static_cast<std::uint8_t>(interior_.size());
    std::copy(interior_.begin(), interior_.end(), out.interior.begin());
  }

  bool dfs(std::size_t comp, bool apart) {
    if (comp == cands_.size()) {
      if (apart) return true;
      if (!fallback_found_) store(fallback_);
      fallback_found_ = true;
      return false;
    }
    for (const Candidate& c : cands_[comp]) {
      if (budget_ <= 0) return false;
      if (tris_.size() + c.tris.size() > kMaxCellTriangles) continue;
      if (interior_.size() + c.interior.size() > kMaxInterior) continue;
      // Once a fallback is kept only combinations that keep the separation are of use.
      if (fallback_found_ && !(apart && separated(c))) continue;
      const int base = kInterior + static_cast<int>(interior_.size());
      for (std::size_t k = 0; k < c.positions.size(); ++k) {
        g_.positions[static_cast<std::size_t>(base) + k] = c.positions[k];
        key_of_[static_cast<std::size_t>(base) + k] = c.key_base + static_cast<std::uint32_t>(k);
      }
      const std::size_t mark = tris_.size();
      for (LocalTri t : c.tris) {
        for (auto& id : t)
          if (id >= kOwn) id = static_cast<std::uint8_t>(base + (id - kOwn));
        tris_.push_back(t);
        const TriangleKey key = triangle_key(key_of_[t[0]], key_of_[t[1]], key_of_[t[2]]);
        keys_.push_back(key);
        // The box now, the plane once a pair needs it (plane()): most never do.
        topology::TriangleFilter& f = filters_.emplace_back();
        f.box = topology::box_of(g_.positions[t[0]], g_.positions[t[1]], g_.positions[t[2]]);
        planes_.push_back(0);
      }
      if (!crosses(mark)) {
        const bool c_apart = apart && separated(c);
        interior_.insert(interior_.end(), c.interior.begin(), c.interior.end());
        if (dfs(comp + 1, c_apart)) return true;
        interior_.resize(interior_.size() - c.interior.size());
      }
      tris_.resize(mark);
      filters_.resize(mark);
      planes_.resize(mark);
      keys_.resize(mark);
    }
    return false;
  }

  // Do c's interior vertices keep kInteriorSeparation from each other and from those of the
  // components already placed? Two Newton projections can end on nearly one surface point
  // (ring vertices started from two loop vertices next to one sample), which float32 would
  // round to one position far from the origin.
  bool separated(const Candidate& c) const {
    for (std::size_t a = 0; a < c.interior.size(); ++a) {
      for (std::size_t b = 0; b < a; ++b)
        if (!interior_separated(c.interior[a].data(), c.interior[b].data())) return false;
      for (const P3& q : interior_)
        if (!interior_separated(c.interior[a].data(), q.data())) return false;
    }
    return true;
  }

  // Triangle i's full filter (topology::triangle_filter).
  const topology::TriangleFilter& plane(std::size_t i) {
    if (!planes_[i]) {
      filters_[i] = topology::triangle_filter(g_.positions.data(), tris_[i]);
      planes_[i] = 1;
    }
    return filters_[i];
  }

  // Does any triangle from `mark` on meet any other triangle?
  bool crosses(std::size_t mark) {
    for (std::size_t i = mark; i < tris_.size(); ++i)
      for (std::size_t j = 0; j < i; ++j) {
        if (!topology::boxes_overlap(filters_[i].box, filters_[j].box)) continue;
        --budget_;
        const int known = memo_ ? memo_->find(keys_[i], keys_[j]) : 0;
        if (known != 0) {
          if (known == 2) return true;
          continue;
        }
        const bool meet = !topology::certainly_apart(g_.positions.data(), tris_[i], plane(i), tris_[j], plane(j)) &&
                          topology::triangles_intersect(g_.positions.data(), tris_[i], tris_[j]);
        if (memo_) memo_->store(keys_[i], keys_[j], meet);
        if (meet) return true;
      }
    return false;
  }

  CellGeometry& g_;
  const std::vector<std::vector<Candidate>>& cands_;
  std::vector<LocalTri> tris_;
  std::vector<topology::TriangleFilter> filters_;  // of tris_: boxes, and planes where planes_
  std::vector<std::uint8_t> planes_;
  std::vector<TriangleKey> keys_;                  // of tris_
  std::array<std::uint32_t, kInterior + kMaxInterior> key_of_{};  // vertex keys by id
  std::vector<P3> interior_;
  long& budget_;
  CellMesh& fallback_;
  bool& fallback_found_;
  PairMemo* memo_;  // null: every test computed
};

}  // namespace

void project_to_surface(const double* s, double clamp, double* p) {
  for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a], clamp, 1.0 - clamp);
  newton_to_surface(Trilinear(s), s, clamp, 8, p);
}

bool embed_cell(const Analysis& a, CellGeometry& g, CellMesh& out) {
  // The stages search for combinations whose interior vertices keep kInteriorSeparation,
  // keeping the first embedded one that does not. Where none keeps it and the budget is not
  // spent, a second search (its own budget) has tube rings whose close vertices are merged;
  // failing that, the kept combination is taken (embedded, rather than the table's crossing
  // triangles). A cell whose first embedded combination keeps the separation gets that one,
  // after the same pair tests as without the bound.
  CellMesh fallback;
  bool fallback_found = false;
  VertexKeys keys;
  PairMemo memo;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (attempt == 1 && std::none_of(a.components.begin(), a.components.end(), [](const auto& c) { return c.size() == 2; }))
      break;
    Builder b(g, attempt == 1, keys);
    std::vector<std::vector<Candidate>> cands(a.components.size());
    long budget = kBudget;
    for (int stage = 0; stage < 4; ++stage) {
      for (std::size_t k = 0; k < a.components.size(); ++k) {
        const auto& comp = a.components[k];
        if (comp.size() == 1)
          b.disc(a.loops[static_cast<std::size_t>(comp[0])], cands[k], stage);
        else
          b.tube(a.loops[static_cast<std::size_t>(comp[0])], a.loops[static_cast<std::size_t>(comp[1])], cands[k], stage);
      }
      // Keys fit triangle_key's 21 bits, far more interior vertices than a search places; were
      // they to run out, the search would go on without the memo.
      Search search(g, cands, budget, fallback, fallback_found, keys.next < (1u << 21) ? &memo : nullptr);
      if (search.run(out)) return true;
      if (budget <= 0) break;
    }
    if (budget <= 0) break;
  }
  if (!fallback_found) return false;
  out = fallback;
  return true;
}

}  // namespace saddle::topology

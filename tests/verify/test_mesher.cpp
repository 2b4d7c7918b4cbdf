// See test_mesher.hpp.
#include "verify/test_mesher.hpp"

#include <cmath>
#include <map>
#include <stdexcept>

namespace saddle::test {
namespace {

using P3 = std::array<double, 3>;

P3 sub(const P3& a, const P3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
P3 cross(const P3& a, const P3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const P3& a, const P3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double dist2(const P3& a, const P3& b) {
  const P3 d = sub(a, b);
  return dot(d, d);
}

class Builder {
 public:
  Builder(const Volume& v, double iso, const MesherOptions& o) : volume_(v), iso_(iso), options_(o) {}

  Mesh run() {
    const Index3& d = volume_.dims();
    for (std::int64_t k = 0; k + 1 < d[2]; ++k)
      for (std::int64_t j = 0; j + 1 < d[1]; ++j)
        for (std::int64_t i = 0; i + 1 < d[0]; ++i) cell({i, j, k});
    return std::move(mesh_);
  }

 private:
  double value(const Cell& p) const { return volume_.value(p[0], p[1], p[2]); }
  bool black(const Cell& p) const { return value(p) >= iso_; }

  // The vertex on the grid edge from p along `axis` (created on first use).
  std::uint32_t edge_vertex(const Cell& p, int axis) {
    const auto key = std::make_tuple(p[0], p[1], p[2], axis);
    const auto it = vertices_.find(key);
    if (it != vertices_.end()) return it->second;
    Cell q = p;
    q[static_cast<std::size_t>(axis)] += 1;
    const double f0 = value(p), f1 = value(q);
    const double s = (iso_ - f0) / (f1 - f0);
    Vec3f pos{static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
    pos[static_cast<std::size_t>(axis)] += static_cast<float>(s);
    const auto id = static_cast<std::uint32_t>(mesh_.positions.size());
    mesh_.positions.push_back(pos);
    vertices_.emplace(key, id);
    return id;
  }
  P3 position(std::uint32_t v) const {
    const Vec3f& p = mesh_.positions[v];
    return {p[0], p[1], p[2]};
  }

  struct Segment {
    std::uint32_t from, to;
  };

  void cell(const Cell& c) {
    std::vector<Segment> segments;
    for (int axis = 0; axis < 3; ++axis) {
      const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
      for (int side = 0; side < 2; ++side) {
        // Face corners in cyclic order (u,w) = (0,0), (1,0), (1,1), (0,1).
        std::array<Cell, 4> corner{};
        constexpr std::array<std::array<int, 2>, 4> cycle{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
        for (std::size_t n = 0; n < 4; ++n) {
          Cell p = c;
          p[static_cast<std::size_t>(axis)] += side;
          p[static_cast<std::size_t>(u)] += cycle[n][0];
          p[static_cast<std::size_t>(w)] += cycle[n][1];
          corner[n] = p;
        }
        std::array<bool, 4> b{};
        for (std::size_t n = 0; n < 4; ++n) b[n] = black(corner[n]);
        // Face edge n joins corner n and corner n+1; its vertex if crossed.
        auto face_edge_vertex = [&](std::size_t n) {
          const Cell& p = corner[n];
          const Cell& q = corner[(n + 1) % 4];
          Cell lo = p;
          int along = 0;
          for (int a = 0; a < 3; ++a)
            if (p[static_cast<std::size_t>(a)] != q[static_cast<std::size_t>(a)]) {
              along = a;
              lo[static_cast<std::size_t>(a)] = std::min(p[static_cast<std::size_t>(a)], q[static_cast<std::size_t>(a)]);
            }
          return edge_vertex(lo, along);
        };
        std::vector<std::size_t> crossed;
        for (std::size_t n = 0; n < 4; ++n)
          if (b[n] != b[(n + 1) % 4]) crossed.push_back(n);
        // Pairs of face edges; each pair cuts off the corners between them.
        std::vector<std::array<std::size_t, 2>> pairs;
        if (crossed.size() == 2) {
          pairs.push_back({crossed[0], crossed[1]});
        } else if (crossed.size() == 4) {
          const double g0 = value(corner[0]) - iso_, g1 = value(corner[1]) - iso_;
          const double g2 = value(corner[2]) - iso_, g3 = value(corner[3]) - iso_;
          const double p02 = g0 * g2, p13 = g1 * g3;
          bool black_joined = b[0] ? p02 >= p13 : p13 >= p02;
          Cell face_lo = c;
          face_lo[static_cast<std::size_t>(axis)] += side;
          if (options_.flipped_faces.count({face_lo[0], face_lo[1], face_lo[2], axis})) black_joined = !black_joined;
          // Cut off the corners of the colour that is not joined: corner n lies between face
          // edges n-1 and n.
          for (std::size_t n = 0; n < 4; ++n)
            if (b[n] != black_joined) pairs.push_back({(n + 3) % 4, n});
        }
        P3 normal{0, 0, 0};
        normal[static_cast<std::size_t>(axis)] = side == 0 ? -1.0 : 1.0;
        for (const auto& pr : pairs) {
          const std::uint32_t a = face_edge_vertex(pr[0]), e = face_edge_vertex(pr[1]);
          // A corner between the two edges (going forward from pr[0]); white on the left.
          const Cell& x = corner[(pr[0] + 1) % 4];
          const P3 xp{static_cast<double>(x[0]), static_cast<double>(x[1]), static_cast<double>(x[2])};
          const double s = dot(cross(normal, sub(position(e), position(a))), sub(xp, position(a)));
          const bool keep = black(x) ? s < 0.0 : s > 0.0;
          segments.push_back(keep ? Segment{a, e} : Segment{e, a});
        }
      }
    }
    if (segments.empty()) return;
    std::map<std::uint32_t, std::uint32_t> next;
    for (const Segment& s : segments)
      if (!next.emplace(s.from, s.to).second) throw std::logic_error("test mesher: incoherent loop orientation");
    std::vector<std::vector<std::uint32_t>> loops;
    std::set<std::uint32_t> seen;
    for (const Segment& s : segments) {
      if (seen.count(s.from)) continue;
      std::vector<std::uint32_t> loop;
      for (std::uint32_t v = s.from; !seen.count(v); v = next.at(v)) {
        seen.insert(v);
        loop.push_back(v);
      }
      loops.push_back(std::move(loop));
    }
    if (options_.tube_cells.count(c)) {
      if (loops.size() != 2) throw std::logic_error("test mesher: a tube cell needs exactly two loops");
      tube(loops[0], loops[1]);
      return;
    }
    const bool centroid = options_.centroid_cells.count(c) != 0;
    for (const auto& loop : loops) disc(c, loop, centroid);
  }

  // Cell faces (bit 2*axis + side) holding vertex v, for the cell c.
  unsigned faces_of(std::uint32_t v, const Cell& c) const {
    unsigned mask = 0;
    const P3 p = position(v);
    for (std::size_t a = 0; a < 3; ++a) {
      if (p[a] == static_cast<double>(c[a])) mask |= 1u << (2 * a);
      if (p[a] == static_cast<double>(c[a] + 1)) mask |= 1u << (2 * a + 1);
    }
    return mask;
  }

  void disc(const Cell& c, const std::vector<std::uint32_t>& loop, bool centroid) {
    const std::size_t k = loop.size();
    // A fan triangle with its three vertices on one cell face would lie in that face; fan such
    // loops around an interior vertex instead.
    for (std::size_t i = 1; i + 1 < k && !centroid; ++i)
      centroid = (faces_of(loop[0], c) & faces_of(loop[i], c) & faces_of(loop[i + 1], c)) != 0;
    if (centroid) {
      P3 m{0, 0, 0};
      for (std::uint32_t v : loop)
        for (std::size_t a = 0; a < 3; ++a) m[a] += position(v)[a] / static_cast<double>(k);
      const auto centre = static_cast<std::uint32_t>(mesh_.positions.size());
      mesh_.positions.push_back({static_cast<float>(m[0]), static_cast<float>(m[1]), static_cast<float>(m[2])});
      for (std::size_t i = 0; i < k; ++i) mesh_.triangles.push_back({loop[i], loop[(i + 1) % k], centre});
      return;
    }
    for (std::size_t i = 1; i + 1 < k; ++i) mesh_.triangles.push_back({loop[0], loop[i], loop[i + 1]});
  }

  // A tube between loops a and b (each in its induced boundary direction), through a ring of
  // interior vertices r_i halfway between a_i and the middle of the two loops, so that every
  // triangle has a vertex strictly inside the cell: strip(a, reversed r) + strip(r, b).
  void tube(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
    P3 middle{0, 0, 0};
    for (const auto* loop : {&a, &b})
      for (std::uint32_t v : *loop)
        for (std::size_t x = 0; x < 3; ++x) middle[x] += 0.5 * position(v)[x] / static_cast<double>(loop->size());
    std::vector<std::uint32_t> ring;
    for (std::uint32_t v : a) {
      const P3 p = position(v);
      ring.push_back(static_cast<std::uint32_t>(mesh_.positions.size()));
      mesh_.positions.push_back({static_cast<float>(0.5 * (p[0] + middle[0])), static_cast<float>(0.5 * (p[1] + middle[1])),
                                 static_cast<float>(0.5 * (p[2] + middle[2]))});
    }
    const std::vector<std::uint32_t> reversed(ring.rbegin(), ring.rend());
    strip(a, reversed);
    strip(ring, b);
  }

  // Annulus between loops a and b, both in their induced boundary direction: i goes up along a
  // while j goes down along b.
  void strip(const std::vector<std::uint32_t>& a, const std::vector<std::uint32_t>& b) {
    const std::size_t k = a.size(), m = b.size();
    std::size_t j0 = 0;
    for (std::size_t j = 1; j < m; ++j)
      if (dist2(position(a[0]), position(b[j])) < dist2(position(a[0]), position(b[j0]))) j0 = j;
    std::size_t i = 0, j = j0, done_a = 0, done_b = 0;
    auto bj = [&](std::size_t x) { return b[x % m]; };
    auto bprev = [&](std::size_t x) { return b[(x + m - 1) % m]; };
    while (done_a < k || done_b < m) {
      const bool take_a = done_b == m ||
                          (done_a < k && dist2(position(a[(i + 1) % k]), position(bj(j))) <=
                                             dist2(position(a[i % k]), position(bprev(j))));
      if (take_a) {
        mesh_.triangles.push_back({a[i % k], a[(i + 1) % k], bj(j)});
        ++i;
        ++done_a;
      } else {
        mesh_.triangles.push_back({bprev(j), bj(j), a[i % k]});
        j = (j + m - 1) % m;
        ++done_b;
      }
    }
  }

  const Volume& volume_;
  double iso_;
  const MesherOptions& options_;
  Mesh mesh_;
  std::map<std::tuple<std::int64_t, std::int64_t, std::int64_t, int>, std::uint32_t> vertices_;
};

}  // namespace

Mesh mesh_by_rule(const Volume& volume, double iso, const MesherOptions& options) {
  return Builder(volume, iso, options).run();
}

Volume make_volume(const Index3& dims, const std::function<double(std::int64_t, std::int64_t, std::int64_t)>& value) {
  Volume v(dims, ScalarType::f64, "test volume");
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) v.set_value(v.linear_index(i, j, k), value(i, j, k));
  return v;
}

Volume embed_cell(const Index3& dims, const Cell& at, const std::array<double, 8>& values, double padding) {
  return make_volume(dims, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const std::int64_t x = i - at[0], y = j - at[1], z = k - at[2];
    if (x >= 0 && x <= 1 && y >= 0 && y <= 1 && z >= 0 && z <= 1) return values[static_cast<std::size_t>(x + 2 * y + 4 * z)];
    return padding;
  });
}

}  // namespace saddle::test

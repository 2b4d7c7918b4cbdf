// Fast whole-mesh hygiene for the volume tests (sort-based, fine for tens of millions of
// triangles): open edges inside the box, non-manifold edges and vertices, orientation,
// degenerate and zero-area triangles, duplicate vertex positions.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle::testing {

struct Hygiene {
  std::uint64_t interior_open_edges = 0;  // used once, not on the box boundary
  std::uint64_t non_manifold_edges = 0;
  std::uint64_t misoriented_edges = 0;
  std::uint64_t non_manifold_vertices = 0;
  std::uint64_t repeated_index = 0;
  std::uint64_t zero_area = 0;
  std::uint64_t duplicate_positions = 0;
  std::uint64_t unused_vertices = 0;
  bool clean() const {
    return interior_open_edges == 0 && non_manifold_edges == 0 && misoriented_edges == 0 && non_manifold_vertices == 0 &&
           repeated_index == 0 && zero_area == 0 && duplicate_positions == 0 && unused_vertices == 0;
  }
};

inline Hygiene check_hygiene(const Mesh& m, const Volume& vol) {
  Hygiene h;
  const auto& o = vol.origin();
  const auto& s = vol.spacing();
  const auto& d = vol.dims();
  // Which box faces a vertex lies on (bit 2a: min side of axis a, bit 2a+1: max side).
  auto faces_of = [&](const Vec3f& p) {
    unsigned bits = 0;
    for (int a = 0; a < 3; ++a) {
      const double idx = (static_cast<double>(p[static_cast<std::size_t>(a)]) - o[static_cast<std::size_t>(a)]) / s[static_cast<std::size_t>(a)];
      const double tol = 1e-4 * std::max(1.0, static_cast<double>(d[static_cast<std::size_t>(a)]));
      if (std::abs(idx) <= tol) bits |= 1u << (2 * a);
      if (std::abs(idx - static_cast<double>(d[static_cast<std::size_t>(a)] - 1)) <= tol) bits |= 2u << (2 * a);
    }
    return bits;
  };
  struct HalfEdge {
    std::uint32_t lo, hi;
    bool forward;
    bool operator<(const HalfEdge& e) const { return lo != e.lo ? lo < e.lo : hi != e.hi ? hi < e.hi : forward < e.forward; }
  };
  std::vector<HalfEdge> edges;
  edges.reserve(3 * m.triangles.size());
  std::vector<std::uint8_t> used(m.positions.size(), 0);
  for (const auto& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ++h.repeated_index;
    const auto &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
    const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    if (n[0] == 0 && n[1] == 0 && n[2] == 0) ++h.zero_area;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = t[static_cast<std::size_t>(k)], q = t[static_cast<std::size_t>((k + 1) % 3)];
      used[p] = 1;
      edges.push_back({std::min(p, q), std::max(p, q), p < q});
    }
  }
  for (auto u : used) h.unused_vertices += u == 0;
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
    const std::size_t n = j - i;
    if (n == 1) {
      if ((faces_of(m.positions[edges[i].lo]) & faces_of(m.positions[edges[i].hi])) == 0) ++h.interior_open_edges;
    } else if (n > 2) {
      ++h.non_manifold_edges;
    } else if (edges[i].forward == edges[i + 1].forward) {
      ++h.misoriented_edges;
    }
    i = j;
  }
  // Vertex fans: the link of every vertex (the opposite edges of its triangles) must be
  // connected — one path or one cycle. Incident triangles gathered in CSR form.
  std::vector<std::uint64_t> offset(m.positions.size() + 1, 0);
  for (const auto& t : m.triangles)
    for (auto v : t) ++offset[v + 1];
  for (std::size_t v = 0; v < m.positions.size(); ++v) offset[v + 1] += offset[v];
  std::vector<std::uint64_t> fill(offset.begin(), offset.end() - 1);
  std::vector<std::array<std::uint32_t, 2>> link(3 * m.triangles.size());
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k)
      link[fill[t[static_cast<std::size_t>(k)]]++] = {t[static_cast<std::size_t>((k + 1) % 3)], t[static_cast<std::size_t>((k + 2) % 3)]};
  std::vector<std::uint32_t> nodes, parent;
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    if (offset[v] == offset[v + 1]) continue;
    nodes.clear();
    for (auto i = offset[v]; i < offset[v + 1]; ++i) {
      nodes.push_back(link[i][0]);
      nodes.push_back(link[i][1]);
    }
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    parent.resize(nodes.size());
    std::iota(parent.begin(), parent.end(), 0u);
    auto id = [&](std::uint32_t x) { return static_cast<std::uint32_t>(std::lower_bound(nodes.begin(), nodes.end(), x) - nodes.begin()); };
    auto find = [&](std::uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    std::size_t comps = nodes.size();
    for (auto i = offset[v]; i < offset[v + 1]; ++i) {
      const auto a = find(id(link[i][0])), b = find(id(link[i][1]));
      if (a != b) {
        parent[a] = b;
        --comps;
      }
    }
    if (comps != 1) ++h.non_manifold_vertices;
  }
  std::vector<std::uint32_t> order(m.positions.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return m.positions[a] < m.positions[b]; });
  for (std::size_t i = 1; i < order.size(); ++i) h.duplicate_positions += m.positions[order[i]] == m.positions[order[i - 1]];
  return h;
}

}  // namespace saddle::testing

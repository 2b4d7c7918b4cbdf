// Independent mesh measurements for the extraction tests: components, boundary loops, Euler
// characteristic, manifoldness and orientation, computed from the triangles alone.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <utility>
#include <vector>

#include "saddle/mesh.hpp"

namespace saddle::testing {

struct MeshTopology {
  int components = 0;
  int boundary_loops = 0;
  long euler = 0;
  long boundary_edges = 0;
  long non_manifold_edges = 0;   // used by more than two triangles
  long misoriented_edges = 0;    // interior edge used twice in the same direction
  long non_manifold_vertices = 0;
  long degenerate_triangles = 0;  // repeated index
};

inline MeshTopology measure(const Mesh& m) {
  MeshTopology r;
  const std::size_t nv = m.positions.size();
  std::vector<std::size_t> parent(nv);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  std::set<std::uint32_t> used;
  for (const auto& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ++r.degenerate_triangles;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      ++directed[{a, b}];
      used.insert(a);
      parent[find(a)] = find(b);
    }
  }
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> undirected;
  for (const auto& [e, n] : directed) undirected[{std::min(e.first, e.second), std::max(e.first, e.second)}] += n;
  std::map<std::uint32_t, std::vector<std::uint32_t>> boundary_next;
  for (const auto& [e, n] : undirected) {
    const int fwd = directed.count(e) ? directed.at(e) : 0;
    const int bwd = directed.count({e.second, e.first}) ? directed.at({e.second, e.first}) : 0;
    if (n == 1) {
      ++r.boundary_edges;
      if (fwd) boundary_next[e.first].push_back(e.second); else boundary_next[e.second].push_back(e.first);
    } else if (n > 2) {
      ++r.non_manifold_edges;
    } else if (fwd != 1 || bwd != 1) {
      ++r.misoriented_edges;
    }
  }
  // Boundary loops: follow boundary edges.
  std::set<std::pair<std::uint32_t, std::uint32_t>> visited;
  for (const auto& [a, outs] : boundary_next)
    for (std::uint32_t b : outs) {
      if (visited.count({a, b})) continue;
      ++r.boundary_loops;
      std::uint32_t x = a, y = b;
      while (!visited.count({x, y})) {
        visited.insert({x, y});
        auto it = boundary_next.find(y);
        if (it == boundary_next.end()) break;
        std::uint32_t z = it->second[0];
        for (std::uint32_t c : it->second)
          if (!visited.count({y, c})) z = c;
        x = y;
        y = z;
      }
    }
  std::set<std::size_t> roots;
  for (std::uint32_t v : used) roots.insert(find(v));
  r.components = static_cast<int>(roots.size());
  r.euler = static_cast<long>(used.size()) - static_cast<long>(undirected.size()) + static_cast<long>(m.triangles.size());
  // Vertex fans: the triangles around a vertex must form one connected fan.
  std::map<std::uint32_t, std::vector<std::pair<std::uint32_t, std::uint32_t>>> around;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k)
      around[t[static_cast<std::size_t>(k)]].push_back({t[static_cast<std::size_t>((k + 1) % 3)], t[static_cast<std::size_t>((k + 2) % 3)]});
  for (const auto& [v, link] : around) {
    std::map<std::uint32_t, std::uint32_t> p;
    std::function<std::uint32_t(std::uint32_t)> f = [&](std::uint32_t x) {
      if (!p.count(x)) p[x] = x;
      return p[x] == x ? x : (p[x] = f(p[x]));
    };
    for (const auto& [a, b] : link) p[f(a)] = f(b);
    std::set<std::uint32_t> rs;
    for (const auto& [a, b] : link) rs.insert(f(a));
    if (rs.size() > 1) ++r.non_manifold_vertices;
  }
  return r;
}

}  // namespace saddle::testing

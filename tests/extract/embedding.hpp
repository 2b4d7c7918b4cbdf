// Intersecting triangle pairs of an extracted mesh, counted with the exact predicates of
// src/topology/embedding.hpp. Triangles are grouped by the cell that holds them (the cell of
// the centroid: a triangle lies in its closed cell and never in a face, so its centroid is
// strictly inside); pairs are tested within each cell and, when `neighbours` is set, also
// between face-, edge- and corner-adjacent cells, which checks the per-cell argument of
// docs/algorithms.md ("Embedding") instead of assuming it.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <fmt/format.h>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"
#include "topology/embedding.hpp"

namespace saddle::testing {

struct EmbeddingReport {
  std::uint64_t pairs = 0;          // intersecting pairs
  std::uint64_t cells = 0;          // cells holding at least one such pair
  std::uint64_t neighbour_pairs = 0;  // of them, pairs from two different cells
  std::string first;                // the first offending pair, for the failure message
};

inline EmbeddingReport embedding_report(const Mesh& m, const Volume& v, bool neighbours = false) {
  const auto dims = v.dims();
  const auto origin = v.origin();
  const auto spacing = v.spacing();
  auto cell_of = [&](const Triangle& t) {
    std::int64_t c[3];
    for (int a = 0; a < 3; ++a) {
      const auto k = static_cast<std::size_t>(a);
      double x = 0;
      for (int n = 0; n < 3; ++n) x += double(m.positions[t[static_cast<std::size_t>(n)]][k]);
      x = (x / 3.0 - origin[k]) / spacing[k];
      c[a] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(x)), 0, dims[k] - 2);
    }
    return c[0] + dims[0] * (c[1] + dims[1] * c[2]);
  };
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> by_cell;
  for (std::uint32_t i = 0; i < m.triangles.size(); ++i) by_cell[cell_of(m.triangles[i])].push_back(i);
  EmbeddingReport r;
  auto test = [&](std::uint32_t a, std::uint32_t b, bool across) {
    const Triangle& ta = m.triangles[a];
    const Triangle& tb = m.triangles[b];
    const auto ba = topology::box_of(m.positions[ta[0]], m.positions[ta[1]], m.positions[ta[2]]);
    const auto bb = topology::box_of(m.positions[tb[0]], m.positions[tb[1]], m.positions[tb[2]]);
    if (!topology::boxes_overlap(ba, bb)) return false;
    if (!topology::triangles_intersect(m.positions.data(), ta, tb)) return false;
    ++r.pairs;
    r.neighbour_pairs += across;
    if (r.first.empty()) {
      auto p = [&](std::uint32_t id) {
        const auto& q = m.positions[id];
        return fmt::format("({} {} {})", q[0], q[1], q[2]);
      };
      r.first = fmt::format("triangles {} [{} {} {}] and {} [{} {} {}]", a, p(ta[0]), p(ta[1]), p(ta[2]), b, p(tb[0]),
                            p(tb[1]), p(tb[2]));
    }
    return true;
  };
  std::vector<std::int64_t> keys;
  for (const auto& kv : by_cell) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end());
  for (std::int64_t key : keys) {
    const auto& tris = by_cell[key];
    bool bad = false;
    for (std::size_t i = 0; i < tris.size(); ++i)
      for (std::size_t j = i + 1; j < tris.size(); ++j) bad |= test(tris[i], tris[j], false);
    if (neighbours) {
      const std::int64_t ci = key % dims[0], cj = (key / dims[0]) % dims[1], ck = key / (dims[0] * dims[1]);
      for (std::int64_t dz = -1; dz <= 1; ++dz)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dx = -1; dx <= 1; ++dx) {
            const std::int64_t ni = ci + dx, nj = cj + dy, nk = ck + dz;
            if (ni < 0 || nj < 0 || nk < 0 || ni > dims[0] - 2 || nj > dims[1] - 2 || nk > dims[2] - 2) continue;
            const std::int64_t other = ni + dims[0] * (nj + dims[1] * nk);
            if (other <= key) continue;  // each unordered pair of cells once
            const auto it = by_cell.find(other);
            if (it == by_cell.end()) continue;
            for (std::uint32_t a : tris)
              for (std::uint32_t b : it->second) bad |= test(a, b, true);
          }
    }
    r.cells += bad;
  }
  return r;
}

}  // namespace saddle::testing

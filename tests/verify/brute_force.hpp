// Independent references for analyze_cell: a brute-force flood fill of the sampled trilinear
// function, and the distance of a cell from a topology change.
#pragma once

#include <array>

namespace saddle::test {

// Samples F on the (n+1)^3 grid of the cell and flood-fills each colour (black = F >= iso) with
// 6-adjacency, in the cell and on its surface. Along an axis-parallel segment F is linear, so two
// adjacent samples of one colour are joined by a segment of that colour: every join the fill
// finds is real, and a finer grid can only join more.
struct BruteForce {
  std::array<int, 8> cell_label{};  // equal <=> corners joined in the cell (by the sampled paths)
  int cell_regions = 0;             // distinct corner regions in the cell
  int surface_regions = 0;          // distinct corner regions on the cell surface
};
BruteForce brute_force(const std::array<double, 8>& values, double iso, int n);

// The smallest |F - iso| over the critical points of F on each stratum of the closed cell
// (corners, face saddles inside their faces, body saddles of docs/algorithms.md inside the
// cell), divided by the range of the corner values. Small = near-degenerate.
double cell_margin(const std::array<double, 8>& values, double iso);

}  // namespace saddle::test

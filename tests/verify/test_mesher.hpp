// A small rule-based mesher for verify's tests, written here so the tests need neither the
// extractor nor hand-typed vertex lists: every crossed grid edge gets one vertex at its exact
// crossing; on each cell face the crossings are paired by the asymptotic decider (or the flipped
// decision, to build a broken mesh); the face segments chain into boundary loops oriented with
// white on the left seen from outside the cell (so normals point toward decreasing values); each
// loop becomes a fan of triangles (a disc), or two loops of a chosen cell become a tube.
// It knows nothing of interior tunnels by itself: the caller says which cells get a tube.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <set>
#include <tuple>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle::test {

using Cell = std::array<std::int64_t, 3>;
// A grid face: its lowest grid point and the axis it is normal to.
using GridFace = std::tuple<std::int64_t, std::int64_t, std::int64_t, int>;

struct MesherOptions {
  std::set<GridFace> flipped_faces;  // faces whose decider outcome is reversed (in both cells)
  std::set<Cell> tube_cells;         // cells with exactly two loops, meshed as one tube
  std::set<Cell> centroid_cells;     // discs fanned around a vertex at the loop centroid
};

// Index coordinates = world coordinates (origin 0, spacing 1).
Mesh mesh_by_rule(const Volume& volume, double iso, const MesherOptions& options = {});

// A float64 volume with origin 0, spacing 1 and value(i, j, k) at each sample.
Volume make_volume(const Index3& dims, const std::function<double(std::int64_t, std::int64_t, std::int64_t)>& value);
// A volume of `dims` filled with `padding`, with one cell at `at` set to the 8 values (corner
// order n = x + 2y + 4z).
Volume embed_cell(const Index3& dims, const Cell& at, const std::array<double, 8>& values, double padding);

}  // namespace saddle::test

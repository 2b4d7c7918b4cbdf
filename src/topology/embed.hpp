// Embedded re-triangulation of one cell (docs/algorithms.md, "Embedding").
//
// A table entry fixes a cell's topology: its boundary loops and which loops bound one
// component (a disc or a tube). Its triangles are chosen once per entry, from nominal
// positions, and for some vertex positions two of them cross: one sheet's fan folds through
// another sheet of the same cell, or a tube's zip or ring cuts itself. `embed_cell` keeps the
// topology and searches, at the cell's actual positions, for triangles no two of which
// intersect (exact predicates, topology/embedding.hpp): other fans, other zips, centre
// vertices and rings of interior vertices placed on the trilinear surface. The search is a
// function of the cell's values only, so the result is deterministic.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>

#include "cases/triangulation.hpp"
#include "saddle/mesh.hpp"

namespace saddle::topology {

using cases::Analysis;
using cases::kInterior;
using cases::kMaxInterior;

// The bound every cell keeps (what `saddle verify` checks).
constexpr int kMaxCellTriangles = 24;

// A cell's own triangles, replacing its table entry's: local ids as in Entry (0..11 edge
// vertices, kInterior + k the k-th interior vertex), interior vertices in cell coordinates.
struct CellMesh {
  std::uint8_t count = 0, interior_count = 0;
  std::array<std::array<std::uint8_t, 3>, kMaxCellTriangles> tris{};
  std::array<std::array<double, 3>, kMaxInterior> interior{};
};

// What the search knows of the cell: its shifted values (F - t, corner order of cube.hpp),
// the cell coordinates of its edge vertices, their positions as the mesh will hold them, and
// the map from cell coordinates to those positions (the extractor's own float conversion).
struct CellGeometry {
  const double* s = nullptr;
  std::array<std::array<double, 3>, 12> edge_local{};
  std::array<Vec3f, kInterior + kMaxInterior> positions{};  // [0, 12): edge vertices
  std::function<Vec3f(const std::array<double, 3>&)> world;
};

// Searches for triangles of configuration `a` (a valid analysis of the cell's colouring and
// decisions) that are pairwise disjoint except at shared vertices and edges, with at most
// kMaxCellTriangles triangles and kMaxInterior interior vertices, preferring candidates whose
// interior vertices keep kInteriorSeparation (below) from each other. Returns false when the
// bounded search finds none.
bool embed_cell(const Analysis& a, CellGeometry& g, CellMesh& out);

// Two interior vertices of one cell are at least this far apart along some axis (cell
// coordinates: their Chebyshev distance is >= kInteriorSeparation), four times the 1/256 clamp.
// Where spacing/256 is at least the float32 resolution of the coordinates (hypothesis (H) of
// docs/algorithms.md) that is four units in the last place or more, so after rounding the
// written positions differ by more than the 2 units `saddle verify` welds: the mesh never
// holds two near-coincident interior vertices, whatever the origin. Edge vertices need no such
// bound (they lie on distinct edges, clamped 1/256 inside them, and interior vertices 1/256
// inside the cell).
constexpr double kInteriorSeparation = 1.0 / 64.0;

// Whether cell points a and b keep kInteriorSeparation along some axis.
inline bool interior_separated(const double* a, const double* b) {
  return std::abs(a[0] - b[0]) >= kInteriorSeparation || std::abs(a[1] - b[1]) >= kInteriorSeparation ||
         std::abs(a[2] - b[2]) >= kInteriorSeparation;
}

// Moves cell point p onto the surface {s = 0} of the trilinear interpolant by Newton steps
// along the gradient, kept inside the cell by `clamp` (the pipeline's rule for its interior
// vertices).
void project_to_surface(const double* s, double clamp, double* p);

}  // namespace saddle::topology

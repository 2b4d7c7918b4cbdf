// Moving vertices after extraction without losing the certificate (docs/algorithms.md,
// "Constrained smoothing" and "Trimonotonic interpolants"): every vertex moves only on its
// carrier, an edge vertex along its own crossed grid edge and an interior vertex inside its
// cell, at least kSmoothMargin from the ends and faces, so colours, crossings and each cell's
// topology are those of the extracted mesh. Two triangles of different cells can meet only in
// what they share on the common face, for any positions on the carriers; within a cell the
// moved triangles are tested with the extractor's exact check, and the moves of a cell that
// would cross or collapse are backed off (the vertices keep their previous positions), in
// rounds until no tested cell fails. Every step reads the previous positions only (Jacobi),
// so the result is the same for any thread count.
#pragma once

#include <cstdint>
#include <functional>

#include "extract/pipeline.hpp"
#include "saddle/extract.hpp"

namespace saddle::smooth {

struct Result {
  std::uint64_t held_vertices = 0;  // vertices whose move was backed off at least once
};

// Places the vertices of `mesh` (extracted with `carriers`) on options.interpolant's surface,
// then runs options.smooth constrained Taubin iterations; recomputes normals (area-weighted,
// from the triangles) and values (the interpolant at the vertex) when options ask for them.
// `progress` (may be empty) receives fractions in [0, 1] on the calling thread.
Result apply(const VolumeView& volume, double iso, const ExtractOptions& options, const pipeline::Carriers& carriers,
             Mesh& mesh, const std::function<void(double)>& progress);

}  // namespace saddle::smooth

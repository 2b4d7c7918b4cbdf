// Closing an isosurface on the volume's box: the caps that make every component a closed solid.
#pragma once

#include "saddle/extract.hpp"

namespace saddle::closing {

// Appends to `mesh` (as pipeline::run wrote it with `options`) the caps on the six box faces:
// the part of each face where the solid lies ({F >= iso}, or {F < iso} with options.flip),
// bounded by the mesh's own boundary edges on that face. Cap vertices at sample points are
// new (appended after the surface's vertices, in face and square order); the surface's vertices
// on the box are reused, so the caps are welded to it. Throws Error(internal) when the mesh's
// boundary does not close up face square by face square (a broken invariant of the pipeline).
void close_on_box(const VolumeView& volume, double iso, const ExtractOptions& options, Mesh& mesh);

}  // namespace saddle::closing

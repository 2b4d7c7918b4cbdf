// saddle CLI — what each mesh format can hold, and the one rule for asking more of it.
//
// The rule (docs/cli.md, "Output formats"): an output option the chosen format cannot honour
// is a usage error (exit 1) raised before the volume is read, naming the formats that can.
// Nothing asked for is dropped silently. --ascii with OBJ or OFF is honoured, not refused:
// both formats are text already.
#pragma once

#include "saddle/io.hpp"

namespace saddle::cli {

// What the user asked to be written, beyond positions and triangles.
struct MeshRequest {
  bool normals = false;  // --normals: per-vertex normals (PLY, OBJ)
  bool values = false;   // --values: per-vertex values (PLY)
  bool ascii = false;    // --ascii: a text file (PLY as ASCII; OBJ and OFF always; not STL)
  bool components = false;  // --components: per-vertex and per-face component ids (PLY)
};

// Throws Error(usage) with the option as context when `format` cannot store what `request`
// asks for.
void require_format_supports(MeshFormat format, const MeshRequest& request);

}  // namespace saddle::cli

// Independent readers of the two write-only mesh formats, for the tests: each one checks a
// file against its specification's rules and returns the arrays it holds, without any of
// saddle's own code. A broken rule is a GoogleTest failure naming it.
//
// - glTF 2.0 binary (Khronos glTF 2.0 specification, 4.4 GLB): header magic/version/length,
//   chunk order, types and 4-byte padding (spaces after JSON, zeros after BIN), the JSON's
//   asset version, buffer, buffer views (ranges, alignment, targets) and accessors (types,
//   ranges, POSITION min/max equal to the data's true bounds, indices inside the vertex range,
//   unit normals).
// - VTK XML PolyData with raw appended data compressed by vtkZLibDataCompressor and
//   header_type UInt64: the XML parsed with pugixml, every block inflated with zlib and its
//   size compared with the header, arrays packed back to back and nothing after them but the
//   closing tags.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace saddle::test {

// Plain arrays, so that a comparison with a saddle::Mesh is exact and independent.
struct ExportedMesh {
  std::vector<std::array<float, 3>> positions;
  std::vector<std::array<float, 3>> normals;  // empty when the file has none
  std::vector<float> values;                  // empty when the file has none
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

// Checks every rule listed above and returns the mesh; on a broken rule the test fails
// (ADD_FAILURE) and what could be read is returned.
ExportedMesh parse_glb(const std::string& bytes);
ExportedMesh parse_vtp(const std::string& bytes);

}  // namespace saddle::test

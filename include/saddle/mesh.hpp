// saddle — an indexed triangle mesh in world coordinates.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace saddle {

using Vec3f = std::array<float, 3>;
using Triangle = std::array<std::uint32_t, 3>;

// Positions are world coordinates (origin + index * spacing). `normals` and `values` are
// either empty or hold one entry per vertex. Counts are 64-bit (size_t); vertex indices are
// 32-bit, which suffices for up to 4,294,967,295 vertices (48 GB of positions); extraction
// reports Error(too_large) beyond that.
struct Mesh {
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;
  std::vector<float> values;
  std::vector<Triangle> triangles;

  std::size_t vertex_count() const noexcept { return positions.size(); }
  std::size_t triangle_count() const noexcept { return triangles.size(); }
  bool has_normals() const noexcept { return !normals.empty(); }
  bool has_values() const noexcept { return !values.empty(); }
};

}  // namespace saddle

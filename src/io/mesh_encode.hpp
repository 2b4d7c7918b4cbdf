// saddle — the record encoders of the mesh writers (private to src/io).
//
// Each encoder turns a range of a mesh's vertices [v0, v1) or triangles [f0, f1) into the
// bytes of one format, so that a writer holding the whole mesh (mesh_ply.cpp, mesh_stl.cpp)
// and a writer that receives the mesh a piece at a time produce the same bytes by calling the
// same code. Binary encoders write into a caller-sized span (the record sizes below give its
// size) and return the end of what they wrote; they neither allocate nor call through a
// pointer per record, so the loops stay a few stores per record. Text encoders append to an
// fmt buffer.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

#include <fmt/compile.h>
#include <fmt/format.h>

#include "saddle/mesh.hpp"

namespace saddle::io::encode {

// Which optional per-vertex (and per-face) properties a PLY file carries; the header and the
// records both follow it.
struct PlyLayout {
  bool normals = false;
  bool values = false;
  bool components = false;

  static PlyLayout of(const Mesh& mesh) noexcept {
    return {mesh.has_normals(), mesh.has_values(), mesh.has_components()};
  }
  std::size_t vertex_record() const noexcept {
    return 12 + (normals ? 12 : 0) + (values ? 4 : 0) + (components ? 4 : 0);
  }
  std::size_t face_record() const noexcept { return 1 + 3 * 4 + (components ? 4 : 0); }
  // A vertex record is then the position alone, which a little-endian machine stores exactly
  // as Mesh::positions holds it: the vertex section can be written from the mesh's memory.
  bool positions_only() const noexcept { return !normals && !values && !components; }
};

inline constexpr bool kLittleEndianHost = std::endian::native == std::endian::little;

// The PLY header for `vertices` vertices and `faces` triangles.
inline void ply_header(fmt::memory_buffer& out, PlyLayout layout, std::uint64_t vertices,
                       std::uint64_t faces, bool ascii, std::string_view banner) {
  fmt::format_to(fmt::appender(out),
                 "ply\nformat {} 1.0\ncomment {}\nelement vertex {}\n"
                 "property float x\nproperty float y\nproperty float z\n",
                 ascii ? "ascii" : "binary_little_endian", banner, vertices);
  const auto append = [&](std::string_view s) { out.append(s.data(), s.data() + s.size()); };
  if (layout.normals) append("property float nx\nproperty float ny\nproperty float nz\n");
  if (layout.values) append("property float value\n");
  if (layout.components) append("property uint component\n");
  fmt::format_to(fmt::appender(out), "element face {}\nproperty list uchar uint vertex_indices\n", faces);
  if (layout.components) append("property uint component\n");
  append("end_header\n");
}

namespace detail {
template <class T>
inline char* put_le(char* p, T value) noexcept {
  if constexpr (!kLittleEndianHost) {
    auto bytes = std::bit_cast<std::array<unsigned char, sizeof(T)>>(value);
    std::reverse(bytes.begin(), bytes.end());
    value = std::bit_cast<T>(bytes);
  }
  std::memcpy(p, &value, sizeof(T));
  return p + sizeof(T);
}
template <class T, std::size_t N>
inline char* put_le(char* p, const std::array<T, N>& values) noexcept {
  if constexpr (kLittleEndianHost) {
    std::memcpy(p, values.data(), sizeof(T) * N);
    return p + sizeof(T) * N;
  } else {
    for (T v : values) p = put_le(p, v);
    return p;
  }
}
}  // namespace detail

// Binary little-endian PLY vertex records [v0, v1) into `dst`, which must hold
// (v1 - v0) * layout.vertex_record() bytes. Returns the end of the written bytes.
inline char* ply_binary_vertices(const Mesh& mesh, PlyLayout layout, std::size_t v0, std::size_t v1,
                                 char* dst) noexcept {
  const Vec3f* positions = mesh.positions.data();
  if (layout.positions_only()) {
    if constexpr (kLittleEndianHost) {
      std::memcpy(dst, positions + v0, (v1 - v0) * sizeof(Vec3f));
      return dst + (v1 - v0) * sizeof(Vec3f);
    }
  }
  // One loop per layout that occurs in practice, so that no record tests a flag.
  char* p = dst;
  if (layout.normals && !layout.values && !layout.components) {
    const Vec3f* normals = mesh.normals.data();
    for (std::size_t v = v0; v < v1; ++v) p = detail::put_le(detail::put_le(p, positions[v]), normals[v]);
    return p;
  }
  for (std::size_t v = v0; v < v1; ++v) {
    p = detail::put_le(p, positions[v]);
    if (layout.normals) p = detail::put_le(p, mesh.normals[v]);
    if (layout.values) p = detail::put_le(p, mesh.values[v]);
    if (layout.components) p = detail::put_le(p, mesh.vertex_component[v]);
  }
  return p;
}

// Binary PLY face records [f0, f1) (`3`, then three uint32 indices, then the component when
// the layout has one) into `dst`, which must hold (f1 - f0) * layout.face_record() bytes.
inline char* ply_binary_faces(const Mesh& mesh, PlyLayout layout, std::size_t f0, std::size_t f1,
                              char* dst) noexcept {
  const Triangle* triangles = mesh.triangles.data();
  char* p = dst;
  if (!layout.components) {
    for (std::size_t t = f0; t < f1; ++t) {
      *p = 3;
      p = detail::put_le(p + 1, triangles[t]);
    }
    return p;
  }
  for (std::size_t t = f0; t < f1; ++t) {
    *p = 3;
    p = detail::put_le(p + 1, triangles[t]);
    p = detail::put_le(p, mesh.triangle_component[t]);
  }
  return p;
}

// ASCII PLY vertex lines [v0, v1). `{}` is fmt's shortest representation that reads back to
// the same float.
inline void ply_ascii_vertices(fmt::memory_buffer& out, const Mesh& mesh, PlyLayout layout, std::size_t v0,
                               std::size_t v1) {
  for (std::size_t v = v0; v < v1; ++v) {
    const Vec3f& p = mesh.positions[v];
    fmt::format_to(fmt::appender(out), FMT_COMPILE("{} {} {}"), p[0], p[1], p[2]);
    if (layout.normals) {
      const Vec3f& n = mesh.normals[v];
      fmt::format_to(fmt::appender(out), FMT_COMPILE(" {} {} {}"), n[0], n[1], n[2]);
    }
    if (layout.values) fmt::format_to(fmt::appender(out), FMT_COMPILE(" {}"), mesh.values[v]);
    if (layout.components) fmt::format_to(fmt::appender(out), FMT_COMPILE(" {}"), mesh.vertex_component[v]);
    out.push_back('\n');
  }
}

// ASCII PLY face lines [f0, f1).
inline void ply_ascii_faces(fmt::memory_buffer& out, const Mesh& mesh, PlyLayout layout, std::size_t f0,
                            std::size_t f1) {
  for (std::size_t i = f0; i < f1; ++i) {
    const Triangle& t = mesh.triangles[i];
    fmt::format_to(fmt::appender(out), FMT_COMPILE("3 {} {} {}"), t[0], t[1], t[2]);
    if (layout.components) fmt::format_to(fmt::appender(out), FMT_COMPILE(" {}"), mesh.triangle_component[i]);
    out.push_back('\n');
  }
}

}  // namespace saddle::io::encode

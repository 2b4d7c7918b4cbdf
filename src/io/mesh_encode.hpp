// saddle — the record encoders of the mesh writers: PLY, STL, OBJ, OFF (private to src/io).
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
#include <cmath>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

#include <fmt/compile.h>
#include <fmt/format.h>

#include "io/mesh_formats.hpp"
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

// ---- STL ----------------------------------------------------------------------------------

inline constexpr std::size_t kStlFacetSize = 50;
// The 80 bytes of text and the triangle count before the facets.
inline constexpr std::size_t kStlHeaderSize = 84;

// The binary STL header into `dst` (kStlHeaderSize bytes): "binary STL <banner>" padded with
// zeros (never "solid" first, which readers would take for ASCII STL), then the count.
inline void stl_header(char* dst, std::string_view banner, std::uint32_t triangles) noexcept {
  std::memset(dst, 0, kStlHeaderSize - 4);
  constexpr std::string_view kPrefix = "binary STL ";
  const std::size_t prefix = std::min(kPrefix.size(), kStlHeaderSize - 4);
  std::memcpy(dst, kPrefix.data(), prefix);
  std::memcpy(dst + prefix, banner.data(), std::min(banner.size(), kStlHeaderSize - 4 - prefix));
  detail::put_le(dst + kStlHeaderSize - 4, triangles);
}

// Binary STL facets of triangles [f0, f1) into `dst` ((f1 - f0) * kStlFacetSize bytes): the
// unit normal of the triangle, its three corners, and a zero attribute count. `positions` holds
// the vertices from `first_vertex` on (a streamed piece of the mesh): vertex v is
// positions[v - first_vertex].
inline char* stl_binary_facets(const Vec3f* positions, std::uint64_t first_vertex, const Triangle* triangles,
                               std::size_t f0, std::size_t f1, char* dst) noexcept {
  char* p = dst;
  for (std::size_t t = f0; t < f1; ++t) {
    const Vec3f& a = positions[triangles[t][0] - first_vertex];
    const Vec3f& b = positions[triangles[t][1] - first_vertex];
    const Vec3f& c = positions[triangles[t][2] - first_vertex];
    // The facet normal in double: float cross products of long thin triangles lose most of
    // their digits to cancellation.
    const double ux = double{b[0]} - a[0], uy = double{b[1]} - a[1], uz = double{b[2]} - a[2];
    const double vx = double{c[0]} - a[0], vy = double{c[1]} - a[1], vz = double{c[2]} - a[2];
    double nx = uy * vz - uz * vy;
    double ny = uz * vx - ux * vz;
    double nz = ux * vy - uy * vx;
    const double length = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (length > 0 && std::isfinite(length)) {
      nx /= length;
      ny /= length;
      nz /= length;
    } else {
      nx = ny = nz = 0;  // a degenerate triangle has no direction
    }
    const std::array<float, 12> facet{
        static_cast<float>(nx), static_cast<float>(ny), static_cast<float>(nz),
        a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]};
    p = detail::put_le(p, facet);
    p = detail::put_le(p, std::uint16_t{0});  // attribute byte count: unused
  }
  return p;
}

// ---- OBJ and OFF text -------------------------------------------------------------------

// OBJ `v` lines (or `vn` lines with `normals`) for points [v0, v1).
inline void obj_vertices(fmt::memory_buffer& out, const Vec3f* points, bool normals, std::size_t v0, std::size_t v1) {
  for (std::size_t v = v0; v < v1; ++v) {
    const Vec3f& p = points[v];
    if (normals) {
      fmt::format_to(fmt::appender(out), FMT_COMPILE("vn {} {} {}\n"), p[0], p[1], p[2]);
    } else {
      fmt::format_to(fmt::appender(out), FMT_COMPILE("v {} {} {}\n"), p[0], p[1], p[2]);
    }
  }
}

// OBJ `f` lines for triangles [f0, f1), indices counted from 1 (`i//i` with normals).
inline void obj_faces(fmt::memory_buffer& out, const Triangle* triangles, bool normals, std::size_t f0,
                      std::size_t f1) {
  for (std::size_t i = f0; i < f1; ++i) {
    const Triangle& t = triangles[i];
    // Widened first so that index 4294967295 does not wrap to 0.
    const std::uint64_t a = std::uint64_t{t[0]} + 1;
    const std::uint64_t b = std::uint64_t{t[1]} + 1;
    const std::uint64_t c = std::uint64_t{t[2]} + 1;
    if (normals) {
      fmt::format_to(fmt::appender(out), FMT_COMPILE("f {0}//{0} {1}//{1} {2}//{2}\n"), a, b, c);
    } else {
      fmt::format_to(fmt::appender(out), FMT_COMPILE("f {} {} {}\n"), a, b, c);
    }
  }
}

// OFF vertex lines [v0, v1).
inline void off_vertices(fmt::memory_buffer& out, const Vec3f* positions, std::size_t v0, std::size_t v1) {
  for (std::size_t v = v0; v < v1; ++v) {
    const Vec3f& p = positions[v];
    fmt::format_to(fmt::appender(out), FMT_COMPILE("{} {} {}\n"), p[0], p[1], p[2]);
  }
}

// OFF face lines [f0, f1).
inline void off_faces(fmt::memory_buffer& out, const Triangle* triangles, std::size_t f0, std::size_t f1) {
  for (std::size_t i = f0; i < f1; ++i) {
    const Triangle& t = triangles[i];
    fmt::format_to(fmt::appender(out), FMT_COMPILE("3 {} {} {}\n"), t[0], t[1], t[2]);
  }
}

}  // namespace saddle::io::encode

namespace saddle::io {

// ---- the sections of each file, for write_mesh and the streaming writers (mesh_stream.cpp) ----
//
// write_mesh writes a whole Mesh at once; the streaming writers write the header last, once the
// counts are known, and every section as its parts arrive. Both go through these, so a streamed
// file has the bytes of the one write_mesh writes.

// PLY (mesh_ply.cpp): the header for these counts and properties; then write_ply_binary_body
// and write_ply_ascii_body write a mesh's vertex records followed by its face records, so a
// mesh holding only vertices (or only triangles, with any indices) gives one section's part.
void write_ply_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t faces, bool normals, bool values,
                      bool components, bool ascii);
void write_ply_binary_body(const Mesh& mesh, OutputBuffer& out);
void write_ply_ascii_body(const Mesh& mesh, OutputBuffer& out);

// OBJ (mesh_obj.cpp): header comment, `v` lines, `vn` lines, `f` lines (1-based indices;
// `f a//a ...` when the file has normals).
void write_obj_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t triangles);
void write_obj_positions(OutputBuffer& out, const Vec3f* positions, std::size_t count);
void write_obj_normals(OutputBuffer& out, const Vec3f* normals, std::size_t count);
void write_obj_faces(OutputBuffer& out, const Triangle* triangles, std::size_t count, bool normals);

// OFF (mesh_off.cpp): "OFF" and the counts, vertex lines, face lines.
void write_off_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t triangles);
void write_off_positions(OutputBuffer& out, const Vec3f* positions, std::size_t count);
void write_off_faces(OutputBuffer& out, const Triangle* triangles, std::size_t count);

// Binary STL (mesh_stl.cpp): the 84-byte header with the triangle count (Error(too_large)
// naming `file` past 2^32 - 1), then 50-byte facets. `positions` holds the vertices
// [first_vertex, ...) that the triangles' indices name.
void write_stl_header(OutputBuffer& out, std::uint64_t triangles, const AtomicFile& file);
void write_stl_facets(OutputBuffer& out, const Vec3f* positions, std::uint64_t first_vertex,
                      const Triangle* triangles, std::size_t count);

}  // namespace saddle::io

// saddle — the sections of each mesh file format, encoded separately (private to src/io).
//
// write_mesh writes a whole Mesh at once; the streaming writers (mesh_stream.cpp) write the
// header last, once the counts are known, and every section as its parts arrive. Both go
// through these encoders, so a streamed file has the bytes of the one write_mesh writes.
#pragma once

#include <cstddef>
#include <cstdint>

#include "io/mesh_formats.hpp"

namespace saddle::io {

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

// saddle — writing a mesh file while the mesh is being made (private to src/io; used by the
// out-of-core extraction, extract/stream.cpp).
//
// Every format saddle streams (binary or ASCII PLY, OBJ, OFF, binary STL) puts counts in its
// header and all vertices before any face, while an extraction in slabs makes vertices and
// faces together. So each section goes to its own spool, a temporary file beside the output
// (the same file system, registered for removal like every AtomicFile), and commit() writes
// the header with the final counts and then the spools, in order, into the output's own
// AtomicFile. The input is read once (a compressed volume is decoded once) at the price of
// writing the mesh twice; the spools' pages sit in the page cache, not in the process. The
// bytes are those write_mesh writes for the whole mesh (same encoders, mesh_encode.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh.hpp"

namespace saddle::io {

class MeshStreamWriter {
 public:
  // Writes `target` atomically at commit(); `fd` >= 0 writes that open descriptor instead
  // (standard output, named `target` in messages), with the spools in the temporary
  // directory. Throws Error(usage) for a format that cannot stream (VTP, GLB), Error(output)
  // when a spool cannot be created.
  MeshStreamWriter(const std::filesystem::path& target, MeshFormat format, bool ascii, bool normals, bool values,
                   int fd = -1);
  ~MeshStreamWriter();
  MeshStreamWriter(const MeshStreamWriter&) = delete;
  MeshStreamWriter& operator=(const MeshStreamWriter&) = delete;

  // Appends the next part: vertices [first_vertex, first_vertex + vertices) from `chunk`
  // (whose positions may go on past them, for STL facets that use the next part's vertices)
  // and every triangle of `chunk`, whose indices are global. `chunk`'s arrays are lent to the
  // encoders and put back before returning.
  void add(Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices);
  // Writes the header and the sections into the output and renames it into place.
  void commit();

  std::uint64_t vertices() const noexcept { return vertices_; }
  std::uint64_t triangles() const noexcept { return triangles_; }
  // STL facets hold positions: parts must carry the next layer's edge vertices.
  bool needs_next_positions() const noexcept { return format_ == MeshFormat::stl; }
  std::uint64_t bytes_written() const noexcept { return bytes_; }
  // Memory one writer holds at most (its spools' buffers), and what all writers of a process
  // share, since they encode one part at a time.
  static std::uint64_t buffer_bytes() noexcept;
  static std::uint64_t shared_buffer_bytes() noexcept;

 private:
  std::filesystem::path target_;
  MeshFormat format_;
  bool ascii_, normals_, values_;
  int fd_;
  std::vector<std::unique_ptr<AtomicFile>> spools_;
  std::uint64_t vertices_ = 0, triangles_ = 0, bytes_ = 0;
};

}  // namespace saddle::io

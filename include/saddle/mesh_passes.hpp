// saddle — a mesh file read in passes, never held, whatever its format: for verifying a mesh
// larger than memory (verify_mesh with VerifyMeshPasses, saddle/verify.hpp). Implemented by io
// (src/io/mesh_passes.cpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "saddle/io.hpp"

namespace saddle {

// What a MeshPassReader may use while it prepares the passes: an STL's corners are welded
// (to read_stl's vertices) by sorting them on disk, holding at most `memory_budget` bytes of
// them (0: 64 MiB) in temporary files in `temp_directory` (empty: $TMPDIR, or /tmp), unnamed.
struct MeshPassOptions {
  std::uint64_t memory_budget = 0;
  std::string temp_directory;
};

// Any mesh file that can be read in passes, as PlyPassReader reads a PLY: PLY, OFF, OBJ, GLB,
// STL and VTP (mesh_reads_in_passes). Each read() hands out the positions and triangles read_mesh gives
// (polygons fanned as read_mesh fans them, OBJ's negative indices resolved), in input order,
// in consecutive chunks of at most 65536, or throws read_mesh's Error for the file. The
// constructor reads a PLY's or OFF's header, and an OBJ or GLB file once through (an OBJ's counts
// are known only at its end; a GLB's errors only once its indices are read), throwing there any
// error read_mesh would; Error(bad_input) for a file of another format. An STL is read once
// through by the constructor, which welds its corners as read_stl does within options (the
// welded mesh, 12 bytes per vertex and per triangle, goes to an unnamed temporary file there;
// Error(output) naming the directory when it cannot be written) and each read() reads that
// back. A VTP's constructor parses its XML (held, with its DOM, for the reader's life: the whole
// mesh where its arrays are inline, ascii or binary; a few KiB before appended data) and
// decodes every array through once, finding read_mesh's errors; a pass decodes the arrays a
// piece at a time (appended data: the mapped pages behind given back). A read holds the file's window (about 1 MiB; a GLB: its JSON and the mapped pages of
// about 1 MiB of the accessor being read, those behind it given back) and two chunks.
class MeshPassReader {
 public:
  using Chunks = PlyPassReader::Chunks;
  explicit MeshPassReader(const std::filesystem::path& path, const MeshPassOptions& options = {});
  ~MeshPassReader();
  MeshPassReader(const MeshPassReader&) = delete;
  MeshPassReader& operator=(const MeshPassReader&) = delete;

  MeshFormat format() const noexcept;
  std::uint64_t vertex_count() const noexcept;
  std::uint64_t face_count() const noexcept;  // faces (polygons) in the file
  // Bytes per vertex of read_mesh's Mesh for this file: 12, 12 more with normals, 4 with values.
  std::uint64_t mesh_vertex_bytes() const noexcept;
  // Bytes the reader holds for its whole life besides a read's window and chunks: a VTP's XML
  // and DOM (counted as three times the XML's size); 0 for the other formats.
  std::uint64_t held_bytes() const noexcept;
  void read(const Chunks& chunks) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
// Whether MeshPassReader reads `path`: its format (from the extension, or from its first
// bytes where the extension names none, as read_mesh decides) is PLY, OFF, OBJ, GLB, STL or VTP. False for
// a file that cannot be opened (read_mesh then names the problem).
bool mesh_reads_in_passes(const std::filesystem::path& path);

}  // namespace saddle

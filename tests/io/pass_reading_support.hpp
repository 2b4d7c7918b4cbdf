// Shared by the tests of the mesh pass readers (PlyPassReader, MeshPassReader): a mesh as bytes,
// read whole by read_mesh or in two passes of chunks by a pass reader, or the error it gave.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "saddle/io.hpp"

namespace saddle::test {

template <class T>
std::string bytes_of(const T* items, std::size_t n) {
  return std::to_string(n) + ":" + std::string(reinterpret_cast<const char*>(items), n * sizeof(T));
}

inline std::string error_text(const Error& e) {
  return "error " + std::to_string(static_cast<int>(e.code())) + " " + e.context() + " | " + e.problem() + " | " +
         e.hint();
}

// `vertex_bytes`: the bytes a vertex of the mesh holds (position, normal, value).
inline std::string read_whole(const std::filesystem::path& path, std::uint64_t* vertex_bytes = nullptr) {
  try {
    const Mesh mesh = read_mesh(path);
    if (vertex_bytes != nullptr)
      *vertex_bytes = 12 * (mesh.has_normals() ? 2 : 1) + (mesh.has_values() ? 4 : 0);
    return "mesh " + bytes_of(mesh.positions.data(), mesh.positions.size()) +
           bytes_of(mesh.triangles.data(), mesh.triangles.size());
  } catch (const Error& e) {
    return error_text(e);
  }
}

// Two passes of `Reader`; the second must hand out what the first did. `order` records the
// element order ('v' and 't' runs); `vertex_bytes` is the reader's mesh_vertex_bytes(), where
// it has one.
template <class Reader>
std::string read_in_passes_of(const std::filesystem::path& path, std::string* order, std::uint64_t* vertex_bytes) {
  try {
    const Reader reader(path);
    if constexpr (requires { reader.mesh_vertex_bytes(); })
      if (vertex_bytes != nullptr) *vertex_bytes = reader.mesh_vertex_bytes();
    std::string first_pass;
    for (int pass = 0; pass < 2; ++pass) {
      Buffer<Vec3f> positions;
      Buffer<Triangle> triangles;
      std::string seen;
      typename Reader::Chunks chunks;
      chunks.vertices = [&](std::uint64_t first, const Vec3f* p, std::size_t n) {
        EXPECT_EQ(first, positions.size());
        EXPECT_GT(n, 0u);
        EXPECT_LE(n, 65536u);
        positions.insert(positions.end(), p, p + n);
        if (seen.empty() || seen.back() != 'v') seen += 'v';
      };
      chunks.triangles = [&](std::uint64_t first, const Triangle* t, std::size_t n) {
        EXPECT_EQ(first, triangles.size());
        EXPECT_GT(n, 0u);
        EXPECT_LE(n, 65536u + 4096u);
        triangles.insert(triangles.end(), t, t + n);
        if (seen.empty() || seen.back() != 't') seen += 't';
      };
      reader.read(chunks);
      EXPECT_EQ(positions.size(), reader.vertex_count()) << path;
      const std::string got = "mesh " + bytes_of(positions.data(), positions.size()) +
                              bytes_of(triangles.data(), triangles.size());
      if (pass == 0) first_pass = got;
      EXPECT_EQ(got, first_pass) << path;
      if (order != nullptr) *order = seen;
    }
    return first_pass;
  } catch (const Error& e) {
    return error_text(e);
  }
}

}  // namespace saddle::test

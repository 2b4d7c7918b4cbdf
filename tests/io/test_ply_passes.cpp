// PlyPassReader: every PLY fixture (good, malformed, the fuzzers' findings) read in passes gives
// read_mesh's positions and triangles, in input order, in consecutive chunks of at most 65536,
// or fails with read_mesh's error (code, file, problem, hint), whatever the chunk size of the
// file window; a pass can be repeated; a mesh larger than a chunk whose faces come before its
// vertices is handed out whole in the file's element order.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "io/mesh_formats.hpp"
#include "saddle/io.hpp"
#include "pass_reading_support.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

std::string read_in_passes(const fs::path& path, std::string* order = nullptr) {
  return read_in_passes_of<PlyPassReader>(path, order, nullptr);
}

TEST(PlyPasses, EveryPlyFixtureReadsAsReadMeshDoes) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(mesh_data("")))
    if (e.is_regular_file() && e.path().extension() == ".ply") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 20u);
  std::size_t meshes = 0, errors = 0;
  for (const fs::path& file : files) {
    const std::string whole = read_whole(file);
    (whole.starts_with("mesh") ? meshes : errors) += 1;
    for (std::size_t chunk : {std::size_t{3}, std::size_t{4096}, std::size_t{0}}) {
      const ChunkSize scope(chunk);
      EXPECT_EQ(read_in_passes(file), whole) << file << ", chunks of " << chunk;
    }
  }
  EXPECT_GT(meshes, 5u);
  EXPECT_GT(errors, 10u);
}

TEST(PlyPasses, ALargeMeshWithItsFacesFirstIsHandedOutInFileOrder) {
  ScratchDir dir;
  // 70000 vertices on a line and quads over them, faces first, with normals and an extra
  // property that are read past: more than one chunk of each.
  const std::size_t n = 70000;
  std::string header = "ply\nformat binary_little_endian 1.0\nelement face " + std::to_string(n / 2 - 1) +
                       "\nproperty list uchar int vertex_indices\nelement vertex " + std::to_string(n) +
                       "\nproperty float x\nproperty uchar flag\nproperty float y\nproperty float z\n"
                       "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
  std::string body;
  for (std::size_t q = 0; q + 1 < n / 2; ++q) {
    body += static_cast<char>(4);
    for (const std::size_t v : {2 * q, 2 * q + 1, 2 * q + 3, 2 * q + 2}) {
      const auto index = static_cast<std::int32_t>(v);
      body.append(reinterpret_cast<const char*>(&index), 4);
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    const float p[3] = {static_cast<float>(v / 2), static_cast<float>(v % 2), 0.5f};
    body.append(reinterpret_cast<const char*>(&p[0]), 4);
    body += 'x';
    body.append(reinterpret_cast<const char*>(&p[1]), 8);
    const float normal[3] = {0.0f, 0.0f, 1.0f};
    body.append(reinterpret_cast<const char*>(normal), 12);
  }
  write_bytes(dir / "faces_first.ply", header + body);
  std::string order;
  EXPECT_EQ(read_in_passes(dir / "faces_first.ply", &order), read_whole(dir / "faces_first.ply"));
  EXPECT_EQ(order, "tv");
  const PlyPassReader reader(dir / "faces_first.ply");
  EXPECT_EQ(reader.vertex_count(), n);
  EXPECT_EQ(reader.face_count(), n / 2 - 1);
  EXPECT_EQ(reader.mesh_vertex_bytes(), 24u);  // positions and normals, as read_mesh holds them
}

}  // namespace
}  // namespace saddle::test

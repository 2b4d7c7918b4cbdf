// MeshPassReader: every PLY, OFF, OBJ and GLB fixture (good, malformed, the fuzzers' findings)
// read in passes gives read_mesh's positions and triangles, in input order, in consecutive chunks
// of at most 65536, or fails with read_mesh's error (code, file, problem, hint), whatever the
// chunk size of the file window; a pass can be repeated; OBJ's relative indices, polygons and
// corner forms, OFF's polygons and comments, GLB's primitives, strides and index types are read
// as read_mesh reads them; the vertices of a file that lists them first all come before the
// first triangle; other formats are refused.
#include <algorithm>
#include <string>
#include <vector>

#include "io/mesh_formats.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh_passes.hpp"
#include "pass_reading_support.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

std::string read_in_passes(const fs::path& path, std::uint64_t* vertex_bytes = nullptr, std::string* order = nullptr) {
  return read_in_passes_of<MeshPassReader>(path, order, vertex_bytes);
}

TEST(MeshPasses, EveryPlyOffAndObjFixtureReadsAsReadMeshDoes) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(mesh_data("")))
    if (e.is_regular_file() && (e.path().extension() == ".ply" || e.path().extension() == ".off" ||
                                e.path().extension() == ".obj" || e.path().extension() == ".glb"))
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 60u);
  std::size_t meshes[3] = {}, errors[3] = {};
  for (const fs::path& file : files) {
    const std::size_t kind = file.extension() == ".ply" ? 0 : file.extension() == ".off" ? 1 : 2;  // GLB: with OBJ
    std::uint64_t whole_bytes = 0;
    const std::string whole = read_whole(file, &whole_bytes);
    (whole.starts_with("mesh") ? meshes : errors)[kind] += 1;
    for (std::size_t chunk : {std::size_t{3}, std::size_t{4096}, std::size_t{0}}) {
      const ChunkSize scope(chunk);
      std::uint64_t pass_bytes = 0;
      EXPECT_EQ(read_in_passes(file, &pass_bytes), whole) << file << ", chunks of " << chunk;
      if (whole.starts_with("mesh")) {
        EXPECT_EQ(pass_bytes, whole_bytes) << file;
      }
    }
  }
  for (std::size_t kind = 0; kind < 3; ++kind) {
    EXPECT_GT(meshes[kind], 3u) << kind;
    EXPECT_GT(errors[kind], 4u) << kind;
  }
}

TEST(MeshPasses, ObjRelativeIndicesPolygonsAndCornerFormsAreReadMeshs) {
  ScratchDir dir;
  // Negative indices, a pentagon, v/vt, v//vn and v/vt/vn corners, faces between vertices,
  // a face before the vertex it names, comments, groups and texture coordinates.
  write_bytes(dir / "forms.obj",
              "# a comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0 # trailing\nvt 0 0\nvn 0 0 1\n"
              "f -3 -2 -1\ng part\nv 0 1 0\nv 0.5 2 0\nf 1/1 2/1 3/1 5/1 4/1\nf 1//1 3//1 4//1\n"
              "f 6/1/1 1/1/1 2/1/1\nv 2 2 2\ns off\nusemtl m\nf -1 -2 -3\n");
  EXPECT_EQ(read_in_passes(dir / "forms.obj"), read_whole(dir / "forms.obj"));
  EXPECT_TRUE(read_whole(dir / "forms.obj").starts_with("mesh 6:"));
  const MeshPassReader reader(dir / "forms.obj");
  EXPECT_EQ(reader.format(), MeshFormat::obj);
  EXPECT_EQ(reader.vertex_count(), 6u);
  EXPECT_EQ(reader.face_count(), 5u);
}

TEST(MeshPasses, OffPolygonsAndCommentsAreReadMeshs) {
  ScratchDir dir;
  write_bytes(dir / "poly.off",
              "# header comment\nNOFF # normals follow\n\n5 3 0\n0 0 0 0 0 1\n1 0 0 0 0 1 # c\n1 1 0 0 0 1\n"
              "# between\n0 1 0 0 0 1\n0.5 2 0 0 0 1\n5 0 1 2 4 3 0.5 0.5 0.5\n2 0 1\n3 2 3 0\n");
  std::uint64_t whole_bytes = 0, pass_bytes = 0;
  EXPECT_EQ(read_in_passes(dir / "poly.off", &pass_bytes), read_whole(dir / "poly.off", &whole_bytes));
  EXPECT_TRUE(read_whole(dir / "poly.off").starts_with("mesh 5:"));
  EXPECT_EQ(pass_bytes, 24u);
  EXPECT_EQ(whole_bytes, 24u);
  const MeshPassReader reader(dir / "poly.off");
  EXPECT_EQ(reader.vertex_count(), 5u);
  EXPECT_EQ(reader.face_count(), 3u);
}

TEST(MeshPasses, VerticesListedFirstAllComeBeforeTheFirstTriangle) {
  ScratchDir dir;
  // More than a chunk of each: a strip of 70000 vertices and its quads.
  const std::size_t n = 70000;
  std::string obj, off = "OFF\n" + std::to_string(n) + " " + std::to_string(n / 2 - 1) + " 0\n";
  for (std::size_t v = 0; v < n; ++v) {
    const std::string p = std::to_string(v / 2) + " " + std::to_string(v % 2) + " 0.5\n";
    obj += "v " + p;
    off += p;
  }
  for (std::size_t q = 0; q + 1 < n / 2; ++q) {
    const std::string a = std::to_string(2 * q), b = std::to_string(2 * q + 1), c = std::to_string(2 * q + 3),
                      d = std::to_string(2 * q + 2);
    off += "4 " + a + " " + b + " " + c + " " + d + "\n";
    obj += "f " + std::to_string(2 * q + 1) + " " + std::to_string(2 * q + 2) + " " + std::to_string(2 * q + 4) +
           " " + std::to_string(2 * q + 3) + "\n";
  }
  write_bytes(dir / "strip.obj", obj);
  write_bytes(dir / "strip.off", off);
  for (const char* name : {"strip.obj", "strip.off"}) {
    std::string order;
    EXPECT_EQ(read_in_passes(dir / name, nullptr, &order), read_whole(dir / name)) << name;
    EXPECT_EQ(order, "vt") << name;
  }
}

// ---- GLB (a file built here byte by byte, as in test_mesh_export_read.cpp) ---------------------

template <class T>
void put(std::string& s, T value) {
  s.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

std::string glb(std::string json, const std::string& bin) {
  while (json.size() % 4 != 0) json += ' ';
  std::string out = "glTF";
  put<std::uint32_t>(out, 2);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size())));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(json.size()));
  out += "JSON" + json;
  if (!bin.empty()) {
    put<std::uint32_t>(out, static_cast<std::uint32_t>(bin.size()));
    out += std::string("BIN\0", 4) + bin;
  }
  return out;
}

// Two primitives: a quad as interleaved position+normal (stride 24) with uint16 indices, and
// one triangle without indices; `corners` indices in the first (a multiple of 3 or not).
std::string two_primitive_glb(const std::string& index_type = "5123", std::uint16_t last_index = 3,
                              int corners = 6) {
  std::string bin;
  const float quad[4][6] = {{0, 0, 0, 0, 0, 1}, {1, 0, 0, 0, 0, 1}, {1, 1, 0, 0, 0, 1}, {0, 1, 0, 0, 0, 1}};
  for (const auto& v : quad)
    for (float f : v) put(bin, f);  // 96 bytes
  for (std::uint16_t i : {std::uint16_t{0}, std::uint16_t{1}, std::uint16_t{2}, std::uint16_t{0}, std::uint16_t{2},
                          last_index})
    put(bin, i);  // 12 bytes, at 96
  for (float f : {5.f, 5.f, 5.f, 6.f, 5.f, 5.f, 5.f, 6.f, 5.f}) put(bin, f);  // 36 bytes, at 108
  const std::string json = fmt::format(
      R"({{"asset":{{"version":"2.0"}},"nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[)"
      R"({{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2}},{{"attributes":{{"POSITION":3}},"mode":4}}]}}],)"
      R"("buffers":[{{"byteLength":144}}],"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":96,"byteStride":24}},)"
      R"({{"buffer":0,"byteOffset":96,"byteLength":12}},{{"buffer":0,"byteOffset":108,"byteLength":36}}],)"
      R"("accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}},)"
      R"({{"bufferView":0,"byteOffset":12,"componentType":5126,"count":4,"type":"VEC3"}},)"
      R"({{"bufferView":1,"componentType":{},"count":{},"type":"SCALAR"}},)"
      R"({{"bufferView":2,"componentType":5126,"count":3,"type":"VEC3"}}]}})",
      index_type, corners);
  return glb(json, bin);
}

TEST(MeshPasses, GlbPrimitivesStridesAndIndexTypesAreReadMeshs) {
  ScratchDir dir;
  write_bytes(dir / "q.glb", two_primitive_glb());
  EXPECT_EQ(read_in_passes(dir / "q.glb"), read_whole(dir / "q.glb"));
  EXPECT_TRUE(read_whole(dir / "q.glb").starts_with("mesh 7:"));
  // read_mesh's errors, the ones found only once the indices are read included.
  write_bytes(dir / "float.glb", two_primitive_glb("5126"));
  write_bytes(dir / "range.glb", two_primitive_glb("5123", 4));
  write_bytes(dir / "five.glb", two_primitive_glb("5123", 3, 5));
  for (const char* name : {"float.glb", "range.glb", "five.glb"}) {
    EXPECT_TRUE(read_whole(dir / name).starts_with("error ")) << name;
    EXPECT_EQ(read_in_passes(dir / name), read_whole(dir / name)) << name;
  }
  // A mesh saddle writes, with normals and values, larger than a chunk and than the pages given
  // back at a time.
  Mesh big;
  for (std::uint32_t v = 0; v < 150000; ++v) {
    big.positions.push_back({static_cast<float>(v / 2), static_cast<float>(v % 2), 0.25f});
    big.normals.push_back({0.0f, 0.0f, 1.0f});
    big.values.push_back(static_cast<float>(v));
  }
  for (std::uint32_t q = 0; q + 3 < 150000; q += 2) {
    big.triangles.push_back({q, q + 1, q + 3});
    big.triangles.push_back({q, q + 3, q + 2});
  }
  write_mesh(big, dir / "big.glb");
  std::uint64_t whole_bytes = 0, pass_bytes = 0;
  std::string order;
  EXPECT_EQ(read_in_passes(dir / "big.glb", &pass_bytes, &order), read_whole(dir / "big.glb", &whole_bytes));
  EXPECT_EQ(order, "vt");
  EXPECT_EQ(pass_bytes, 28u);
  EXPECT_EQ(whole_bytes, 28u);
  const MeshPassReader reader(dir / "big.glb");
  EXPECT_EQ(reader.format(), MeshFormat::glb);
  EXPECT_EQ(reader.vertex_count(), 150000u);
  EXPECT_EQ(reader.face_count(), big.triangles.size());
}

TEST(MeshPasses, OtherFormatsAreRefused) {
  const fs::path stl = mesh_data("stl/binary_cube.stl");
  ASSERT_TRUE(fs::exists(stl));
  EXPECT_FALSE(mesh_reads_in_passes(stl));
  EXPECT_TRUE(mesh_reads_in_passes(mesh_data("off/cube_comments.off")));
  EXPECT_FALSE(mesh_reads_in_passes(mesh_data("missing.off")));
  try {
    const MeshPassReader reader(stl);
    FAIL() << "an STL file is not read in passes";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.problem(), "this mesh format is not read in passes");
  }
}

}  // namespace
}  // namespace saddle::test

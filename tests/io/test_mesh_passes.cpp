// MeshPassReader: every PLY, OFF, OBJ, GLB, STL and VTP fixture (good, malformed, the fuzzers' findings)
// read in passes gives read_mesh's positions and triangles, in input order, in consecutive chunks
// of at most 65536, or fails with read_mesh's error (code, file, problem, hint), whatever the
// chunk size of the file window; a pass can be repeated; OBJ's relative indices, polygons and
// corner forms, OFF's polygons and comments, GLB's primitives, strides and index types are read
// as read_mesh reads them; the vertices of a file that lists them first all come before the
// first triangle; an STL's corners welded on disk in runs give read_stl's vertices and
// triangles exactly, binary and ASCII; a VTP's arrays decoded a piece at a time give
// read_vtp's mesh or error in every encoding, for every prefix and corrupted byte; a file of no
// mesh format is refused.
#include <algorithm>
#include <cmath>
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

// ---- STL: the corners welded on disk ---------------------------------------------------------

// A MeshPassReader whose STL weld holds at most `kBudget` bytes of records (the sorter's least,
// 4096 records, per sort): a mesh of more corners than that is sorted in several runs on disk.
struct SmallBudgetReader : MeshPassReader {
  static constexpr std::uint64_t kBudget = 64 << 10;
  explicit SmallBudgetReader(const fs::path& path) : MeshPassReader(path, {kBudget, ""}) {}
};

std::string read_in_small_passes(const fs::path& path) { return read_in_passes_of<SmallBudgetReader>(path, nullptr, nullptr); }

// A closed grid of quads on a torus, `n` by `n`, as triangles, each vertex repeated in every
// triangle that holds it, as STL stores it; positions from a float grid, so that neighbours
// differ in their low bits only; a few exact copies of a vertex far apart in the file, signed
// zeros (+0 and -0 stay apart), and a triangle repeated.
Mesh torus_soup(std::size_t n) {
  Mesh mesh;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const double u = 6.283185307179586 * static_cast<double>(i) / static_cast<double>(n);
      const double v = 6.283185307179586 * static_cast<double>(j) / static_cast<double>(n);
      mesh.positions.push_back({static_cast<float>((2 + std::cos(v)) * std::cos(u)),
                                static_cast<float>((2 + std::cos(v)) * std::sin(u)), static_cast<float>(std::sin(v))});
    }
  mesh.positions[0] = {0.0f, 0.0f, 0.0f};
  mesh.positions[n + 1] = {-0.0f, 0.0f, 0.0f};
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const auto at = [&](std::size_t a, std::size_t b) { return static_cast<std::uint32_t>((a % n) * n + b % n); };
      mesh.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  mesh.triangles.push_back(mesh.triangles[7]);
  return mesh;
}

std::string ascii_stl(const Mesh& mesh, std::size_t polygon_every) {
  std::string text = "solid torus\n";
  auto vertex = [&](std::uint32_t v) {
    const Vec3f& p = mesh.positions[v];
    text += fmt::format("      vertex {} {} {}\n", p[0], p[1], p[2]);
  };
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    text += "  facet normal 0 0 1\n    outer loop\n";
    for (std::uint32_t v : mesh.triangles[t]) vertex(v);
    // Now and then a quad: the triangle's fourth corner, fanned by read_stl.
    if (polygon_every != 0 && t % polygon_every == 0) vertex(mesh.triangles[(t + 1) % mesh.triangles.size()][2]);
    text += "    endloop\n  endfacet\n";
  }
  return text + "endsolid torus\n";
}

TEST(MeshPasses, EveryStlFixtureReadsAsReadMeshDoes) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(mesh_data("")))
    if (e.is_regular_file() && e.path().extension() == ".stl") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 20u);
  std::size_t meshes = 0, errors = 0;
  for (const fs::path& file : files) {
    EXPECT_TRUE(mesh_reads_in_passes(file)) << file;
    std::uint64_t whole_bytes = 0;
    const std::string whole = read_whole(file, &whole_bytes);
    (whole.starts_with("mesh") ? meshes : errors) += 1;
    for (std::size_t chunk : {std::size_t{3}, std::size_t{0}}) {
      const ChunkSize scope(chunk);
      std::uint64_t pass_bytes = 0;
      EXPECT_EQ(read_in_passes(file, &pass_bytes), whole) << file << ", chunks of " << chunk;
      EXPECT_EQ(read_in_small_passes(file), whole) << file << ", chunks of " << chunk;
      if (whole.starts_with("mesh")) {
        EXPECT_EQ(pass_bytes, whole_bytes) << file;
      }
    }
  }
  EXPECT_GT(meshes, 5u);
  EXPECT_GT(errors, 4u);
}

// More corners than the budget holds: sorted in runs on disk, merged, and the vertices and
// triangles still read_stl's, binary and ASCII (with quads), in chunks of at most 65536, the
// temporary files gone once the reader is.
TEST(MeshPasses, StlWeldedOnDiskGivesReadStlsVerticesAndTriangles) {
  ScratchDir dir;
  const fs::path tmp = dir / "tmp";
  fs::create_directories(tmp);
  // 80001 triangles, 240003 corners: 59 runs of 4096, merged two at a time in rounds.
  const Mesh soup = torus_soup(200);
  MeshWriteOptions binary;
  binary.format = MeshFormat::stl;
  write_mesh(soup, dir / "torus.stl", binary);
  write_bytes(dir / "torus_ascii.stl", ascii_stl(soup, 97));
  for (const char* name : {"torus.stl", "torus_ascii.stl"}) {
    const std::string whole = read_whole(dir / name);
    ASSERT_TRUE(whole.starts_with("mesh 40000:")) << name << ": " << whole.substr(0, 200);
    EXPECT_EQ(read_in_passes(dir / name), whole) << name;
    EXPECT_EQ(read_in_small_passes(dir / name), whole) << name;
    {
      const MeshPassReader reader(dir / name, {SmallBudgetReader::kBudget, tmp.string()});
      EXPECT_EQ(reader.format(), MeshFormat::stl);
      EXPECT_EQ(reader.vertex_count(), 40000u);
      EXPECT_EQ(reader.face_count(), soup.triangles.size()) << name;  // facets, quads counted once
      EXPECT_EQ(reader.mesh_vertex_bytes(), 12u);
      EXPECT_TRUE(fs::is_empty(tmp)) << "the files are unnamed: nothing is listed";
    }
    EXPECT_TRUE(fs::is_empty(tmp));
  }
}

TEST(MeshPasses, StlTemporaryFilesInAMissingDirectoryAreAnOutputError) {
  ScratchDir dir;
  try {
    const MeshPassReader reader(mesh_data("stl/binary_cube.stl"), {0, (dir / "missing").string()});
    FAIL() << "no directory to write to";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.context(), (dir / "missing").string());
    EXPECT_EQ(e.problem().rfind("cannot create the temporary file for welding the STL mesh's corners: ", 0), 0u)
        << e.problem();
  }
}

// ---- VTP: the arrays decoded a piece at a time ------------------------------------------------

// VTK's own files in each encoding (ascii, base64 binary with zlib and UInt32 headers, appended
// base64 without compression, appended raw with zlib), a hand-built big-endian one whose arrays
// are one zlib block each (Float64, Int64, Int32), saddle's own with normals and values, and a
// mesh of many 32 KiB blocks.
std::vector<fs::path> vtp_files(const ScratchDir& dir) {
  std::vector<fs::path> files;
  for (const char* name : {"sphere_ascii.vtp", "sphere_binary_zlib32.vtp", "sphere_appended_base64.vtp",
                           "sphere_appended_raw_zlib.vtp", "one_block_be.vtp"})
    files.push_back(mesh_data(std::string("vtk/") + name));
  Mesh cube = cube_mesh();
  cube.normals.assign(8, Vec3f{0, 0, 1});
  cube.values.assign(8, 0.5f);
  write_mesh(cube, dir / "cube.vtp");
  write_mesh(torus_soup(200), dir / "torus.vtp");
  files.push_back(dir / "cube.vtp");
  files.push_back(dir / "torus.vtp");
  return files;
}

TEST(MeshPasses, EveryVtpEncodingReadsAsReadMeshDoes) {
  ScratchDir dir;
  for (const fs::path& file : vtp_files(dir)) {
    ASSERT_TRUE(fs::exists(file)) << file;
    EXPECT_TRUE(mesh_reads_in_passes(file)) << file;
    std::uint64_t whole_bytes = 0, pass_bytes = 0;
    const std::string whole = read_whole(file, &whole_bytes);
    EXPECT_TRUE(whole.starts_with("mesh")) << file << ": " << whole;
    EXPECT_EQ(read_in_passes(file, &pass_bytes), whole) << file;
    EXPECT_EQ(pass_bytes, whole_bytes) << file;
  }
  EXPECT_TRUE(read_whole(mesh_data("vtk/one_block_be.vtp")).starts_with("mesh 6000:"));
  const MeshPassReader reader(mesh_data("vtk/one_block_be.vtp"));
  EXPECT_EQ(reader.format(), MeshFormat::vtp);
  EXPECT_EQ(reader.vertex_count(), 6000u);
  EXPECT_EQ(reader.face_count(), 7009u);
  EXPECT_EQ(MeshPassReader(dir / "cube.vtp").mesh_vertex_bytes(), 28u);
  // The XML is held, with its DOM: the whole file where the arrays are inline, the few KiB
  // before appended data otherwise.
  const fs::path ascii = mesh_data("vtk/sphere_ascii.vtp");
  EXPECT_GE(MeshPassReader(ascii).held_bytes(), 2 * fs::file_size(ascii));
  EXPECT_GT(fs::file_size(dir / "torus.vtp"), 500000u);
  EXPECT_LT(MeshPassReader(dir / "torus.vtp").held_bytes(), 8192u);
  EXPECT_EQ(MeshPassReader(mesh_data("off/cube_comments.off")).held_bytes(), 0u);
}

// Prefixes of a file and corrupted bytes: the pass reader gives read_mesh's mesh or its
// error (code, file, problem, hint), whichever the constructor or a pass meets first.
TEST(MeshPasses, VtpPrefixesAndCorruptionsGiveReadMeshsErrors) {
  const ScratchDir dir(true);
  Mesh cube = cube_mesh();
  cube.normals.assign(8, Vec3f{0, 0, 1});
  cube.values.assign(8, 0.5f);
  write_mesh(cube, dir / "cube.vtp");
  std::size_t errors = 0;
  for (const fs::path& file : {fs::path(dir / "cube.vtp"), mesh_data("vtk/sphere_binary_zlib32.vtp"),
                               mesh_data("vtk/sphere_appended_base64.vtp"), mesh_data("vtk/sphere_ascii.vtp")}) {
    const std::string bytes = read_bytes(file);
    const fs::path edited = dir / "edited.vtp";
    auto same = [&](const std::string& content, const std::string& what) {
      write_bytes(edited, content);
      const std::string whole = read_whole(edited);
      errors += whole.starts_with("error") ? 1 : 0;
      EXPECT_EQ(read_in_passes(edited), whole) << file << " " << what;
    };
    for (std::size_t n = 0; n < bytes.size(); n += 7) same(bytes.substr(0, n), "cut at " + std::to_string(n));
    // Every other byte, as 0xff and '9' in turn.
    for (std::size_t n = 0; n < bytes.size(); n += 2) {
      std::string corrupt = bytes;
      corrupt[n] = n % 4 == 0 ? '\xff' : '9';
      same(corrupt, "byte " + std::to_string(n) + " as " + std::to_string(static_cast<int>(corrupt[n])));
      if (HasFailure()) return;
    }
  }
  EXPECT_GT(errors, 1000u);
}

TEST(MeshPasses, FilesOfNoMeshFormatAreRefused) {
  const fs::path text = mesh_data("vtk/sphere_points.txt");
  ASSERT_TRUE(fs::exists(text));
  EXPECT_FALSE(mesh_reads_in_passes(text));
  EXPECT_TRUE(mesh_reads_in_passes(mesh_data("off/cube_comments.off")));
  EXPECT_FALSE(mesh_reads_in_passes(mesh_data("missing.off")));
  try {
    const MeshPassReader reader(text);
    FAIL() << "a text file is not a mesh";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.problem(), "this mesh format is not read in passes");
  }
}

}  // namespace
}  // namespace saddle::test

// Reading VTP and GLB back (for `saddle verify`): saddle's own files round-trip exactly, files
// written by VTK's vtkXMLPolyDataWriter in every DataArray encoding give the same sphere as
// VTK's PLY, a hand-made GLB with interleaved attributes and short indices reads, every error
// path says what is wrong, and every prefix or corrupted byte of a fixture ends cleanly.
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "io/test_mesh_support.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle::test {
namespace {

Buffer<Vec3f> sphere_points() {
  std::ifstream in(mesh_data("vtk/sphere_points.txt"));
  Buffer<Vec3f> points;
  for (double x, y, z; in >> x >> y >> z;) {
    points.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  }
  return points;
}

TEST(MeshExportRead, SaddlesOwnFilesReadBackExactly) {
  const Volume volume = make_demo_volume(32);
  ExtractOptions options;
  options.normals = options.values = true;
  const Mesh mesh = extract(volume, 0.0, options);
  ScratchDir dir;
  for (const char* name : {"m.vtp", "m.glb"}) {
    SCOPED_TRACE(name);
    write_mesh(mesh, dir / name);
    const Mesh back = read_mesh(dir / name);
    EXPECT_EQ(back.positions, mesh.positions);
    EXPECT_EQ(back.normals, mesh.normals);
    EXPECT_EQ(back.values, mesh.values);
    EXPECT_EQ(back.triangles, mesh.triangles);
  }
}

TEST(MeshExportRead, FormatIsRecognisedByContentUnderAnotherName) {
  ScratchDir dir;
  for (const char* name : {"m.vtp", "m.glb"}) {
    write_mesh(cube_mesh(), dir / name);
    fs::rename(dir / name, dir / "mesh.bin");
    EXPECT_EQ(read_mesh(dir / "mesh.bin").triangles, cube_mesh().triangles) << name;
  }
}

TEST(MeshExportRead, EveryVtkEncodingGivesVtksSphere) {
  const Buffer<Vec3f> points = sphere_points();
  ASSERT_EQ(points.size(), 34u);
  const Mesh reference = read_mesh(mesh_data("vtk/sphere_binary_le.ply"));
  for (const char* name : {"vtk/sphere_appended_raw_zlib.vtp", "vtk/sphere_appended_base64.vtp",
                           "vtk/sphere_binary_zlib32.vtp", "vtk/sphere_ascii.vtp"}) {
    SCOPED_TRACE(name);
    const Mesh mesh = read_mesh(mesh_data(name));
    EXPECT_EQ(mesh.positions, points);
    EXPECT_EQ(mesh.triangles, reference.triangles);
    ASSERT_EQ(mesh.normals.size(), 34u) << "the active Normals are read";
    for (const Vec3f& n : mesh.normals) EXPECT_NEAR(n[0] * n[0] + n[1] * n[1] + n[2] * n[2], 1.0f, 1e-5f);
    EXPECT_TRUE(mesh.values.empty()) << "the sphere has no active scalars";
  }
}

// ---- a GLB built here, byte by byte ---------------------------------------------------------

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
// one triangle without indices.
std::string two_primitive_glb(const std::string& node = "{\"mesh\":0}", const std::string& index_type = "5123",
                              std::uint16_t last_index = 3) {
  std::string bin;
  const float quad[4][6] = {{0, 0, 0, 0, 0, 1}, {1, 0, 0, 0, 0, 1}, {1, 1, 0, 0, 0, 1}, {0, 1, 0, 0, 0, 1}};
  for (const auto& v : quad)
    for (float f : v) put(bin, f);  // 96 bytes
  for (std::uint16_t i : {std::uint16_t{0}, std::uint16_t{1}, std::uint16_t{2}, std::uint16_t{0}, std::uint16_t{2},
                          last_index})
    put(bin, i);  // 12 bytes, at 96
  for (float f : {5.f, 5.f, 5.f, 6.f, 5.f, 5.f, 5.f, 6.f, 5.f}) put(bin, f);  // 36 bytes, at 108
  const std::string json = fmt::format(
      R"({{"asset":{{"version":"2.0"}},"nodes":[{}],"meshes":[{{"primitives":[)"
      R"({{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2}},{{"attributes":{{"POSITION":3}},"mode":4}}]}}],)"
      R"("buffers":[{{"byteLength":144}}],"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":96,"byteStride":24}},)"
      R"({{"buffer":0,"byteOffset":96,"byteLength":12}},{{"buffer":0,"byteOffset":108,"byteLength":36}}],)"
      R"("accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3"}},)"
      R"({{"bufferView":0,"byteOffset":12,"componentType":5126,"count":4,"type":"VEC3"}},)"
      R"({{"bufferView":1,"componentType":{},"count":6,"type":"SCALAR"}},)"
      R"({{"bufferView":2,"componentType":5126,"count":3,"type":"VEC3"}}]}})",
      node, index_type);
  return glb(json, bin);
}

TEST(MeshExportRead, GlbWithStridesShortIndicesAndTwoPrimitives) {
  ScratchDir dir;
  write_bytes(dir / "q.glb", two_primitive_glb());
  const Mesh mesh = read_mesh(dir / "q.glb");
  EXPECT_EQ(mesh.positions,
            (Buffer<Vec3f>{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {5, 5, 5}, {6, 5, 5}, {5, 6, 5}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {0, 2, 3}, {4, 5, 6}}));
  EXPECT_TRUE(mesh.normals.empty()) << "only one of the two primitives has NORMAL";
}

std::string error_of(const ScratchDir& dir, const std::string& name, const std::string& bytes) {
  write_bytes(dir / name, bytes);
  try {
    read_mesh(dir / name);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input) << e.what();
    EXPECT_EQ(e.context(), (dir / name).string());
    return e.problem();
  }
  return "(read without error)";
}

TEST(MeshExportRead, GlbErrorsSayWhatIsWrong) {
  ScratchDir dir;
  const std::string good = two_primitive_glb();
  EXPECT_EQ(error_of(dir, "a.glb", "GLTF" + good.substr(4)), "not a glTF binary file: it does not start with \"glTF\"");
  EXPECT_EQ(error_of(dir, "a.glb", good.substr(0, good.size() - 1)),
            fmt::format("truncated: the header says {} bytes, the file has {}", good.size(), good.size() - 1));
  EXPECT_EQ(error_of(dir, "a.glb", two_primitive_glb(R"({"mesh":0,"translation":[0,0,1]})")),
            "a node transforms its mesh (matrix, translation, rotation or scale)");
  EXPECT_EQ(error_of(dir, "a.glb", two_primitive_glb(R"({"mesh":0,"scale":[1,1,1]})")), "(read without error)")
      << "an identity transform moves nothing";
  EXPECT_EQ(error_of(dir, "a.glb", two_primitive_glb("{\"mesh\":0}", "5126")),
            "accessor 2 has componentType 5126, which saddle does not read here");
  EXPECT_EQ(error_of(dir, "a.glb", two_primitive_glb("{\"mesh\":0}", "5123", 4)),
            "index 5 of a primitive refers to vertex 4, but it has 4");
  std::string lines = good;
  lines.replace(lines.find(R"("mode":4)"), 8, R"("mode":1)");
  EXPECT_EQ(error_of(dir, "a.glb", lines), "a primitive has mode 1; saddle reads triangles (mode 4)");
  std::string overrun = good;
  overrun.replace(overrun.find(R"("byteLength":36)"), 15, R"("byteLength":96)");
  EXPECT_EQ(error_of(dir, "a.glb", overrun), "bufferView 2 (bytes 108 to 204) lies outside the 144 bytes of the BIN chunk");
  std::string short_length = good;
  short_length[8] = 13;  // found by fuzz_mesh_glb: a length inside the headers
  short_length[9] = short_length[10] = short_length[11] = 0;
  EXPECT_EQ(error_of(dir, "a.glb", short_length), "the header says 13 bytes, fewer than a GLB's headers take");
  std::string json_broken = good;
  json_broken[20] = '[';
  EXPECT_EQ(error_of(dir, "a.glb", json_broken), "the JSON chunk is not a JSON object");
}

TEST(MeshExportRead, VtpErrorsSayWhatIsWrong) {
  ScratchDir dir;
  const std::string ascii = read_bytes(mesh_data("vtk/sphere_ascii.vtp"));
  auto edited = [&](const std::string& from, const std::string& to) {
    std::string s = ascii;
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? s : s.replace(at, from.size(), to);
  };
  EXPECT_EQ(error_of(dir, "a.vtp", edited(R"(type="PolyData")", R"(type="ImageData")")),
            "<VTKFile type='ImageData'> is not PolyData; saddle reads .vtp surfaces");
  EXPECT_EQ(error_of(dir, "a.vtp", edited(R"(NumberOfLines="0")", R"(NumberOfLines="2")")),
            "the piece has 2 Lines; saddle reads surfaces of polygons only");
  EXPECT_EQ(error_of(dir, "a.vtp", edited(R"(NumberOfPoints="34")", R"(NumberOfPoints="35")")),
            "DataArray 'Points': value 102 of 105 is missing or not a number");
  EXPECT_EQ(error_of(dir, "a.vtp", edited("<Piece", "<Piece/><Piece")),
            "the PolyData has 2 pieces; saddle reads single-piece .vtp files");
  const std::string raw = read_bytes(mesh_data("vtk/sphere_appended_raw_zlib.vtp"));
  std::string corrupt = raw;
  corrupt[corrupt.size() - 40] = static_cast<char>(corrupt[corrupt.size() - 40] ^ 0x55);
  EXPECT_NE(error_of(dir, "a.vtp", corrupt).find("is corrupt or does not inflate"), std::string::npos);
  std::string no_marker = raw;
  no_marker[no_marker.find('_', no_marker.find("<AppendedData"))] = '#';
  EXPECT_EQ(error_of(dir, "a.vtp", no_marker).rfind("<AppendedData> at byte ", 0), 0u);
  std::string bad_index = read_bytes(mesh_data("vtk/sphere_ascii.vtp"));
  const std::size_t connectivity = bad_index.find("Name=\"connectivity\"", bad_index.find("<Polys>"));
  const std::size_t first = bad_index.find('>', connectivity) + 1;
  const std::size_t value = bad_index.find_first_not_of(" \n", first);
  bad_index.replace(value, bad_index.find_first_of(" \n", value) - value, "34");
  EXPECT_EQ(error_of(dir, "a.vtp", bad_index), "Polys connectivity[0] = 34 is not one of the 34 points");
}

// Anything but a mesh or Error(bad_input) fails (as in test_mesh_errors.cpp, for these formats).
void expect_clean(const ScratchDir& dir, const std::string& name, const std::string& bytes, const std::string& what) {
  write_bytes(dir / name, bytes);
  try {
    const Mesh mesh = read_mesh(dir / name);
    for (const Triangle& t : mesh.triangles)
      for (std::uint32_t i : t) ASSERT_LT(i, mesh.vertex_count()) << what;
    if (mesh.has_normals()) {
      ASSERT_EQ(mesh.normals.size(), mesh.vertex_count()) << what;
    }
    if (mesh.has_values()) {
      ASSERT_EQ(mesh.values.size(), mesh.vertex_count()) << what;
    }
  } catch (const Error& e) {
    ASSERT_TRUE(e.code() == ErrorCode::bad_input || e.code() == ErrorCode::too_large) << what << ": " << e.what();
  }
}

std::vector<std::pair<std::string, std::string>> robustness_inputs() {
  ScratchDir dir;
  Mesh cube = cube_mesh();
  cube.normals.assign(8, Vec3f{0, 0, 1});
  cube.values.assign(8, 0.5f);
  write_mesh(cube, dir / "c.vtp");
  write_mesh(cube, dir / "c.glb");
  return {{"c.vtp", read_bytes(dir / "c.vtp")},
          {"c.glb", read_bytes(dir / "c.glb")},
          {"q.glb", two_primitive_glb()},
          {"s.vtp", read_bytes(mesh_data("vtk/sphere_binary_zlib32.vtp"))},
          {"t.vtp", read_bytes(mesh_data("vtk/sphere_appended_base64.vtp"))}};
}

TEST(MeshExportRead, EveryPrefixEndsCleanly) {
  const ScratchDir dir(true);
  for (const auto& [name, bytes] : robustness_inputs()) {
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      expect_clean(dir, name, bytes.substr(0, n), name + " cut at " + std::to_string(n));
      if (HasFatalFailure()) return;
    }
  }
}

TEST(MeshExportRead, CorruptingAnyByteEndsCleanly) {
  const ScratchDir dir(true);
  for (const auto& [name, bytes] : robustness_inputs()) {
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      for (char c : {'\xff', '9', '"'}) {
        std::string corrupt = bytes;
        corrupt[n] = c;
        expect_clean(dir, name, corrupt, name + " byte " + std::to_string(n));
        if (HasFatalFailure()) return;
      }
    }
  }
}

}  // namespace
}  // namespace saddle::test

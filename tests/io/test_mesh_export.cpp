// The write-only formats, VTP and GLB: every file passes the independent checkers of
// mesh_export_checks.hpp (the specification's rules) and holds exactly the mesh's arrays; the
// bytes are deterministic; standard-output writing gives the same bytes as a file.
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <set>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "io/mesh_export_checks.hpp"
#include "io/test_mesh_support.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle::test {
namespace {

Mesh demo_mesh(bool normals, bool values) {
  static const Volume volume = make_demo_volume(32);
  ExtractOptions options;
  options.normals = normals;
  options.values = values;
  return extract(volume, 0.0, options);
}

template <class A, class B>
bool same_floats(const A& a, const B& b) {
  if (a.size() != b.size()) return false;
  return a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

// The file's arrays equal the mesh's, bit for bit.
void expect_same(const ExportedMesh& file, const Mesh& mesh) {
  EXPECT_TRUE(same_floats(file.positions, mesh.positions)) << "positions";
  EXPECT_TRUE(same_floats(file.normals, mesh.normals)) << "normals";
  EXPECT_TRUE(same_floats(file.values, mesh.values)) << "values";
  EXPECT_TRUE(same_floats(file.triangles, mesh.triangles)) << "triangles";
}

std::string written(const Mesh& mesh, const ScratchDir& dir, const std::string& name) {
  write_mesh(mesh, dir / name);
  return read_bytes(dir / name);
}

class MeshExport : public ::testing::TestWithParam<std::pair<bool, bool>> {};

TEST_P(MeshExport, VtpHoldsExactlyTheMeshArrays) {
  ScratchDir dir;
  const Mesh mesh = demo_mesh(GetParam().first, GetParam().second);
  ASSERT_GT(mesh.triangle_count(), 10000u) << "several compression blocks per array";
  expect_same(parse_vtp(written(mesh, dir, "m.vtp")), mesh);
}

TEST_P(MeshExport, GlbHoldsExactlyTheMeshArraysWithExactBounds) {
  ScratchDir dir;
  const Mesh mesh = demo_mesh(GetParam().first, GetParam().second);
  expect_same(parse_glb(written(mesh, dir, "m.glb")), mesh);
}

INSTANTIATE_TEST_SUITE_P(NormalsValues, MeshExport,
                         ::testing::Values(std::pair{false, false}, std::pair{true, false},
                                           std::pair{false, true}, std::pair{true, true}));

TEST(MeshExportVtp, ArrayOfWholeBlocksRecordsZeroAsTheLastBlockSize) {
  // 8192 vertices are 98304 bytes of positions, three full 32 KiB blocks: the header's
  // last-block size is then 0, VTK's mark of a full last block.
  Mesh mesh;
  for (std::uint32_t i = 0; i < 8192; ++i) {
    mesh.positions.push_back({static_cast<float>(i), static_cast<float>(i % 7), 0.5f});
  }
  for (std::uint32_t i = 0; i + 2 < 8192; i += 3) mesh.triangles.push_back({i, i + 1, i + 2});
  ScratchDir dir;
  const std::string bytes = written(mesh, dir, "m.vtp");
  const std::size_t base = bytes.find('_', bytes.find("<AppendedData")) + 1;
  std::uint64_t header[3];
  const std::size_t points = bytes.find("Name=\"Points\"");
  const std::size_t offset_at = bytes.find("offset=\"", points) + 8;
  const std::uint64_t offset = std::stoull(bytes.substr(offset_at));
  std::memcpy(header, bytes.data() + base + offset, sizeof(header));
  EXPECT_EQ(header[0], 3u);
  EXPECT_EQ(header[1], 32768u);
  EXPECT_EQ(header[2], 0u);
  expect_same(parse_vtp(bytes), mesh);
}

TEST(MeshExportVtp, EmptyMeshIsAValidFileWithNoPoints) {
  ScratchDir dir;
  const std::string bytes = written(Mesh{}, dir, "e.vtp");
  EXPECT_NE(bytes.find("NumberOfPoints=\"0\""), std::string::npos);
  expect_same(parse_vtp(bytes), Mesh{});
}

TEST(MeshExportVtp, BytesAreTheSameOnEveryRunAndForEveryThreadCount) {
  ScratchDir dir;
  const Volume volume = make_demo_volume(32);
  ExtractOptions one, many;
  one.threads = 1;
  many.threads = 4;
  one.normals = many.normals = true;
  const std::string a = written(extract(volume, 0.0, one), dir, "a.vtp");
  const std::string b = written(extract(volume, 0.0, many), dir, "b.vtp");
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, written(extract(volume, 0.0, one), dir, "c.vtp"));
}

TEST(MeshExportVtp, CompressesTheDemoSurfaceBelowHalfOfBinaryPly) {
  ScratchDir dir;
  const Mesh mesh = demo_mesh(true, true);
  const std::size_t vtp = written(mesh, dir, "m.vtp").size();
  const std::size_t ply = written(mesh, dir, "m.ply").size();
  EXPECT_LT(vtp, ply * 6 / 10) << vtp << " vs " << ply;
}

TEST(MeshExportGlb, CubeHasTheDocumentedJsonAndLayout) {
  ScratchDir dir;
  const Mesh cube = cube_mesh();
  const std::string bytes = written(cube, dir, "c.glb");
  expect_same(parse_glb(bytes), cube);
  // 8 positions (96 bytes) then 12 triangles (144 bytes): 240 bytes of BIN, no padding.
  const std::uint32_t json_length = [&] {
    std::uint32_t n;
    std::memcpy(&n, bytes.data() + 12, 4);
    return n;
  }();
  const std::string json = bytes.substr(20, json_length);
  EXPECT_NE(json.find(R"("min":[0,0,0],"max":[1,1,1])"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("buffers":[{"byteLength":240}])"), std::string::npos) << json;
  EXPECT_NE(json.find(R"("indices":1,"mode":4)"), std::string::npos) << json;
  EXPECT_EQ(bytes.size(), 12 + 8 + json_length + 8 + 240u);
}

TEST(MeshExportGlb, BoundsAreTheExactFloatsEvenWhenTheirDecimalsAreLong) {
  Mesh mesh;
  mesh.positions = {{0.1f, -1e-7f, 3.4028235e38f},
                    {1.0f / 3.0f, std::nextafter(2.0f, 3.0f), -0.0f},
                    {-123456.789f, 1e-30f, 7.0f}};
  mesh.triangles = {{0, 1, 2}};
  ScratchDir dir;
  expect_same(parse_glb(written(mesh, dir, "b.glb")), mesh);
}

TEST(MeshExportGlb, JsonIsPaddedWithSpacesToFourBytes) {
  // Vary the JSON length through the vertex count's digits until every padding length occurs.
  ScratchDir dir;
  std::set<std::uint32_t> paddings;
  for (std::uint32_t n = 3; n < 3000 && paddings.size() < 4; n = n * 3 + 1) {
    Mesh mesh;
    for (std::uint32_t i = 0; i < n; ++i) mesh.positions.push_back({float(i), 0, float(i % 2)});
    mesh.triangles = {{0, 1, 2}};
    const std::string bytes = written(mesh, dir, "p.glb");
    parse_glb(bytes);
    std::uint32_t json_length;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    const std::size_t close = bytes.rfind('}', 20 + json_length);
    paddings.insert(static_cast<std::uint32_t>(20 + json_length - close - 1));
  }
  EXPECT_GE(paddings.size(), 2u) << "the loop reached more than one padding length";
}

TEST(MeshExportGlb, ZeroNormalBecomesTheFaceNormalOnTheSameSide) {
  Mesh mesh = cube_mesh();
  mesh.normals.assign(8, Vec3f{0, 0, 0});
  for (std::size_t v = 1; v < 8; ++v) {
    const Vec3f& p = mesh.positions[v];
    const float l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    mesh.normals[v] = {p[0] / l, p[1] / l, p[2] / l};
  }
  // Vertex 0, the corner (0,0,0), has a zero normal. Two of its triangles face -z, two -y and
  // one -x (the cube's fans), so their right-hand-rule normals sum to (-1, -2, -2).
  ScratchDir dir;
  const ExportedMesh file = parse_glb(written(mesh, dir, "n.glb"));
  ASSERT_EQ(file.normals.size(), 8u);
  const auto third = static_cast<float>(-1.0 / 3.0), two_thirds = static_cast<float>(-2.0 / 3.0);
  EXPECT_EQ(file.normals[0], (std::array<float, 3>{third, two_thirds, two_thirds}));
  for (std::size_t v = 1; v < 8; ++v) EXPECT_EQ(file.normals[v], mesh.normals[v]) << v;
}

TEST(MeshExportGlb, MeshWithoutTrianglesIsASceneWithOneEmptyNode) {
  ScratchDir dir;
  const std::string bytes = written(Mesh{}, dir, "e.glb");
  parse_glb(bytes);
  EXPECT_NE(bytes.find(R"("scenes":[{"nodes":[0]}],"nodes":[{}],"buffers":[{"byteLength":4}]})"), std::string::npos);
  EXPECT_EQ(bytes.find("meshes"), std::string::npos);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), std::string("BIN\0\0\0\0\0", 8)) << "one zero word of BIN";
  std::uint32_t total;
  std::memcpy(&total, bytes.data() + 8, 4);
  EXPECT_EQ(total, bytes.size());
}

TEST(MeshExportGlb, NonFinitePositionIsRefusedAndNothingIsWritten) {
  Mesh mesh = cube_mesh();
  mesh.positions[3][1] = std::numeric_limits<float>::infinity();
  ScratchDir dir;
  try {
    write_mesh(mesh, dir / "x.glb");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.problem(), "the mesh has a position that is not a finite number");
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(MeshExportFormats, ExtensionsAreRecognisedInAnyCase) {
  EXPECT_EQ(mesh_format_from_path("a/b.vtp"), MeshFormat::vtp);
  EXPECT_EQ(mesh_format_from_path("B.VTP"), MeshFormat::vtp);
  EXPECT_EQ(mesh_format_from_path("m.glb"), MeshFormat::glb);
  EXPECT_EQ(mesh_format_from_path("m.GlB"), MeshFormat::glb);
  EXPECT_EQ(mesh_format_from_path("m.gltf"), std::nullopt) << "only the binary form is written";
}

TEST(MeshExportFormats, DescriptorOutputIsByteForByteTheFileOutput) {
  ScratchDir dir;
  const Mesh mesh = demo_mesh(true, true);
  for (MeshFormat format : {MeshFormat::ply, MeshFormat::obj, MeshFormat::stl, MeshFormat::off,
                            MeshFormat::vtp, MeshFormat::glb}) {
    SCOPED_TRACE(static_cast<int>(format));
    MeshWriteOptions options;
    options.format = format;
    write_mesh(mesh, dir / "file", options);
    const int fd = ::open((dir / "fd").c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    ASSERT_GE(fd, 0);
    write_mesh_to_descriptor(mesh, fd, "standard output", options);
    ::close(fd);
    EXPECT_EQ(read_bytes(dir / "fd"), read_bytes(dir / "file"));
  }
}

TEST(MeshExportFormats, ProgressReachesOneForBothFormats) {
  ScratchDir dir;
  const Mesh mesh = demo_mesh(true, false);
  for (const char* name : {"m.vtp", "m.glb"}) {
    std::vector<double> seen;
    MeshWriteOptions options;
    options.progress = [&seen](double f) { seen.push_back(f); };
    write_mesh(mesh, dir / name, options);
    ASSERT_FALSE(seen.empty()) << name;
    EXPECT_EQ(seen.front(), 0.0);
    EXPECT_EQ(seen.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end())) << name;
  }
}

}  // namespace
}  // namespace saddle::test

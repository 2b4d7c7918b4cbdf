// Mesh readers on hand-made fixtures of every variant (tests/data/meshes, written byte by byte
// by make_fixtures.py to imitate VTK, MeshLab, meshio, Blender, scanners and CAD exporters).
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

void expect_cube(const Mesh& mesh) {
  EXPECT_EQ(mesh.positions, kCubePositions);
  EXPECT_EQ(mesh.triangles, cube_triangles());
}

// ---- PLY ------------------------------------------------------------------------------------

TEST(MeshReadPly, VtkBinaryLittleEndian) {
  const Mesh mesh = read_mesh(mesh_data("ply/vtk_binary_le.ply"));
  expect_cube(mesh);
  EXPECT_FALSE(mesh.has_normals());
  EXPECT_FALSE(mesh.has_values());
}

TEST(MeshReadPly, BigEndianDoublesAndQuadsAreFanned) {
  expect_cube(read_mesh(mesh_data("ply/big_endian_double_quads.ply")));
}

TEST(MeshReadPly, SizedTypeNamesAsMeshioWritesThem) {
  expect_cube(read_mesh(mesh_data("ply/meshio_sized_types.ply")));
}

TEST(MeshReadPly, FindsCoordinatesAmongOtherPropertiesAndSkipsOtherElements) {
  // Colour before x, z before y, a variable-length list on the vertices, a ushort/uint index
  // list followed by a face flag, then edge and material elements.
  const Mesh mesh = read_mesh(mesh_data("ply/extras_normals_values.ply"));
  expect_cube(mesh);
  ASSERT_EQ(mesh.normals.size(), 8u);
  ASSERT_EQ(mesh.values.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    const Vec3f& p = kCubePositions[i];
    EXPECT_EQ(mesh.normals[i], (Vec3f{p[0] - 0.5f, p[1] - 0.5f, p[2] - 0.5f}));
    EXPECT_EQ(mesh.values[i], 0.25f * static_cast<float>(i));
  }
}

TEST(MeshReadPly, OldVertexIndexNameWithCharCountsAndShortIndices) {
  const Mesh mesh = read_mesh(mesh_data("ply/vertex_index_short.ply"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(MeshReadPly, AsciiWithCrlfCommentsExtraPropertiesAndAPentagon) {
  const Mesh mesh = read_mesh(mesh_data("ply/ascii_crlf_pentagon.ply"));
  const Buffer<Vec3f> pentagon{
      {0, 0, 0}, {1, 0, 0}, {1.5f, 1, 0}, {0.5f, 1.5f, 0}, {-0.5f, 1, 0}};
  EXPECT_EQ(mesh.positions, pentagon);
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
}

TEST(MeshReadPly, AsciiNumbersInEveryShapeWithNormalsAndValues) {
  const Mesh mesh = read_mesh(mesh_data("ply/ascii_normals_values.ply"));
  ASSERT_EQ(mesh.vertex_count(), 3u);
  EXPECT_EQ(mesh.positions[1], (Vec3f{1, 0, 0}));  // "1e0 0.0 +0"
  EXPECT_EQ(bits(mesh.positions[2][2]), bits(-0.0f));  // "-0" keeps its sign
  EXPECT_EQ(mesh.normals, (Buffer<Vec3f>(3, Vec3f{0, 0, 1})));
  EXPECT_EQ(mesh.values[0], -1.5f);
  EXPECT_EQ(mesh.values[1], 2.5e-3f);
  EXPECT_TRUE(std::isinf(mesh.values[2]));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

TEST(MeshReadPly, TriangleStripsKeepTheirOrientationAndDropJoiningTriangles) {
  const Mesh mesh = read_mesh(mesh_data("ply/tristrips.ply"));
  EXPECT_EQ(mesh.vertex_count(), 7u);
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {2, 1, 3}, {4, 5, 6}}));
}

TEST(MeshReadPly, PointCloudWithoutFacesHasNoTriangles) {
  const Mesh mesh = read_mesh(mesh_data("ply/points_only.ply"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{1, 2, 3}, {4, 5, 6}}));
  EXPECT_TRUE(mesh.triangles.empty());
}

// ---- OBJ ------------------------------------------------------------------------------------

TEST(MeshReadObj, EveryCornerFormAndRelativeIndices) {
  // Quads as `a`, `a/b`, `a//c`, `a/b/c`, half of them with negative indices, among mtllib,
  // o, g, vt, usemtl, s, l and p statements.
  const Mesh mesh = read_mesh(mesh_data("obj/cube_corner_forms.obj"));
  expect_cube(mesh);
  EXPECT_FALSE(mesh.has_normals()) << "one shared vn is not a normal per vertex";
}

TEST(MeshReadObj, NormalsPairedOneToOneBecomeVertexNormals) {
  const Mesh mesh = read_mesh(mesh_data("obj/meshlab_paired_normals.obj"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  EXPECT_EQ(mesh.normals, (Buffer<Vec3f>{{0, 0, 1}, {0, 0.6f, 0.8f}, {0.6f, 0, 0.8f}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

TEST(MeshReadObj, NormalsIndexedIndependentlyAreDropped) {
  const Mesh mesh = read_mesh(mesh_data("obj/unpaired_normals.obj"));
  EXPECT_EQ(mesh.vertex_count(), 3u);
  EXPECT_FALSE(mesh.has_normals());
  EXPECT_EQ(mesh.triangle_count(), 1u);
}

TEST(MeshReadObj, VertexColoursAfterTheCoordinatesAreIgnored) {
  const Mesh mesh = read_mesh(mesh_data("obj/vertex_colours.obj"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

// ---- STL ------------------------------------------------------------------------------------

TEST(MeshReadStl, BinaryCornersAreWeldedIntoAnIndexedMesh) {
  const Mesh mesh = read_mesh(mesh_data("stl/binary_cube.stl"));
  EXPECT_EQ(mesh.vertex_count(), 8u);
  EXPECT_EQ(triangle_soup(mesh), triangle_soup(cube_mesh()));
  EXPECT_FALSE(mesh.has_normals());
}

TEST(MeshReadStl, BinaryWhoseHeaderStartsWithSolidIsStillBinary) {
  const Mesh mesh = read_mesh(mesh_data("stl/binary_solid_header.stl"));
  EXPECT_EQ(mesh.vertex_count(), 8u);
  EXPECT_EQ(triangle_soup(mesh), triangle_soup(cube_mesh()));
}

TEST(MeshReadStl, WeldingIsBitwiseSoSignedZerosStayApart) {
  const Mesh mesh = read_mesh(mesh_data("stl/binary_signed_zero.stl"));
  EXPECT_EQ(mesh.vertex_count(), 4u);
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {3, 2, 1}}));
}

TEST(MeshReadStl, AsciiSharesTheDiagonal) {
  const Mesh mesh = read_mesh(mesh_data("stl/ascii_square.stl"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(MeshReadStl, AsciiKeywordsInUpperCaseWithCrlf) {
  const Mesh mesh = read_mesh(mesh_data("stl/ascii_upper_case.stl"));
  EXPECT_EQ(mesh.vertex_count(), 3u);
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

// ---- OFF ------------------------------------------------------------------------------------

TEST(MeshReadOff, CommentsBlankLinesAndQuads) {
  expect_cube(read_mesh(mesh_data("off/cube_comments.off")));
}

TEST(MeshReadOff, CountsOnTheKeywordLine) {
  const Mesh mesh = read_mesh(mesh_data("off/counts_on_keyword_line.off"));
  EXPECT_EQ(mesh.vertex_count(), 3u);
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

TEST(MeshReadOff, ColourColumnsAreIgnored) {
  const Mesh mesh = read_mesh(mesh_data("off/coff_colours.off"));
  EXPECT_EQ(mesh.positions, (Buffer<Vec3f>{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

TEST(MeshReadOff, NoffNormalsAreReadAndEdgeFacesSkipped) {
  const Mesh mesh = read_mesh(mesh_data("off/noff_normals.off"));
  EXPECT_EQ(mesh.normals, (Buffer<Vec3f>(3, Vec3f{0, 0, 1})));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{0, 1, 2}}));
}

TEST(MeshReadOff, TheKeywordIsOptional) {
  const Mesh mesh = read_mesh(mesh_data("off/no_keyword.off"));
  EXPECT_EQ(mesh.triangles, (Buffer<Triangle>{{2, 1, 0}}));
}

// ---- files written by VTK itself (tests/data/meshes/vtk/make_vtk_fixtures.py) ---------------

Buffer<Vec3f> vtk_sphere_points() {
  std::ifstream in(mesh_data("vtk/sphere_points.txt"));
  if (!in) throw std::runtime_error("missing test fixture " + mesh_data("vtk/sphere_points.txt").string());
  Buffer<Vec3f> points;
  for (double x, y, z; in >> x >> y >> z;) {
    points.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  }
  return points;
}

TEST(MeshReadVtk, EveryWriterOfVtkGivesTheSameSphere) {
  const Buffer<Vec3f> points = vtk_sphere_points();
  ASSERT_EQ(points.size(), 34u);
  const Mesh reference = read_mesh(mesh_data("vtk/sphere_binary_le.ply"));
  EXPECT_EQ(reference.positions, points);
  EXPECT_EQ(reference.triangle_count(), 64u);
  for (const char* name : {"vtk/sphere_binary_be.ply", "vtk/sphere_ascii.ply", "vtk/sphere.obj"}) {
    SCOPED_TRACE(name);
    const Mesh mesh = read_mesh(mesh_data(name));
    EXPECT_EQ(mesh.positions, points);
    EXPECT_EQ(mesh.triangles, reference.triangles);
  }
  // vtkOBJWriter pairs one normal with each point (`f a//a`), so they are kept.
  const Mesh obj = read_mesh(mesh_data("vtk/sphere.obj"));
  ASSERT_EQ(obj.normals.size(), 34u);
  for (std::size_t i = 0; i < 34; ++i) {
    const Vec3f& n = obj.normals[i];
    EXPECT_NEAR(n[0] * n[0] + n[1] * n[1] + n[2] * n[2], 1.0f, 1e-5f) << i;
  }
  for (const char* name : {"vtk/sphere_binary.stl", "vtk/sphere_ascii.stl"}) {
    SCOPED_TRACE(name);
    const Mesh mesh = read_mesh(mesh_data(name));
    EXPECT_EQ(mesh.vertex_count(), 34u) << "every shared corner welded";
    EXPECT_EQ(triangle_soup(mesh), triangle_soup(reference));
  }
}

// ---- choosing the reader --------------------------------------------------------------------

TEST(MeshRead, UnknownExtensionsAreRecognisedByContent) {
  ScratchDir dir;
  for (const char* name : {"ply/vtk_binary_le.ply", "ply/ascii_crlf_pentagon.ply",
                           "obj/cube_corner_forms.obj", "stl/binary_cube.stl",
                           "stl/ascii_square.stl", "off/cube_comments.off"}) {
    SCOPED_TRACE(name);
    const fs::path copy = dir / "mesh.dat";
    fs::copy_file(mesh_data(name), copy, fs::copy_options::overwrite_existing);
    EXPECT_EQ(triangle_soup(read_mesh(copy)), triangle_soup(read_mesh(mesh_data(name))));
  }
}

TEST(MeshRead, ExtensionIsCaseInsensitive) {
  ScratchDir dir;
  fs::copy_file(mesh_data("ply/vtk_binary_le.ply"), dir / "CUBE.PLY");
  expect_cube(read_mesh(dir / "CUBE.PLY"));
}

}  // namespace
}  // namespace saddle::test

// The PLY record encoders (src/io/mesh_encode.hpp): a range of records encodes to exactly the
// bytes of those records in the whole file, so writers that receive a mesh piece by piece and
// write_mesh produce the same file.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/mesh_encode.hpp"
#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

namespace encode = saddle::io::encode;

// Distinct, exactly representable values in every field, so that a misplaced byte shows.
Mesh numbered_mesh(std::size_t vertices, std::size_t triangles, bool normals, bool values, bool components) {
  Mesh m;
  m.positions.resize(vertices);
  for (std::size_t v = 0; v < vertices; ++v) {
    const auto f = static_cast<float>(v);
    m.positions[v] = {f, f + 0.5f, -f};
  }
  if (normals) {
    m.normals.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) m.normals[v] = {0.25f, -0.5f, static_cast<float>(v % 7)};
  }
  if (values) {
    m.values.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) m.values[v] = static_cast<float>(v) * 0.125f;
  }
  m.triangles.resize(triangles);
  for (std::size_t t = 0; t < triangles; ++t) {
    const auto a = static_cast<std::uint32_t>(t % vertices);
    m.triangles[t] = {a, static_cast<std::uint32_t>((t + 1) % vertices), static_cast<std::uint32_t>((t + 7) % vertices)};
  }
  if (components) {
    m.vertex_component.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) m.vertex_component[v] = static_cast<std::uint32_t>(v / 3);
    m.triangle_component.resize(triangles);
    for (std::size_t t = 0; t < triangles; ++t) m.triangle_component[t] = static_cast<std::uint32_t>(t / 5);
  }
  return m;
}

std::string vertices_bytes(const Mesh& m, encode::PlyLayout layout, std::size_t v0, std::size_t v1) {
  std::string s((v1 - v0) * layout.vertex_record(), '\0');
  const char* end = encode::ply_binary_vertices(m, layout, v0, v1, s.data());
  EXPECT_EQ(end, s.data() + s.size());
  return s;
}

std::string faces_bytes(const Mesh& m, encode::PlyLayout layout, std::size_t f0, std::size_t f1) {
  std::string s((f1 - f0) * layout.face_record(), '\0');
  const char* end = encode::ply_binary_faces(m, layout, f0, f1, s.data());
  EXPECT_EQ(end, s.data() + s.size());
  return s;
}

template <class T>
void put(std::string& s, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));  // the test machines are little-endian, as PLY's binary is
  s.append(b, sizeof(T));
}

TEST(MeshEncodePly, BinaryRecordsHoldTheDocumentedFieldsInOrder) {
  const Mesh m = numbered_mesh(4, 3, true, true, true);
  const encode::PlyLayout layout = encode::PlyLayout::of(m);
  EXPECT_EQ(layout.vertex_record(), 32u);
  EXPECT_EQ(layout.face_record(), 17u);
  std::string expected;
  for (std::size_t v = 1; v < 3; ++v) {
    for (float c : m.positions[v]) put(expected, c);
    for (float c : m.normals[v]) put(expected, c);
    put(expected, m.values[v]);
    put(expected, m.vertex_component[v]);
  }
  EXPECT_EQ(vertices_bytes(m, layout, 1, 3), expected);
  expected.clear();
  for (std::size_t t = 0; t < 3; ++t) {
    expected.push_back('\3');
    for (std::uint32_t i : m.triangles[t]) put(expected, i);
    put(expected, m.triangle_component[t]);
  }
  EXPECT_EQ(faces_bytes(m, layout, 0, 3), expected);
}

// Every combination of optional properties: any split of the records encodes to the same bytes
// as the whole, and write_mesh's file is the header followed by exactly those bytes.
TEST(MeshEncodePly, RangesConcatenateToTheFileWriteMeshWrites) {
  ScratchDir dir;
  for (int flags = 0; flags < 8; ++flags) {
    SCOPED_TRACE(flags);
    const Mesh m = numbered_mesh(1000, 1900, (flags & 1) != 0, (flags & 2) != 0, (flags & 4) != 0);
    const encode::PlyLayout layout = encode::PlyLayout::of(m);
    const std::string vertices = vertices_bytes(m, layout, 0, 1000);
    const std::string faces = faces_bytes(m, layout, 0, 1900);
    EXPECT_EQ(vertices_bytes(m, layout, 0, 333) + vertices_bytes(m, layout, 333, 334) +
                  vertices_bytes(m, layout, 334, 1000),
              vertices);
    EXPECT_EQ(faces_bytes(m, layout, 0, 1) + faces_bytes(m, layout, 1, 1899) + faces_bytes(m, layout, 1899, 1900),
              faces);
    EXPECT_EQ(vertices_bytes(m, layout, 500, 500), "");

    fmt::memory_buffer header;
    encode::ply_header(header, layout, 1000, 1900, false, "written by saddle " SADDLE_VERSION_STRING);
    write_mesh(m, dir / "m.ply");
    EXPECT_TRUE(read_bytes(dir / "m.ply") == fmt::to_string(header) + vertices + faces);

    fmt::memory_buffer text;
    encode::ply_header(text, layout, 1000, 1900, true, "written by saddle " SADDLE_VERSION_STRING);
    encode::ply_ascii_vertices(text, m, layout, 0, 400);
    encode::ply_ascii_vertices(text, m, layout, 400, 1000);
    encode::ply_ascii_faces(text, m, layout, 0, 1900);
    MeshWriteOptions ascii;
    ascii.ascii = true;
    write_mesh(m, dir / "a.ply", ascii);
    EXPECT_TRUE(read_bytes(dir / "a.ply") == fmt::to_string(text));
  }
}

// Positions-only vertices go to the file straight from the mesh in 16 MiB slices: a mesh
// larger than one slice is still written whole and in order.
TEST(MeshEncodePly, PositionsLargerThanOneWriteSliceAreWrittenWhole) {
  ScratchDir dir;
  const std::size_t vertices = (std::size_t{16} << 20) / 12 + 4321;
  const Mesh m = numbered_mesh(vertices, 10, false, false, false);
  write_mesh(m, dir / "big.ply");
  const std::string bytes = read_bytes(dir / "big.ply");
  const std::string tail = vertices_bytes(m, encode::PlyLayout::of(m), 0, vertices) +
                           faces_bytes(m, encode::PlyLayout::of(m), 0, 10);
  ASSERT_GT(bytes.size(), tail.size());
  EXPECT_TRUE(bytes.compare(bytes.size() - tail.size(), tail.size(), tail) == 0);
}

}  // namespace
}  // namespace saddle::test

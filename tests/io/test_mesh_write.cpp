// Mesh writers: every format is read back by a small parser written here, independently of
// saddle's readers (std::istringstream, strtof, memcpy), so that a bug shared by a writer and
// its reader cannot hide. Then read_mesh round trips, and the choice of format.
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

// ---- a mesh full of awkward floats ----------------------------------------------------------

float awkward_float(std::mt19937& rng, std::size_t i, bool allow_nan) {
  static const float kSpecial[] = {0.0f, -0.0f, 0.1f, -1.0f / 3, 3.14159265f,
                                   std::numeric_limits<float>::max(),
                                   -std::numeric_limits<float>::max(),
                                   std::numeric_limits<float>::min(),
                                   std::numeric_limits<float>::denorm_min(), 1e-40f, 16777217.0f,
                                   123456.789f, 1e30f, -7e-30f,
                                   std::numeric_limits<float>::infinity()};
  constexpr std::size_t kCount = sizeof(kSpecial) / sizeof(kSpecial[0]);
  if (i < kCount) return kSpecial[i];
  for (;;) {
    const std::uint32_t u = static_cast<std::uint32_t>(rng());
    float f;
    std::memcpy(&f, &u, 4);
    if (std::isnan(f) && !allow_nan) continue;
    return f;
  }
}

Mesh awkward_mesh(bool normals, bool values, bool allow_nan, std::size_t vertices = 500,
                  std::size_t triangles = 900) {
  std::mt19937 rng(12345);
  Mesh m;
  for (std::size_t v = 0; v < vertices; ++v) {
    m.positions.push_back({awkward_float(rng, v, allow_nan), awkward_float(rng, v + 3, allow_nan),
                           awkward_float(rng, v + 7, allow_nan)});
    if (normals) {
      m.normals.push_back({awkward_float(rng, v + 1, allow_nan), awkward_float(rng, 99, allow_nan),
                           awkward_float(rng, v + 2, allow_nan)});
    }
    if (values) m.values.push_back(awkward_float(rng, v + 5, allow_nan));
  }
  std::uniform_int_distribution<std::uint32_t> index(0, static_cast<std::uint32_t>(vertices - 1));
  for (std::size_t t = 0; t < triangles; ++t) {
    m.triangles.push_back({index(rng), index(rng), index(rng)});  // braces: left to right
  }
  return m;
}

template <class A, class B>
void expect_same_bits(const A& expected, const B& actual,
                      const char* what) {
  ASSERT_EQ(expected.size(), actual.size()) << what;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(bits(expected[i][c]), bits(actual[i][c]))
          << what << " " << i << "." << c << ": " << expected[i][c] << " vs " << actual[i][c];
    }
  }
}

template <class A, class B, class = std::enable_if_t<std::is_same_v<typename A::value_type, float>>>
void expect_same_bits(const A& expected, const B& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    ASSERT_EQ(bits(expected[i]), bits(actual[i])) << "value " << i;
  }
}

// strtof, not from_chars: a different parser from the library's.
float independent_float(const std::string& token) {
  char* end = nullptr;
  const float f = std::strtof(token.c_str(), &end);
  EXPECT_EQ(*end, '\0') << "not a float: " << token;
  return f;
}

// ---- an independent PLY parser (ascii and binary_little_endian, the types saddle writes) ----

struct PlyProperty {
  std::string type, name, count_type;
  bool list = false;
};
struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};
struct IndependentPly {
  std::string format;
  std::string header;
  std::vector<PlyElement> elements;
  std::map<std::string, std::vector<float>> vertex;  // column by property name
  std::vector<std::vector<std::uint32_t>> faces;
};

IndependentPly parse_ply(const std::string& bytes) {
  IndependentPly ply;
  const std::size_t end = bytes.find("end_header\n");
  EXPECT_NE(end, std::string::npos);
  ply.header = bytes.substr(0, end + 11);
  std::istringstream header(ply.header);
  std::string line;
  std::getline(header, line);
  EXPECT_EQ(line, "ply");
  while (std::getline(header, line)) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      std::string version;
      words >> ply.format >> version;
      EXPECT_EQ(version, "1.0");
    } else if (keyword == "element") {
      PlyElement e;
      words >> e.name >> e.count;
      ply.elements.push_back(e);
    } else if (keyword == "property") {
      PlyProperty p;
      words >> p.type;
      if (p.type == "list") {
        p.list = true;
        words >> p.count_type >> p.type;
      }
      words >> p.name;
      ply.elements.back().properties.push_back(p);
    }
  }
  std::size_t pos = end + 11;
  std::istringstream ascii(bytes.substr(pos));
  auto binary = [&](std::size_t n) {
    EXPECT_LE(pos + n, bytes.size());
    const char* p = bytes.data() + pos;
    pos += n;
    return p;
  };
  for (const PlyElement& e : ply.elements) {
    for (std::size_t i = 0; i < e.count; ++i) {
      for (const PlyProperty& p : e.properties) {
        if (!p.list) {
          EXPECT_EQ(p.type, "float");
          float f = 0;
          if (ply.format == "ascii") {
            std::string token;
            ascii >> token;
            f = independent_float(token);
          } else {
            std::memcpy(&f, binary(4), 4);
          }
          if (e.name == "vertex") ply.vertex[p.name].push_back(f);
          continue;
        }
        EXPECT_EQ(p.count_type, "uchar");
        EXPECT_EQ(p.type, "uint");
        unsigned count = 0;
        std::vector<std::uint32_t> face;
        if (ply.format == "ascii") {
          ascii >> count;
          face.resize(count);
          for (auto& index : face) ascii >> index;
        } else {
          count = static_cast<unsigned char>(*binary(1));
          face.resize(count);
          for (auto& index : face) std::memcpy(&index, binary(4), 4);
        }
        ply.faces.push_back(face);
      }
    }
  }
  if (ply.format == "ascii") {
    std::string rest;
    EXPECT_FALSE(ascii >> rest) << "trailing text: " << rest;
  } else {
    EXPECT_EQ(pos, bytes.size()) << "trailing bytes";
  }
  return ply;
}

void expect_ply_matches(const Mesh& mesh, const IndependentPly& ply) {
  ASSERT_EQ(ply.elements.size(), 2u);
  EXPECT_EQ(ply.elements[0].name, "vertex");
  EXPECT_EQ(ply.elements[0].count, mesh.vertex_count());
  EXPECT_EQ(ply.elements[1].name, "face");
  EXPECT_EQ(ply.elements[1].count, mesh.triangle_count());
  auto column3 = [&](const char* a, const char* b, const char* c) {
    std::vector<Vec3f> out;
    const auto& x = ply.vertex.at(a);
    const auto& y = ply.vertex.at(b);
    const auto& z = ply.vertex.at(c);
    for (std::size_t i = 0; i < x.size(); ++i) out.push_back({x[i], y[i], z[i]});
    return out;
  };
  expect_same_bits(mesh.positions, column3("x", "y", "z"), "position");
  if (mesh.has_normals()) {
    expect_same_bits(mesh.normals, column3("nx", "ny", "nz"), "normal");
  } else {
    EXPECT_EQ(ply.vertex.count("nx"), 0u);
  }
  if (mesh.has_values()) {
    expect_same_bits(mesh.values, ply.vertex.at("value"));
  } else {
    EXPECT_EQ(ply.vertex.count("value"), 0u);
  }
  ASSERT_EQ(ply.faces.size(), mesh.triangle_count());
  for (std::size_t t = 0; t < ply.faces.size(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    ASSERT_EQ(ply.faces[t], (std::vector<std::uint32_t>{tri[0], tri[1], tri[2]})) << "face " << t;
  }
}

TEST(MeshWritePly, BinaryIsLittleEndianWithTheDocumentedHeader) {
  ScratchDir dir;
  const Mesh mesh = awkward_mesh(true, true, true);
  write_mesh(mesh, dir / "m.ply");
  const std::string bytes = read_bytes(dir / "m.ply");
  const IndependentPly ply = parse_ply(bytes);
  EXPECT_EQ(ply.format, "binary_little_endian");
  const std::string expected_header =
      "ply\nformat binary_little_endian 1.0\ncomment written by saddle " SADDLE_VERSION_STRING
      "\nelement vertex 500\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\nproperty float value\n"
      "element face 900\nproperty list uchar uint vertex_indices\nend_header\n";
  EXPECT_EQ(ply.header, expected_header);
  EXPECT_EQ(bytes.size(), expected_header.size() + 500 * 28 + 900 * 13);
  expect_ply_matches(mesh, ply);  // NaN payloads included: binary is bit-exact
}

TEST(MeshWritePly, BinaryWithoutOptionalPropertiesHasOnlyPositions) {
  ScratchDir dir;
  const Mesh mesh = awkward_mesh(false, false, true);
  write_mesh(mesh, dir / "m.ply");
  const IndependentPly ply = parse_ply(read_bytes(dir / "m.ply"));
  ASSERT_EQ(ply.elements.size(), 2u);
  EXPECT_EQ(ply.elements[0].properties.size(), 3u);
  expect_ply_matches(mesh, ply);
}

// Outputs of 8 MiB and more are written by a thread of their own from a few buffers used in
// turn (AtomicFile::write_in_background): the bytes must come out in order, whole.
TEST(MeshWritePly, LargeBinaryWrittenInTheBackgroundIsByteExact) {
  ScratchDir dir;
  for (const bool attributes : {false, true}) {
    const Mesh mesh = awkward_mesh(attributes, attributes, true, 300000, 600000);
    write_mesh(mesh, dir / "m.ply");
    const std::string bytes = read_bytes(dir / "m.ply");
    ASSERT_GT(bytes.size(), std::size_t{8} << 20);
    const IndependentPly ply = parse_ply(bytes);
    expect_ply_matches(mesh, ply);
    EXPECT_EQ(dir.entries(), (std::set<std::string>{"m.ply"}));
  }
}

TEST(MeshWritePly, AsciiRoundTripsEveryFloatExactly) {
  ScratchDir dir;
  // Shortest round-trip text reads back to the same bits (subnormals, -0, FLT_MAX, inf).
  const Mesh mesh = awkward_mesh(true, true, false);
  MeshWriteOptions options;
  options.ascii = true;
  write_mesh(mesh, dir / "m.ply", options);
  const IndependentPly ply = parse_ply(read_bytes(dir / "m.ply"));
  EXPECT_EQ(ply.format, "ascii");
  expect_ply_matches(mesh, ply);
}

TEST(MeshWritePly, AsciiUsesShortestFloatText) {
  ScratchDir dir;
  Mesh mesh;
  mesh.positions = {{0.1f, 1.0f, -2.5f}};
  MeshWriteOptions options;
  options.ascii = true;
  write_mesh(mesh, dir / "m.ply", options);
  const std::string text = read_bytes(dir / "m.ply");
  EXPECT_NE(text.find("end_header\n0.1 1 -2.5\n"), std::string::npos) << text;
}

// ---- OBJ ------------------------------------------------------------------------------------

struct IndependentObj {
  std::vector<Vec3f> v, vn;
  std::vector<std::vector<std::string>> faces;  // corner tokens as written
};

IndependentObj parse_obj(const std::string& text) {
  IndependentObj obj;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "v" || keyword == "vn") {
      std::string a, b, c, extra;
      words >> a >> b >> c;
      EXPECT_FALSE(words >> extra) << line;
      (keyword == "v" ? obj.v : obj.vn)
          .push_back({independent_float(a), independent_float(b), independent_float(c)});
    } else if (keyword == "f") {
      std::vector<std::string> corners;
      for (std::string corner; words >> corner;) corners.push_back(corner);
      obj.faces.push_back(corners);
    } else {
      EXPECT_TRUE(keyword.empty() || keyword[0] == '#') << line;
    }
  }
  return obj;
}

TEST(MeshWriteObj, WritesOneBasedFacesAndPairedNormals) {
  ScratchDir dir;
  const Mesh mesh = awkward_mesh(true, true, false);
  write_mesh(mesh, dir / "m.obj");
  const IndependentObj obj = parse_obj(read_bytes(dir / "m.obj"));
  expect_same_bits(mesh.positions, obj.v, "v");
  expect_same_bits(mesh.normals, obj.vn, "vn");
  ASSERT_EQ(obj.faces.size(), mesh.triangle_count());
  for (std::size_t t = 0; t < obj.faces.size(); ++t) {
    ASSERT_EQ(obj.faces[t].size(), 3u);
    for (int k = 0; k < 3; ++k) {
      const std::string i = std::to_string(mesh.triangles[t][k] + 1);
      ASSERT_EQ(obj.faces[t][k], i + "//" + i) << "face " << t;
    }
  }
}

TEST(MeshWriteObj, WithoutNormalsWritesPlainFaces) {
  ScratchDir dir;
  write_mesh(cube_mesh(), dir / "cube.OBJ");  // extension case does not matter
  const IndependentObj obj = parse_obj(read_bytes(dir / "cube.OBJ"));
  EXPECT_TRUE(obj.vn.empty());
  ASSERT_EQ(obj.faces.size(), 12u);
  EXPECT_EQ(obj.faces[0], (std::vector<std::string>{"1", "4", "3"}));
  expect_same_bits(kCubePositions, obj.v, "v");
}

// ---- STL ------------------------------------------------------------------------------------

TEST(MeshWriteStl, BinaryHasHeaderCountAndFacetNormalsFromTheTriangles) {
  ScratchDir dir;
  Mesh mesh = awkward_mesh(true, true, false, 50, 80);
  // A known triangle and a degenerate one, to pin the normal's direction and the zero case.
  mesh.positions[0] = {0, 0, 0};
  mesh.positions[1] = {2, 0, 0};
  mesh.positions[2] = {0, 3, 0};
  mesh.triangles[0] = {0, 1, 2};
  mesh.triangles[1] = {0, 0, 1};
  write_mesh(mesh, dir / "m.stl");
  const std::string bytes = read_bytes(dir / "m.stl");
  ASSERT_EQ(bytes.size(), 84 + 50 * mesh.triangle_count());
  EXPECT_NE(bytes.substr(0, 5), "solid") << "would be taken for ASCII STL";
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  EXPECT_EQ(count, mesh.triangle_count());
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    float f[12];
    std::memcpy(f, bytes.data() + 84 + 50 * t, sizeof f);
    std::uint16_t attribute = 1;
    std::memcpy(&attribute, bytes.data() + 84 + 50 * t + 48, 2);
    EXPECT_EQ(attribute, 0);
    for (int k = 0; k < 3; ++k) {
      const Vec3f& p = mesh.positions[mesh.triangles[t][k]];
      for (int c = 0; c < 3; ++c) ASSERT_EQ(bits(f[3 + 3 * k + c]), bits(p[c])) << "facet " << t;
    }
    const double length =
        std::sqrt(double{f[0]} * f[0] + double{f[1]} * f[1] + double{f[2]} * f[2]);
    EXPECT_TRUE(std::abs(length - 1) < 1e-6 || length == 0) << "facet " << t;
  }
  float n[3];
  std::memcpy(n, bytes.data() + 84, sizeof n);
  EXPECT_FLOAT_EQ(n[0], 0);
  EXPECT_FLOAT_EQ(n[1], 0);
  EXPECT_FLOAT_EQ(n[2], 1);  // (2,0,0) x (0,3,0) points along +z
  std::memcpy(n, bytes.data() + 84 + 50, sizeof n);
  EXPECT_EQ(n[0], 0);
  EXPECT_EQ(n[1], 0);
  EXPECT_EQ(n[2], 0);
}

// ---- OFF ------------------------------------------------------------------------------------

TEST(MeshWriteOff, WritesCountsVerticesAndTriangles) {
  ScratchDir dir;
  const Mesh mesh = awkward_mesh(true, true, false);
  write_mesh(mesh, dir / "m.off");
  std::istringstream in(read_bytes(dir / "m.off"));
  std::string keyword;
  std::size_t nv = 0, nf = 0, ne = 1;
  in >> keyword >> nv >> nf >> ne;
  EXPECT_EQ(keyword, "OFF");
  ASSERT_EQ(nv, mesh.vertex_count());
  ASSERT_EQ(nf, mesh.triangle_count());
  EXPECT_EQ(ne, 0u);
  std::vector<Vec3f> positions(nv);
  for (Vec3f& p : positions) {
    std::string a, b, c;
    in >> a >> b >> c;
    p = {independent_float(a), independent_float(b), independent_float(c)};
  }
  expect_same_bits(mesh.positions, positions, "position");
  for (std::size_t t = 0; t < nf; ++t) {
    unsigned size = 0;
    Triangle tri{};
    in >> size >> tri[0] >> tri[1] >> tri[2];
    ASSERT_EQ(size, 3u);
    ASSERT_EQ(tri, mesh.triangles[t]) << "face " << t;
  }
  std::string rest;
  EXPECT_FALSE(in >> rest);
}

// ---- read_mesh round trips ------------------------------------------------------------------

TEST(MeshRoundTrip, EveryFormatReadsBackWhatWasWritten) {
  ScratchDir dir;
  const Mesh mesh = awkward_mesh(true, true, false);
  struct Case {
    std::string name;
    bool ascii;
    bool keeps_normals, keeps_values, keeps_indices;
  };
  for (const Case& c : {Case{"a.ply", false, true, true, true},
                        Case{"b.ply", true, true, true, true},
                        Case{"c.obj", false, true, false, true},
                        Case{"d.off", false, false, false, true},
                        Case{"e.stl", false, false, false, false}}) {
    SCOPED_TRACE(c.name);
    MeshWriteOptions options;
    options.ascii = c.ascii;
    write_mesh(mesh, dir / c.name, options);
    const Mesh back = read_mesh(dir / c.name);
    if (c.keeps_indices) {
      expect_same_bits(mesh.positions, back.positions, "position");
      EXPECT_EQ(mesh.triangles, back.triangles);
    } else {
      // STL keeps only corner positions; the reader welds exact copies back together.
      const auto expected = triangle_soup(mesh);
      const auto actual = triangle_soup(back);
      ASSERT_EQ(expected.size(), actual.size());
      for (std::size_t t = 0; t < expected.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
          for (int a = 0; a < 3; ++a) ASSERT_EQ(bits(expected[t][k][a]), bits(actual[t][k][a]));
        }
      }
      EXPECT_LE(back.vertex_count(), mesh.vertex_count());
    }
    if (c.keeps_normals) {
      expect_same_bits(mesh.normals, back.normals, "normal");
    } else {
      EXPECT_FALSE(back.has_normals());
    }
    if (c.keeps_values) {
      expect_same_bits(mesh.values, back.values);
    } else {
      EXPECT_FALSE(back.has_values());
    }
  }
}

TEST(MeshRoundTrip, StlWeldsSharedCornersBackToTheOriginalVertexCount) {
  ScratchDir dir;
  write_mesh(cube_mesh(), dir / "cube.stl");
  const Mesh back = read_mesh(dir / "cube.stl");
  EXPECT_EQ(back.vertex_count(), 8u);
  EXPECT_EQ(back.triangle_count(), 12u);
  EXPECT_EQ(triangle_soup(back), triangle_soup(cube_mesh()));
}

TEST(MeshRoundTrip, EmptyMeshIsWrittenAndReadInEveryFormat) {
  ScratchDir dir;
  for (const char* name : {"e.ply", "e.obj", "e.stl", "e.off"}) {
    SCOPED_TRACE(name);
    write_mesh(Mesh{}, dir / name);
    const Mesh back = read_mesh(dir / name);
    EXPECT_EQ(back.vertex_count(), 0u);
    EXPECT_EQ(back.triangle_count(), 0u);
  }
}

// ---- choosing the format; refusing bad meshes -----------------------------------------------

TEST(MeshFormat, IsChosenByExtensionIgnoringCase) {
  EXPECT_EQ(mesh_format_from_path("a/b.ply"), MeshFormat::ply);
  EXPECT_EQ(mesh_format_from_path("B.PLY"), MeshFormat::ply);
  EXPECT_EQ(mesh_format_from_path("x.Obj"), MeshFormat::obj);
  EXPECT_EQ(mesh_format_from_path("x.stl"), MeshFormat::stl);
  EXPECT_EQ(mesh_format_from_path("x.off"), MeshFormat::off);
  EXPECT_EQ(mesh_format_from_path("x.vtk"), std::nullopt);
  EXPECT_EQ(mesh_format_from_path("ply"), std::nullopt);
}

TEST(MeshFormat, UnknownExtensionIsAUsageErrorNamingTheKnownOnes) {
  ScratchDir dir;
  try {
    write_mesh(cube_mesh(), dir / "mesh.vtk");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.context(), (dir / "mesh.vtk").string());
    EXPECT_NE(e.problem().find(".vtk"), std::string::npos) << e.problem();
    for (const char* ext : {".ply", ".obj", ".stl", ".off"}) {
      EXPECT_NE(e.hint().find(ext), std::string::npos) << e.hint();
    }
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(MeshFormat, ExplicitFormatOverridesTheExtension) {
  ScratchDir dir;
  MeshWriteOptions options;
  options.format = MeshFormat::off;
  write_mesh(cube_mesh(), dir / "mesh.txt", options);
  EXPECT_EQ(read_bytes(dir / "mesh.txt").substr(0, 4), "OFF\n");
  // read_mesh recognises it by its contents.
  EXPECT_EQ(read_mesh(dir / "mesh.txt").triangles, cube_triangles());
}

TEST(MeshWrite, RefusesAMeshWhoseArraysDisagreeAndWritesNothing) {
  ScratchDir dir;
  Mesh bad_normals = cube_mesh();
  bad_normals.normals.resize(3);
  Mesh bad_values = cube_mesh();
  bad_values.values.resize(9);
  Mesh bad_index = cube_mesh();
  bad_index.triangles[4][1] = 8;
  for (const auto& [mesh, words] :
       {std::pair{bad_normals, "3 normals for 8 vertices"},
        std::pair{bad_values, "9 values for 8 vertices"},
        std::pair{bad_index, "triangle 4 refers to vertex 8"}}) {
    try {
      write_mesh(mesh, dir / "m.ply");
      FAIL() << "expected an Error";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::usage);
      EXPECT_NE(e.problem().find(words), std::string::npos) << e.problem();
    }
  }
  EXPECT_TRUE(dir.entries().empty());
}

// A binary PLY checks its indices while it encodes them, so a bad one deep in a large mesh is
// found after megabytes are written: the temporary file goes, a file already there stays.
TEST(MeshWrite, ABadIndexFoundWhileWritingLeavesTheTargetAsItWas) {
  ScratchDir dir;
  Mesh mesh = awkward_mesh(false, false, false, 300000, 600000);
  mesh.triangles[500000][2] = 300000;
  {
    std::ofstream mine(dir / "m.ply", std::ios::binary);
    mine << "mine";
  }
  try {
    write_mesh(mesh, dir / "m.ply");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.context(), (dir / "m.ply").string());
    EXPECT_NE(e.problem().find("triangle 500000 refers to vertex 300000, but the mesh has 300000 vertices"),
              std::string::npos)
        << e.problem();
  }
  EXPECT_EQ(read_bytes(dir / "m.ply"), "mine");
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"m.ply"}));
  // Every other format, and ASCII PLY, checks before the first byte: the same words.
  for (const char* name : {"m.obj", "m.stl", "m.off", "m.vtp", "m.glb"}) {
    EXPECT_THROW(write_mesh(mesh, dir / name), Error) << name;
  }
  MeshWriteOptions ascii;
  ascii.ascii = true;
  EXPECT_THROW(write_mesh(mesh, dir / "a.ply", ascii), Error);
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"m.ply"}));
}

// The background thread's write error reaches the caller as the plain writes' would.
TEST(MeshWrite, AFullDiskMetByTheBackgroundWriterIsAnOutputError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const Mesh mesh = awkward_mesh(false, false, false, 300000, 600000);
  MeshWriteOptions ply;
  ply.format = MeshFormat::ply;
  try {
    write_mesh(mesh, "/dev/full", ply);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.context(), "/dev/full");
    EXPECT_NE(e.problem().find("writing failed after 0 bytes"), std::string::npos) << e.problem();
  }
}

}  // namespace
}  // namespace saddle::test

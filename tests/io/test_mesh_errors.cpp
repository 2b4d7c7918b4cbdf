// Mesh readers on malformed input: every error path, with the code and the words the user
// sees (line or byte offset, the element or face number, the bad value). Then every prefix
// and many corruptions of the good fixtures, and the inputs the fuzzers found, which must all
// end in a clean saddle::Error or a mesh, never a crash or another exception type.
#include <algorithm>

#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

struct Malformed {
  const char* file;
  std::vector<std::string> words;  // all must appear in Error::problem()
};

void PrintTo(const Malformed& m, std::ostream* os) { *os << m.file; }

class MeshReadMalformed : public ::testing::TestWithParam<Malformed> {};

TEST_P(MeshReadMalformed, ThrowsBadInputNamingTheProblem) {
  const Malformed& m = GetParam();
  const fs::path path = mesh_data(std::string("malformed/") + m.file);
  ASSERT_TRUE(fs::exists(path)) << path;
  try {
    (void)read_mesh(path);
    FAIL() << "expected an Error for " << m.file;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input) << e.what();
    EXPECT_EQ(e.context(), path.string());
    for (const std::string& w : m.words) {
      EXPECT_NE(e.problem().find(w), std::string::npos)
          << "missing '" << w << "' in: " << e.problem();
    }
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Ply, MeshReadMalformed,
    ::testing::Values(
        Malformed{"ply_truncated_faces.ply", {"truncated", "'face' element 11", "byte offset"}},
        Malformed{"ply_truncated_vertices.ply", {"8 'vertex' elements", "50 bytes"}},
        Malformed{"ply_index_out_of_range.ply",
                  {"byte offset 336", "face 5 refers to vertex 99", "has 8 vertices"}},
        Malformed{"ply_negative_index.ply", {"face 2 refers to vertex -1"}},
        Malformed{"ply_huge_count.ply", {"4000000000000 'vertex' elements"}},
        Malformed{"ply_no_end_header.ply", {"without 'end_header'"}},
        Malformed{"ply_unknown_type.ply", {"line 4", "unknown property type 'float128'"}},
        Malformed{"ply_bad_format.ply", {"line 2", "'binary_middle_endian'"}},
        Malformed{"ply_no_format.ply", {"no 'format' line"}},
        Malformed{"ply_no_magic.ply", {"not a PLY file"}},
        Malformed{"ply_missing_z.ply", {"line 3", "no 'z' property"}},
        Malformed{"ply_no_vertex_indices.ply", {"no 'vertex_indices' list"}},
        Malformed{"ply_ascii_not_a_number.ply", {"line 9", "vertex 1", "'y'", "'zero'"}},
        Malformed{"ply_ascii_truncated.ply", {"ends inside 'face' element 0 of 1"}},
        Malformed{"ply_ascii_index_out_of_range.ply",
                  {"line 14", "face 1 refers to vertex 3", "has 3 vertices"}},
        Malformed{"ply_float_list_count.ply", {"line 8", "integer type"}},
        Malformed{"ply_bad_list_length.ply", {"truncated", "'face' element 0", "255 items"}},
        Malformed{"empty.ply", {"not a PLY file"}}));

INSTANTIATE_TEST_SUITE_P(
    Obj, MeshReadMalformed,
    ::testing::Values(
        Malformed{"obj_index_zero.obj", {"line 4", "face 0 refers to vertex 0"}},
        Malformed{"obj_index_out_of_range.obj",
                  {"line 5", "face 1 refers to vertex 4", "has 3 vertices"}},
        Malformed{"obj_relative_too_far.obj",
                  {"line 3", "refers to vertex -3", "2 vertices are defined before it"}},
        Malformed{"obj_bad_vertex.obj", {"line 2", "three numbers"}},
        Malformed{"obj_bad_index.obj", {"line 4", "'x/1' is not an integer"}}));

INSTANTIATE_TEST_SUITE_P(
    Stl, MeshReadMalformed,
    ::testing::Values(
        Malformed{"stl_truncated.stl", {"truncated", "12 triangles", "654 bytes", "triangle 11"}},
        Malformed{"stl_too_short.stl", {"at least 84 bytes", "has 40"}},
        Malformed{"stl_huge_count.stl", {"4294967295 triangles"}},
        Malformed{"stl_ascii_bad_vertex.stl", {"line 5", "three numbers"}},
        Malformed{"stl_ascii_two_vertices.stl", {"line 2", "2 vertices"}},
        Malformed{"stl_ascii_unterminated.stl", {"truncated", "starts at line 2"}},
        Malformed{"stl_ascii_unknown_keyword.stl", {"line 3", "'vertices'"}}));

INSTANTIATE_TEST_SUITE_P(
    Off, MeshReadMalformed,
    ::testing::Values(
        Malformed{"off_bad_keyword.off", {"not an OFF file", "'MESH'"}},
        Malformed{"off_huge_count.off", {"999999999999 vertices"}},
        Malformed{"off_truncated.off", {"truncated", "2 of 3 vertices"}},
        Malformed{"off_index_out_of_range.off",
                  {"line 7", "face 1 refers to vertex 7", "has 3 vertices"}},
        Malformed{"off_short_face.off", {"line 6", "declares 4 vertices but lists 3"}},
        Malformed{"off_bad_number.off", {"line 5", "vertex 2"}},
        Malformed{"off_binary.off", {"binary OFF"}},
        Malformed{"off_4d.off", {"'4OFF'"}},
        Malformed{"unknown_format.mesh", {"unsupported mesh format"}}));

TEST(MeshRead, MissingFileIsBadInput) {
  try {
    (void)read_mesh("/nonexistent/saddle/mesh.ply");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), "/nonexistent/saddle/mesh.ply");
    EXPECT_NE(e.problem().find("cannot open"), std::string::npos) << e.problem();
  }
}

TEST(MeshRead, DirectoryIsBadInput) {
  ScratchDir dir;
  fs::create_directory(dir / "d.ply");
  try {
    (void)read_mesh(dir / "d.ply");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_NE(e.problem().find("directory"), std::string::npos) << e.problem();
  }
}

// Reads `bytes` as a file named `name`; anything but a mesh or Error(bad_input) fails.
void expect_clean_outcome(const ScratchDir& dir, const std::string& name, const std::string& bytes,
                          const std::string& what) {
  const fs::path path = dir / name;
  write_bytes(path, bytes);
  try {
    const Mesh mesh = read_mesh(path);
    for (const Triangle& t : mesh.triangles) {
      for (std::uint32_t i : t) ASSERT_LT(i, mesh.vertex_count()) << what;
    }
    if (mesh.has_normals()) {
      ASSERT_EQ(mesh.normals.size(), mesh.vertex_count()) << what;
    }
    if (mesh.has_values()) {
      ASSERT_EQ(mesh.values.size(), mesh.vertex_count()) << what;
    }
  } catch (const Error& e) {
    ASSERT_EQ(e.code(), ErrorCode::bad_input) << what << ": " << e.what();
    ASSERT_FALSE(e.problem().empty()) << what;
  }
}

std::vector<fs::path> good_fixtures() {
  std::vector<fs::path> files;
  for (const char* folder : {"ply", "obj", "stl", "off"}) {
    for (const auto& e : fs::directory_iterator(mesh_data(folder))) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(MeshReadRobustness, EveryPrefixOfEveryFixtureEndsCleanly) {
  const ScratchDir dir(true);
  for (const fs::path& fixture : good_fixtures()) {
    const std::string bytes = read_bytes(fixture);
    const std::string name = "cut" + fixture.extension().string();
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      expect_clean_outcome(dir, name, bytes.substr(0, n),
                           fixture.filename().string() + " cut at " + std::to_string(n));
      if (HasFatalFailure()) return;
    }
  }
}

TEST(MeshReadRobustness, CorruptingAnyByteOfAnyFixtureEndsCleanly) {
  const ScratchDir dir(true);
  for (const fs::path& fixture : good_fixtures()) {
    const std::string bytes = read_bytes(fixture);
    const std::string name = "bad" + fixture.extension().string();
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      // A high byte (sizes, counts), a digit (ASCII numbers), a line end (ASCII structure).
      for (char c : {'\xff', '9', '\n'}) {
        std::string corrupt = bytes;
        corrupt[n] = c;
        expect_clean_outcome(dir, name, corrupt,
                             fixture.filename().string() + " byte " + std::to_string(n));
        if (HasFatalFailure()) return;
      }
    }
  }
}

// Inputs from the libFuzzer targets (fuzz/fuzz_mesh_read.cpp): any that once crashed or hung
// a reader, and a sample of the minimized corpus (see tests/data/meshes/fuzz/README.md). Each
// is read under its own extension.
TEST(MeshReadRobustness, FuzzerFindingsEndCleanly) {
  const fs::path folder = mesh_data("fuzz");
  const ScratchDir dir(true);
  std::size_t count = 0;
  for (const auto& e : fs::directory_iterator(folder)) {
    if (e.path().filename() == "README.md") continue;
    expect_clean_outcome(dir, "finding" + e.path().extension().string(), read_bytes(e.path()),
                         e.path().filename().string());
    ++count;
  }
  EXPECT_GT(count, 0u);
}

}  // namespace
}  // namespace saddle::test

// saddle verify --memory-limit with an OFF, OBJ or GLB mesh spilled to disk, as a PLY is
// (cli_verify_spill_test): read in passes (MeshPassReader), never held, the report (text and
// --json, the seconds aside) is the in-memory one for a passing and a failing mesh; a malformed
// file gives the in-memory error, one line naming the file, with its exit code; the spill file
// is gone afterwards; a limit too small names the spilled minimum. A mesh of another format
// larger than the limit is still refused naming its size.
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"
#include "cli/cli_verify_spill_fixture.hpp"
#include "cli/cli_verify_support.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::string kMalformed = SADDLE_TEST_DATA "/meshes/malformed/";
const std::vector<std::string> kLayout{"--dims", "32", "32", "32", "--type", "uint8"};

class CliVerifySpillFormats : public SpillingCliTest {};

TEST_F(CliVerifySpillFormats, ASpilledOffObjOrGlbMeshGivesTheInMemoryReportAndLeavesNothing) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const PlyHeader header = read_ply_header(path("b.ply"));
  for (const std::string mesh : {"b.off", "b.obj", "b.glb"}) {
    ASSERT_EQ(run(concat({"extract", kBucky, "-o", mesh, "-q", "--iso", "127.5"}, kLayout)).status, 0);
    for (const std::string iso : {"127.5", "100"}) {  // the mesh of 127.5 fails at 100
      const CliResult plain = run(concat({"verify", kBucky, mesh, "--iso", iso, "--json", "plain.json"}, kLayout));
      ASSERT_EQ(plain.status, iso == "127.5" ? 0 : 1) << plain.err;
      const CliResult spilled = run(concat(
          {"verify", kBucky, mesh, "--iso", iso, "--memory-limit", "200M", "--json", "spilled.json"}, kLayout));
      EXPECT_EQ(spilled.status, plain.status) << spilled.err;
      EXPECT_EQ(spilled.err, note(mesh, header.vertices, header.faces));
      EXPECT_EQ(without_verdict(spilled.out), without_verdict(plain.out)) << mesh << " at " << iso;
      EXPECT_NE(spilled.out.find("verdict:"), std::string::npos);
      EXPECT_EQ(json_without_seconds(read_file(path("spilled.json"))), json_without_seconds(read_file(path("plain.json"))))
          << mesh << " at " << iso;
      EXPECT_TRUE(tmp_empty()) << mesh;
    }
  }
}

// OBJ's corner forms and relative indices, read in passes, name the vertices read_mesh's do: the
// rewritten file gets the plain file's report.
TEST_F(CliVerifySpillFormats, ObjCornerFormsAndRelativeIndicesGiveTheSameReport) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.obj", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  // Every face's corners as v/1/v, after a texture coordinate, and every tenth face as
  // negative indices (counted back from the vertices before it, all of them).
  std::string text = "vt 0 0\n";
  std::size_t vertices = 0, faces = 0;
  for (const std::string& line : lines(read_file(path("b.obj")))) {
    if (line.rfind("v ", 0) == 0) ++vertices;
    if (line.rfind("f ", 0) != 0) {
      text += line + "\n";
      continue;
    }
    std::string out = "f";
    std::size_t at = 2;
    while (at < line.size()) {
      const std::size_t end = std::min(line.find(' ', at), line.size());
      const long index = std::stol(line.substr(at, end - at));
      out += faces % 10 == 0 ? " " + std::to_string(index - 1 - static_cast<long>(vertices))
                             : " " + std::to_string(index) + "/1/" + std::to_string(index);
      at = end + 1;
    }
    text += out + "\n";
    ++faces;
  }
  write_file(path("forms.obj"), text);
  const CliResult plain = run(concat({"verify", kBucky, "b.obj", "--iso", "127.5"}, kLayout));
  ASSERT_EQ(plain.status, 0) << plain.err;
  const CliResult spilled = run(concat({"verify", kBucky, "forms.obj", "--iso", "127.5", "--memory-limit", "200M"}, kLayout));
  EXPECT_EQ(spilled.status, 0) << spilled.err;
  EXPECT_EQ(without_verdict(spilled.out), without_verdict(plain.out));
}

TEST_F(CliVerifySpillFormats, AMalformedFileGivesTheInMemoryErrorAlone) {
  for (const std::string name :
       {"obj_bad_index.obj", "obj_bad_vertex.obj", "obj_index_out_of_range.obj", "obj_index_zero.obj",
        "obj_relative_too_far.obj", "off_4d.off", "off_bad_keyword.off", "off_bad_number.off", "off_binary.off",
        "off_huge_count.off", "off_index_out_of_range.off", "off_short_face.off", "off_truncated.off"}) {
    std::filesystem::copy_file(kMalformed + name, path(name));
    const CliResult plain = run(concat({"verify", kBucky, name, "--iso", "127.5"}, kLayout));
    const CliResult spilled = run(concat({"verify", kBucky, name, "--iso", "127.5", "--memory-limit", "200M"}, kLayout));
    EXPECT_EQ(plain.status, 2) << name << ": " << plain.err;
    EXPECT_EQ(spilled.status, 2) << name << ": " << spilled.err;
    EXPECT_EQ(spilled.out, "") << name;
    ASSERT_EQ(lines(plain.err).size(), 1u) << plain.err;
    EXPECT_EQ(plain.err.rfind("saddle: error: " + name + ": ", 0), 0u) << plain.err;
    // The error is read_mesh's; an OFF whose body is broken has been announced as spilled.
    const std::vector<std::string> err = lines(spilled.err);
    ASSERT_FALSE(err.empty()) << name;
    EXPECT_EQ(err.back() + "\n", plain.err) << name;
    EXPECT_LE(err.size(), 2u) << spilled.err;
    if (err.size() == 2) {
      EXPECT_EQ(err[0].rfind("saddle: note: " + name + ": the mesh (", 0), 0u) << spilled.err;
    }
    EXPECT_TRUE(tmp_empty()) << name;
  }
}

TEST_F(CliVerifySpillFormats, ALimitTooSmallNamesTheSpilledMinimum) {
  ::unsetenv("SADDLE_VERIFY_SPILL");  // the mesh's 195K are more than half of 64K: spilled anyway
  for (const std::string mesh : {"b.off", "b.obj"}) {
    ASSERT_EQ(run(concat({"extract", kBucky, "-o", mesh, "-q", "--iso", "127.5"}, kLayout)).status, 0);
    const CliResult refused = run(concat({"verify", kBucky, mesh, "--iso", "127.5", "--memory-limit", "64K"}, kLayout));
    EXPECT_EQ(refused.status, 4);
    EXPECT_EQ(refused.out, "");
    const std::vector<std::string> err = lines(refused.err);
    ASSERT_EQ(err.size(), 2u) << refused.err;
    EXPECT_TRUE(std::regex_match(err[1], std::regex("saddle: error: " + std::regex_replace(mesh, std::regex("\\."), "\\.") +
                                                    R"(: verifying the mesh spilled to disk needs about (\d+)M of )"
                                                    R"(memory \(23K for the z of its 5648 vertices, 4 bytes each; 64M )"
                                                    R"(for the checks of one slab; (\d+)M held besides\), over the )"
                                                    R"(limit of 64K \(hint: a limit of \1M is the least that could )"
                                                    R"(do; the mesh's slabs come on top\))")))
        << err[1];
    EXPECT_TRUE(tmp_empty());
  }
}

TEST_F(CliVerifySpillFormats, AnStlMeshLargerThanTheLimitIsStillRefusedNamingItsSize) {
  ::unsetenv("SADDLE_VERIFY_SPILL");
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.stl", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const CliResult refused = run(concat({"verify", kBucky, "b.stl", "--iso", "127.5", "--memory-limit", "64K"}, kLayout));
  EXPECT_EQ(refused.status, 4);
  EXPECT_EQ(refused.out, "");
  ASSERT_EQ(lines(refused.err).size(), 1u) << refused.err;
  EXPECT_EQ(refused.err.rfind("saddle: error: b.stl: the mesh is held whole while it is checked: 5648 vertices and "
                              "10970 triangles take ",
                              0),
            0u)
      << refused.err;
}

}  // namespace
}  // namespace saddle::test

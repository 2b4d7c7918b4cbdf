// saddle verify --memory-limit with an OFF, OBJ, GLB, STL (binary and ASCII) or VTP mesh spilled
// to disk, as a PLY is (cli_verify_spill_test): read in passes (MeshPassReader; an STL welded on
// disk first, a VTP's arrays decoded a piece at a time), never held, the report (text and
// --json, the seconds aside) is the in-memory one for a passing and a failing mesh; a malformed
// file gives the in-memory error, one line naming the file, with its exit code; the spill and
// weld files are gone afterwards; a limit too small names the spilled minimum; an STL that fits
// is read whole.
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <fmt/format.h>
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

// The binary STL `stl` as ASCII STL, facet by facet (the positions printed exactly).
std::string ascii_stl_of(const std::string& stl) {
  std::uint32_t count = 0;
  std::memcpy(&count, stl.data() + 80, 4);
  std::string text = "solid bucky\n";
  for (std::uint32_t t = 0; t < count; ++t) {
    float f[12];
    std::memcpy(f, stl.data() + 84 + 50 * std::size_t{t}, sizeof f);
    text += fmt::format("facet normal {} {} {}\nouter loop\n", f[0], f[1], f[2]);
    for (int c = 1; c < 4; ++c) text += fmt::format("vertex {} {} {}\n", f[3 * c], f[3 * c + 1], f[3 * c + 2]);
    text += "endloop\nendfacet\n";
  }
  return text + "endsolid bucky\n";
}

TEST_F(CliVerifySpillFormats, ASpilledOffObjGlbStlOrVtpMeshGivesTheInMemoryReportAndLeavesNothing) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.stl", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  write_file(path("ascii.stl"), ascii_stl_of(read_file(path("b.stl"))));
  const PlyHeader header = read_ply_header(path("b.ply"));
  for (const std::string mesh : {"b.off", "b.obj", "b.glb", "b.stl", "ascii.stl", "b.vtp"}) {
    if (!std::filesystem::exists(path(mesh))) {
      ASSERT_EQ(run(concat({"extract", kBucky, "-o", mesh, "-q", "--iso", "127.5"}, kLayout)).status, 0);
    }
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
        "off_huge_count.off", "off_index_out_of_range.off", "off_short_face.off", "off_truncated.off",
        "stl_ascii_bad_vertex.stl", "stl_ascii_two_vertices.stl", "stl_ascii_unknown_keyword.stl",
        "stl_ascii_unterminated.stl", "stl_huge_count.stl", "stl_too_short.stl", "stl_truncated.stl"}) {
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
  for (const std::string mesh : {"b.off", "b.obj", "b.stl", "b.vtp"}) {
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

// VTP files broken in their bytes (a corrupt zlib block, a truncated file, an index out of
// range, an offset that goes back, base64 text cut short): the in-memory error alone.
TEST_F(CliVerifySpillFormats, AMalformedVtpGivesTheInMemoryErrorAlone) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.vtp", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const std::string raw = read_file(path("b.vtp"));
  const std::string ascii = read_file(SADDLE_TEST_DATA "/meshes/vtk/sphere_ascii.vtp");
  const std::string base64 = read_file(SADDLE_TEST_DATA "/meshes/vtk/sphere_binary_zlib32.vtp");
  std::vector<std::pair<std::string, std::string>> files;
  std::string corrupt = raw;
  corrupt[raw.size() / 2] = static_cast<char>(corrupt[raw.size() / 2] ^ 0x55);
  files.emplace_back("corrupt.vtp", corrupt);
  files.emplace_back("truncated.vtp", raw.substr(0, raw.size() * 3 / 4));
  std::string index = ascii;
  const std::size_t connectivity = index.find("Name=\"connectivity\"");
  const std::size_t value = index.find_first_not_of(" \n", index.find('>', connectivity) + 1);
  index.replace(value, index.find_first_of(" \n", value) - value, "34");
  files.emplace_back("index.vtp", index);
  std::string offsets = ascii;
  const std::size_t offset = offsets.find_first_not_of(" \n", offsets.find('>', offsets.find("Name=\"offsets\"")) + 1);
  offsets.replace(offset, offsets.find_first_of(" \n", offset) - offset, "100");
  files.emplace_back("offsets.vtp", offsets);
  std::string cut = base64;
  const std::size_t text = cut.find("format=\"binary\"");
  const std::size_t begin = cut.find('>', text) + 1;
  cut.erase(begin + 40, cut.find('<', begin) - begin - 40);
  files.emplace_back("cut.vtp", cut);
  for (const auto& [name, bytes] : files) {
    write_file(path(name), bytes);
    const CliResult plain = run(concat({"verify", kBucky, name, "--iso", "127.5"}, kLayout));
    const CliResult spilled = run(concat({"verify", kBucky, name, "--iso", "127.5", "--memory-limit", "200M"}, kLayout));
    EXPECT_EQ(plain.status, 2) << name << ": " << plain.err;
    EXPECT_EQ(spilled.status, 2) << name << ": " << spilled.err;
    EXPECT_EQ(spilled.out, "") << name;
    ASSERT_EQ(lines(plain.err).size(), 1u) << plain.err;
    EXPECT_EQ(plain.err.rfind("saddle: error: " + name + ": ", 0), 0u) << plain.err;
    EXPECT_EQ(spilled.err, plain.err) << name;  // found by the reader's first pass, before the note
    EXPECT_TRUE(tmp_empty()) << name;
  }
}

// Under a limit it fits, an STL is read whole without a weld on disk: no note, the in-memory
// report.
TEST_F(CliVerifySpillFormats, AnStlThatFitsIsReadWhole) {
  ::unsetenv("SADDLE_VERIFY_SPILL");
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.stl", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const CliResult plain = run(concat({"verify", kBucky, "b.stl", "--iso", "127.5"}, kLayout));
  const CliResult held = run(concat({"verify", kBucky, "b.stl", "--iso", "127.5", "--memory-limit", "1G"}, kLayout));
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(held.status, 0) << held.err;
  EXPECT_EQ(held.err, "");
  EXPECT_EQ(without_verdict(held.out), without_verdict(plain.out));
}

}  // namespace
}  // namespace saddle::test

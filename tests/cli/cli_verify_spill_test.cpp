// saddle verify --memory-limit with a PLY mesh spilled to disk (a PLY whose arrays would take
// more than half the limit; SADDLE_VERIFY_SPILL=1 spills any PLY, as here on small meshes):
// the report (text and --json, the seconds aside) is the in-memory one, passing or failing;
// a broken mesh gives the in-memory error; the spill file, in $TMPDIR, is gone after success
// and failure; a limit too small names the spilled minimum; other formats keep the refusal of
// a mesh larger than the limit.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"
#include "cli/cli_verify_spill_fixture.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kLayout{"--dims", "32", "32", "32", "--type", "uint8"};

class CliVerifySpill : public SpillingCliTest {};

std::string without_seconds(const std::string& report) {
  return std::regex_replace(report, std::regex(R"(\d+\.\d+ s\)|"seconds": ?[0-9.e+-]+)"), "");
}

TEST_F(CliVerifySpill, ASpilledMeshGivesTheInMemoryReportAndLeavesNothing) {
  for (const std::string iso : {"127.5", "100"}) {  // the mesh of 127.5 fails at 100
    for (const bool ascii : {false, true}) {
      const std::string mesh = ascii ? "a.ply" : "b.ply";
      std::vector<std::string> extract = concat({"extract", kBucky, "-o", mesh, "-q", "--iso", "127.5"}, kLayout);
      if (ascii) extract.push_back("--ascii");
      ASSERT_EQ(run(extract).status, 0);
      const CliResult plain =
          run(concat({"verify", kBucky, mesh, "--iso", iso, "--json", "plain.json"}, kLayout));
      ASSERT_EQ(plain.status, iso == "127.5" ? 0 : 1) << plain.err;
      const CliResult spilled = run(concat(
          {"verify", kBucky, mesh, "--iso", iso, "--memory-limit", "200M", "--json", "spilled.json"}, kLayout));
      EXPECT_EQ(spilled.status, plain.status) << spilled.err;
      const PlyHeader header = read_ply_header(path(mesh));
      EXPECT_EQ(spilled.err, note(mesh, header.vertices, header.faces));
      EXPECT_EQ(without_seconds(spilled.out), without_seconds(plain.out)) << mesh << " at " << iso;
      EXPECT_EQ(without_seconds(read_file(path("spilled.json"))), without_seconds(read_file(path("plain.json"))));
      EXPECT_TRUE(tmp_empty());
    }
  }
}

// The PLY's bytes with `edit` applied to its ASCII body lines.
void write_edited_ply(const std::filesystem::path& from, const std::filesystem::path& to, std::size_t line,
                      const std::string& replacement) {
  std::vector<std::string> all = lines(read_file(from));
  ASSERT_LT(line, all.size());
  all[line] = replacement;
  std::string text;
  for (const std::string& l : all) text += l + "\n";
  write_file(to, text);
}

TEST_F(CliVerifySpill, ABrokenMeshGivesTheInMemoryError) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "a.ply", "-q", "--ascii", "--iso", "127.5"}, kLayout)).status, 0);
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const PlyHeader header = read_ply_header(path("a.ply"));
  const std::size_t body = lines(read_file(path("a.ply"))).size() - header.vertices - header.faces;
  // A NaN coordinate, an index out of range, a truncated binary file, a hole and a flipped
  // triangle (the last two fail checks).
  write_edited_ply(path("a.ply"), path("nan.ply"), body + 10, "nan 1 2");
  write_edited_ply(path("a.ply"), path("index.ply"), body + header.vertices + 20, "3 0 1 999999");
  const std::string binary = read_file(path("b.ply"));
  write_file(path("short.ply"), binary.substr(0, binary.size() - 100));
  write_edited_ply(path("a.ply"), path("hole.ply"), body + header.vertices + 20, "3 0 0 0");
  std::vector<std::string> face = lines(read_file(path("a.ply")));
  {
    std::istringstream in(face[body + header.vertices + 30]);
    int n = 0, a = 0, b = 0, c = 0;
    in >> n >> a >> b >> c;
    write_edited_ply(path("a.ply"), path("flip.ply"), body + header.vertices + 30,
                     "3 " + std::to_string(b) + " " + std::to_string(a) + " " + std::to_string(c));
  }
  for (const std::string mesh : {"nan.ply", "index.ply", "short.ply", "hole.ply", "flip.ply"}) {
    const CliResult plain = run(concat({"verify", kBucky, mesh, "--iso", "127.5"}, kLayout));
    const CliResult spilled = run(concat({"verify", kBucky, mesh, "--iso", "127.5", "--memory-limit", "200M"}, kLayout));
    EXPECT_NE(plain.status, 0) << mesh;
    EXPECT_EQ(spilled.status, plain.status) << mesh << ": " << spilled.err;
    EXPECT_EQ(without_seconds(spilled.out), without_seconds(plain.out)) << mesh;
    // The header is read before the note, so a broken header's error comes alone.
    const std::string tail = spilled.err.substr(spilled.err.find('\n') + 1);
    EXPECT_EQ(spilled.err.rfind("saddle: note: " + mesh + ": the mesh (", 0), 0u) << spilled.err;
    EXPECT_EQ(tail, plain.err) << mesh;
    EXPECT_TRUE(tmp_empty()) << mesh;
  }
}

TEST_F(CliVerifySpill, ALimitTooSmallNamesTheSpilledMinimum) {
  ::unsetenv("SADDLE_VERIFY_SPILL");  // the mesh's 195K are more than half of 64K: spilled anyway
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  const CliResult refused = run(concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--memory-limit", "64K"}, kLayout));
  EXPECT_EQ(refused.status, 4);
  EXPECT_EQ(refused.out, "");
  const std::vector<std::string> err = lines(refused.err);
  ASSERT_EQ(err.size(), 2u) << refused.err;
  EXPECT_TRUE(std::regex_match(err[1], std::regex(R"(saddle: error: b\.ply: verifying the mesh spilled to disk needs )"
                                                  R"(about (\d+)M of memory \(23K for the z of its 5648 vertices, 4 )"
                                                  R"(bytes each; 64M for the checks of one slab; (\d+)M held besides\), )"
                                                  R"(over the limit of 64K \(hint: a limit of \1M is the least that )"
                                                  R"(could do; the mesh's slabs come on top\))")))
      << err[1];
  // The least that could do is not always enough: then the slab's own minimum is named.
  const std::string first = std::regex_replace(err[1], std::regex(R"(.*a limit of (\d+M) is the least.*)"), "$1");
  const CliResult again = run(concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--memory-limit", first}, kLayout));
  std::string limit = first;
  if (again.status == 4) {
    limit = std::regex_replace(lines(again.err).back(), std::regex(R"(.*a limit of at least (\d+M) would do.*)"), "$1");
    ASSERT_NE(limit, first) << again.err;
  }
  const CliResult passed = run(concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--memory-limit", limit}, kLayout));
  EXPECT_EQ(passed.status, 0) << passed.err;
  EXPECT_TRUE(tmp_empty());
}

TEST_F(CliVerifySpill, AFullSpillDirectoryIsExit3) {
  ASSERT_EQ(run(concat({"extract", kBucky, "-o", "b.ply", "-q", "--iso", "127.5"}, kLayout)).status, 0);
  ::setenv("TMPDIR", path("missing").c_str(), 1);
  const CliResult failed = run(concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--memory-limit", "200M"}, kLayout));
  EXPECT_EQ(failed.status, 3);
  EXPECT_EQ(failed.out, "");
  EXPECT_EQ(lines(failed.err).back().rfind("saddle: error: " + path("missing").string() +
                                               ": cannot create the spill file for the mesh: No such file or directory "
                                               "(hint: set TMPDIR to a writable directory with ",
                                           0),
            0u)
      << failed.err;
}

}  // namespace
}  // namespace saddle::test

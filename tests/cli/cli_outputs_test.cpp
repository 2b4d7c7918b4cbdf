// Outputs never destroy data: an output that is an input (the volume, its detached data files,
// the mesh being verified) or another output is refused before anything is written; symbolic
// links are followed and kept; devices and FIFOs are written in place; "-" is stdout.
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kRawLayout{"--dims", "2", "2", "2", "--type", "uint8"};
// Eight samples 0..7: iso 3.5 crosses the one cell, so there is a mesh to (not) write.
const std::string kSamples("\x00\x01\x02\x03\x04\x05\x06\x07", 8);

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class CliOutputs : public CliTest {
 protected:
  // Runs and checks the refusal: exit 1, one line on stderr containing every one of `parts`,
  // and the directory's files (names and bytes) exactly as before.
  void expect_refused(const std::vector<std::string>& args, const std::vector<std::string>& parts) {
    std::vector<std::pair<std::string, std::string>> before;
    for (const std::string& name : files()) {
      before.emplace_back(name, fs::is_regular_file(path(name)) ? read_file(path(name)) : "");
    }
    const CliResult r = run(args);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
    for (const std::string& part : parts) EXPECT_TRUE(has(r.err, part)) << part << " in: " << r.err;
    std::vector<std::pair<std::string, std::string>> after;
    for (const std::string& name : files()) {
      after.emplace_back(name, fs::is_regular_file(path(name)) ? read_file(path(name)) : "");
    }
    EXPECT_EQ(after, before) << "a refused run changed the directory";
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  void write_raw(const std::string& name) { write_file(path(name), kSamples); }
  void write_mesh_file(const std::string& name) {
    const CliResult r = run({"extract", "-q", "-o", name});
    ASSERT_EQ(r.status, 0) << r.err;
  }
};

// ---- outputs that are inputs ------------------------------------------------------------

TEST_F(CliOutputs, MeshOverTheRawInputIsRefused) {
  write_raw("v.ply");
  expect_refused(concat({"extract", "v.ply", "--iso", "3.5", "-o", "v.ply"}, kRawLayout),
                 {"saddle: error: v.ply: -o is the same file as the input volume 'v.ply'",
                  "nothing was written"});
}

TEST_F(CliOutputs, MeshThroughASymlinkToTheInputIsRefused) {
  write_raw("v.raw");
  fs::create_symlink("v.raw", path("link.ply"));
  expect_refused(concat({"extract", "v.raw", "--iso", "3.5", "-o", "link.ply"}, kRawLayout),
                 {"link.ply: -o is the same file as the input volume 'v.raw'"});
  EXPECT_TRUE(fs::is_symlink(path("link.ply")));
}

TEST_F(CliOutputs, MeshOverAHardLinkOfTheInputIsRefused) {
  write_raw("v.raw");
  fs::create_hard_link(path("v.raw"), path("hard.ply"));
  expect_refused(concat({"extract", "v.raw", "--iso", "3.5", "-o", "hard.ply"}, kRawLayout),
                 {"hard.ply: -o is the same file as the input volume 'v.raw'"});
}

TEST_F(CliOutputs, MeshOverTheInputSpelledDifferentlyIsRefused) {
  write_raw("v.ply");
  fs::create_directory(path("sub"));
  expect_refused(concat({"extract", "v.ply", "--iso", "3.5", "-o", "sub/../v.ply"}, kRawLayout),
                 {"the input volume 'v.ply'"});
}

TEST_F(CliOutputs, StatsOverTheInputIsRefused) {
  write_raw("v.raw");
  expect_refused(
      concat({"extract", "v.raw", "--iso", "3.5", "-o", "m.ply", "--stats", "v.raw"}, kRawLayout),
      {"v.raw: --stats is the same file as the input volume 'v.raw'"});
  EXPECT_FALSE(fs::exists(path("m.ply")));
}

TEST_F(CliOutputs, MeshOverAnNrrdDetachedDataFileIsRefused) {
  write_file(path("v.nhdr"),
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
             "data file: d.ply\n\n");
  write_file(path("d.ply"), kSamples);
  expect_refused({"extract", "v.nhdr", "--iso", "3.5", "-o", "d.ply"},
                 {"d.ply: -o is the same file as the data file 'd.ply' of 'v.nhdr'"});
}

TEST_F(CliOutputs, MeshOverOneFileOfAnNrrdNumberedSeriesIsRefused) {
  write_file(path("v.nhdr"),
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
             "data file: s%d.raw 1 2 1\n\n");
  write_file(path("s1.raw"), kSamples.substr(0, 4));
  write_file(path("s2.raw"), kSamples.substr(4));
  expect_refused({"extract", "v.nhdr", "--iso", "3.5", "-o", "s2.raw", "--format", "ply"},
                 {"s2.raw: -o is the same file as the data file 's2.raw' of 'v.nhdr'"});
}

TEST_F(CliOutputs, StatsOverOneFileOfAnNrrdListIsRefused) {
  write_file(path("v.nhdr"),
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
             "data file: LIST\na.raw\nb.raw\n");
  write_file(path("a.raw"), kSamples.substr(0, 4));
  write_file(path("b.raw"), kSamples.substr(4));
  expect_refused({"extract", "v.nhdr", "--iso", "3.5", "-o", "m.ply", "--stats", "b.raw"},
                 {"b.raw: --stats is the same file as the data file 'b.raw' of 'v.nhdr'"});
}

TEST_F(CliOutputs, MeshOverAMetaImageDataFileIsRefused) {
  write_file(path("v.mhd"),
             "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
             "ElementDataFile = m.stl\n");
  write_file(path("m.stl"), kSamples);
  expect_refused({"extract", "v.mhd", "--iso", "3.5", "-o", "m.stl"},
                 {"m.stl: -o is the same file as the data file 'm.stl' of 'v.mhd'"});
}

TEST_F(CliOutputs, MeshOverAFileOfAMetaImageListIsRefused) {
  write_file(path("v.mhd"),
             "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
             "ElementDataFile = LIST 2D\nl0.raw\nl1.raw\n");
  write_file(path("l0.raw"), kSamples.substr(0, 4));
  write_file(path("l1.raw"), kSamples.substr(4));
  expect_refused({"extract", "v.mhd", "--iso", "3.5", "-o", "l0.raw", "--format", "off"},
                 {"l0.raw: -o is the same file as the data file 'l0.raw' of 'v.mhd'"});
}

TEST_F(CliOutputs, OneOfSeveralThresholdOutputsOverTheInputIsRefused) {
  write_raw("v-iso4.5.ply");
  expect_refused(concat({"extract", "v-iso4.5.ply", "--iso", "3.5", "--iso", "4.5", "-o",
                         "v.ply"},
                        kRawLayout),
                 {"-o (iso 4.5) is the same file as the input volume 'v-iso4.5.ply'"});
}

TEST_F(CliOutputs, VerifyJsonOverTheVolumeIsRefused) {
  write_raw("v.raw");
  write_mesh_file("m.ply");
  expect_refused(
      concat({"verify", "v.raw", "m.ply", "--iso", "3.5", "--json", "v.raw"}, kRawLayout),
      {"v.raw: --json is the same file as the input volume 'v.raw'"});
}

TEST_F(CliOutputs, VerifyJsonOverTheMeshIsRefused) {
  write_raw("v.raw");
  write_mesh_file("m.ply");
  expect_refused(
      concat({"verify", "v.raw", "m.ply", "--iso", "3.5", "--json", "m.ply"}, kRawLayout),
      {"m.ply: --json is the same file as the mesh 'm.ply'"});
}

TEST_F(CliOutputs, VerifyJsonOverADetachedDataFileIsRefused) {
  write_file(path("v.nhdr"),
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
             "data file: d.raw\n\n");
  write_file(path("d.raw"), kSamples);
  write_mesh_file("m.ply");
  expect_refused({"verify", "v.nhdr", "m.ply", "--iso", "3.5", "--json", "d.raw"},
                 {"d.raw: --json is the same file as the data file 'd.raw' of 'v.nhdr'"});
}

// ---- outputs that are each other --------------------------------------------------------

TEST_F(CliOutputs, MeshAndStatsOfTheSameNameAreRefused) {
  expect_refused({"extract", "-o", "out.ply", "--stats", "out.ply"},
                 {"out.ply: -o 'out.ply' and --stats are the same file; nothing was written"});
}

TEST_F(CliOutputs, MeshAndStatsThroughALinkToOneFileAreRefused) {
  write_file(path("s.json"), "{}\n");
  fs::create_symlink("s.json", path("alias.ply"));
  expect_refused({"extract", "-o", "alias.ply", "--stats", "./s.json"},
                 {"-o 'alias.ply' and --stats are the same file"});
}

TEST_F(CliOutputs, MeshAndStatsThroughADanglingLinkToOneNewFileAreRefused) {
  fs::create_symlink("new.ply", path("dangling.ply"));
  expect_refused({"extract", "-o", "dangling.ply", "--stats", "new.ply"},
                 {"-o 'dangling.ply' and --stats are the same file"});
}

// ---- symbolic links and non-regular destinations ----------------------------------------

TEST_F(CliOutputs, SymlinkLoopIsAnOutputFailure) {
  fs::create_symlink("b.ply", path("a.ply"));
  fs::create_symlink("a.ply", path("b.ply"));
  const CliResult r = run({"extract", "-q", "-o", "a.ply"});
  EXPECT_EQ(r.status, 3);
  EXPECT_EQ(r.err,
            "saddle: error: a.ply: more than 40 symbolic links to follow (a link loop?) (hint: "
            "point the link at a file)\n");
  EXPECT_EQ(files(), (std::vector<std::string>{"a.ply", "b.ply"}));
}

TEST_F(CliOutputs, SymlinkedOutputReplacesItsTargetAndStaysALink) {
  fs::create_directory(path("real"));
  write_file(path("real/mesh.ply"), "old");
  fs::create_symlink("real/mesh.ply", path("latest.ply"));
  const CliResult r = run({"extract", "-q", "-o", "latest.ply"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(path("latest.ply")));
  EXPECT_EQ(fs::read_symlink(path("latest.ply")), "real/mesh.ply");
  EXPECT_GT(read_ply_header(path("real/mesh.ply")).faces, 0u);
  EXPECT_EQ(files(), (std::vector<std::string>{"latest.ply", "real"}));
  std::vector<std::string> in_real;
  for (const auto& e : fs::directory_iterator(path("real"))) in_real.push_back(e.path().filename());
  EXPECT_EQ(in_real, std::vector<std::string>{"mesh.ply"});
}

TEST_F(CliOutputs, DanglingSymlinkCreatesTheFileItNames) {
  fs::create_directory(path("real"));
  fs::create_symlink("real/new.ply", path("next.ply"));
  const CliResult r = run({"extract", "-q", "-o", "next.ply"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(path("next.ply")));
  EXPECT_GT(read_ply_header(path("real/new.ply")).faces, 0u);
}

TEST_F(CliOutputs, SymlinkToDevNullIsWrittenThroughAndKept) {
  fs::create_symlink("/dev/null", path("null.json"));
  const CliResult r = run({"extract", "-q", "-o", "null.json", "--format", "stl", "--stats",
                           "null.json.stats"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(path("null.json")));
  EXPECT_EQ(fs::read_symlink(path("null.json")), "/dev/null");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST_F(CliOutputs, TwoOutputsToOneCharacterDeviceAreAllowed) {
  const CliResult r = run({"extract", "-q", "-o", "/dev/null", "--format", "ply", "--stats",
                           "/dev/null"});
  EXPECT_EQ(r.status, 0) << r.err;
}

TEST_F(CliOutputs, FifoIsWrittenInPlaceNotReplaced) {
  ASSERT_EQ(::mkfifo(path("stats.fifo").c_str(), 0600), 0);
  std::string received;
  std::thread reader([&] {
    std::ifstream in(path("stats.fifo"), std::ios::binary);
    received.assign(std::istreambuf_iterator<char>(in), {});
  });
  const CliResult r = run({"extract", "-q", "-o", "m.ply", "--stats", "stats.fifo"});
  reader.join();
  ASSERT_EQ(r.status, 0) << r.err;
  struct stat s {};
  ASSERT_EQ(::lstat(path("stats.fifo").c_str(), &s), 0);
  EXPECT_TRUE(S_ISFIFO(s.st_mode));
  EXPECT_EQ(nlohmann::json::parse(received).at("output"), "m.ply");
  EXPECT_EQ(files(), (std::vector<std::string>{"m.ply", "stats.fifo"}));
}

// ---- "-" is standard output -----------------------------------------------------------

TEST_F(CliOutputs, DashWritesTheMeshToStdoutInTheGivenFormat) {
  const CliResult r = run({"extract", "-q", "-o", "-", "--format", "obj"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out.rfind("# written by saddle", 0), 0u) << r.out.substr(0, 80);
  EXPECT_TRUE(has(r.out, "\nf ")) << "no faces in the OBJ on stdout";
  EXPECT_TRUE(files().empty());
}

TEST_F(CliOutputs, DashMeshIsTheSameAsTheFileMesh) {
  ASSERT_EQ(run({"extract", "-q", "-o", "m.stl"}).status, 0);
  const CliResult r = run({"extract", "-q", "-o", "-", "--format", "stl"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, read_file(path("m.stl")));
}

TEST_F(CliOutputs, DashWithoutFormatIsAUsageError) {
  const CliResult r = run({"extract", "-q", "-o", "-"});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "saddle: error: -o -: standard output has no extension to tell the format (hint: "
            "add --format ply, obj, stl, off, vtp or glb)\n");
  EXPECT_TRUE(r.out.empty());
}

TEST_F(CliOutputs, FormatOverridesTheExtension) {
  const CliResult r = run({"extract", "-q", "-o", "mesh.ply", "--format", "off"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_file(path("mesh.ply")).rfind("OFF", 0), 0u);
}

TEST_F(CliOutputs, UnknownFormatIsAUsageError) {
  const CliResult r = run({"extract", "-q", "-o", "-", "--format", "vrml"});
  EXPECT_EQ(r.status, 1);
  EXPECT_TRUE(has(r.err, "--format")) << r.err;
}

TEST_F(CliOutputs, DashStatsWritesTheJsonToStdout) {
  const CliResult r = run({"extract", "-q", "-o", "m.ply", "--stats", "-"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json stats = nlohmann::json::parse(r.out);
  EXPECT_EQ(stats.at("output"), "m.ply");
  EXPECT_GT(stats.at("triangles").get<int>(), 0);
  EXPECT_EQ(files(), std::vector<std::string>{"m.ply"});
}

TEST_F(CliOutputs, VerifyJsonDashPrintsOnlyTheJson) {
  const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
  ASSERT_EQ(run({"extract", "-q", kBucky, "--dims", "32", "32", "32", "--type", "uint8", "--iso",
                 "127.5", "-o", "b.ply"})
                .status,
            0);
  const CliResult r = run({"verify", kBucky, "b.ply", "--dims", "32", "32", "32", "--type",
                           "uint8", "--iso", "127.5", "--json", "-"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(r.out);  // nothing but JSON
  EXPECT_TRUE(report.is_object());
}

TEST_F(CliOutputs, TwoOutputsToStdoutAreRefused) {
  expect_refused({"extract", "-o", "-", "--format", "ply", "--stats", "-"},
                 {"saddle: error: -: -o and --stats both write to standard output; nothing was "
                  "written (hint: send at most one output to '-')"});
}

TEST_F(CliOutputs, SeveralThresholdsToStdoutAreRefused) {
  expect_refused({"extract", "-o", "-", "--format", "ply", "--iso", "0", "--iso", "0.5"},
                 {"saddle: error: -o -: 2 thresholds make 2 meshes, but standard output holds one; "
                  "nothing was written (hint: give -o a file name (with {iso} where the threshold "
                  "goes), or run saddle once per threshold)"});
}

TEST_F(CliOutputs, DevStdoutAndDashAreTheSameOutput) {
  expect_refused({"extract", "-o", "/dev/stdout", "--format", "ply", "--stats", "-"},
                 {"-o '/dev/stdout' and --stats are the same file"});
}

}  // namespace
}  // namespace saddle::test

// saddle extract --closed / --largest / --min-triangles / --min-volume / --components, saddle
// verify --closed / --subset and saddle info MESH, run as a user runs them.
#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kLayout{"--dims", "32", "32", "32", "--type", "uint8"};
const std::string kIso = "127.5";  // the surface reaches the box faces at this threshold

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
std::vector<std::string> extract(const std::vector<std::string>& more) {
  return with(with({"extract", kBucky}, kLayout), with({"--iso", kIso, "-q"}, more));
}
std::vector<std::string> verify(const std::string& mesh, const std::vector<std::string>& more) {
  return with(with({"verify", kBucky, mesh}, kLayout), with({"--iso", kIso}, more));
}
std::string fmt_kept(std::size_t kept, std::size_t all) {
  return "saddle: kept " + std::to_string(kept) + " of " + std::to_string(all) + " components";
}
bool has_line_starting(const std::string& text, const std::string& prefix) {
  for (const std::string& l : lines(text))
    if (l.rfind(prefix, 0) == 0) return true;
  return false;
}

using Solids = CliTest;

TEST_F(Solids, ClosedMeshesPassVerifyClosedAndEveryComponentIsClosed) {
  const CliResult r = run(extract({"--closed", "-o", "s.ply", "--verify", "--stats", "s.json"}));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stats = nlohmann::json::parse(read_file(path("s.json")));
  EXPECT_EQ(stats["closed"], true);
  EXPECT_EQ(stats["verify_passed"], true);
  const auto& m = stats["measures"];
  EXPECT_EQ(m["closed"], true);
  EXPECT_GT(m["volume"].get<double>(), 0.0);
  EXPECT_EQ(m["component_count"].get<std::size_t>(), m["components"].size());
  double volume = 0.0;
  for (const auto& c : m["components"]) {
    EXPECT_EQ(c["closed"], true);
    EXPECT_FALSE(c["genus"].is_null());
    EXPECT_EQ(c["euler"].get<int>(), 2 - 2 * c["genus"].get<int>());
    volume += c["volume"].get<double>();
  }
  EXPECT_NEAR(volume, m["volume"].get<double>(), 1e-9 * volume);

  const CliResult v = run(verify("s.ply", {"--closed"}));
  EXPECT_EQ(v.status, 0) << v.out;
  for (const char* line : {"PASS closed ", "PASS caps ", "PASS enclosed_volume ", "PASS topology ", "PASS self_intersections "})
    EXPECT_TRUE(has_line_starting(v.out, line)) << line << "\n" << v.out;
}

TEST_F(Solids, AnOpenMeshFailsVerifyClosed) {
  ASSERT_EQ(run(extract({"-o", "open.ply"})).status, 0);
  const CliResult v = run(verify("open.ply", {"--closed"}));
  EXPECT_EQ(v.status, 1);
  EXPECT_TRUE(has_line_starting(v.out, "FAIL closed ")) << v.out;
  EXPECT_TRUE(has_line_starting(v.out, "FAIL caps ")) << v.out;
}

TEST_F(Solids, ClosedFilesAreTheSameForEveryThreadCount) {
  ASSERT_EQ(run(extract({"--closed", "-o", "one.ply", "--threads", "1"})).status, 0);
  ASSERT_EQ(run(extract({"--closed", "-o", "two.ply", "--threads", "2"})).status, 0);
  EXPECT_EQ(read_file(path("one.ply")), read_file(path("two.ply")));
}

TEST_F(Solids, FlippedClosedSolidsAreTheComplement) {
  ASSERT_EQ(run(extract({"--closed", "--flip", "-o", "f.ply"})).status, 0);
  EXPECT_EQ(run(verify("f.ply", {"--closed", "--normals", "increasing"})).status, 0);
}

TEST_F(Solids, MarchingCubesCannotBeClosed) {
  const CliResult r = run(extract({"--closed", "--method", "mc", "-o", "m.ply"}));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "saddle: error: --closed: the mc method can crack on ambiguous faces, so its mesh cannot be closed into a "
            "solid (hint: use --method saddle (the default) or greedy)\n");
  EXPECT_TRUE(files().empty());
}

TEST_F(Solids, MinVolumeNeedsClosed) {
  const CliResult r = run(extract({"--min-volume", "5", "-o", "m.ply"}));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "saddle: error: --min-volume: only closed components enclose a volume (hint: add --closed, or filter "
            "with --largest or --min-triangles)\n");
}

TEST_F(Solids, LargestKeepsOneComponentWithIdsAndVerifySubsetAcceptsIt) {
  const CliResult r = run(with(extract({"--closed", "--largest", "1", "--components", "-o", "l.ply"}), {}));
  ASSERT_EQ(r.status, 0) << r.err;
  const PlyHeader h = read_ply_header(path("l.ply"));
  EXPECT_EQ(h.vertex_properties.back(), "component");
  const auto info = nlohmann::json::parse(run({"info", "l.ply", "--json"}).out);
  EXPECT_EQ(info["component_count"], 1);
  EXPECT_EQ(info["closed"], true);
  EXPECT_EQ(info["triangles"].get<std::size_t>(), h.faces);
  // The filtered mesh lacks the dropped components: the whole-surface checks fail, the
  // per-component ones hold, and --subset claims only those.
  EXPECT_EQ(run(verify("l.ply", {"--closed"})).status, 1);
  const CliResult s = run(verify("l.ply", {"--closed", "--subset"}));
  EXPECT_EQ(s.status, 0) << s.out;
  EXPECT_TRUE(has_line_starting(s.out, "PASS subset ")) << s.out;
  EXPECT_FALSE(has_line_starting(s.out, "PASS partition ")) << s.out;
}

TEST_F(Solids, FiltersSayWhatTheyDropped) {
  const CliResult r = run(with(with({"extract", kBucky}, kLayout), {"--iso", kIso, "--closed", "--min-triangles", "100",
                                                                   "-o", "k.ply", "--stats", "k.json"}));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stats = nlohmann::json::parse(read_file(path("k.json")));
  const auto kept = stats["kept_components"].get<std::size_t>(), dropped = stats["dropped_components"].get<std::size_t>();
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(stats["measures"]["component_count"].get<std::size_t>(), kept);
  for (const auto& c : stats["measures"]["components"]) EXPECT_GE(c["triangles"].get<int>(), 100);
  EXPECT_NE(r.err.find(fmt_kept(kept, kept + dropped)), std::string::npos) << r.err;
}

TEST_F(Solids, ComponentIdsAreWrittenPerVertexAndPerFace) {
  ASSERT_EQ(run(extract({"--closed", "--components", "--ascii", "-o", "c.ply"})).status, 0);
  const std::string ply = read_file(path("c.ply"));
  EXPECT_NE(ply.find("property uint component\nelement face "), std::string::npos);
  EXPECT_NE(ply.find("property list uchar uint vertex_indices\nproperty uint component\nend_header\n"), std::string::npos);
  const std::vector<std::string> text = lines(ply);
  const PlyHeader h = read_ply_header(path("c.ply"));
  std::size_t body = 0;
  while (text[body] != "end_header") ++body;
  ++body;
  std::vector<unsigned> vertex_id;
  for (std::size_t v = 0; v < h.vertices; ++v) {
    std::istringstream words(text[body + v]);
    double x, y, z;
    unsigned id;
    words >> x >> y >> z >> id;
    vertex_id.push_back(id);
  }
  unsigned highest = 0;
  for (std::size_t f = 0; f < h.faces; ++f) {
    std::istringstream words(text[body + h.vertices + f]);
    unsigned n, a, b, c, id;
    words >> n >> a >> b >> c >> id;
    ASSERT_EQ(vertex_id[a], id);
    ASSERT_EQ(vertex_id[b], id);
    ASSERT_EQ(vertex_id[c], id);
    ASSERT_LE(id, highest + 1) << "ids are numbered in order of first face";
    highest = std::max(highest, id);
  }
  const auto info = nlohmann::json::parse(run({"info", "c.ply", "--json"}).out);
  EXPECT_EQ(info["component_count"].get<unsigned>(), highest + 1);
}

TEST_F(Solids, ComponentsNeedPly) {
  const CliResult r = run(extract({"--components", "-o", "x.obj"}));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err,
            "saddle: error: --components: .obj files cannot store per-vertex and per-face component ids (hint: write "
            ".ply, or drop --components ('saddle info MESH' lists the components of any mesh))\n");
}

TEST_F(Solids, InfoOnAMeshListsItsComponents) {
  ASSERT_EQ(run(extract({"--closed", "--largest", "2", "-o", "two.stl"})).status, 0);
  const CliResult r = run({"info", "two.stl"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::vector<std::string> text = lines(r.out);
  ASSERT_GE(text.size(), 9u);
  EXPECT_EQ(text[0], "file:        two.stl");
  EXPECT_EQ(text[1], "format:      stl mesh");
  EXPECT_EQ(text[4], "components:  2 (2 closed)");
  EXPECT_EQ(text[5].rfind("area:        ", 0), 0u);
  EXPECT_EQ(text[6].rfind("volume:      ", 0), 0u);
  EXPECT_EQ(text[7].rfind("  #0: ", 0), 0u);
  EXPECT_NE(text[7].find(", genus "), std::string::npos);
}

}  // namespace
}  // namespace saddle::test

// saddle extract --split-vertices: one surface written as several meshes by z-range. The parts
// joined (each part's indices mapped to its own vertices) are the unsplit mesh, triangle for
// triangle and in order; every part is a mesh of its own, under the count, with no unused
// vertex; the files are the same bytes in memory and in slabs, for any limit and thread count.
// SADDLE_TEST_INDEX_LIMIT stands for 2^32 - 2 so that the limit itself can be reached.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "cli/cli_volumes.hpp"
#include "saddle/io.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

// A process-wide environment variable for the runs of one test.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) { ::setenv(name, value, 1); }
  ~ScopedEnv() { ::unsetenv(name_); }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
};

// Every corner of every triangle as its vertex record (position, normal, value), in order.
std::vector<float> corners(const Mesh& m) {
  std::vector<float> out;
  for (const Triangle& t : m.triangles)
    for (std::uint32_t id : t) {
      const Vec3f& p = m.positions[id];
      out.insert(out.end(), {p[0], p[1], p[2]});
      if (m.has_normals()) out.insert(out.end(), {m.normals[id][0], m.normals[id][1], m.normals[id][2]});
      if (!m.values.empty()) out.push_back(m.values[id]);
    }
  return out;
}

class CliSplit : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    write_gyroid(path("vol.raw"), 120, 100, 60);
  }
  std::vector<std::string> extract(const std::vector<std::string>& more) const {
    return concat({"extract", "vol.raw", "--dims", "120", "100", "60", "--type", "uint8", "--iso", "128", "-q"}, more);
  }
  // The part files NAME-part0.EXT, ... that exist, in order.
  std::vector<fs::path> parts(const std::string& stem, const std::string& ext) const {
    std::vector<fs::path> out;
    for (std::size_t k = 0; fs::exists(path(stem + "-part" + std::to_string(k) + ext)); ++k)
      out.push_back(path(stem + "-part" + std::to_string(k) + ext));
    return out;
  }
};

TEST_F(CliSplit, PartsJoinToTheUnsplitMeshAndEachIsAMeshOfItsOwn) {
  ASSERT_EQ(run(extract({"--normals", "--values", "-o", "whole.ply"})).status, 0);
  const CliResult r = run(extract({"--normals", "--values", "-o", "s.ply", "--split-vertices", "30000", "--stats", "s.json"}));
  ASSERT_EQ(r.status, 0) << r.err;
  const Mesh whole = read_mesh(path("whole.ply"));
  const std::vector<fs::path> files = parts("s", ".ply");
  ASSERT_EQ(files.size(), 5u);
  const auto stats = nlohmann::json::parse(read_file(path("s.json")));
  ASSERT_EQ(stats["parts"].size(), files.size());
  EXPECT_EQ(stats["split_vertices"].get<std::uint64_t>(), 30000u);
  std::vector<float> joined;
  std::uint64_t triangles = 0, vertices = 0;
  std::int64_t layer = 0;
  for (std::size_t k = 0; k < files.size(); ++k) {
    const Mesh part = read_mesh(files[k]);
    ASSERT_GT(part.triangle_count(), 0u);
    EXPECT_LE(part.vertex_count(), 30000u) << files[k];
    // Every vertex of a part is used by its triangles, and every index names one of its vertices.
    std::vector<bool> used(part.vertex_count(), false);
    for (const Triangle& t : part.triangles)
      for (std::uint32_t id : t) {
        ASSERT_LT(id, part.vertex_count());
        used[id] = true;
      }
    EXPECT_EQ(std::count(used.begin(), used.end(), false), 0) << files[k];
    const auto& s = stats["parts"][k];
    EXPECT_EQ(s["output"].get<std::string>(), "s-part" + std::to_string(k) + ".ply");
    EXPECT_EQ(s["vertices"].get<std::uint64_t>(), part.vertex_count());
    EXPECT_EQ(s["triangles"].get<std::uint64_t>(), part.triangle_count());
    EXPECT_EQ(s["cell_layers"][0].get<std::int64_t>(), layer) << "parts cover the layers in order";
    layer = s["cell_layers"][1].get<std::int64_t>();
    EXPECT_EQ(s["bytes_written"].get<std::uint64_t>(), fs::file_size(files[k]));
    const std::vector<float> c = corners(part);
    joined.insert(joined.end(), c.begin(), c.end());
    triangles += part.triangle_count();
    vertices += part.vertex_count();
  }
  EXPECT_EQ(layer, 59);
  EXPECT_EQ(triangles, whole.triangle_count());
  // The vertices on a cut are in both parts that meet there.
  EXPECT_GT(vertices, whole.vertex_count());
  EXPECT_EQ(stats["vertices"].get<std::uint64_t>(), vertices);
  EXPECT_TRUE(joined == corners(whole)) << "the parts' triangles, in order, are the unsplit mesh's";
}

TEST_F(CliSplit, TheSummaryNamesThePartsAndAStalePartIsNamedNotRemoved) {
  write_file(path("s-part7.ply"), "an older run's part");
  write_file(path("s-part5.ply"), "an older run's part");
  const CliResult r = run(concat({"extract", "vol.raw", "--dims", "120", "100", "60", "--type", "uint8", "--iso", "128"},
                                 {"-o", "s.ply", "--split-vertices", "30000"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("triangles in"), std::string::npos);
  EXPECT_NE(r.err.find("(saddle, iso 128) -> s-part0.ply ... s-part4.ply (5 parts)\n"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("saddle: warning: s-part5.ply is not part of this mesh (5 parts); it was left as it was\n"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(read_file(path("s-part5.ply")), "an older run's part");
  EXPECT_EQ(read_file(path("s-part7.ply")), "an older run's part");
}

TEST_F(CliSplit, EveryFormatHasTheSameBytesInMemoryInSlabsAndOnAnyThreadCount) {
  struct Case {
    std::string ext;
    std::vector<std::string> flags;
  };
  const Case cases[] = {{".ply", {"--normals", "--values"}}, {".stl", {}}, {".obj", {"--normals"}}, {".off", {"--flip"}}};
  for (const Case& c : cases) {
    ASSERT_EQ(run(extract(concat(c.flags, {"-o", "mem" + c.ext, "--split-vertices", "30000", "--threads", "1"}))).status, 0);
    ASSERT_EQ(run(extract(concat(c.flags, {"-o", "two" + c.ext, "--split-vertices", "30000", "--threads", "2"}))).status, 0);
    // The limit a refused launch suggests: slabs of some of the 59 layers, whose boundaries
    // fall inside parts.
    const auto sliced = concat(c.flags, {"-o", "slab" + c.ext, "--split-vertices", "30000", "--stats", "s.json"});
    const CliResult probe = run(extract(concat(sliced, {"--memory-limit", "1M"})));
    ASSERT_EQ(probe.status, 4) << probe.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(probe.err, m, std::regex(R"(give --memory-limit ([0-9]+M) or more)"))) << probe.err;
    const CliResult slabs = run(extract(concat(sliced, {"--memory-limit", m[1].str()})));
    ASSERT_EQ(slabs.status, 0) << slabs.err;
    EXPECT_GT(nlohmann::json::parse(read_file(path("s.json")))["streaming"]["slabs"].get<int>(), 1) << c.ext;
    const auto mem = parts("mem", c.ext), two = parts("two", c.ext), slab = parts("slab", c.ext);
    ASSERT_EQ(mem.size(), 5u) << c.ext;
    ASSERT_EQ(two.size(), mem.size()) << c.ext;
    ASSERT_EQ(slab.size(), mem.size()) << c.ext;
    for (std::size_t k = 0; k < mem.size(); ++k) {
      EXPECT_TRUE(read_file(mem[k]) == read_file(two[k])) << mem[k] << " differs on 2 threads";
      EXPECT_TRUE(read_file(mem[k]) == read_file(slab[k])) << mem[k] << " differs in slabs";
    }
  }
}

TEST_F(CliSplit, PastTheIndexLimitAnUnsplitMeshIsExit4AndMaxSplitsAtIt) {
  const ScopedEnv limit("SADDLE_TEST_INDEX_LIMIT", "30000");
  const CliResult memory = run(extract({"-o", "m.ply"}));
  EXPECT_EQ(memory.status, 4);
  EXPECT_EQ(memory.err,
            "saddle: error: vol.raw: the mesh would have 114897 vertices; 32-bit indices allow at most 30,000 (hint: "
            "extract a sub-volume or a coarser sampling, or split the mesh into parts (saddle extract "
            "--split-vertices))\n");
  const CliResult slabs = run(extract({"-o", "m.ply", "--memory-limit", "1G"}));
  EXPECT_EQ(slabs.status, 4);
  EXPECT_NE(slabs.err.find("the mesh would have more than 30,000 vertices (32-bit indices) by cell layer"),
            std::string::npos)
      << slabs.err;
  EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
  const CliResult over = run(extract({"-o", "m.ply", "--split-vertices", "30001"}));
  EXPECT_EQ(over.status, 1);
  EXPECT_EQ(over.err,
            "saddle: error: --split-vertices: '30001' is not a vertex count from 1 to 30,000 (hint: give a count, or "
            "'max' for the most 32-bit indices number)\n");
  // "max" is the limit; a part also holds at most as many triangles as binary STL counts (the
  // limit + 1 here, 2^32 - 1 in earnest), which cuts this surface's parts more often.
  ASSERT_EQ(run(extract({"-o", "max.ply", "--split-vertices", "max", "--stats", "s.json"})).status, 0);
  const std::vector<fs::path> max = parts("max", ".ply");
  ASSERT_EQ(max.size(), 9u);
  std::uint64_t triangles = 0;
  for (const fs::path& p : max) {
    const Mesh m = read_mesh(p);
    EXPECT_LE(m.vertex_count(), 30000u) << p;
    EXPECT_LE(m.triangle_count(), 30001u) << p;
    triangles += m.triangle_count();
  }
  EXPECT_EQ(triangles, 224969u);
  EXPECT_EQ(nlohmann::json::parse(read_file(path("s.json")))["split_vertices"].get<std::uint64_t>(), 30000u);
}

TEST_F(CliSplit, ALayerLargerThanAPartIsExit4AndLeavesNothing) {
  const CliResult r = run(extract({"-o", "s.ply", "--split-vertices", "3000", "--memory-limit", "1G"}));
  EXPECT_EQ(r.status, 4);
  EXPECT_TRUE(std::regex_match(
      r.err, std::regex(R"(saddle: error: vol\.raw: the surface at iso 128 has [0-9]+ vertices in cell layer 0 alone \(with the [0-9]+ it shares with the next layer\), more than the 3,000 a part may hold \(hint: give --split-vertices a larger count\)\n)")))
      << r.err;
  EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
}

TEST_F(CliSplit, APartThatCannotBeCreatedLeavesNoPartBehind) {
  // Part 2 is begun once parts 0 and 1 are written: its name is a directory.
  fs::create_directory(path("s-part2.ply"));
  const CliResult r = run(extract({"-o", "s.ply", "--split-vertices", "30000"}));
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("s-part2.ply"), std::string::npos) << r.err;
  EXPECT_EQ(files(), (std::vector<std::string>{"s-part2.ply", "vol.raw"}));
}

TEST_F(CliSplit, RefusalsComeBeforeAnythingIsWritten) {
  struct Case {
    std::vector<std::string> args;
    std::string err;
  };
  const Case cases[] = {
      {{"-o", "s.ply", "--split-vertices", "0"},
       "saddle: error: --split-vertices: '0' is not a vertex count from 1 to 4,294,967,294 (hint: give a count, or "
       "'max' for the most 32-bit indices number)\n"},
      {{"-o", "s.ply", "--split-vertices", "many"},
       "saddle: error: --split-vertices: 'many' is not a vertex count from 1 to 4,294,967,294 (hint: give a count, or "
       "'max' for the most 32-bit indices number)\n"},
      {{"--format", "ply", "-o", "-", "--split-vertices", "max"},
       "saddle: error: --split-vertices: a mesh split into parts needs a file name for each part (hint: give -o a "
       "file name)\n"},
      {{"-o", "s.ply", "--split-vertices", "max", "--closed"},
       "saddle: error: --split-vertices: --closed cannot be combined with a split into parts (it needs the whole "
       "mesh) (hint: drop --split-vertices, or --closed)\n"},
      {{"-o", "s.vtp", "--split-vertices", "max"},
       "saddle: error: --split-vertices: VTP and GLB output cannot be combined with a split into parts (it needs the "
       "whole mesh) (hint: drop --split-vertices, or VTP and GLB output)\n"},
      {{"-o", "s.ply", "--split-vertices", "max", "--stats", "s-part3.ply"},
       "saddle: error: s-part3.ply: --stats would be overwritten by a part of -o s.ply (--split-vertices writes "
       "s-partK.ply) (hint: choose another -o)\n"},
  };
  for (const Case& c : cases) {
    const CliResult r = run(extract(c.args));
    EXPECT_EQ(r.status, 1) << c.args.back();
    EXPECT_EQ(r.err, c.err);
    EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
  }
  // An input named like a part is not overwritten.
  fs::rename(path("vol.raw"), path("v-part0.raw"));
  const CliResult r = run({"extract", "v-part0.raw", "--dims", "120", "100", "60", "--type", "uint8", "--iso", "128",
                           "-o", "v.raw.ply", "--split-vertices", "max", "--format", "ply"});
  EXPECT_EQ(r.status, 0) << r.err;  // v.raw-part0.ply: another name
  const CliResult same = run({"extract", "v-part0.raw", "--dims", "120", "100", "60", "--type", "uint8", "--iso",
                              "128", "-o", "v.raw", "--split-vertices", "max", "--format", "ply"});
  EXPECT_EQ(same.status, 1);
  EXPECT_EQ(same.err,
            "saddle: error: v-part0.raw: the input volume would be overwritten by a part of -o v.raw (--split-vertices "
            "writes v-partK.raw) (hint: choose another -o)\n");
}

}  // namespace
}  // namespace saddle::test

// `mpirun -n P saddle extract --split-vertices N ...` (builds with -DSADDLE_MPI=ON): every part
// file the bytes of the one a single process writes (tests/cli/cli_stream_split_test.cpp has
// what a part is), for every P, parts spanning several ranks' slabs and slabs holding several
// parts alike; the statistics of the parts; and failures that end every rank alike and leave no
// part behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "distributed/mpi_runner.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

class DistributedCliSplit : public DistributedCli {
 protected:
  // The part files STEM-part0EXT, ... that exist, in order.
  std::vector<fs::path> parts(const std::string& stem, const std::string& ext) const {
    std::vector<fs::path> out;
    for (std::size_t k = 0; fs::exists(path(stem + "-part" + std::to_string(k) + ext)); ++k)
      out.push_back(path(stem + "-part" + std::to_string(k) + ext));
    return out;
  }
  // The parts of `stem` are those of `expected` (the serial run's), byte for byte.
  void expect_same_parts(const std::string& expected, const std::string& stem, const std::string& ext,
                         const std::string& what) const {
    const std::vector<fs::path> want = parts(expected, ext), got = parts(stem, ext);
    ASSERT_EQ(got.size(), want.size()) << what;
    for (std::size_t k = 0; k < want.size(); ++k)
      EXPECT_TRUE(read_file(got[k]) == read_file(want[k])) << what << ": part " << k << " differs";
    EXPECT_FALSE(fs::exists(path(stem + ext))) << what << ": the unsplit name is not written";
  }
  nlohmann::json json(const std::string& name) const { return nlohmann::json::parse(read_file(path(name))); }
};

// The parts' cell layers [first, end) and the ranks' slabs, from the statistics.
using Ranges = std::vector<std::pair<std::int64_t, std::int64_t>>;
Ranges part_layers(const nlohmann::json& stats) {
  Ranges out;
  for (const auto& p : stats["parts"]) out.emplace_back(p["cell_layers"][0], p["cell_layers"][1]);
  return out;
}
Ranges rank_layers(const nlohmann::json& stats) {
  Ranges out;
  for (const auto& r : stats["mpi"]["per_rank"]) out.emplace_back(r["first_layer"], r["end_layer"]);
  return out;
}
// Whether a part's layers lie in more than one rank's slab, and whether a slab holds the whole
// of two parts' ends (so that a rank writes parts of several files).
bool a_part_spans_ranks(const Ranges& parts, const Ranges& ranks) {
  for (const auto& [pf, pe] : parts)
    for (const auto& [rf, re] : ranks)
      if (rf < re && rf > pf && rf < pe) return true;
  return false;
}
bool a_rank_holds_two_part_ends(const Ranges& parts, const Ranges& ranks) {
  for (const auto& [rf, re] : ranks) {
    int ends = 0;
    for (const auto& part : parts) ends += part.second - 1 >= rf && part.second - 1 < re;
    if (ends >= 2) return true;
  }
  return false;
}

TEST_F(DistributedCliSplit, SyntheticPartsAreTheSerialPartsForOneToFourRanksInPlyAndStl) {
  const std::string volume = write_field("field.raw", 40, 36, 30);
  const std::vector<std::string> args =
      concat({"extract", volume, "--iso", "0.25", "--split-vertices", "3000", "-q"}, raw_layout(40, 36, 30));
  struct Case {
    std::string ext;
    std::vector<std::string> flags;
  };
  const Case cases[] = {{".ply", {"--normals"}}, {".ply", {"--values"}}, {".stl", {}}};
  for (const Case& c : cases) {
    const std::string what = c.ext + (c.flags.empty() ? "" : " " + c.flags.front());
    ASSERT_EQ(serial(concat(args, concat(c.flags, {"-o", "serial" + c.ext}))).status, 0);
    ASSERT_EQ(parts("serial", c.ext).size(), 6u) << what;
    for (int p = 1; p <= 4; ++p) {
      const CliResult r = mpi(p, concat(args, concat(c.flags, {"-o", "mpi" + c.ext, "--stats", "mpi.json"})));
      ASSERT_EQ(r.status, 0) << r.err;
      expect_every_rank_exits(r, p, 0);
      expect_same_parts("serial", "mpi", c.ext, what + ", P = " + std::to_string(p));
      const nlohmann::json stats = json("mpi.json");
      // What the runs cover: on 2 ranks each slab holds the ends of several parts, on 4 parts
      // cross the slabs' boundaries.
      if (p == 2) {
        EXPECT_TRUE(a_rank_holds_two_part_ends(part_layers(stats), rank_layers(stats)));
      }
      if (p == 4) {
        EXPECT_TRUE(a_part_spans_ranks(part_layers(stats), rank_layers(stats)));
      }
      for (const fs::path& f : parts("mpi", c.ext)) fs::remove(f);
    }
  }
}

TEST_F(DistributedCliSplit, CtScanPartsAndTheirStatisticsAreTheSerialOnesOnTwoAndThreeRanks) {
  const std::vector<std::string> args{"extract", kHead, "--iso", "1150", "--normals", "--split-vertices", "8000", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply", "--stats", "serial.json"})).status, 0);
  const nlohmann::json one = json("serial.json");
  ASSERT_EQ(one["parts"].size(), 6u);
  // The serial parts are moved aside: a run under mpirun writes the same names, so that the
  // statistics compare whole.
  for (const fs::path& f : parts("serial", ".ply")) fs::rename(f, path("one-" + f.filename().string()));
  for (int p : {2, 3}) {
    const CliResult r = mpi(p, concat(args, {"-o", "serial.ply", "--stats", "mpi.json"}));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::vector<fs::path> got = parts("serial", ".ply");
    ASSERT_EQ(got.size(), 6u);
    for (const fs::path& f : got)
      EXPECT_TRUE(read_file(f) == read_file(path("one-" + f.filename().string()))) << f << ", P = " << p;
    const nlohmann::json m = json("mpi.json");
    EXPECT_EQ(m["parts"], one["parts"]) << "P = " << p;
    EXPECT_EQ(m["split_vertices"], 8000);
    EXPECT_EQ(m["vertices"], one["vertices"]);
    EXPECT_EQ(m["triangles"], one["triangles"]);
    std::uint64_t written = 0, files = 0;
    for (const auto& rank : m["mpi"]["per_rank"]) written += rank["bytes_written"].get<std::uint64_t>();
    for (const fs::path& f : got) files += fs::file_size(f);
    EXPECT_EQ(written, files);
    EXPECT_EQ(m["bytes_written"].get<std::uint64_t>(), files);
    if (p != 3) continue;
    // Payloads passed to collectives (docs/scaling.md): the unsplit run's 100 + 8 per layer of
    // the pre-pass share (92 layers: 30, 31, 31), plus the split's agreement (4), 24 per layer of
    // the rank's slab in the gather, and 16 per part (the kept vertices and the bytes written).
    // Without --memory-limit a rank reads its pre-pass share with the layer above it (shares of
    // 30, 31 and 31 cell layers), and its slab [a, e) once, as point layers [a - 1, e + 3): one
    // ghost layer below for the normals, one above, and one more for the normals of the next
    // layer's vertices a part keeps. The last layer of a part is filled from the slab held.
    const std::int64_t shares[] = {30, 31, 31};
    for (int rank = 0; rank < 3; ++rank) {
      const auto& s = m["mpi"]["per_rank"][rank];
      const std::int64_t a = s["first_layer"], e = s["end_layer"];
      const std::int64_t slab = std::min<std::int64_t>(93, e + 3) - std::max<std::int64_t>(0, a - 1);
      EXPECT_EQ(s["bytes_read"].get<std::int64_t>(), (shares[rank] + 1 + slab) * 64 * 64 * 2) << "rank " << rank;
    }
    for (int rank : {1, 2}) {
      const auto& s = m["mpi"]["per_rank"][rank];
      const std::uint64_t slab = s["end_layer"].get<std::uint64_t>() - s["first_layer"].get<std::uint64_t>();
      EXPECT_EQ(s["bytes_communicated"].get<std::uint64_t>(), 100u + 8u * 31u + 4u + 24u * slab + 16u * 6u)
          << "rank " << rank;
    }
  }
}

TEST_F(DistributedCliSplit, TwoThresholdsAreEachCutWhereOneProcessCutsThem) {
  const std::vector<std::string> args{"extract", kBucky, "--dims", "32", "32", "32", "--type", "uint8",
                                      "--iso", "100", "--iso", "150", "--split-vertices", "1500", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
  ASSERT_GE(parts("serial-iso100", ".ply").size(), 2u);
  ASSERT_NE(parts("serial-iso100", ".ply").size(), parts("serial-iso150", ".ply").size());
  const CliResult r = mpi(3, concat(args, {"-o", "mpi.ply"}));
  ASSERT_EQ(r.status, 0) << r.err;
  expect_same_parts("serial-iso100", "mpi-iso100", ".ply", "iso 100");
  expect_same_parts("serial-iso150", "mpi-iso150", ".ply", "iso 150");
}

TEST_F(DistributedCliSplit, MoreRanksThanLayersGiveTheSerialParts) {
  // 3 cell layers (2 parts: [0, 1), [1, 3)) for 5 ranks; 1 layer (1 part) for 3 ranks.
  struct Case {
    int nz, ranks;
    std::size_t parts;
  };
  for (const Case& c : {Case{4, 5, 2}, Case{2, 3, 1}}) {
    const int nz = c.nz, ranks = c.ranks;
    const std::string volume = write_field("thin.raw", 20, 18, nz);
    const std::vector<std::string> args =
        concat({"extract", volume, "--iso", "0.1", "--split-vertices", "350", "-q"}, raw_layout(20, 18, nz));
    // PLY with normals (a ghost layer below each slab), STL (STL stores none).
    for (const std::string ext : {".ply", ".stl"}) {
      const std::vector<std::string> flags = ext == ".ply" ? std::vector<std::string>{"--normals"} : std::vector<std::string>{};
      ASSERT_EQ(serial(concat(args, concat(flags, {"-o", "serial" + ext}))).status, 0);
      ASSERT_EQ(parts("serial", ext).size(), c.parts) << ext;
      const CliResult r = mpi(ranks, concat(args, concat(flags, {"-o", "mpi" + ext, "--stats", "stats.json"})));
      ASSERT_EQ(r.status, 0) << r.err;
      expect_same_parts("serial", "mpi", ext, "nz = " + std::to_string(nz) + " " + ext);
      int empty = 0;
      for (const auto& [first, end] : rank_layers(json("stats.json"))) empty += first == end;
      EXPECT_EQ(empty, ranks - (nz - 1));
    }
    for (const std::string stem : {"serial", "mpi"})
      for (const std::string ext : {".ply", ".stl"})
        for (const fs::path& f : parts(stem, ext)) fs::remove(f);
  }
}

TEST_F(DistributedCliSplit, AMemoryLimitPerRankReadsTheSlabInPartsAndGivesTheSameParts) {
  // The last layers of parts lie outside what a rank holds when it looks for them.
  write_wide_field();
  const std::vector<std::string> args{"extract", "field.raw", "--dims", "320", "320", "60", "--type", "uint8",
                                      "--iso", "128", "--normals", "--split-vertices", "250000", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
  ASSERT_GE(parts("serial", ".ply").size(), 4u);
  const CliResult refused = mpi(3, concat(args, {"-o", "mpi.ply", "--memory-limit", "1M"}));
  expect_every_rank_exits(refused, 3, 4);
  const std::string text = saddle_lines(refused.err).at(0);
  const std::size_t at = text.find("give --memory-limit ");
  ASSERT_NE(at, std::string::npos) << text;
  const std::string suggested = std::to_string(std::stoi(text.substr(at + 20))) + "M";
  const CliResult r = mpi(3, concat(args, {"-o", "mpi.ply", "--memory-limit", suggested, "--stats", "stats.json"}));
  expect_every_rank_exits(r, 3, 0);
  expect_same_parts("serial", "mpi", ".ply", "--memory-limit " + suggested);
  for (const auto& rank : json("stats.json")["mpi"]["per_rank"])
    EXPECT_GT(rank["slab_reads"].get<int>(), 2) << "rank " << rank["rank"] << " read its slab in fewer parts";
}

TEST_F(DistributedCliSplit, AWriteErrorOnOneRankEndsEveryRankAndLeavesNoPart) {
  // Rank 1 alone may write files of at most 512 bytes (SIGXFSZ ignored: the write fails with
  // EFBIG); every part it writes into is larger. TCP instead of shared memory, whose segment
  // rank 1 could not size.
  const CliResult r =
      mpi_with(3, {"--mca", "btl", "self,tcp"},
               "if [ \"$OMPI_COMM_WORLD_RANK\" = 1 ]; then trap '' XFSZ; ulimit -f 1; fi; ",
               {"extract", kHead, "--iso", "1150", "-o", "mesh.ply", "--split-vertices", "8000", "-q"});
  expect_every_rank_exits(r, 3, 3);
  const std::vector<std::string> got = saddle_lines(r.err);
  ASSERT_EQ(got.size(), 3u) << r.err;
  EXPECT_EQ(got[1], got[0]);
  EXPECT_EQ(got[2], got[0]);
  EXPECT_TRUE(std::regex_match(got[0], std::regex(R"(saddle: error: mesh-part[0-9]\.ply: rank 1 could not write .*)")))
      << got[0];
  EXPECT_TRUE(files().empty());
}

TEST_F(DistributedCliSplit, APartThatCannotBeCreatedEndsEveryRankWithTheSerialMessage) {
  fs::create_directory(path("mesh-part2.ply"));
  const std::vector<std::string> args{"extract", kHead, "--iso", "1150", "-o", "mesh.ply", "--split-vertices", "8000",
                                      "-q"};
  const CliResult alone = serial(args);
  ASSERT_EQ(alone.status, 3);
  ASSERT_EQ(saddle_lines(alone.err).size(), 1u) << alone.err;
  const CliResult r = mpi(3, args);
  expect_every_rank_exits(r, 3, 3);
  expect_one_message(r, 3, saddle_lines(alone.err).front());
  EXPECT_EQ(files(), std::vector<std::string>{"mesh-part2.ply"});
}

TEST_F(DistributedCliSplit, ALayerLargerThanAPartEndsEveryRankWithTheSerialMessage) {
  const std::vector<std::string> args{"extract", kHead, "--iso", "1150", "-o", "mesh.ply", "--split-vertices", "300"};
  const CliResult alone = serial(args);
  ASSERT_EQ(alone.status, 4);
  ASSERT_EQ(saddle_lines(alone.err).size(), 1u) << alone.err;
  EXPECT_NE(alone.err.find("more than the 300 a part may hold"), std::string::npos) << alone.err;
  const CliResult r = mpi(3, args);
  expect_every_rank_exits(r, 3, 4);
  expect_one_message(r, 3, saddle_lines(alone.err).front());
  EXPECT_TRUE(files().empty());
}

TEST_F(DistributedCliSplit, RankZeroNamesThePartsAndAStalePartOnce) {
  write_file(path("mesh-part6.ply"), "an older run's part");
  const CliResult r = mpi(3, {"extract", kHead, "--iso", "1150", "-o", "mesh.ply", "--split-vertices", "8000"});
  expect_every_rank_exits(r, 3, 0);
  const std::vector<std::string> got = saddle_lines(r.err);
  ASSERT_EQ(got.size(), 3u) << r.err;
  EXPECT_TRUE(std::regex_match(got[0], std::regex(R"(saddle: 41,620 vertices, 78,854 triangles in [0-9.]+ s \(saddle, iso 1150\) -> mesh-part0\.ply \.\.\. mesh-part5\.ply \(6 parts\))")))
      << got[0];
  EXPECT_EQ(got[1], "saddle: warning: mesh-part6.ply is not part of this mesh (6 parts); it was left as it was");
  EXPECT_EQ(got[2].rfind("saddle: 3 ranks; load imbalance ", 0), 0u) << got[2];
  EXPECT_EQ(read_file(path("mesh-part6.ply")), "an older run's part");
}

TEST_F(DistributedCliSplit, FormatsWithoutOffsetsAreRefusedOnEveryRank) {
  const CliResult r = mpi(2, {"extract", kHead, "--iso", "1150", "-o", "mesh.obj", "--split-vertices", "8000"});
  expect_every_rank_exits(r, 2, 1);
  expect_one_message(r, 2,
                     "saddle: error: mpirun: OBJ output cannot be combined with a distributed run, which writes binary "
                     "PLY or STL files that every rank reads and writes a slab of (hint: run saddle without mpirun for "
                     "it)");
  EXPECT_TRUE(files().empty());
}

}  // namespace
}  // namespace saddle::test

// `mpirun -n P saddle extract ...` (builds with -DSADDLE_MPI=ON): the serial program's bytes for
// every P, the per-rank statistics, and failures that end every rank alike. The runner is the
// CLI tests' one, starting /usr/bin/env so that a test runs mpirun or the plain program.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "distributed/mpi_runner.hpp"

namespace saddle::test {
namespace {

TEST_F(DistributedCli, CtScanWithNormalsIsTheSerialPlyForOneToFourRanks) {
  const std::vector<std::string> args{"extract", kHead, "--iso", "1150", "--normals", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
  const std::string expected = read_file(path("serial.ply"));
  ASSERT_GT(read_ply_header(path("serial.ply")).faces, 1000u);
  for (int p = 1; p <= 4; ++p) {
    const CliResult r = mpi(p, concat(args, {"-o", "mpi.ply"}));
    ASSERT_EQ(r.status, 0) << r.err;
    expect_every_rank_exits(r, p, 0);
    EXPECT_TRUE(read_file(path("mpi.ply")) == expected) << "P = " << p;
  }
}

TEST_F(DistributedCli, TwoThresholdsWithoutNormalsAreTheSerialPlysForThreeRanks) {
  const std::vector<std::string> args{"extract", kBucky, "--dims", "32", "32", "32", "--type", "uint8",
                                      "--iso", "100", "--iso", "150", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
  const std::string low = read_file(path("serial-iso100.ply")), high = read_file(path("serial-iso150.ply"));
  const CliResult r = mpi(3, concat(args, {"-o", "mpi.ply"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(read_file(path("mpi-iso100.ply")) == low);
  EXPECT_TRUE(read_file(path("mpi-iso150.ply")) == high);
}

TEST_F(DistributedCli, SyntheticFieldIsTheSerialStlForOneToFourRanks) {
  const std::string volume = write_field("field.raw", 23, 17, 29);
  const std::vector<std::string> args = concat({"extract", volume, "--iso", "0.25", "-q"}, raw_layout(23, 17, 29));
  ASSERT_EQ(serial(concat(args, {"-o", "serial.stl"})).status, 0);
  const std::string expected = read_file(path("serial.stl"));
  ASSERT_GT(expected.size(), 84u + 50u * 100u);
  for (int p = 1; p <= 4; ++p) {
    const CliResult r = mpi(p, concat(args, {"-o", "mpi.stl"}));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(read_file(path("mpi.stl")) == expected) << "P = " << p;
  }
}

TEST_F(DistributedCli, MoreRanksThanLayersLeaveRanksEmptyAndTheFileTheSame) {
  // 3 samples along z: 2 cell layers for 4 ranks; 2 samples: 1 layer for 3 ranks.
  for (const auto& [nz, ranks] : {std::pair{3, 4}, std::pair{2, 3}}) {
    const std::string volume = write_field("thin.raw", 20, 18, nz);
    const std::vector<std::string> args =
        concat({"extract", volume, "--iso", "0.1", "--normals", "-q"}, raw_layout(20, 18, nz));
    ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
    const CliResult r = mpi(ranks, concat(args, {"-o", "mpi.ply", "--stats", "stats.json"}));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(read_file(path("mpi.ply")) == read_file(path("serial.ply"))) << "nz = " << nz;
    const auto stats = nlohmann::json::parse(read_file(path("stats.json")));
    int empty = 0;
    for (const auto& rank : stats["mpi"]["per_rank"]) empty += rank["first_layer"] == rank["end_layer"];
    EXPECT_EQ(empty, ranks - (nz - 1));
  }
}

TEST_F(DistributedCli, AMemoryLimitPerRankReadsTheSlabInPartsAndGivesTheSameFile) {
  write_wide_field();
  const std::vector<std::string> args{"extract", "field.raw", "--dims", "320", "320", "60", "--type", "uint8",
                                      "--iso", "128", "--normals", "-q"};
  ASSERT_EQ(serial(concat(args, {"-o", "serial.ply"})).status, 0);
  ASSERT_GT(read_ply_header(path("serial.ply")).faces, 100000u);
  const CliResult refused = mpi(3, concat(args, {"-o", "mpi.ply", "--memory-limit", "1M"}));
  expect_every_rank_exits(refused, 3, 4);
  const std::string text = saddle_lines(refused.err).at(0);
  const std::size_t at = text.find("give --memory-limit ");
  ASSERT_NE(at, std::string::npos) << text;
  const std::string suggested = std::to_string(std::stoi(text.substr(at + 20))) + "M";
  const CliResult r = mpi(3, concat(args, {"-o", "mpi.ply", "--memory-limit", suggested, "--stats", "stats.json"}));
  expect_every_rank_exits(r, 3, 0);
  EXPECT_TRUE(read_file(path("mpi.ply")) == read_file(path("serial.ply")));
  const auto stats = nlohmann::json::parse(read_file(path("stats.json")));
  for (const auto& rank : stats["mpi"]["per_rank"])
    EXPECT_GT(rank["slab_reads"].get<int>(), 2) << "rank " << rank["rank"] << " read its slab in fewer parts";
}

TEST_F(DistributedCli, StatsGiveEveryRanksSlabTimesBytesAndTheImbalance) {
  const CliResult r = mpi(3, {"extract", kHead, "--iso", "1150", "-o", "mpi.ply", "--stats", "stats.json", "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stats = nlohmann::json::parse(read_file(path("stats.json")));
  const auto& m = stats["mpi"];
  EXPECT_EQ(m["ranks"], 3);
  ASSERT_EQ(m["per_rank"].size(), 3u);
  std::int64_t next = 0;
  std::uint64_t written = 0, read = 0;
  double slowest = 0, sum = 0;
  for (const auto& rank : m["per_rank"]) {
    EXPECT_EQ(rank["first_layer"].get<std::int64_t>(), next);  // the slabs tile the 92 layers in order
    next = rank["end_layer"].get<std::int64_t>();
    written += rank["bytes_written"].get<std::uint64_t>();
    read += rank["bytes_read"].get<std::uint64_t>();
    // Without --threads: the node's hardware threads shared among its 3 ranks.
    EXPECT_EQ(rank["threads"].get<int>(), std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / 3));
    for (const char* key : {"prepass_seconds", "read_seconds", "extract_seconds", "write_seconds", "seconds"})
      EXPECT_GE(rank[key].get<double>(), 0.0) << key;
    slowest = std::max(slowest, rank["slab_seconds"].get<double>());
    sum += rank["slab_seconds"].get<double>();
  }
  EXPECT_EQ(next, 92);
  EXPECT_EQ(written, read_file(path("mpi.ply")).size());
  EXPECT_EQ(stats["bytes_written"].get<std::uint64_t>(), written);
  // Every sample once in the pre-pass, and each slab with its ghost layers once more.
  const std::uint64_t volume_bytes = 64ull * 64 * 93 * 2;
  EXPECT_GE(read, 2 * volume_bytes);
  EXPECT_LE(read, 2 * volume_bytes + 3 * 3 * 64 * 64 * 2);
  // Payloads passed to collectives (docs/scaling.md): 100 bytes for one threshold and 8 per layer
  // of the pre-pass share (92 layers: 30, 31, 31); rank 0 also sends the temporary file's name.
  EXPECT_EQ(m["per_rank"][1]["bytes_communicated"].get<std::uint64_t>(), 100u + 8u * 31u);
  EXPECT_EQ(m["per_rank"][2]["bytes_communicated"].get<std::uint64_t>(), 100u + 8u * 31u);
  EXPECT_GT(m["per_rank"][0]["bytes_communicated"].get<std::uint64_t>(), 100u + 8u * 30u);
  EXPECT_NEAR(m["imbalance"].get<double>(), slowest / (sum / 3), 1e-9);
  EXPECT_GE(m["imbalance"].get<double>(), 1.0);
}

TEST_F(DistributedCli, NanSeenByTheLastRankAloneEndsEveryRankWithTheSerialMessage) {
  // Only the top layer is NaN: in the pre-pass, only the last rank reads it.
  const std::string volume = write_field("nan.raw", 16, 16, 12, 11);
  const std::vector<std::string> args = concat({"extract", volume, "--iso", "0.2"}, raw_layout(16, 16, 12));
  const CliResult alone = serial(concat(args, {"-o", "serial.ply"}));
  ASSERT_EQ(alone.status, 2);
  ASSERT_EQ(saddle_lines(alone.err).size(), 1u) << alone.err;
  const CliResult r = mpi(3, concat(args, {"-o", "mpi.ply"}));
  expect_every_rank_exits(r, 3, 2);
  expect_one_message(r, 3, saddle_lines(alone.err).front());
  EXPECT_EQ(files(), (std::vector<std::string>{"nan.raw"}));
}

TEST_F(DistributedCli, AWriteErrorEndsEveryRankWithTheSameMessage) {
  const CliResult r = mpi(2, {"extract", kHead, "--iso", "1150", "-o", "/dev/full", "--format", "ply", "-q"});
  expect_every_rank_exits(r, 2, 3);
  const std::vector<std::string> got = saddle_lines(r.err);
  ASSERT_EQ(got.size(), 2u) << r.err;
  EXPECT_EQ(got[0], got[1]);
  EXPECT_NE(got[0].find("saddle: error: /dev/full: rank "), std::string::npos) << got[0];
}

TEST_F(DistributedCli, AnOutputDirectoryThatCannotBeWrittenLeavesNothing) {
  // /proc/self is a directory in which no one, root included, can create a file.
  const CliResult r = mpi(2, {"extract", kHead, "--iso", "1150", "-o", "/proc/self/mesh.ply", "-q"});
  expect_every_rank_exits(r, 2, 3);
  const std::vector<std::string> got = saddle_lines(r.err);
  ASSERT_EQ(got.size(), 2u) << r.err;
  EXPECT_EQ(got[0], got[1]);
  EXPECT_EQ(got[0].rfind("saddle: error: /proc/self/mesh.ply: ", 0), 0u) << got[0];
  EXPECT_TRUE(files().empty());
}

TEST_F(DistributedCli, FormatsWithoutOffsetsAreRefusedOnEveryRank) {
  const CliResult r = mpi(2, {"extract", kHead, "--iso", "1150", "-o", "mesh.obj"});
  expect_every_rank_exits(r, 2, 1);
  expect_one_message(r, 2,
                     "saddle: error: mpirun: OBJ output cannot be combined with a distributed run, which writes binary "
                     "PLY or STL files that every rank reads and writes a slab of (hint: run saddle without mpirun for "
                     "it)");
  EXPECT_TRUE(files().empty());
  EXPECT_EQ(plain_mpi(2, {"extract", kHead, "--iso", "1150", "-o", "mesh.obj"}).status, 1);
}

// Past the vertex limit (lowered by SADDLE_TEST_INDEX_LIMIT, which mpirun passes to its ranks)
// every rank ends with exit 4 after counting, and no file is made; --split-vertices max writes
// it as parts, the same on three ranks as on one process.
TEST_F(DistributedCli, PastTheIndexLimitEveryRankEndsWithExit4AndNoFile) {
  ::setenv("SADDLE_TEST_INDEX_LIMIT", "20000", 1);
  const CliResult r = mpi(3, {"extract", kHead, "--iso", "1150", "-o", "mesh.ply"});
  const CliResult split = serial({"extract", kHead, "--iso", "1150", "-o", "mesh.ply", "--split-vertices", "max", "-q"});
  const CliResult mpi_split = mpi(3, {"extract", kHead, "--iso", "1150", "-o", "m.ply", "--split-vertices", "max", "-q"});
  ::unsetenv("SADDLE_TEST_INDEX_LIMIT");
  expect_every_rank_exits(r, 3, 4);
  const std::vector<std::string> got = saddle_lines(r.err);
  ASSERT_EQ(got.size(), 3u) << r.err;
  EXPECT_TRUE(std::regex_match(got[0], std::regex(R"(saddle: error: .*the mesh at iso 1150 would have [0-9]+ vertices, more than the 20,000 that 32-bit indices number \(hint: extract a sub-volume or a coarser sampling, or write it as parts \(saddle extract --split-vertices\)\))")))
      << got[0];
  EXPECT_EQ(got[1], got[0]);
  EXPECT_EQ(got[2], got[0]);
  ASSERT_EQ(split.status, 0) << split.err;
  EXPECT_TRUE(std::filesystem::exists(path("mesh-part1.ply")));
  EXPECT_FALSE(std::filesystem::exists(path("mesh.ply")));
  expect_every_rank_exits(mpi_split, 3, 0);
  std::size_t k = 0;
  for (; std::filesystem::exists(path("mesh-part" + std::to_string(k) + ".ply")); ++k)
    EXPECT_TRUE(read_file(path("m-part" + std::to_string(k) + ".ply")) ==
                read_file(path("mesh-part" + std::to_string(k) + ".ply")))
        << "part " << k;
  EXPECT_FALSE(std::filesystem::exists(path("m-part" + std::to_string(k) + ".ply")));
  EXPECT_FALSE(std::filesystem::exists(path("m.ply")));
}

// An output named like one of the volume's data files (known once its header is read) is refused
// on every rank with the single process's line, and the data file is left as it was; so is a
// part of a split.
TEST_F(DistributedCli, AnOutputThatIsADataFileOfTheVolumeIsRefusedOnEveryRank) {
  const auto header = [&](const std::string& data) {
    write_file(path("v.nhdr"),
               "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 32 32 32\nencoding: raw\ndata file: " + data + "\n");
  };
  write_file(path("v-part0.ply"), read_file(kBucky));
  write_file(path("v.data"), read_file(kBucky));
  for (const std::vector<std::string>& out : {std::vector<std::string>{"-o", "v.data", "--format", "ply"},
                                               std::vector<std::string>{"-o", "v.ply", "--split-vertices", "max"}}) {
    const std::vector<std::string> args = concat({"extract", "v.nhdr", "--iso", "128", "-q"}, out);
    // The split's first part is the data file that the header names.
    header(out[1] == "v.ply" ? "v-part0.ply" : "v.data");
    const CliResult alone = serial(args);
    ASSERT_EQ(alone.status, 1) << alone.err;
    ASSERT_EQ(saddle_lines(alone.err).size(), 1u) << alone.err;
    const CliResult r = mpi(2, args);
    expect_every_rank_exits(r, 2, 1);
    expect_one_message(r, 2, saddle_lines(alone.err).front());
    EXPECT_EQ(read_file(path("v.data")), read_file(kBucky));
    EXPECT_EQ(read_file(path("v-part0.ply")), read_file(kBucky));
    EXPECT_EQ(files(), (std::vector<std::string>{"v-part0.ply", "v.data", "v.nhdr"}));
  }
}

}  // namespace
}  // namespace saddle::test

// saddle extract --memory-limit: extraction in z-slabs, meshes streamed to their files. The
// files are those of the in-memory path, byte for byte; what cannot stream is refused before
// anything is read; a limit too small for one slab is exit 4 with the smallest that works.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>
#include <regex>
#include <thread>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "cli/cli_volumes.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

class CliStream : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    write_gyroid(path("vol.raw"), 120, 100, 60);
  }
  const std::vector<std::string> layout{"vol.raw", "--dims", "120", "100", "60", "--type", "uint8"};
};

TEST_F(CliStream, EveryFormatHasTheInMemoryBytesUnderATightLimit) {
  struct Case {
    std::string file;
    std::vector<std::string> flags;
  };
  const Case cases[] = {{"n.ply", {"--normals", "--values"}}, {"a.ply", {"--ascii"}}, {"s.stl", {}},
                        {"o.obj", {"--normals"}},             {"f.off", {"--flip"}}};
  for (const Case& c : cases) {
    const auto args = concat(concat({"extract"}, layout), concat({"--iso", "128", "-q"}, c.flags));
    const CliResult a = run(concat(args, {"-o", "mem-" + c.file}));
    ASSERT_EQ(a.status, 0) << a.err;
    const auto streamed = concat(args, {"-o", "slab-" + c.file, "--stats", "s.json", "--memory-limit"});
    const CliResult probe = run(concat(streamed, {"1M"}));
    ASSERT_EQ(probe.status, 4) << probe.err;
    ASSERT_GT(suggested_limit(probe), 0u) << probe.err;
    // The suggested limit, 4 to 5 MiB above this launch's minimum: slabs of some of the 59 cell
    // layers (about 100 KiB each).
    const std::string limit = std::to_string(suggested_limit(probe));
    const CliResult b = run(concat(streamed, {limit}));
    ASSERT_EQ(b.status, 0) << b.err;
    EXPECT_TRUE(read_file(path("mem-" + c.file)) == read_file(path("slab-" + c.file))) << c.file << " differs";
    const auto stats = nlohmann::json::parse(read_file(path("s.json")));
    EXPECT_GT(stats["streaming"]["slabs"].get<int>(), 1) << c.file;
    EXPECT_EQ(stats["streaming"]["bytes_read"].get<std::uint64_t>(), 120u * 100u * 60u);
    // The final copy and the waits for the writing thread are parts of the write time.
    const double write = stats["write_seconds"].get<double>();
    EXPECT_GE(stats["streaming"]["finish_seconds"].get<double>(), 0.0);
    EXPECT_LE(stats["streaming"]["finish_seconds"].get<double>(), write);
    EXPECT_GE(stats["streaming"]["write_wait_seconds"].get<double>(), 0.0);
    EXPECT_LE(stats["streaming"]["write_wait_seconds"].get<double>(), write);
    if (!kSanitizedBuild) {
      EXPECT_LE(stats["peak_rss_bytes"].get<std::uint64_t>(), std::stoull(limit)) << c.file;
    }
  }
}

TEST_F(CliStream, SeveralThresholdsInOnePassAreNamedAsInMemory) {
  const auto args = concat(concat({"extract"}, layout), {"--iso", "100", "128", "150", "-q", "-o", "s-{iso}.ply"});
  ASSERT_EQ(run(args).status, 0);
  fs::create_directory(path("slabs"));
  const CliResult r = run(concat(concat({"extract"}, layout), {"--iso", "100", "128", "150", "-o", "slabs/s.ply",
                                                                "--memory-limit", "200M"}));
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* iso : {"100", "128", "150"})
    EXPECT_TRUE(read_file(path(std::string("s-") + iso + ".ply")) ==
                read_file(path(std::string("slabs/s-iso") + iso + ".ply")))
        << iso;
  // One summary per surface, then the pass.
  EXPECT_NE(r.err.find("(saddle, iso 150) -> slabs/s-iso150.ply"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("saddle: streamed 1 slab of up to 59 layers under a memory limit of 200.0 MiB"), std::string::npos)
      << r.err;
}

TEST_F(CliStream, StandardOutputGetsTheSameBytes) {
  const auto args = concat(concat({"extract"}, layout), {"--iso", "128", "-q", "--format", "ply", "-o", "-"});
  const CliResult a = run(args);
  // 1G: room for a sanitizer build's own resident memory; the streamed bytes are the point here.
  const CliResult b = run(concat(args, {"--memory-limit", "1G"}));
  ASSERT_EQ(a.status, 0);
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_GT(a.out.size(), 1000u);
  EXPECT_TRUE(a.out == b.out);
  EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
}

TEST_F(CliStream, ALimitTooSmallForOneSlabIsExit4WithTheMinimum) {
  const CliResult r = run(concat(concat({"extract"}, layout), {"--iso", "128", "-o", "x.ply", "--memory-limit", "2M"}));
  EXPECT_EQ(r.status, 4);
  EXPECT_TRUE(std::regex_search(
      r.err, std::regex(R"(^saddle: error: vol\.raw: a memory limit of 2\.0 MiB cannot hold one slab of this 120 x 100 x 60 uint8 volume: at least [0-9.]+ MiB \([0-9]+ bytes\) is needed \(hint: give --memory-limit [0-9]+M or more\)\n$)")))
      << r.err;
  EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
  // It suggests 4 to 5 MiB above the minimum (docs/cli.md), and that limit works in another launch.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, std::regex(R"(at least [0-9.]+ MiB \(([0-9]+) bytes\))"))) << r.err;
  const std::uint64_t minimum = std::stoull(m[1].str());
  EXPECT_GE(suggested_limit(r), minimum + (std::uint64_t{4} << 20)) << r.err;
  EXPECT_LT(suggested_limit(r), minimum + (std::uint64_t{5} << 20)) << r.err;
  const std::string suggested = std::to_string(suggested_limit(r));
  EXPECT_EQ(run(concat(concat({"extract"}, layout), {"--iso", "128", "-o", "x.ply", "--memory-limit", suggested})).status, 0);
}

TEST_F(CliStream, WholeMeshOptionsAreRefusedBeforeReading) {
  const struct {
    std::vector<std::string> flags;
    std::string named;
  } cases[] = {{{"--closed"}, "--closed"},
               {{"--smooth", "2"}, "--smooth"},
               {{"--interpolant", "smoothstep"}, "--interpolant"},
               {{"--largest", "1"}, "component filters"},
               {{"--components"}, "--components"},
               {{"--verify"}, "--verify"}};
  for (const auto& c : cases) {
    const CliResult r =
        run(concat(concat(concat({"extract"}, layout), {"--iso", "128", "-o", "x.ply", "--memory-limit", "1G"}), c.flags));
    EXPECT_EQ(r.status, 1) << c.named;
    EXPECT_EQ(r.err, "saddle: error: --memory-limit: " + c.named +
                         " cannot be combined with extraction in slabs (hint: drop --memory-limit to extract in memory)\n");
  }
  const CliResult vtp = run(concat(concat({"extract"}, layout), {"--iso", "128", "-o", "x.vtp", "--memory-limit", "1G"}));
  EXPECT_EQ(vtp.status, 1);
  EXPECT_NE(vtp.err.find("VTP and GLB output cannot be combined with extraction in slabs"), std::string::npos) << vtp.err;
  const CliResult size = run(concat(concat({"extract"}, layout), {"--iso", "128", "--memory-limit", "lots"}));
  EXPECT_EQ(size.status, 1);
  EXPECT_NE(size.err.find("--memory-limit: 'lots' is not a memory size"), std::string::npos) << size.err;
  EXPECT_EQ(files(), std::vector<std::string>{"vol.raw"});
}

TEST_F(CliStream, AFormatThatCannotStreamIsBadInputNamingTheFile) {
  const std::string tiff = SADDLE_TEST_DATA "/real/skimage/multipage.tif";
  const CliResult r = run({"extract", tiff, "--iso", "1", "-o", "x.ply", "--memory-limit", "1G"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "saddle: error: " + tiff +
                       ": a TIFF file cannot be read a slab at a time (hint: read the volume whole, without a memory "
                       "limit, or convert it to raw or gzip NRRD)\n");
  EXPECT_TRUE(files() == std::vector<std::string>{"vol.raw"});
}

TEST_F(CliStream, AnOutputThatIsTheInputIsRefused) {
  write_gyroid(path("vol.ply"), 8, 8, 8);
  const std::string before = read_file(path("vol.ply"));
  const CliResult r =
      run({"extract", "vol.ply", "--dims", "8", "8", "8", "--type", "uint8", "--iso", "128", "-o", "vol.ply", "--memory-limit", "1G"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(read_file(path("vol.ply")), before);
}

// Without --memory-limit, a volume larger than the memory available is extracted in slabs,
// and stderr says so. SADDLE_AVAILABLE_MEMORY stands for a machine smaller than the volume.
TEST_F(CliStream, TooLittleAvailableMemoryChoosesSlabsAndSaysSo) {
  const auto args = concat(concat({"extract"}, layout), {"--iso", "128", "-o"});
  const CliResult a = run(concat(args, {"mem.ply"}));
  ASSERT_EQ(a.status, 0);
  EXPECT_EQ(a.err.find("slabs"), std::string::npos) << a.err;
  ::setenv("SADDLE_AVAILABLE_MEMORY", "200000000", 1);
  const CliResult roomy = run(concat(args, {"roomy.ply"}));
  ::setenv("SADDLE_AVAILABLE_MEMORY", "1000000", 1);
  const CliResult b = run(concat(args, {"slab.ply"}));
  ::unsetenv("SADDLE_AVAILABLE_MEMORY");
  EXPECT_EQ(roomy.err.find("slabs"), std::string::npos) << roomy.err;
  // 1 MB available cannot hold even one slab: the plan's exit 4, with the minimum.
  EXPECT_EQ(b.status, 4) << b.err;
  EXPECT_NE(b.err.find("saddle: note: vol.raw needs about 1.7 MiB in memory but 976.6 KiB is available: extracting "
                       "in slabs under a memory limit of 732.4 KiB (choose one with --memory-limit)"),
            std::string::npos)
      << b.err;
}

// An interrupted streaming run removes its spools and its output's temporary file, as an
// in-memory one removes the latter.
TEST_F(CliStream, SignalWhileStreamingRemovesEverySpool) {
  std::mt19937 random(3);
  std::string noise(128 * 128 * 128, '\0');
  for (char& c : noise) c = static_cast<char>(random() & 0xff);
  write_file(path("noise.raw"), noise);
  std::vector<std::string> strings{SADDLE_CLI_PATH, "extract", "noise.raw", "--dims", "128", "128", "128", "--type",
                                   "uint8", "--iso", "127.5", "-q", "-o", "out.ply", "--memory-limit", "200M"};
  std::vector<char*> argv;
  for (std::string& a : strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, path("err.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addchdir_np(&actions, dir_.c_str());
  pid_t pid = -1;
  ASSERT_EQ(::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // The spools are created before the first slab is read.
  bool spooling = false;
  for (int n = 0; n < 2000 && !spooling; ++n) {
    for (const std::string& f : files()) spooling = spooling || f.rfind(".out.ply.tmp-", 0) == 0;
    if (!spooling) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_TRUE(spooling);
  ::kill(pid, SIGINT);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << read_file(path("err.txt"));
  EXPECT_EQ(read_file(path("err.txt")), "saddle: interrupted by SIGINT; unfinished output files were removed\n");
  EXPECT_EQ(files(), (std::vector<std::string>{"err.txt", "noise.raw", "vol.raw"}));
}

}  // namespace
}  // namespace saddle::test

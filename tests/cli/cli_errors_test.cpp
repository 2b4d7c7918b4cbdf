// Every failure is one documented exit status and one line naming the file (docs/cli.md, "Exit
// status"): memory that runs out in a worker, mesh paths that are not files, messages that
// quote hostile names.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};

// Runs the program in `cwd` with its address space limited to `limit_bytes` (RLIMIT_AS, what
// `ulimit -v` sets), so that allocations and thread stacks fail as on a small machine.
CliResult run_limited(const std::vector<std::string>& args, const fs::path& cwd, std::uint64_t limit_bytes) {
  CliResult result;
  const fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  std::vector<std::string> argv_strings{SADDLE_CLI_PATH};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const rlimit limit{limit_bytes, limit_bytes};
    const int in_fd = ::open("/dev/null", O_RDONLY);
    const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in_fd < 0 || out_fd < 0 || err_fd < 0 || ::dup2(in_fd, 0) < 0 || ::dup2(out_fd, 1) < 0 ||
        ::dup2(err_fd, 2) < 0 || ::chdir(cwd.c_str()) != 0 || ::setrlimit(RLIMIT_AS, &limit) != 0) {
      ::_exit(120);
    }
    ::execv(argv[0], argv.data());
    ::_exit(121);
  }
  if (pid < 0) {
    ADD_FAILURE() << "fork failed";
    return result;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  int status = 0;
  for (;;) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "saddle did not finish within the timeout";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = read_file(out);
  result.err = read_file(err);
  fs::remove(out);
  fs::remove(err);
  return result;
}

class CliErrors : public CliTest {
 protected:
  // A 96^3 uint8 volume of pseudo-random noise: its isosurface at 127.5 has millions of
  // triangles, so checking it needs far more memory than reading it.
  void write_noise(const std::string& name) const {
    std::string bytes(96 * 96 * 96, '\0');
    std::uint32_t state = 12345;
    for (char& b : bytes) {
      state = state * 1664525u + 1013904223u;
      b = static_cast<char>(state >> 24);
    }
    write_file(path(name), bytes);
  }
  const std::vector<std::string> noise_layout{"--dims", "96", "96", "96", "--type", "uint8"};

  // The address space the program needs to start and read the noise volume: the limits below
  // are this plus a margin too small for the real work. 0 when it cannot run under a limit at
  // all (a sanitizer build reserves terabytes of shadow memory), and the test is skipped.
  std::uint64_t startup_bytes() const {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    return 0;
#else
    for (std::uint64_t limit = 32ull << 20; limit <= (1ull << 30); limit += 32ull << 20) {
      const CliResult r = run_limited(concat({"info", "noise.raw"}, noise_layout), dir_, limit);
      if (r.status == 0) return limit;
    }
    return 0;
#endif
  }
};

// ---- row: memory or threads that run out in a worker ----------------------------------------

// Whatever the limit, a run ends in success or in exit 4 with one line that names the file and
// the bytes wanted: never std::terminate (134), never "internal error" (5).
TEST_F(CliErrors, VerifyThatRunsOutOfMemoryExitsFourNamingTheMeshAndTheSize) {
  write_noise("noise.raw");
  const CliResult made = run(concat({"extract", "noise.raw", "--iso", "127.5", "-o", "n.ply", "-q"}, noise_layout));
  ASSERT_EQ(made.status, 0) << made.err;
  const std::uint64_t base = startup_bytes();
  if (base == 0) GTEST_SKIP() << "the program cannot run under an address-space limit (sanitizer build?)";
  int out_of_memory = 0;
  for (std::uint64_t extra : {16ull << 20, 64ull << 20, 128ull << 20, 256ull << 20}) {
    const CliResult r =
        run_limited(concat({"verify", "noise.raw", "n.ply", "--iso", "127.5", "--threads", "4"}, noise_layout), dir_,
                    base + extra);
    ASSERT_TRUE(r.status == 0 || r.status == 1 || r.status == 4) << "limit " << base + extra << ": " << r.status
                                                                  << " " << r.err;
    if (r.status != 4) continue;
    ++out_of_memory;
    ASSERT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_TRUE(r.err.starts_with("saddle: error: n.ply: out of memory") ||
                r.err.starts_with("saddle: error: noise.raw: ")) << r.err;
    EXPECT_NE(r.err.find(" bytes"), std::string::npos) << r.err;
  }
  EXPECT_GT(out_of_memory, 0) << "no limit made verify run out of memory";
}

TEST_F(CliErrors, ExtractThatRunsOutOfMemoryExitsFourNamingTheVolumeAndTheSize) {
  write_noise("noise.raw");
  const std::uint64_t base = startup_bytes();
  if (base == 0) GTEST_SKIP() << "the program cannot run under an address-space limit (sanitizer build?)";
  int out_of_memory = 0;
  for (std::uint64_t extra : {8ull << 20, 32ull << 20, 64ull << 20, 128ull << 20}) {
    const CliResult r = run_limited(
        concat({"extract", "noise.raw", "--iso", "127.5", "-o", "n.ply", "-q", "--normals"}, noise_layout), dir_,
        base + extra);
    ASSERT_TRUE(r.status == 0 || r.status == 4) << "limit " << base + extra << ": " << r.status << " " << r.err;
    if (r.status != 4) continue;
    ++out_of_memory;
    ASSERT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_TRUE(r.err.starts_with("saddle: error: noise.raw: ")) << r.err;
    EXPECT_NE(r.err.find("out of memory"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" bytes"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("n.ply"))) << "a failed extraction leaves no mesh";
  }
  EXPECT_GT(out_of_memory, 0) << "no limit made extract run out of memory";
}

// docs/cli.md: a mesh written before `--verify` fails is kept, complete.
TEST_F(CliErrors, ExtractVerifyThatRunsOutOfMemoryWhileCheckingKeepsTheWrittenMesh) {
  write_noise("noise.raw");
  const std::uint64_t base = startup_bytes();
  if (base == 0) GTEST_SKIP() << "the program cannot run under an address-space limit (sanitizer build?)";
  int while_checking = 0;
  // Extraction needs about 100 MB here and checking about 350 MB: the middle rungs fail while
  // checking on any machine whose startup needs less than the measured base.
  for (std::uint64_t extra : {96ull << 20, 160ull << 20, 224ull << 20, 288ull << 20}) {
    fs::remove(path("n.ply"));
    const CliResult r = run_limited(
        concat({"extract", "noise.raw", "--iso", "127.5", "-o", "n.ply", "-q", "--verify"}, noise_layout), dir_,
        base + extra);
    ASSERT_TRUE(r.status == 0 || r.status == 4) << "limit " << base + extra << ": " << r.status << " " << r.err;
    if (r.status != 4 || r.err.find("out of memory while checking") == std::string::npos) continue;
    ++while_checking;
    EXPECT_TRUE(r.err.starts_with("saddle: error: noise.raw: out of memory while checking a mesh of ")) << r.err;
    EXPECT_GT(read_ply_header(path("n.ply")).faces, 1000000u) << "the mesh was written whole before the check";
  }
  EXPECT_GT(while_checking, 0) << "no limit let extraction finish and verification run out of memory";
}

// docs/cli.md: a thread that cannot be created is not an error; the work runs on the threads
// that exist and the report is the one every thread count gives.
TEST_F(CliErrors, VerifyWithMoreThreadsThanTheSystemAllowsStillGivesTheReport) {
  write_noise("noise.raw");  // for startup_bytes()
  const CliResult made = run(concat({"extract", kBucky, "--iso", "127.5", "-o", "b.ply", "-q"}, kBuckyLayout));
  ASSERT_EQ(made.status, 0) << made.err;
  const CliResult one = run(concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--threads", "1"}, kBuckyLayout));
  ASSERT_EQ(one.status, 0) << one.err;
  // 64 threads need 512 MB of stacks (8 MB each): far beyond the limit, so most cannot be
  // created, while the few that can keep the test light on a shared machine.
  const std::uint64_t base = startup_bytes();
  if (base == 0) GTEST_SKIP() << "the program cannot run under an address-space limit (sanitizer build?)";
  const CliResult many = run_limited(
      concat({"verify", kBucky, "b.ply", "--iso", "127.5", "--threads", "64"}, kBuckyLayout), dir_, base + (64ull << 20));
  EXPECT_EQ(many.status, 0) << many.err;
  const auto without_time = [](const std::string& report) {
    std::string kept;
    for (const std::string& line : lines(report)) {
      if (line.find("seconds") == std::string::npos && line.find(" s)") == std::string::npos) kept += line + "\n";
    }
    return kept;
  };
  EXPECT_EQ(without_time(many.out), without_time(one.out));
}

// ---- row: verify on something that is not a mesh file ---------------------------------------

TEST_F(CliErrors, VerifyRefusesADeviceAsTheMesh) {
  const CliResult r = run(concat({"verify", kBucky, "/dev/zero", "--iso", "127.5"}, kBuckyLayout));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: /dev/zero: not a regular file (hint: give a mesh file, not a device or a pipe)\n");
}

TEST_F(CliErrors, VerifyRefusesAFifoAsTheMeshWithoutWaitingForAWriter) {
  ASSERT_EQ(::mkfifo(path("mesh.ply").c_str(), 0600), 0);
  const CliResult r = run(concat({"verify", kBucky, "mesh.ply", "--iso", "127.5"}, kBuckyLayout));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: mesh.ply: not a regular file (hint: give a mesh file, not a device or a pipe)\n");
}

// ---- row: every message names the file, in words that say what happened ----------------------

const std::string kTriangle =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST_F(CliErrors, NanInVerifysVolumeNamesTheVolumeFile) {
  std::string samples(64 * sizeof(float), '\0');
  const float nan = std::nanf("");
  std::memcpy(samples.data() + 21 * sizeof(float), &nan, sizeof nan);
  write_file(path("nan.raw"), samples);
  write_file(path("t.ply"), kTriangle + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const CliResult r = run({"verify", "nan.raw", "t.ply", "--iso", "0.5", "--dims", "4", "4", "4", "--type", "float32"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err,
            "saddle: error: nan.raw: sample 21 at index (i=1, j=1, k=1) is NaN; isosurfaces need finite samples "
            "(hint: replace non-finite values (e.g. with the background value) before extracting)\n");
}

TEST_F(CliErrors, NonFiniteMeshVertexNamesTheMeshFile) {
  write_file(path("inf.ply"), kTriangle + "0 0 0\ninf 0 0\n0 1 0\n3 0 1 2\n");
  const CliResult r = run(concat({"verify", kBucky, "inf.ply", "--iso", "127.5"}, kBuckyLayout));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: inf.ply: vertex 1 has a non-finite coordinate (hint: remove NaN/Inf vertices "
                   "before verifying)\n");
}

TEST_F(CliErrors, ControlCharactersInAFileNameAreEscaped) {
  const CliResult r = run({"info", "scan\x1b[2J\x07.nrrd"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: scan\\x1b[2J\\x07.nrrd: volume file does not exist\n");
}

// The data file a header names is a header value too: escaped and cut in the message.
TEST_F(CliErrors, ALongHeaderValueWithEscapesIsEscapedAndCut) {
  std::string name(4096, 'A');
  for (std::size_t i = 0; i < name.size(); i += 64) name[i] = '\x1b';
  write_file(path("long.nhdr"), "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: " + name +
                                    "\n");
  const CliResult r = run({"info", "long.nhdr"});
  EXPECT_EQ(r.status, 2) << r.err;
  std::string shown;  // the first 200 bytes of the name, escaped
  for (std::size_t i = 0; i < 200; ++i) shown += i % 64 == 0 ? "\\x1b" : "A";
  EXPECT_EQ(r.err, "saddle: error: long.nhdr: cannot open the data file '" + shown + "...': File name too long\n");
}

TEST_F(CliErrors, AVtkFileCutInsideItsHeaderSaysTruncated) {
  write_file(path("cut.vtk"), "# vtk DataFile Version 3.0\ncut\nBINARY\nDATASET STRUCTURED_PO");
  const CliResult r = run({"info", "cut.vtk"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err,
            "saddle: error: cut.vtk: truncated: the file ends in the middle of header line 4 ('DATASET "
            "STRUCTURED_PO') (hint: the file is incomplete; copy or download it again)\n");
}

TEST_F(CliErrors, CorruptGzipInNiftiSaysCorruptCompressedData) {
  const std::string file = SADDLE_TEST_DATA "/volumes/nifti/corrupt.nii.gz";
  const CliResult r = run({"info", file});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: " + file +
                       ": corrupt compressed data in the sample data near byte 122 of the file: invalid distance too "
                       "far back\n");
}

TEST_F(CliErrors, OutOfRangeDimsReportTheValueGiven) {
  write_file(path("v.raw"), std::string(8, '\0'));
  const CliResult r = run({"info", "v.raw", "--dims", "99999999999999999999", "2", "2", "--type", "uint8"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.err,
            "saddle: error: --dims: 99999999999999999999 is not a whole number from 2 to 9223372036854775807 "
            "(hint: see 'saddle info --help')\n");
}

TEST_F(CliErrors, ASymlinkLoopIsCalledOne) {
  fs::create_symlink("loop.nrrd", path("loop.nrrd"));
  CliResult r = run({"info", "loop.nrrd"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: loop.nrrd: volume file is a symbolic link loop (a link that leads back to "
                   "itself)\n");
  fs::create_symlink("loop.ply", path("loop.ply"));
  r = run(concat({"verify", kBucky, "loop.ply", "--iso", "127.5"}, kBuckyLayout));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.err, "saddle: error: loop.ply: cannot open: a symbolic link loop (a link that leads back to itself) "
                   "(hint: point the link at a file)\n");
}

TEST_F(CliErrors, AnUnknownCommandIsNamedWithTheOnesThatExist) {
  const CliResult r = run({"extarct", "v.raw"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.err, "saddle: error: unknown command 'extarct' (hint: the commands are extract, info and verify; see "
                   "'saddle --help')\n");
}

}  // namespace
}  // namespace saddle::test

// saddle extract -o - --format F: every mesh format goes to standard output byte for byte as it
// would go to a file, with nothing else on stdout; VTP and GLB pass their specification
// checkers there too; a binary format is refused on a terminal; a reader that closes the pipe
// ends saddle by SIGPIPE, or, with SIGPIPE ignored, gives exit 3 and one line. saddle verify
// checks the VTP and GLB files it wrote.
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"
#include "io/mesh_export_checks.hpp"

extern char** environ;

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kBucky128{kBucky, "--dims", "32", "32", "32", "--type", "uint8", "--iso", "128"};

using CliMeshStdout = CliTest;

// Every format with everything it can store.
struct Case {
  std::string format;
  std::vector<std::string> flags;
};
const std::vector<Case> kCases{
    {"ply", {"--normals", "--values"}}, {"ply", {"--normals", "--values", "--ascii"}},
    {"obj", {"--normals"}},             {"stl", {}},
    {"off", {}},                        {"vtp", {"--normals", "--values"}},
    {"glb", {"--normals", "--values"}},
};

TEST_F(CliMeshStdout, EveryFormatOnStdoutIsByteForByteTheFileAndNothingElse) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.format + (c.flags.size() > 2 ? " --ascii" : ""));
    const std::string file = "m." + c.format;
    // Not quiet: the summary line must go to stderr, never into the mesh.
    const CliResult to_file = run(concat(concat({"extract", "-o", file}, kBucky128), c.flags));
    ASSERT_EQ(to_file.status, 0) << to_file.err;
    const CliResult to_stdout = run(concat(concat({"extract", "-o", "-", "--format", c.format}, kBucky128), c.flags));
    ASSERT_EQ(to_stdout.status, 0) << to_stdout.err;
    EXPECT_EQ(to_stdout.out, read_file(path(file)));
    EXPECT_NE(to_stdout.err.find(" triangles in "), std::string::npos) << to_stdout.err;
    EXPECT_NE(to_stdout.err.find("-> -\n"), std::string::npos) << to_stdout.err;
    fs::remove(path(file));
    EXPECT_TRUE(files().empty()) << "writing to stdout leaves no file";
  }
}

TEST_F(CliMeshStdout, VtpAndGlbOnStdoutPassTheirCheckers) {
  const CliResult vtp = run(concat({"extract", "-q", "-o", "-", "--format", "vtp", "--normals"}, kBucky128));
  ASSERT_EQ(vtp.status, 0) << vtp.err;
  const ExportedMesh a = parse_vtp(vtp.out);
  const CliResult glb = run(concat({"extract", "-q", "-o", "-", "--format", "glb", "--normals"}, kBucky128));
  ASSERT_EQ(glb.status, 0) << glb.err;
  const ExportedMesh b = parse_glb(glb.out);
  ASSERT_GT(a.triangles.size(), 1000u);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.normals, b.normals) << "Bucky's gradient vanishes at no vertex";
}

TEST_F(CliMeshStdout, VtpAndGlbStoreNormalsAndValuesButRefuseAscii) {
  for (const char* format : {"vtp", "glb"}) {
    const CliResult r = run({"extract", "-q", "-o", std::string("m.") + format, "--ascii"});
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err, fmt::format("saddle: error: --ascii: .{} files are written in binary only (hint: write .ply "
                                 "with --ascii, or .obj or .off (always text), or drop --ascii)\n",
                                 format));
    EXPECT_TRUE(files().empty());
  }
  ASSERT_EQ(run(concat({"extract", "-q", "-o", "m.vtp", "--normals", "--values"}, kBucky128)).status, 0);
  ASSERT_EQ(run(concat({"extract", "-q", "-o", "m.glb", "--normals", "--values"}, kBucky128)).status, 0);
  const ExportedMesh vtp = parse_vtp(read_file(path("m.vtp")));
  const ExportedMesh glb = parse_glb(read_file(path("m.glb")));
  EXPECT_EQ(vtp.normals.size(), vtp.positions.size());
  EXPECT_EQ(vtp.values.size(), vtp.positions.size());
  EXPECT_EQ(glb.values, vtp.values);
  for (float v : vtp.values) {
    EXPECT_NEAR(v, 128.0f, 1.0f) << "a vertex's value is the threshold up to edge clamping";
  }
}

TEST_F(CliMeshStdout, FormatNamesAndExtensionsIncludeVtpAndGlb) {
  ASSERT_EQ(run(concat({"extract", "-q", "-o", "mesh.dat", "--format", "glb"}, kBucky128)).status, 0);
  EXPECT_EQ(read_file(path("mesh.dat")).substr(0, 4), "glTF");
  const CliResult unknown = run({"extract", "-q", "-o", "mesh.gltf"});
  EXPECT_EQ(unknown.status, 1);
  EXPECT_EQ(unknown.err,
            "saddle: error: mesh.gltf: cannot tell the mesh format from the file name (hint: end it in .ply, .obj, "
            ".stl, .off, .vtp or .glb, or give --format)\n");
}

TEST_F(CliMeshStdout, VerifyChecksTheVtpAndGlbItWrote) {
  for (const char* name : {"m.vtp", "m.glb"}) {
    ASSERT_EQ(run(concat({"extract", "-q", "-o", name, "--normals"}, kBucky128)).status, 0);
    const CliResult r = run(concat(concat({"verify"}, kBucky128), {name}));
    EXPECT_EQ(r.status, 0) << name << ": " << r.err << r.out;
    EXPECT_NE(r.out.find("PASS"), std::string::npos) << r.out;
  }
}

// ---- a closed pipe ------------------------------------------------------------------------

// Runs saddle with stdout the write end of a pipe whose read end is already closed, stderr a
// file, and SIGPIPE either ignored (inherited, as from a shell that ignores it) or default.
int run_into_closed_pipe(const std::vector<std::string>& args, const fs::path& cwd, const fs::path& err,
                         bool ignore_sigpipe) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  ::close(fds[0]);
  std::vector<std::string> strings{SADDLE_CLI_PATH};
  strings.insert(strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t pipe_signal;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  struct sigaction old {};
  if (ignore_sigpipe) {
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    ::sigaction(SIGPIPE, &ignore, &old);  // an ignored signal stays ignored across exec
  } else {
    posix_spawnattr_setsigdefault(&attributes, &pipe_signal);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
  }
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, argv[0], &actions, &attributes, argv.data(), environ);
  if (ignore_sigpipe) ::sigaction(SIGPIPE, &old, nullptr);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  ::close(fds[1]);
  if (rc != 0) return -1;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST_F(CliMeshStdout, ClosedPipeEndsSaddleBySigpipeLikeAnyFilter) {
  for (const char* format : {"ply", "glb"}) {
    EXPECT_EQ(run_into_closed_pipe({"extract", "-q", "-o", "-", "--format", format}, dir_, path("err.txt"), false),
              128 + SIGPIPE);
    EXPECT_EQ(read_file(path("err.txt")), "");
  }
}

TEST_F(CliMeshStdout, ClosedPipeWithSigpipeIgnoredIsExitThreeWithOneLine) {
  for (const char* format : {"ply", "obj", "stl", "off", "vtp", "glb"}) {
    SCOPED_TRACE(format);
    EXPECT_EQ(run_into_closed_pipe({"extract", "-o", "-", "--format", format}, dir_, path("err.txt"), true), 3);
    EXPECT_EQ(read_file(path("err.txt")),
              "saddle: error: standard output: writing failed after 0 bytes: Broken pipe (hint: the program "
              "reading standard output stopped before the end)\n");
  }
  EXPECT_EQ(files(), std::vector<std::string>{"err.txt"});
}

// ---- a terminal ---------------------------------------------------------------------------

PtyResult run_with_terminal_stdout(const std::vector<std::string>& args, const fs::path& cwd) {
  return run_on_pty(args, cwd, /*stderr_to_file=*/true);
}

TEST_F(CliMeshStdout, BinaryFormatToATerminalIsRefusedBeforeReading) {
  for (const char* format : {"ply", "stl", "vtp", "glb"}) {
    SCOPED_TRACE(format);
    // A missing input would be exit 2: the refusal comes first.
    const PtyResult r = run_with_terminal_stdout({"extract", "missing.nrrd", "--iso", "1", "-o", "-", "--format", format},
                                              dir_);
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.terminal, "");
    EXPECT_EQ(r.err, fmt::format("saddle: error: -o -: standard output is a terminal and {} output is binary; "
                                 "nothing was written (hint: redirect it to a file (> mesh) or a pipe, or choose "
                                 "text: --format obj, off, or ply with --ascii)\n",
                                 format));
  }
}

TEST_F(CliMeshStdout, TextFormatToATerminalIsWritten) {
  for (const std::vector<std::string>& format :
       {std::vector<std::string>{"obj"}, {"off"}, {"ply", "--ascii"}}) {
    const PtyResult r = run_with_terminal_stdout(concat(concat({"extract", "-q", "-o", "-", "--format"}, format), kBucky128),
                                              dir_);
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
    EXPECT_GT(r.terminal.size(), 10000u) << format[0];
  }
}

TEST_F(CliMeshStdout, ClosedStdoutIsRefusedBeforeReadingForEveryFormat) {
  for (const char* format : {"vtp", "glb"}) {
    const fs::path err = path("err.txt");
    const std::string command = fmt::format("'{}' extract missing.nrrd --iso 1 -o - --format {} >&- 2>'{}'",
                                            SADDLE_CLI_PATH, format, err.string());
    const int status = std::system(("cd '" + dir_.string() + "' && " + command).c_str());
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 3);
    EXPECT_EQ(read_file(err),
              "saddle: error: standard output: it is closed (hint: redirect it to a file, e.g. > out.txt)\n");
  }
}

}  // namespace
}  // namespace saddle::test

// The standard streams and signals: a failed write to stdout is exit 3 with a message, a closed
// or full stderr changes no exit status, and SIGINT/SIGTERM/SIGHUP while a mesh is being
// written remove the temporary file and exit 128 + the signal number with one line.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <poll.h>
#include <sys/inotify.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

extern char** environ;

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";

// Where a child's stdout or stderr goes: a file opened with `flags`, or closed (empty path).
struct Stream {
  std::string path;
  int flags = O_WRONLY;
};

// Starts saddle with stdin from /dev/null and the given stdout and stderr; returns its pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& cwd, const Stream& out,
            const Stream& err) {
  std::vector<std::string> strings{SADDLE_CLI_PATH};
  strings.insert(strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : strings) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  for (const auto& [fd, stream] : {std::pair{STDOUT_FILENO, out}, std::pair{STDERR_FILENO, err}}) {
    if (stream.path.empty()) {
      posix_spawn_file_actions_addclose(&actions, fd);
    } else {
      posix_spawn_file_actions_addopen(&actions, fd, stream.path.c_str(), stream.flags, 0644);
    }
  }
  posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "cannot start " << SADDLE_CLI_PATH;
  return rc == 0 ? pid : -1;
}

int wait_status(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

int run_with(const std::vector<std::string>& args, const fs::path& cwd, const Stream& out,
             const Stream& err) {
  const pid_t pid = spawn(args, cwd, out, err);
  return pid < 0 ? -1 : wait_status(pid);
}

Stream file(const fs::path& p) { return {p.string(), O_WRONLY | O_CREAT | O_TRUNC}; }

using CliStreams = CliTest;

TEST_F(CliStreams, InfoIntoAFullDeviceIsAnOutputFailureWithAMessage) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const int status = run_with({"info", kBucky, "--dims", "32", "32", "32", "--type", "uint8"},
                              dir_, {"/dev/full"}, file(path("err.txt")));
  EXPECT_EQ(status, 3);
  EXPECT_EQ(read_file(path("err.txt")),
            "saddle: error: standard output: writing failed: No space left on device (hint: "
            "check the disk space of the file it is redirected to)\n");
}

TEST_F(CliStreams, InfoJsonIntoAFullDeviceIsAnOutputFailure) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  EXPECT_EQ(run_with({"info", kBucky, "--dims", "32", "32", "32", "--type", "uint8", "--json"},
                     dir_, {"/dev/full"}, file(path("err.txt"))),
            3);
  EXPECT_EQ(lines(read_file(path("err.txt"))).size(), 1u);
}

TEST_F(CliStreams, MeshToAFullStdoutIsAnOutputFailure) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  EXPECT_EQ(run_with({"extract", "-q", "-o", "-", "--format", "ply"}, dir_, {"/dev/full"},
                     file(path("err.txt"))),
            3);
  EXPECT_TRUE(read_file(path("err.txt")).rfind("saddle: error: standard output: ", 0) == 0)
      << read_file(path("err.txt"));
}

TEST_F(CliStreams, HelpIntoAFullDeviceIsAnOutputFailure) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  EXPECT_EQ(run_with({"--help"}, dir_, {"/dev/full"}, file(path("err.txt"))), 3);
  EXPECT_EQ(read_file(path("err.txt")), "saddle: error: standard output: writing failed\n");
}

TEST_F(CliStreams, ClosedStdoutIsAnOutputFailureForResults) {
  EXPECT_EQ(run_with({"info", kBucky, "--dims", "32", "32", "32", "--type", "uint8"}, dir_, {},
                     file(path("err.txt"))),
            3);
  EXPECT_EQ(read_file(path("err.txt")),
            "saddle: error: standard output: it is closed (hint: redirect it to a file, e.g. > "
            "out.txt)\n");
}

TEST_F(CliStreams, MissingInputWithStderrClosedStillExitsTwo) {
  EXPECT_EQ(run_with({"info", "missing.nrrd"}, dir_, file(path("out.txt")), {}), 2);
  EXPECT_EQ(run_with({"extract", "missing.nrrd", "--iso", "1"}, dir_, file(path("out.txt")), {}),
            2);
  EXPECT_EQ(run_with({"verify", "missing.nrrd", "m.ply", "--iso", "1"}, dir_,
                     file(path("out.txt")), {}),
            2);
  EXPECT_EQ(run_with({"extract", "--no-such-flag"}, dir_, file(path("out.txt")), {}), 1);
}

TEST_F(CliStreams, MissingInputWithStderrFullStillExitsTwo) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  EXPECT_EQ(run_with({"info", "missing.nrrd"}, dir_, file(path("out.txt")), {"/dev/full"}), 2);
}

TEST_F(CliStreams, ExtractWithStderrClosedWritesItsMeshAndSucceeds) {
  // The summary line goes nowhere; the mesh must still be written, and nothing else may be
  // written into it (a file opened as descriptor 2 would receive the messages).
  EXPECT_EQ(run_with({"extract", "-o", "m.ply"}, dir_, file(path("out.txt")), {}), 0);
  EXPECT_GT(read_ply_header(path("m.ply")).faces, 0u);
  EXPECT_EQ(read_file(path("out.txt")), "");
}

// ---- signals --------------------------------------------------------------------------------

// A 96^3 noise volume: its mesh has about a million triangles, tens of MB, so that writing it
// takes long enough for a signal to arrive in the middle.
void write_noise_volume(const fs::path& p) {
  std::mt19937 random(7);
  std::string bytes(96 * 96 * 96, '\0');
  for (char& c : bytes) c = static_cast<char>(random() & 0xff);
  write_file(p, bytes);
}

struct SignalCase {
  int signal_number;
  const char* name;
};

class CliSignals : public CliTest, public ::testing::WithParamInterface<SignalCase> {};

// Starts extracting the noise volume into out.ply and sends `signal_number` the moment the
// temporary file appears (writing has begun); returns the exit status.
int signal_while_writing(const fs::path& dir, int signal_number) {
  write_noise_volume(dir / "noise.raw");
  const int watch = ::inotify_init1(IN_CLOEXEC);
  EXPECT_GE(watch, 0);
  EXPECT_GE(::inotify_add_watch(watch, dir.c_str(), IN_CREATE), 0);
  const pid_t pid = spawn({"extract", "noise.raw", "--dims", "96", "96", "96", "--type",
                           "uint8", "--iso", "127.5", "-q", "-o", "out.ply"},
                          dir, {"/dev/null"}, file(dir / "err.txt"));
  if (pid <= 0 || watch < 0) return -1;
  bool started = false;
  alignas(inotify_event) char buffer[4096];
  // Waits for the temporary file, but not for ever: a child that ends before writing (a
  // crash, an error) is reported with its status instead of hanging the suite.
  while (!started) {
    pollfd ready{watch, POLLIN, 0};
    if (::poll(&ready, 1, 200) > 0) {
      const ssize_t n = ::read(watch, buffer, sizeof buffer);
      if (n <= 0) break;
      for (ssize_t at = 0; at < n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(buffer + at);
        if (event->len > 0 && std::strncmp(event->name, ".out.ply.tmp-", 13) == 0) started = true;
        at += static_cast<ssize_t>(sizeof(inotify_event) + event->len);
      }
      continue;
    }
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      ::close(watch);
      ADD_FAILURE() << "the program ended before writing: "
                    << (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                          : "signal " + std::to_string(WTERMSIG(status)))
                    << "; stderr: " << read_file(dir / "err.txt");
      return -1;
    }
  }
  EXPECT_TRUE(started) << "no temporary file appeared";
  EXPECT_EQ(::kill(pid, signal_number), 0);
  const int status = wait_status(pid);
  ::close(watch);
  return status;
}

TEST_P(CliSignals, SignalWhileWritingRemovesTheTemporaryFileAndExits128PlusSignal) {
  const SignalCase c = GetParam();
  EXPECT_EQ(signal_while_writing(dir_, c.signal_number), 128 + c.signal_number);
  EXPECT_EQ(read_file(path("err.txt")),
            std::string("saddle: interrupted by ") + c.name +
                "; unfinished output files were removed\n");
  EXPECT_EQ(files(), (std::vector<std::string>{"err.txt", "noise.raw"}));
}

TEST_F(CliStreams, HangupIgnoredAtStartStaysIgnored) {
  // As under nohup: the child inherits SIGHUP ignored, and must finish its mesh.
  struct sigaction ignore {}, old {};
  ignore.sa_handler = SIG_IGN;
  ASSERT_EQ(::sigaction(SIGHUP, &ignore, &old), 0);
  const int status = signal_while_writing(dir_, SIGHUP);
  ::sigaction(SIGHUP, &old, nullptr);
  EXPECT_EQ(status, 0);
  EXPECT_EQ(read_file(path("err.txt")), "");
  EXPECT_GT(read_ply_header(path("out.ply")).faces, 100000u);
  EXPECT_EQ(files(), (std::vector<std::string>{"err.txt", "noise.raw", "out.ply"}));
}

INSTANTIATE_TEST_SUITE_P(EachSignal, CliSignals,
                         ::testing::Values(SignalCase{SIGINT, "SIGINT"},
                                           SignalCase{SIGTERM, "SIGTERM"},
                                           SignalCase{SIGHUP, "SIGHUP"}),
                         [](const auto& test) { return std::string(test.param.name); });

}  // namespace
}  // namespace saddle::test

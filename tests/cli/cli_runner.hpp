// Runs the built saddle program the way a user's shell would, and collects what it did.
#pragma once

#include <cstdint>
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sanitized.hpp"

namespace saddle::test {

struct CliResult {
  int status = -1;  // exit status; 128 + signal number when killed by a signal
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs SADDLE_CLI_PATH with `args` in `cwd`. stdin is a pipe that stays open and empty until the
// program exits, so a program that read stdin would hang and be killed after the timeout,
// failing the test instead of blocking it.
CliResult run_cli(const std::vector<std::string>& args, const std::filesystem::path& cwd);

// Runs SADDLE_CLI_PATH with `args` in `cwd` on a pseudo-terminal of 200 x 24 characters, with
// SADDLE_PROGRESS_DELAY=0 so that every progress phase draws. `terminal` is everything the
// terminal received: stdout, and stderr too unless `stderr_to_file`, when stderr goes to a file
// and comes back in `err`.
struct PtyResult {
  int status = -1;
  std::string terminal;
  std::string err;
};
PtyResult run_on_pty(const std::vector<std::string>& args, const std::filesystem::path& cwd,
                     bool stderr_to_file = false);

// A fresh directory per test, removed afterwards; every run happens inside it.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;

  CliResult run(const std::vector<std::string>& args) const { return run_cli(args, dir_); }
  std::filesystem::path path(const std::string& name) const { return dir_ / name; }
  // Names of the files in the test directory (to prove that nothing was left behind).
  std::vector<std::string> files() const;

  std::filesystem::path dir_;
};

struct PlyHeader {
  bool ascii = false;
  std::size_t vertices = 0;
  std::size_t faces = 0;
  std::vector<std::string> vertex_properties;
};
// Parses the header of a PLY file; fails the calling test on anything unexpected.
PlyHeader read_ply_header(const std::filesystem::path& path);

std::string read_file(const std::filesystem::path& path);
void write_file(const std::filesystem::path& path, const std::string& bytes);

// Lines of `text` without their terminators.
std::vector<std::string> lines(const std::string& text);

// The largest peak resident memory (ru_maxrss) of any child this process has waited for: the
// program's own peak, when a test ran only it.
std::uint64_t children_peak_rss();

// `a` followed by `b`: arguments built from shared pieces.
// The limit saddle's own exit-4 message ("give --memory-limit NM or more") suggests, in bytes;
// 0 when `r` has none.
inline std::uint64_t suggested_limit(const CliResult& r) {
  std::smatch m;
  if (!std::regex_search(r.err, m, std::regex(R"(give --memory-limit ([0-9]+)M or more)"))) return 0;
  return std::stoull(m[1].str()) << 20;
}

inline std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace saddle::test

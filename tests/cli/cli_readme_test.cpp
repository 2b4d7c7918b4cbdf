// The README's examples run as printed: every line of a ```sh block that starts with `saddle `
// is run, in order, in one scratch directory (later lines use earlier lines' outputs), with
// the shipped volumes of tests/data/ found where the README says they are. A line that names a
// placeholder (OUT_DIR) is skipped: the README marks it as one.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

using CliReadme = CliTest;

std::vector<std::string> readme_commands() {
  const std::string path = SADDLE_SOURCE_DIR "/README.md";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<std::string> commands;
  bool in_sh = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("```", 0) == 0) {
      in_sh = !in_sh && line == "```sh";
      continue;
    }
    if (in_sh && line.rfind("saddle ", 0) == 0) commands.push_back(line.substr(0, line.find(" #")));
  }
  return commands;
}

TEST_F(CliReadme, EveryExampleRunsOnTheShippedVolumes) {
  const std::vector<std::string> commands = readme_commands();
  ASSERT_GE(commands.size(), 6u) << "the README's examples were not found";
  int ran = 0;
  for (const std::string& command : commands) {
    if (command.find("OUT_DIR") != std::string::npos) continue;
    std::istringstream words(command);
    std::vector<std::string> args;
    for (std::string w; words >> w;) {
      if (w.rfind("tests/data/", 0) == 0) {
        EXPECT_TRUE(std::filesystem::exists(SADDLE_TEST_DATA + w.substr(10))) << w << " is not shipped";
        w = SADDLE_TEST_DATA + w.substr(10);
      }
      args.push_back(w);
    }
    args.erase(args.begin());  // "saddle"
    const CliResult r = run(args);
    EXPECT_EQ(r.status, 0) << command << "\n" << r.err;
    ++ran;
  }
  EXPECT_EQ(ran, static_cast<int>(commands.size()) - 1) << "only the OUT_DIR example is skipped";
  for (const char* out : {"skull.ply", "bucky.obj", "brain-iso40.ply", "brain-iso100.ply"})
    EXPECT_TRUE(std::filesystem::exists(path(out))) << out << " was not written";
}

}  // namespace
}  // namespace saddle::test

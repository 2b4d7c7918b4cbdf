// Shared by the CLI tests of a mesh spilled by `saddle verify`: the spill goes to the test's own
// $TMPDIR, forced (SADDLE_VERIFY_SPILL) for every format that spills, for the test's lifetime.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "cli/cli_runner.hpp"

namespace saddle::test {

class SpillingCliTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    std::filesystem::create_directories(path("tmp"));
    ::setenv("TMPDIR", path("tmp").c_str(), 1);
    ::setenv("SADDLE_VERIFY_SPILL", "1", 1);
  }
  void TearDown() override {
    ::unsetenv("SADDLE_VERIFY_SPILL");
    ::unsetenv("TMPDIR");
    CliTest::TearDown();
  }
  bool tmp_empty() const { return std::filesystem::is_empty(path("tmp")); }
  // The note verify prints when it spills `mesh`.
  std::string note(const std::string& mesh, std::size_t vertices, std::size_t faces) const {
    return "saddle: note: " + mesh + ": the mesh (" + std::to_string(vertices) + " vertices, " +
           std::to_string(faces) + " faces) is spilled to a temporary file in " + path("tmp").string() +
           " while it is checked, not held in memory\n";
  }
};

}  // namespace saddle::test

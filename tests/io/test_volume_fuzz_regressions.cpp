// Inputs the fuzzers (fuzz/fuzz_volume_*.cpp) found or that stress the same paths, kept as
// regression fixtures: each must be refused with one saddle::Error (bad_input or too_large),
// never a crash, a hang or another exception type. The file name's extension picks the reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

TEST(VolumeFuzzRegressions, EveryFixtureFailsWithACleanError) {
  const std::filesystem::path dir = volume_fixture("fuzz");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() != ".md") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty()) << "no fixtures in " << dir;
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    try {
      read_volume(f);
      ADD_FAILURE() << "read succeeded";
    } catch (const Error& e) {
      EXPECT_TRUE(e.code() == ErrorCode::bad_input || e.code() == ErrorCode::too_large) << e.what();
      EXPECT_EQ(e.context(), f.string());
      EXPECT_FALSE(e.problem().empty());
    } catch (const std::exception& e) {
      ADD_FAILURE() << "non-saddle exception: " << e.what();
    }
  }
}

}  // namespace
}  // namespace saddle::test

// read_cell_cases fails loudly: a missing or empty fixture throws an error naming the file, so
// the tests that loop over its records can never pass by checking nothing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "verify/cell_cases.hpp"

namespace saddle::test {
namespace {

TEST(CellCases, MissingFileThrowsNamingIt) {
  const std::string path = SADDLE_TEST_DATA "/cases/no-such-degenerate.txt";
  try {
    read_cell_cases(path);
    ADD_FAILURE() << "no exception for " << path;
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "missing test fixture " + path);
  }
}

TEST(CellCases, FileWithoutRecordsThrowsNamingIt) {
  const auto path = std::filesystem::temp_directory_path() / ("saddle-empty-cases-" + std::to_string(::getpid()));
  std::ofstream(path) << "# no records\n";
  try {
    read_cell_cases(path.string());
    ADD_FAILURE() << "no exception for " << path;
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "test fixture " + path.string() + " holds no [cell] records");
  }
  std::filesystem::remove(path);
}

TEST(CellCases, ShippedFilesHoldEveryRecord) {
  EXPECT_EQ(read_cell_cases(SADDLE_TEST_DATA "/cases/cells.txt").size(), kCellsTxtRecords);
  EXPECT_EQ(read_cell_cases(SADDLE_TEST_DATA "/cases/degenerate.txt").size(), kDegenerateTxtRecords);
}

}  // namespace
}  // namespace saddle::test

// The cell-file parser fails loudly: a missing fixture, an empty one or a record without
// corner values throws an error naming the file, so a test can never pass by looping over
// nothing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "cells_file.hpp"

namespace saddle {
namespace {

// The message of the runtime_error that `f` throws (empty, and a test failure, if none).
template <class F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error thrown";
  return {};
}

std::filesystem::path scratch_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
  std::ofstream(path) << text;
  return path;
}

TEST(CellsFile, MissingFileThrowsNamingIt) {
  const std::string path = SADDLE_TEST_DATA "/cases/no-such-cells.txt";
  EXPECT_EQ(thrown_message([&] { testing::read_cells(path); }), "missing test fixture " + path);
}

TEST(CellsFile, FileWithoutRecordsThrowsNamingIt) {
  const auto path = scratch_file("saddle-empty-cells.txt", "# only a comment\n");
  EXPECT_EQ(thrown_message([&] { testing::read_cells(path.string()); }),
            "test fixture " + path.string() + " holds no [cell] records");
  std::filesystem::remove(path);
}

TEST(CellsFile, RecordWithoutValuesThrowsNamingFileAndRecord) {
  const auto path = scratch_file("saddle-novalues-cells.txt", "[lonely]\niso = 0\n");
  EXPECT_EQ(thrown_message([&] { testing::read_cells(path.string()); }),
            path.string() + ": record [lonely] has no corner values");
  std::filesystem::remove(path);
}

TEST(CellsFile, ShippedFilesHoldEveryRecordWithItsTruth) {
  const auto cells = testing::read_cells(SADDLE_TEST_DATA "/cases/cells.txt");
  ASSERT_EQ(cells.size(), testing::kCellsTxtRecords);
  for (const auto& c : cells) EXPECT_TRUE(c.c.has_value()) << c.name;
  EXPECT_EQ(testing::read_cells(SADDLE_TEST_DATA "/cases/degenerate.txt").size(), testing::kDegenerateTxtRecords);
}

}  // namespace
}  // namespace saddle

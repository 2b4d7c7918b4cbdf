// read_mesh reads regular files only: a FIFO could block forever and /dev/zero never ends.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace {

namespace fs = std::filesystem;

void expect_not_regular(const fs::path& path) {
  try {
    read_mesh(path);
    ADD_FAILURE() << "read_mesh(" << path << ") succeeded";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), path.string());
    EXPECT_EQ(e.problem(), "not a regular file");
  }
}

TEST(MeshReader, RefusesACharacterDevice) {
  expect_not_regular("/dev/zero");
  expect_not_regular("/dev/null");
}

TEST(MeshReader, RefusesAFifoWithoutWaitingForAWriter) {
  const fs::path dir = fs::temp_directory_path() / ("saddle_fifo_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path fifo = dir / "mesh.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_not_regular(fifo);  // opening it for reading alone would block without O_NONBLOCK
  fs::remove_all(dir);
}

TEST(MeshReader, NamesASymlinkLoop) {
  const fs::path dir = fs::temp_directory_path() / ("saddle_loop_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path loop = dir / "loop.ply";
  fs::create_symlink(loop, loop);
  try {
    read_mesh(loop);
    ADD_FAILURE() << "read_mesh succeeded";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.problem(), "cannot open: a symbolic link loop (a link that leads back to itself)");
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace saddle

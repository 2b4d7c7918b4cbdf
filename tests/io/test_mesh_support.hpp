// Helpers shared by the mesh I/O tests: a scratch directory per test, whole-file reads and
// writes, and the unit cube the fixtures in tests/data/meshes are built from.
#pragma once

#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/error.hpp"
#include "io/mesh_formats.hpp"
#include "saddle/mesh.hpp"

namespace saddle::test {

namespace fs = std::filesystem;

inline fs::path mesh_data(const std::string& name) {
  return fs::path(SADDLE_TEST_DATA) / "meshes" / name;
}

// A fresh, empty directory for the current test, removed when the test ends.
class ScratchDir {
 public:
  // `in_memory`: under /dev/shm where there is one, for tests that write thousands of small
  // files and should not wait on a shared disk.
  explicit ScratchDir(bool in_memory = false) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("saddle-mesh-") + (info ? info->test_suite_name() : "t") +
                       "-" + (info ? info->name() : "t") + "-" + std::to_string(::getpid());
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    const bool shm = in_memory && fs::is_directory("/dev/shm") && ::access("/dev/shm", W_OK) == 0;
    path_ = (shm ? fs::path("/dev/shm") : fs::temp_directory_path()) / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

  // Every entry of the directory, hidden ones included (temporary files start with '.').
  std::set<std::string> entries() const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) names.insert(e.path().filename().string());
    return names;
  }

 private:
  fs::path path_;
};

inline std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::uint32_t bits(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// The unit cube of make_fixtures.py: corners, quads (outward, counter-clockwise) and their
// triangles as the fixtures' writers fanned them.
inline const Buffer<Vec3f> kCubePositions{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                               {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
inline const std::vector<std::array<std::uint32_t, 4>> kCubeQuads{
    {0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
inline Buffer<Triangle> cube_triangles() {
  Buffer<Triangle> t;
  for (const auto& q : kCubeQuads) {
    t.push_back({q[0], q[1], q[2]});
    t.push_back({q[0], q[2], q[3]});
  }
  return t;
}

// The triangles of `mesh` as corner positions, so meshes with different vertex numbering
// (welded STL) compare equal when they describe the same surface in the same order.
inline std::vector<std::array<Vec3f, 3>> triangle_soup(const Mesh& mesh) {
  std::vector<std::array<Vec3f, 3>> soup;
  for (const Triangle& t : mesh.triangles) {
    soup.push_back({mesh.positions.at(t[0]), mesh.positions.at(t[1]), mesh.positions.at(t[2])});
  }
  return soup;
}

inline Mesh cube_mesh() {
  Mesh m;
  m.positions.assign(kCubePositions.begin(), kCubePositions.end());
  const auto t = cube_triangles();
  m.triangles.assign(t.begin(), t.end());
  return m;
}

// The chunk size of the mesh readers' file window for the scope of one read.
class ChunkSize {
 public:
  explicit ChunkSize(std::size_t bytes) : previous_(io::mesh_read_chunk_bytes()) { io::mesh_read_chunk_bytes() = bytes; }
  ~ChunkSize() { io::mesh_read_chunk_bytes() = previous_; }
  ChunkSize(const ChunkSize&) = delete;
  ChunkSize& operator=(const ChunkSize&) = delete;

 private:
  std::size_t previous_;
};

}  // namespace saddle::test

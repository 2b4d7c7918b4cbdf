// read_volume's and write_mesh's progress callbacks: called on the caller's thread with
// fractions that start at 0, never decrease, stay in [0, 1] and end with 1, for every volume
// encoding (raw, detached, multi-file, gzip, zlib, ASCII) and every mesh format.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace {

namespace fs = std::filesystem;

struct Recorder {
  std::vector<double> calls;
  std::thread::id caller = std::this_thread::get_id();
  bool other_thread = false;
  std::function<void(double)> callback() {
    return [this](double f) {
      if (std::this_thread::get_id() != caller) other_thread = true;
      calls.push_back(f);
    };
  }
  // Strictly inside (0, 1): the calls that show movement during the work.
  std::size_t intermediate() const {
    std::size_t n = 0;
    for (double f : calls) n += f > 0.0 && f < 1.0;
    return n;
  }
};

void expect_well_formed(const Recorder& r, const std::string& what) {
  ASSERT_GE(r.calls.size(), 2u) << what;
  EXPECT_EQ(r.calls.front(), 0.0) << what;
  EXPECT_EQ(r.calls.back(), 1.0) << what;
  EXPECT_FALSE(r.other_thread) << what;
  for (std::size_t i = 1; i < r.calls.size(); ++i) {
    EXPECT_GE(r.calls[i], r.calls[i - 1]) << what << " call " << i;
    EXPECT_LE(r.calls[i], 1.0) << what << " call " << i;
  }
}

class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("saddle-progress-{}-{}", ::getpid(),
                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

using ReadProgress = TempDir;

TEST_F(ReadProgress, EveryEncodingReportsFromZeroToOneMonotonically) {
  const std::string data = SADDLE_TEST_DATA "/real/";
  struct Case {
    std::string path;
    VolumeLayout layout;
  };
  VolumeLayout bucky;
  bucky.dims = Index3{32, 32, 32};
  bucky.type = ScalarType::u8;
  const std::vector<Case> cases = {
      {data + "bucky/Bucky.raw", bucky},                       // raw
      {data + "HeadMRVolume/HeadMRVolume.mhd", {}},            // detached data file
      {data + "frogtissue/frogtissue.mhd", {}},                // zlib
      {data + "avg152T1/avg152T1_RL_nifti.nii.gz", {}},        // gzip
      {data + "carotid/carotid.vtk", {}},                      // VTK legacy binary
      {data + "nucleon/nucleon.nrrd", {}},                     // NRRD
  };
  for (const Case& c : cases) {
    Recorder r;
    const Volume v = read_volume(c.path, c.layout, nullptr, r.callback());
    EXPECT_GT(v.sample_count(), 0u);
    expect_well_formed(r, c.path);
  }
}

TEST_F(ReadProgress, LargeRawFileReportsWhileReading) {
  // 20 MiB of float32: more than one 16 MiB read chunk.
  const Index3 dims{160, 160, 205};
  std::vector<float> samples(static_cast<std::size_t>(dims[0] * dims[1] * dims[2]), 1.5f);
  const fs::path file = dir_ / "big.raw";
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(samples.data()), static_cast<std::streamsize>(samples.size() * 4));
  VolumeLayout layout;
  layout.dims = dims;
  layout.type = ScalarType::f32;
  Recorder r;
  const Volume v = read_volume(file, layout, nullptr, r.callback());
  expect_well_formed(r, "big.raw");
  EXPECT_GE(r.intermediate(), 1u) << "the first 16 MiB chunk must be reported before the end";
  EXPECT_EQ(v.value(0), 1.5);
}

TEST_F(ReadProgress, AsciiSamplesReportWhileParsing) {
  const fs::path file = dir_ / "ascii.vtk";
  std::string text =
      "# vtk DataFile Version 3.0\nascii volume\nASCII\nDATASET STRUCTURED_POINTS\n"
      "DIMENSIONS 64 64 40\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 163840\n"
      "SCALARS s unsigned_char\nLOOKUP_TABLE default\n";
  for (int i = 0; i < 64 * 64 * 40; ++i) text += std::to_string(i % 200) + (i % 16 == 15 ? "\n" : " ");
  std::ofstream(file) << text;
  Recorder r;
  const Volume v = read_volume(file, {}, nullptr, r.callback());
  expect_well_formed(r, "ascii.vtk");
  EXPECT_GE(r.intermediate(), 1u);
  EXPECT_EQ(v.value(3), 3.0);
}

TEST_F(ReadProgress, AFailedReadEndsWithoutReportingOne) {
  const fs::path file = dir_ / "short.raw";
  std::ofstream(file, std::ios::binary) << std::string(100, 'x');
  VolumeLayout layout;
  layout.dims = Index3{10, 10, 10};
  layout.type = ScalarType::u8;
  Recorder r;
  EXPECT_THROW(read_volume(file, layout, nullptr, r.callback()), Error);
  for (double f : r.calls) EXPECT_LT(f, 1.0);
}

using WriteProgress = TempDir;

TEST_F(WriteProgress, EveryFormatReportsFromZeroToOneMonotonically) {
  // Large enough (several MiB in every format) that the writers flush more than once.
  const Volume volume = make_demo_volume(112);
  ExtractOptions options;
  options.normals = true;
  const Mesh with_normals = extract(volume, 0.0, options);
  options.values = true;
  const Mesh with_values = extract(volume, 0.0, options);
  struct Case {
    std::string name;
    const Mesh* mesh;
    bool ascii;
  };
  const std::vector<Case> cases = {{"m.ply", &with_values, false}, {"a.ply", &with_values, true},
                                   {"m.obj", &with_normals, false}, {"m.stl", &with_normals, false},
                                   {"m.off", &with_normals, false}};
  for (const Case& c : cases) {
    MeshWriteOptions write;
    write.ascii = c.ascii;
    Recorder r;
    write.progress = r.callback();
    Mesh plain = *c.mesh;
    if (c.name != "m.ply" && c.name != "a.ply") plain.values.clear();
    if (c.name == "m.stl" || c.name == "m.off") plain.normals.clear();
    write_mesh(plain, dir_ / c.name, write);
    expect_well_formed(r, c.name);
    EXPECT_GE(r.intermediate(), 1u) << c.name << ": " << fs::file_size(dir_ / c.name) << " bytes";
  }
}

}  // namespace
}  // namespace saddle

// saddle info and extract on the TIFF, HDF5, NIfTI-2/Analyze inputs and on standard input, as
// a user runs them: what `info --json` reports (dims, type, spacing, origin, direction, range,
// rescale), the HDF5 dataset listing, and pipes through a shell.
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

const std::string kData = SADDLE_TEST_DATA;
const std::string kBucky = kData + "/real/bucky/Bucky.raw";

nlohmann::json info_json(const CliResult& r) {
  EXPECT_EQ(r.status, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

using CliVolumeFormats = CliTest;

TEST_F(CliVolumeFormats, InfoJsonDescribesARealImageJTiff) {
  const auto j = info_json(run({"info", "--json", kData + "/real/skimage/_blobs_3d_fiji_skeleton.tif"}));
  EXPECT_EQ(j["format"], "tiff");
  EXPECT_EQ(j["dims"], nlohmann::json({32, 32, 30}));
  EXPECT_EQ(j["type"], "uint8");
  EXPECT_EQ(j["spacing"], nlohmann::json({1.0, 1.0, 1.0}));
  EXPECT_EQ(j["origin"], nlohmann::json({0.0, 0.0, 0.0}));
  EXPECT_EQ(j["direction"], nlohmann::json({1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}));
  EXPECT_EQ(j["min"], 0.0);
  EXPECT_EQ(j["max"], 255.0);
  EXPECT_TRUE(j["rescale"].is_null());
}

TEST_F(CliVolumeFormats, InfoJsonDescribesAnHdf5DatasetWithItsAttributes) {
  const auto j = info_json(run({"info", "--json", kData + "/volumes/hdf5/bucky.h5:/group/chunked_gzip"}));
  EXPECT_EQ(j["format"], "hdf5");
  EXPECT_EQ(j["dims"], nlohmann::json({32, 32, 32}));
  EXPECT_EQ(j["type"], "uint16");
  EXPECT_EQ(j["spacing"], nlohmann::json({0.5, 0.75, 1.25}));
  EXPECT_EQ(j["origin"], nlohmann::json({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["max"], 65535.0);
}

TEST_F(CliVolumeFormats, InfoListsTheDatasetsOfAnHdf5File) {
  const CliResult text = run({"info", kData + "/volumes/hdf5/single.h5"});
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("3D datasets: 1 (of 2 datasets; read one as FILE:/path)"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("  /only  shape 42 x 62 x 48 (z y x)  float64"), std::string::npos) << text.out;
  const auto j = info_json(run({"info", "--json", kData + "/volumes/hdf5/single.h5"}));
  ASSERT_EQ(j["datasets"].size(), 2u);
  EXPECT_EQ(j["datasets"][1]["path"], "/only");
  EXPECT_EQ(j["datasets"][1]["shape"], nlohmann::json({42, 62, 48}));
  EXPECT_EQ(j["datasets"][1]["readable"], true);
  EXPECT_EQ(j["datasets"][0]["readable"], false);
}

TEST_F(CliVolumeFormats, InfoReportsTheNiftiRescale) {
  const auto j = info_json(run({"info", "--json", kData + "/volumes/nifti2/headmr_n2.nii.gz"}));
  EXPECT_EQ(j["type"], "int16");
  EXPECT_EQ(j["min"], -1024.0);
  EXPECT_EQ(j["max"], -769.0);
  EXPECT_EQ(j["direction"], nlohmann::json({-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}));
  EXPECT_EQ(j["rescale"], nlohmann::json({{"slope", 1.0}, {"intercept", -1024.0}, {"stored_type", "int16"},
                                          {"source", "NIfTI scl_slope, scl_inter"}}));
  const CliResult text = run({"info", kData + "/volumes/nifti2/bucky_ni1.hdr"});
  EXPECT_NE(text.out.find("rescale:     value = 1 * stored - 10 (NIfTI scl_slope, scl_inter); stored uint8, read "
                          "as int16"),
            std::string::npos)
      << text.out;
}

TEST_F(CliVolumeFormats, ErrorsAreOneLineNamingTheFileWithExitStatus2) {
  const std::string file = kData + "/volumes/hdf5/bucky.h5";
  const CliResult r = run({"info", file + ":/flat2d"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "saddle: error: " + file + ": dataset /flat2d has 2 dimensions (32, 32); saddle reads 3D datasets\n");
  const CliResult t = run({"extract", kData + "/volumes/tiff/mismatch.tif", "--iso", "100", "-o", "m.ply"});
  EXPECT_EQ(t.status, 2);
  EXPECT_EQ(lines(t.err).size(), 1u) << t.err;
  EXPECT_NE(t.err.find("mismatch.tif: page 2 of 2 is 32 x 16 uint8"), std::string::npos) << t.err;
  EXPECT_TRUE(files().empty());
}

// Runs `command` with /bin/sh in the test directory; stdout and stderr land in files.
CliResult shell(const std::filesystem::path& dir, const std::string& command) {
  const std::string line = "cd '" + dir.string() + "' && " + command + " > out.txt 2> err.txt";
  const int rc = std::system(line.c_str());
  CliResult r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = read_file(dir / "out.txt");
  r.err = read_file(dir / "err.txt");
  std::filesystem::remove(dir / "out.txt");
  std::filesystem::remove(dir / "err.txt");
  return r;
}

TEST_F(CliVolumeFormats, ReadsRawAndNrrdStreamsFromAPipe) {
  const std::string cli = SADDLE_CLI_PATH;
  CliResult r = shell(dir_, "cat '" + kBucky + "' | '" + cli + "' info --json - --dims 32 32 32 --type uint8");
  ASSERT_EQ(r.status, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["file"], "-");
  EXPECT_EQ(j["dims"], nlohmann::json({32, 32, 32}));
  EXPECT_EQ(j["max"], 255.0);
  r = shell(dir_, "cat '" + kData + "/volumes/nrrd/ramp_gzip.nrrd' | '" + cli + "' info --json -");
  ASSERT_EQ(r.status, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "nrrd");
  EXPECT_EQ(j["encoding"], "gzip");
  r = shell(dir_, "cat '" + kBucky + "' | '" + cli + "' extract - --dims 32 32 32 --type uint8 --iso 128 -o b.ply");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_GT(read_ply_header(dir_ / "b.ply").faces, 1000u);
}

TEST_F(CliVolumeFormats, RefusesASeekingFormatOnAPipe) {
  const std::string cli = SADDLE_CLI_PATH;
  const CliResult r =
      shell(dir_, "cat '" + kData + "/volumes/tiff/bucky_i8.tif' | '" + cli + "' info -");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind("saddle: error: standard input: the stream is TIFF; from standard input saddle reads only raw "
                        "samples and NRRD with attached data",
                        0),
            0u)
      << r.err;
}

}  // namespace
}  // namespace saddle::test

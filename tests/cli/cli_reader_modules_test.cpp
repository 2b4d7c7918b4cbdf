// The TIFF, HDF5 and DICOM readers are modules loaded on first use (src/io/reader_modules.cpp):
// a run that reads none of their formats loads none of their libraries, and a module that is
// missing or cannot be loaded is the usual one-line error naming the file, exit 2, no output.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

// Sets an environment variable for one scope (the program inherits the test's environment).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) { ::setenv(name, value.c_str(), 1); }
  ~ScopedEnv() { ::unsetenv(name_); }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
};

const std::string kHint =
    " (hint: reinstall saddle, or set SADDLE_MODULE_DIR to the folder holding its reader modules)\n";

// The objects the dynamic loader opened during one run (LD_DEBUG=files writes them to stderr).
bool loaded(const CliResult& r, const std::string& library) {
  return r.err.find(library) != std::string::npos;
}

using CliReaderModules = CliTest;

TEST_F(CliReaderModules, AMissingModuleIsOneLineNamingTheFileWithExitTwoAndNoOutput) {
  const fs::path empty = path("no-modules");
  fs::create_directories(empty);
  const ScopedEnv env("SADDLE_MODULE_DIR", empty.string());
  const std::string tiff = SADDLE_TEST_DATA "/volumes/tiff/bucky_i8.tif";
  const CliResult t = run({"extract", tiff, "--iso", "100", "-o", "bucky.ply"});
  EXPECT_EQ(t.status, 2);
  EXPECT_EQ(t.err, "saddle: error: " + tiff + ": cannot read TIFF files: the TIFF reader module cannot be loaded: " +
                       "saddle_io_tiff.so is not in " + empty.string() + " (SADDLE_MODULE_DIR)" + kHint);
  EXPECT_FALSE(fs::exists(path("bucky.ply")));

  const std::string h5 = SADDLE_TEST_DATA "/volumes/hdf5/bucky.h5";
  const CliResult h = run({"info", h5});
  EXPECT_EQ(h.status, 2);
  EXPECT_EQ(h.err, "saddle: error: " + h5 + ": cannot read HDF5 files: the HDF5 reader module cannot be loaded: " +
                       "saddle_io_hdf5.so is not in " + empty.string() + " (SADDLE_MODULE_DIR)" + kHint);

  const std::string dcm = SADDLE_TEST_DATA "/dicom/rtdose.dcm";
  const CliResult d = run({"extract", dcm, "--iso", "1", "-o", "dose.ply"});
  EXPECT_EQ(d.status, 2);
  EXPECT_EQ(d.err, "saddle: error: " + dcm + ": cannot read DICOM files: the DICOM reader module cannot be loaded: " +
                       "saddle_io_dicom.so is not in " + empty.string() + " (SADDLE_MODULE_DIR)" + kHint);
  EXPECT_FALSE(fs::exists(path("dose.ply")));
}

TEST_F(CliReaderModules, AModuleThatCannotBeLoadedSaysWhyWithExitTwo) {
  const fs::path broken = path("broken");
  fs::create_directories(broken);
  std::ofstream(broken / "saddle_io_tiff.so") << "not a shared object";
  const ScopedEnv env("SADDLE_MODULE_DIR", broken.string());
  const std::string tiff = SADDLE_TEST_DATA "/volumes/tiff/bucky_i8.tif";
  const CliResult r = run({"extract", tiff, "--iso", "100", "-o", "bucky.ply"});
  EXPECT_EQ(r.status, 2);
  const std::string start = "saddle: error: " + tiff +
                            ": cannot read TIFF files: the TIFF reader module cannot be loaded: " +
                            (broken / "saddle_io_tiff.so").string() + ": ";
  EXPECT_EQ(r.err.substr(0, start.size()), start) << r.err;
  EXPECT_TRUE(r.err.ends_with(kHint)) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(fs::exists(path("bucky.ply")));
}

TEST_F(CliReaderModules, OtherFormatsNeedNoModule) {
  const fs::path empty = path("no-modules");
  fs::create_directories(empty);
  const ScopedEnv env("SADDLE_MODULE_DIR", empty.string());
  const CliResult r = run({"extract", SADDLE_TEST_DATA "/real/headsq/quarter.nhdr", "--iso", "1150", "-o", "skull.ply",
                           "-q"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(path("skull.ply")));
}

// Under the sanitizers the runtime's own loading would not change this; LD_DEBUG is glibc's.
TEST_F(CliReaderModules, StartingLoadsNoFormatLibraryAndAReadLoadsOnlyItsOwn) {
  const ScopedEnv env("LD_DEBUG", "files");
  const CliResult version = run({"--version"});
  ASSERT_EQ(version.status, 0) << version.err;
  for (const char* library : {"saddle_io_", "libtiff", "libhdf5", "libgdcm"}) {
    EXPECT_FALSE(loaded(version, library)) << library;
  }
  const CliResult tiff = run({"info", SADDLE_TEST_DATA "/volumes/tiff/bucky_i8.tif"});
  ASSERT_EQ(tiff.status, 0) << tiff.err;
  EXPECT_TRUE(loaded(tiff, "saddle_io_tiff.so"));
  EXPECT_TRUE(loaded(tiff, "libtiff"));
  for (const char* library : {"saddle_io_hdf5.so", "saddle_io_dicom.so", "libhdf5", "libgdcm"}) {
    EXPECT_FALSE(loaded(tiff, library)) << library;
  }
  const CliResult dicom = run({"info", SADDLE_TEST_DATA "/dicom/rtdose.dcm"});
  ASSERT_EQ(dicom.status, 0) << dicom.err;
  EXPECT_TRUE(loaded(dicom, "saddle_io_dicom.so"));
  EXPECT_TRUE(loaded(dicom, "libgdcm"));
  EXPECT_FALSE(loaded(dicom, "libhdf5"));
}

// The program in <build>/tools finds them in <build>/<libdir>/saddle, as an installed one in
// <prefix>/bin finds <prefix>/<libdir>/saddle (tests/package checks the installed one).
TEST_F(CliReaderModules, TheProgramFindsTheModulesBesideItsOwnFolder) {
  const ScopedEnv env("LD_DEBUG", "files");
  const CliResult r = run({"info", SADDLE_TEST_DATA "/volumes/hdf5/bucky.h5"});
  ASSERT_EQ(r.status, 0) << r.err;
  const fs::path expected =
      (fs::path(SADDLE_CLI_PATH).parent_path() / SADDLE_TEST_MODULE_RELATIVE_DIR / "saddle_io_hdf5.so").lexically_normal();
  EXPECT_TRUE(loaded(r, "file=" + fs::weakly_canonical(expected).string())) << r.err.substr(0, 4000);
}

}  // namespace
}  // namespace saddle::test

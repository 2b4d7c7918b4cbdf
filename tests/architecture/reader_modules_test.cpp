// The reader modules' boundary (docs/architecture.md, "Reader modules"): libtiff's, HDF5's and
// GDCM's headers are included only by the sources that src/io/volume_sources.cmake lists in an
// io_module_<format>_SOURCES list, which become saddle_io_<format>.so; anywhere else (the
// library, the program, the Python extension, the public headers) would link the library back
// into every process.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// "src/io/volume_tiff.cpp" for every file of every io_module_<format>_SOURCES list.
std::set<std::string> module_sources(const std::string& cmake) {
  std::set<std::string> out;
  const std::regex list(R"(set\(io_module_\w+_SOURCES([^)]*)\))");
  for (std::sregex_iterator it(cmake.begin(), cmake.end(), list), end; it != end; ++it) {
    std::istringstream words((*it)[1].str());
    for (std::string w; words >> w;) out.insert("src/io/" + w);
  }
  return out;
}

// The format library a line includes, if any.
bool includes_format_library(const std::string& line) {
  static const std::regex include(R"(^\s*#\s*include\s*[<"](tiffio\.h|tiff\.h|hdf5\.h|H5\w*\.h|gdcm\w*\.h)[>"])");
  return std::regex_search(line, include);
}

// "file:line: <the include>" for each include of a format library outside `allowed`.
std::vector<std::string> violations(const fs::path& root, const std::set<std::string>& allowed) {
  std::vector<std::string> out;
  for (const char* dir : {"src", "tools", "include", "python/src"}) {
    if (!fs::exists(root / dir)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(root / dir)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".cpp" && ext != ".hpp" && ext != ".h" && ext != ".inc")) continue;
      const std::string name = entry.path().lexically_relative(root).generic_string();
      if (allowed.count(name)) continue;
      std::istringstream lines(read_text(entry.path()));
      int number = 0;
      for (std::string line; std::getline(lines, line);) {
        ++number;
        if (includes_format_library(line)) out.push_back(name + ":" + std::to_string(number) + ": " + line);
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ReaderModules, TheListsNameTheThreeReaders) {
  const auto sources = module_sources(read_text(fs::path(SADDLE_SOURCE_DIR) / "src/io/volume_sources.cmake"));
  EXPECT_EQ(sources, (std::set<std::string>{"src/io/read_progress_bridge.cpp", "src/io/volume_dicom.cpp",
                                            "src/io/volume_hdf5.cpp", "src/io/volume_tiff.cpp"}));
}

TEST(ReaderModules, OnlyTheModulesIncludeTiffHdf5OrGdcmHeaders) {
  const fs::path root(SADDLE_SOURCE_DIR);
  const auto sources = module_sources(read_text(root / "src/io/volume_sources.cmake"));
  EXPECT_EQ(violations(root, sources), std::vector<std::string>{});
}

TEST(ReaderModules, AnIncludeOutsideTheModulesIsNamedWithItsLine) {
  const fs::path root = fs::temp_directory_path() / ("saddle-reader-modules-" + std::to_string(::getpid()));
  fs::create_directories(root / "src/io");
  std::ofstream(root / "src/io/volume_tiff.cpp") << "#include <tiffio.h>\n";
  std::ofstream(root / "src/io/read_volume.cpp") << "// reads\n#include <gdcmReader.h>\n#include <vector>\n";
  const auto found = violations(root, {"src/io/volume_tiff.cpp"});
  fs::remove_all(root);
  EXPECT_EQ(found, std::vector<std::string>{"src/io/read_volume.cpp:2: #include <gdcmReader.h>"});
  EXPECT_TRUE(includes_format_library("#include \"hdf5.h\""));
  EXPECT_TRUE(includes_format_library("#  include <H5Ppublic.h>"));
  EXPECT_FALSE(includes_format_library("#include \"io/volume_hdf5.hpp\""));
}

}  // namespace

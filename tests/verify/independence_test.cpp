// verify must not share tables, case logic or decision code with the extractor: its sources
// may include only the public headers saddle/{error,progress,volume,mesh,verify}.hpp, their own folder
// (verify/...) and system or third-party headers.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>

namespace {

TEST(VerifyIndependence, SourcesIncludeOnlyPublicCoreHeadersAndTheirOwn) {
  const std::filesystem::path dir = SADDLE_VERIFY_SOURCE_DIR;
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  const std::set<std::string> allowed_public{"saddle/error.hpp", "saddle/progress.hpp", "saddle/volume.hpp",
                                             "saddle/mesh.hpp", "saddle/verify.hpp"};
  // Third-party headers that may appear in <...>; anything named like a project module is not.
  const std::regex include_line(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  const std::set<std::string> project_modules{"core", "io", "cases", "topology", "assembly", "accel", "extract", "tools"};
  int files = 0, includes = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".cpp" && ext != ".hpp" && ext != ".h" && ext != ".inl") continue;
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      std::smatch m;
      if (!std::regex_search(line, m, include_line)) continue;
      ++includes;
      const std::string header = m[2];
      const std::string where = entry.path().filename().string() + ":" + std::to_string(number) + ": " + header;
      const std::string first = header.substr(0, header.find('/'));
      if (header.rfind("saddle/", 0) == 0) {
        EXPECT_TRUE(allowed_public.count(header)) << where << " (only error, progress, volume, mesh and verify)";
      } else if (header.find('/') != std::string::npos && project_modules.count(first)) {
        ADD_FAILURE() << where << " reaches into another module";
      } else if (m[1] == "\"") {
        EXPECT_EQ(first, "verify") << where << " (quoted includes must be verify's own files)";
      }
    }
  }
  EXPECT_GE(files, 5);
  EXPECT_GE(includes, 20);
}

}  // namespace

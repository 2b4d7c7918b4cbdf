// The module table of docs/architecture.md, enforced. The test reads the table from the
// document itself, so the two cannot drift: for every file under src/<module>/, tools/,
// python/src/ and include/saddle/, every #include of a project header must name the module's own folder or a
// module it may use; a public header saddle/X.hpp counts as the module that implements it
// (the document's second table). A forbidden include fails naming file, line and header.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace saddle {
namespace {

namespace fs = std::filesystem;

const fs::path kRoot = SADDLE_SOURCE_DIR;
const std::string kDoc = "docs/architecture.md";

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t`");
  const auto e = s.find_last_not_of(" \t`");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) out.push_back(trim(part));
  return out;
}

// The rows of the markdown table whose header row is exactly `header` (cells trimmed).
std::vector<std::vector<std::string>> table(const std::string& doc, const std::string& header) {
  std::istringstream in(doc);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  bool inside = false;
  while (std::getline(in, line)) {
    if (!inside) {
      inside = trim(line) == header;
      if (inside) std::getline(in, line);  // the |---|---| separator
      continue;
    }
    if (line.rfind('|', 0) != 0) break;
    std::vector<std::string> cells = split(line.substr(1, line.rfind('|') - 1), '|');
    rows.push_back(cells);
  }
  if (rows.empty()) throw std::runtime_error(kDoc + " has no table headed " + header);
  return rows;
}

struct Rules {
  std::vector<std::string> modules;                  // in the table's order, tools included
  std::map<std::string, std::set<std::string>> uses;  // module -> project modules it may use
  std::set<std::string> public_only;                  // modules limited to the public headers
  std::map<std::string, std::string> header_owner;    // "saddle/io.hpp" -> "io"
};

Rules parse_rules(const std::string& doc) {
  Rules r;
  for (const auto& row : table(doc, "| module | may use |")) {
    if (row.size() != 2) throw std::runtime_error(kDoc + ": module row with " + std::to_string(row.size()) + " cells");
    const std::string& module = row[0];
    std::set<std::string>& uses = r.uses[module];
    // Prose after a dash explains the row ("core only — never the extractor's tables").
    std::string list = row[1].substr(0, row[1].find("\u2014"));
    for (std::string item : split(list, ',')) {
      if (item.size() > 5 && item.compare(item.size() - 5, 5, " only") == 0) item.resize(item.size() - 5);
      if (item == "std" || item == "fmt") continue;  // not project headers
      if (item == "all of the above") {
        uses.insert(r.modules.begin(), r.modules.end());
      } else if (item == "public headers") {
        r.public_only.insert(module);
      } else if (std::find(r.modules.begin(), r.modules.end(), item) != r.modules.end()) {
        uses.insert(item);
      } else {
        throw std::runtime_error(kDoc + ": '" + item + "' in the row of " + module +
                                 " is neither a module above it nor std, fmt, public headers, all of the above");
      }
    }
    r.modules.push_back(module);
  }
  for (const auto& row : table(doc, "| public header | implemented by |")) {
    if (row.size() != 2) throw std::runtime_error(kDoc + ": public header row with " + std::to_string(row.size()) + " cells");
    for (const std::string& header : split(row[0], ',')) r.header_owner["saddle/" + header] = row[1];
  }
  return r;
}

// Violations in one file of `module`; `siblings` are the files beside it (for "local.hpp"),
// `generated` the files the build generates into an include path (for "case_tables.inc").
std::vector<std::string> violations(const Rules& rules, const std::string& module, const std::string& where,
                                    const std::string& text, const std::set<std::string>& siblings,
                                    const std::set<std::string>& generated) {
  static const std::regex include_line(R"(^\s*#\s*include\s*([<"])([^>"]+)[>"])");
  const std::set<std::string> modules(rules.modules.begin(), rules.modules.end());
  const auto& uses = rules.uses.at(module);
  const bool public_only = rules.public_only.count(module) > 0;
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    std::smatch m;
    if (!std::regex_search(line, m, include_line)) continue;
    const std::string header = m[2];
    const std::string first = header.substr(0, header.find('/'));
    const std::string at = where + ":" + std::to_string(number) + ": #include " + std::string(m[1]) + header +
                           (m[1] == "<" ? ">" : "\"") + ": ";
    if (header.find('/') == std::string::npos) {
      if (m[1] == "\"" && !siblings.count(header) && !generated.count(header))
        out.push_back(at + "neither a file beside it nor one the build generates");
      continue;
    }
    std::string owner;
    if (first == "saddle") {
      const auto o = rules.header_owner.find(header);
      if (o == rules.header_owner.end()) {
        out.push_back(at + "not a public header of " + kDoc);
        continue;
      }
      if (public_only) continue;
      owner = o->second;
    } else if (modules.count(first) && !rules.public_only.count(first)) {
      if (public_only) {
        out.push_back(at + module + " may use the public headers only (" + kDoc + ")");
        continue;
      }
      owner = first;
    } else {
      continue;  // a third-party header (<tbb/...>, <nlohmann/...>); not the table's business
    }
    if (owner != module && !uses.count(owner)) {
      std::string allowed;
      for (const auto& u : uses) allowed += (allowed.empty() ? "" : ", ") + u;
      out.push_back(at + module + " may not use " + owner + " (" + kDoc + ": " + module + " may use " +
                    (allowed.empty() ? "no other module" : allowed) + ")");
    }
  }
  return out;
}

bool is_source(const fs::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".cpp" || ext == ".hpp" || ext == ".h" || ext == ".inl";
}

// Every source file of a folder, with the violations of its includes.
std::vector<std::string> check_folder(const Rules& rules, const std::string& module, const fs::path& dir,
                                      const std::set<std::string>& generated, int& files) {
  std::vector<std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file() || !is_source(entry.path())) continue;
    ++files;
    std::set<std::string> siblings;
    for (const auto& s : fs::directory_iterator(entry.path().parent_path())) siblings.insert(s.path().filename().string());
    const auto v = violations(rules, module, fs::relative(entry.path(), kRoot).string(), read_text(entry.path()),
                              siblings, generated);
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

// Files the library's build writes into its include path ("generated/<name>").
std::set<std::string> generated_files() {
  const std::string cmake = read_text(kRoot / "src" / "CMakeLists.txt");
  std::set<std::string> out;
  const std::regex generated(R"(generated/([A-Za-z0-9_.]+))");
  for (std::sregex_iterator i(cmake.begin(), cmake.end(), generated), e; i != e; ++i) out.insert((*i)[1]);
  return out;
}

// Where a module's sources live: src/<module>/, except the two programs outside the library.
fs::path module_folder(const std::string& module) {
  if (module == "tools") return kRoot / "tools";
  if (module == "python") return kRoot / "python" / "src";
  return kRoot / "src" / module;
}

TEST(Layering, TheModuleTableIsReadFromTheDocument) {
  const Rules r = parse_rules(read_text(kRoot / kDoc));
  EXPECT_EQ(r.modules, (std::vector<std::string>{"core", "io", "cases", "topology", "assembly", "accel", "measure",
                                                 "extract", "verify", "distributed", "tools", "python"}));
  EXPECT_EQ(r.uses.at("core"), std::set<std::string>{});
  EXPECT_EQ(r.uses.at("accel"), std::set<std::string>{"core"});
  EXPECT_EQ(r.uses.at("topology"), (std::set<std::string>{"cases", "core"}));
  EXPECT_EQ(r.uses.at("extract"),
            (std::set<std::string>{"core", "io", "cases", "topology", "assembly", "accel", "measure"}));
  EXPECT_EQ(r.uses.at("verify"), std::set<std::string>{"core"});
  EXPECT_EQ(r.public_only, (std::set<std::string>{"tools", "python"}));
  EXPECT_EQ(r.header_owner.at("saddle/volume.hpp"), "core");
  EXPECT_EQ(r.header_owner.at("saddle/verify.hpp"), "verify");
}

TEST(Layering, EveryFolderOfSrcIsAModuleOfTheTable) {
  const Rules r = parse_rules(read_text(kRoot / kDoc));
  std::set<std::string> folders;
  for (const auto& entry : fs::directory_iterator(kRoot / "src"))
    if (entry.is_directory()) folders.insert(entry.path().filename().string());
  std::set<std::string> modules(r.modules.begin(), r.modules.end());
  modules.erase("tools");
  modules.erase("python");
  EXPECT_EQ(folders, modules) << "src/ folders and the rows of " << kDoc << " differ";
  std::set<std::string> headers;
  for (const auto& entry : fs::directory_iterator(kRoot / "include" / "saddle"))
    headers.insert("saddle/" + entry.path().filename().string());
  std::set<std::string> owned;
  for (const auto& [h, owner] : r.header_owner) {
    owned.insert(h);
    EXPECT_TRUE(modules.count(owner)) << h << " is implemented by '" << owner << "', not a module";
  }
  EXPECT_EQ(headers, owned) << "include/saddle/ and the public header table of " << kDoc << " differ";
}

// Tests mirror src: a folder of tests/ is named for the module of src/ it tests, or is one of
// the suites the document names (tests/cli/, tests/package/, ...).
TEST(Layering, EveryFolderOfTestsIsAModuleOrNamedInTheDocument) {
  const std::string doc = read_text(kRoot / kDoc);
  int folders = 0;
  for (const auto& entry : fs::directory_iterator(kRoot / "tests")) {
    if (!entry.is_directory()) continue;
    ++folders;
    const std::string name = entry.path().filename().string();
    EXPECT_TRUE(fs::is_directory(kRoot / "src" / name) || doc.find("tests/" + name + "/") != std::string::npos)
        << "tests/" << name << "/ is neither a module of src/ nor named in " << kDoc;
  }
  EXPECT_GE(folders, 5);
}

TEST(Layering, EveryModuleIncludesOnlyWhatTheTableAllows) {
  const Rules r = parse_rules(read_text(kRoot / kDoc));
  const std::set<std::string> generated = generated_files();
  int files = 0;
  std::vector<std::string> bad;
  for (const std::string& module : r.modules) {
    const fs::path dir = module_folder(module);
    ASSERT_TRUE(fs::is_directory(dir)) << dir;
    const auto v = check_folder(r, module, dir, generated, files);
    bad.insert(bad.end(), v.begin(), v.end());
  }
  for (const auto& b : bad) ADD_FAILURE() << b;
  EXPECT_GE(files, 40) << "the walk found too few files to be a real check";
}

TEST(Layering, PublicHeadersIncludeOnlyWhatTheirModuleMayUse) {
  const Rules r = parse_rules(read_text(kRoot / kDoc));
  int files = 0;
  for (const auto& entry : fs::directory_iterator(kRoot / "include" / "saddle")) {
    ++files;
    const std::string header = "saddle/" + entry.path().filename().string();
    const auto owner = r.header_owner.find(header);
    ASSERT_NE(owner, r.header_owner.end()) << header;
    for (const auto& b : violations(r, owner->second, fs::relative(entry.path(), kRoot).string(),
                                    read_text(entry.path()), {}, {}))
      ADD_FAILURE() << b;
  }
  EXPECT_EQ(files, static_cast<int>(r.header_owner.size()));
}

TEST(Layering, AForbiddenIncludeIsReportedWithFileLineAndHeader) {
  const Rules r = parse_rules(read_text(kRoot / kDoc));
  const std::string text = "// octree\n#include \"accel/minmax_octree.hpp\"\n#include \"extract/pipeline.hpp\"\n";
  EXPECT_EQ(violations(r, "accel", "src/accel/x.cpp", text, {}, {}),
            std::vector<std::string>{"src/accel/x.cpp:3: #include \"extract/pipeline.hpp\": accel may not use extract "
                                     "(docs/architecture.md: accel may use core)"});
  EXPECT_EQ(violations(r, "verify", "src/verify/y.cpp", "#include \"saddle/extract.hpp\"\n", {}, {}),
            std::vector<std::string>{"src/verify/y.cpp:1: #include \"saddle/extract.hpp\": verify may not use extract "
                                     "(docs/architecture.md: verify may use core)"});
  EXPECT_EQ(violations(r, "tools", "tools/z.cpp", "#include <core/dispatch.hpp>\n#include \"saddle/io.hpp\"\n", {}, {}),
            std::vector<std::string>{"tools/z.cpp:1: #include <core/dispatch.hpp>: tools may use the public headers "
                                     "only (docs/architecture.md)"});
  EXPECT_EQ(violations(r, "python", "python/src/m.cpp", "#include \"extract/pipeline.hpp\"\n#include <pybind11/numpy.h>\n", {}, {}),
            std::vector<std::string>{"python/src/m.cpp:1: #include \"extract/pipeline.hpp\": python may use the public "
                                     "headers only (docs/architecture.md)"});
  EXPECT_EQ(violations(r, "core", "src/core/w.cpp", "#include \"nowhere.hpp\"\n", {"w.cpp"}, {}),
            std::vector<std::string>{"src/core/w.cpp:1: #include \"nowhere.hpp\": neither a file beside it nor one "
                                     "the build generates"});
  EXPECT_TRUE(violations(r, "extract", "src/extract/v.cpp", "#include \"accel/minmax_octree.hpp\"\n#include <tbb/info.h>\n",
                         {}, {}).empty());
}

}  // namespace
}  // namespace saddle

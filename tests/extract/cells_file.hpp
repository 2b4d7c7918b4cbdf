// Parser for tests/data/cases/cells.txt and degenerate.txt (test vectors with true topology).
// A missing file, a file without records or a record without corner values throws naming the
// file: a fixture that is not there must fail the test, never make its loop run zero times.
#pragma once

#include <array>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace saddle::testing {

// Records in the shipped files; the tests assert them so that a truncated copy cannot pass.
constexpr std::size_t kCellsTxtRecords = 87;
constexpr std::size_t kDegenerateTxtRecords = 21;

struct CaseCell {
  std::string name, subcase;
  std::array<double, 8> v{};
  double iso = 0;
  std::optional<int> c, l, chi;
};

inline std::vector<CaseCell> read_cells(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("missing test fixture " + path);
  std::vector<CaseCell> cells;
  std::vector<bool> has_values;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("[", 0) == 0) {
      cells.emplace_back();
      has_values.push_back(false);
      cells.back().name = line.substr(1, line.size() - 2);
      continue;
    }
    if (cells.empty()) continue;
    CaseCell& c = cells.back();
    const auto vcan = line.find("v(canonical x+2y+4z) = ");
    if (line.rfind("v = ", 0) == 0 || vcan == 0) {
      std::istringstream s(line.substr(line.find('=') + 1));
      for (double& x : c.v) s >> x;
      if (!s) throw std::runtime_error(path + ": bad corner values in [" + c.name + "]: " + line);
      has_values.back() = true;
    } else if (line.rfind("iso = ", 0) == 0) {
      c.iso = std::stod(line.substr(6));
    } else if (line.find("GT: C=") != std::string::npos) {
      const auto g = line.find("GT: C=");
      int C = 0, L = 0, chi = 0;
      std::sscanf(line.c_str() + g, "GT: C=%d L=%d chi=%d", &C, &L, &chi);
      c.c = C;
      c.l = L;
      c.chi = chi;
      const auto m = line.find("MC33 ");
      if (m != std::string::npos) c.subcase = line.substr(m + 5, line.find(' ', m + 5) - m - 5);
    }
  }
  if (cells.empty()) throw std::runtime_error("test fixture " + path + " holds no [cell] records");
  for (std::size_t i = 0; i < cells.size(); ++i)
    if (!has_values[i]) throw std::runtime_error(path + ": record [" + cells[i].name + "] has no corner values");
  return cells;
}

}  // namespace saddle::testing

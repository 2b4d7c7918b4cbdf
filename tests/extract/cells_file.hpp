// Parser for ../shared/cases/cells.txt and degenerate.txt (test vectors with true topology).
#pragma once

#include <array>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace saddle::testing {

struct CaseCell {
  std::string name, subcase;
  std::array<double, 8> v{};
  double iso = 0;
  std::optional<int> c, l, chi;
};

inline std::vector<CaseCell> read_cells(const std::string& path) {
  std::ifstream in(path);
  std::vector<CaseCell> cells;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("[", 0) == 0) {
      cells.emplace_back();
      cells.back().name = line.substr(1, line.size() - 2);
      continue;
    }
    if (cells.empty()) continue;
    CaseCell& c = cells.back();
    const auto vpos = line.find("v = ");
    const auto vcan = line.find("v(canonical x+2y+4z) = ");
    if (line.rfind("v = ", 0) == 0 || vcan == 0) {
      std::istringstream s(line.substr(line.find('=') + 1));
      for (double& x : c.v) s >> x;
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
    (void)vpos;
  }
  return cells;
}

}  // namespace saddle::testing

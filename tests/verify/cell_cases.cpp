// See cell_cases.hpp.
#include "verify/cell_cases.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace saddle::test {

std::vector<CellCase> read_cell_cases(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("missing test fixture " + path);
  std::vector<CellCase> cases;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind('[', 0) == 0) {
      cases.emplace_back();
      cases.back().name = line.substr(1, line.find(']') - 1);
      continue;
    }
    if (cases.empty()) continue;
    CellCase& c = cases.back();
    if (line.rfind("v = ", 0) == 0 || line.rfind("v(canonical", 0) == 0) {
      std::istringstream s(line.substr(line.find('=') + 1));
      for (double& x : c.values) s >> x;
      if (!s) throw std::runtime_error("bad values line in " + path + ": " + line);
    } else if (line.rfind("iso = ", 0) == 0) {
      c.iso = std::stod(line.substr(6));
    } else if (const auto gt = line.find("GT: C="); gt != std::string::npos) {
      std::array<int, 3> t{};
      if (std::sscanf(line.c_str() + gt, "GT: C=%d L=%d chi=%d", &t[0], &t[1], &t[2]) == 3) c.truth = t;
    } else if (const auto ex = line.find("boundaries) = ("); ex != std::string::npos) {
      int components = 0, euler = 0, boundaries = 0;
      if (std::sscanf(line.c_str() + ex, "boundaries) = (%d, %d, %d)", &components, &euler, &boundaries) == 3)
        c.truth = std::array<int, 3>{components, boundaries, euler};
    }
  }
  // An empty list would let every loop over it pass without checking anything.
  if (cases.empty()) throw std::runtime_error("test fixture " + path + " holds no [cell] records");
  return cases;
}

}  // namespace saddle::test

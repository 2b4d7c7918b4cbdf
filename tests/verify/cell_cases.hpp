// Readers for the single-cell test vectors (tests/data/cases/cells.txt, degenerate.txt).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace saddle::test {

// Records in the shipped files; the tests assert them so that a truncated copy cannot pass.
constexpr std::size_t kCellsTxtRecords = 87;
constexpr std::size_t kDegenerateTxtRecords = 21;

struct CellCase {
  std::string name;                   // the [section] title
  std::array<double, 8> values{};     // corner order n = x + 2y + 4z
  double iso = 0.0;
  std::optional<std::array<int, 3>> truth;  // C, L, chi when the file states them
};

// Parses either file: sections "[name]", then "v = ..." or "v(canonical x+2y+4z) = ...",
// "iso = ...", and "GT: C=.. L=.. chi=.." (cells.txt) or
// "expected (components, euler, boundaries) = (c, e, b)" (degenerate.txt, CGAL's order).
// Throws std::runtime_error naming the path when the file is missing or holds no records.
std::vector<CellCase> read_cell_cases(const std::string& path);

}  // namespace saddle::test

// VerifyReport: the verdict, the text form (one line per check) and the JSON form.
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "saddle/verify.hpp"

namespace saddle {

bool VerifyReport::passed() const {
  for (const VerifyCheck& c : checks)
    if (!c.passed) return false;
  return true;
}

const VerifyCheck* VerifyReport::find(std::string_view name) const {
  for (const VerifyCheck& c : checks)
    if (c.name == name) return &c;
  return nullptr;
}

std::string VerifyReport::text() const {
  std::string out;
  std::vector<std::string> failed;
  for (const VerifyCheck& c : checks) {
    out += fmt::format("{} {:<20} {}\n", c.passed ? "PASS" : "FAIL", c.name, c.summary);
    if (!c.passed) failed.push_back(c.name);
  }
  if (!offending_cells.empty()) {
    out += fmt::format("offending cells ({} in all, first {}):\n", offending_cell_count, offending_cells.size());
    for (const OffendingCell& o : offending_cells)
      out += fmt::format("  cell ({},{},{}) case {} values [{}] {}: {}\n", o.cell[0], o.cell[1], o.cell[2],
                         o.case_index, fmt::join(o.values, " "), o.check, o.problem);
  }
  if (failed.empty())
    out += fmt::format("verdict: PASS ({} checks; {} vertices, {} triangles, {} crossed cells, {:.3f} s)\n",
                       checks.size(), input_vertices, input_triangles, crossed_cells, seconds);
  else
    out += fmt::format("verdict: FAIL ({} of {} checks failed: {})\n", failed.size(), checks.size(),
                       fmt::join(failed, ", "));
  return out;
}

std::string VerifyReport::json() const {
  nlohmann::json j;
  j["passed"] = passed();
  nlohmann::json list = nlohmann::json::array();
  for (const VerifyCheck& c : checks)
    list.push_back({{"name", c.name}, {"passed", c.passed}, {"summary", c.summary}, {"tested", c.tested},
                    {"failed", c.failed}});
  j["checks"] = std::move(list);
  nlohmann::json cells = nlohmann::json::array();
  for (const OffendingCell& o : offending_cells)
    cells.push_back({{"cell", o.cell}, {"case_index", o.case_index}, {"values", o.values}, {"check", o.check},
                     {"problem", o.problem}});
  j["offending_cells"] = std::move(cells);
  j["offending_cell_count"] = offending_cell_count;
  nlohmann::json pairs = nlohmann::json::array();
  for (const IntersectingPair& p : intersecting_pairs) {
    nlohmann::json pair_cells = nlohmann::json::array();
    for (const Index3& c : p.cells) pair_cells.push_back(c[0] < 0 ? nlohmann::json(nullptr) : nlohmann::json(c));
    pairs.push_back({{"triangles", p.triangles}, {"vertices", p.vertices}, {"cells", std::move(pair_cells)}});
  }
  j["intersecting_pairs"] = std::move(pairs);
  j["intersecting_pair_count"] = intersecting_pair_count;
  j["input_vertices"] = input_vertices;
  j["input_triangles"] = input_triangles;
  j["welded_vertices"] = welded_vertices;
  j["crossed_cells"] = crossed_cells;
  j["crossed_edges"] = crossed_edges;
  j["max_displacement"] = max_displacement;
  j["seconds"] = seconds;
  return j.dump(2);
}

}  // namespace saddle

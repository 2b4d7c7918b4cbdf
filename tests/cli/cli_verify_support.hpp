// Shared by the CLI tests of `saddle verify --memory-limit`: the parts of a report that do not
// depend on time.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace saddle::test {

// The report without the verdict line, which carries the seconds; the JSON without them.
inline std::string without_verdict(const std::string& report) { return report.substr(0, report.find("verdict:")); }
inline std::string json_without_seconds(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text);
  j.erase("seconds");
  return j.dump();
}

}  // namespace saddle::test

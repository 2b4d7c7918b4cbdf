// saddle CLI — a mesh's components and measures as JSON (extract --stats, info --json) and
// as text (info).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "saddle/measure.hpp"

namespace saddle::cli {

// {"area", "volume" (null unless every component is closed), "closed", "component_count",
//  "components": [{"id", "triangles", "vertices", "edges", "area", "volume", "closed",
//  "boundary_loops", "euler", "genus", "box"}]}
nlohmann::ordered_json measures_json(const MeshMeasures& measures);
std::string measures_text(const MeshMeasures& measures);

}  // namespace saddle::cli

#include <iterator>

#include <fmt/format.h>

#include "cli_common.hpp"
#include "measures_report.hpp"

namespace saddle::cli {

namespace {

nlohmann::ordered_json optional_json(const std::optional<double>& v) {
  return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

}  // namespace

nlohmann::ordered_json measures_json(const MeshMeasures& measures) {
  nlohmann::ordered_json components = nlohmann::ordered_json::array();
  for (std::size_t id = 0; id < measures.components.size(); ++id) {
    const ComponentMeasures& c = measures.components[id];
    components.push_back({
        {"id", id},
        {"triangles", c.triangles},
        {"vertices", c.vertices},
        {"edges", c.edges},
        {"area", c.area},
        {"volume", optional_json(c.volume)},
        {"closed", c.closed},
        {"boundary_loops", c.boundary_loops},
        {"euler", c.euler},
        {"genus", c.genus ? nlohmann::ordered_json(*c.genus) : nlohmann::ordered_json(nullptr)},
        {"box", c.box},
    });
  }
  return {
      {"area", measures.area},
      {"volume", optional_json(measures.volume)},
      {"closed", measures.closed},
      {"component_count", measures.components.size()},
      {"components", std::move(components)},
  };
}

std::string measures_text(const MeshMeasures& measures) {
  std::string text;
  auto out = std::back_inserter(text);
  std::size_t closed = 0;
  for (const ComponentMeasures& c : measures.components) closed += c.closed;
  fmt::format_to(out, "components:  {} ({} closed)\n", group_digits(measures.components.size()),
                 group_digits(closed));
  fmt::format_to(out, "area:        {:.7g}\n", measures.area);
  fmt::format_to(out, "volume:      {}\n",
                 measures.volume ? fmt::format("{:.7g}", *measures.volume) : std::string("none (not every component is closed)"));
  for (std::size_t id = 0; id < measures.components.size(); ++id) {
    const ComponentMeasures& c = measures.components[id];
    fmt::format_to(out, "  #{}: {} triangles, area {:.7g}, {}, chi {}, genus {}, box {:.7g} {:.7g} {:.7g} .. {:.7g} {:.7g} {:.7g}\n",
                   id, group_digits(c.triangles), c.area,
                   c.volume ? fmt::format("volume {:.7g}", *c.volume)
                            : fmt::format("open ({} boundary loops)", c.boundary_loops),
                   c.euler, c.genus ? std::to_string(*c.genus) : std::string("-"), c.box[0][0], c.box[0][1],
                   c.box[0][2], c.box[1][0], c.box[1][1], c.box[1][2]);
  }
  return text;
}

}  // namespace saddle::cli

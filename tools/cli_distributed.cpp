#include "cli_distributed.hpp"

#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "console.hpp"
#include "output_guard.hpp"
#include "saddle/distributed.hpp"
#include "saddle/error.hpp"

namespace saddle::cli {

namespace fs = std::filesystem;

namespace {

// What a distributed run cannot do; empty when it can. The checks are the same on every rank.
std::string undistributable(const ExtractArgs& args, const MeshWriteOptions& mesh_options) {
  if (args.input.empty()) return "the demo volume";
  if (args.input == "-") return "standard input";
  if (is_stdout(args.output)) return "standard output";
  if (args.closed) return "--closed";
  if (args.smooth != 0) return "--smooth";
  if (args.interpolant != "trilinear") return "--interpolant";
  if (args.largest > 0 || args.min_triangles > 0 || args.min_volume > 0.0) return "component filters";
  if (args.components) return "--components";
  if (args.verify) return "--verify";
  if (mesh_options.ascii) return "ASCII PLY (--ascii)";
  if (mesh_options.format != MeshFormat::ply && mesh_options.format != MeshFormat::stl)
    return fmt::format("{} output", mesh_options.format == MeshFormat::obj   ? "OBJ"
                                    : mesh_options.format == MeshFormat::off ? "OFF"
                                    : mesh_options.format == MeshFormat::vtp ? "VTP"
                                                                             : "GLB");
  return {};
}

nlohmann::ordered_json rank_json(const distributed::RankStats& r, int rank) {
  return {{"rank", rank},
          {"first_layer", r.first_layer},
          {"end_layer", r.end_layer},
          {"estimated_work", r.estimated_work},
          {"threads", r.threads},
          {"slab_reads", r.slabs},
          {"bytes_read", r.bytes_read},
          {"bytes_written", r.bytes_written},
          {"bytes_communicated", r.bytes_communicated},
          {"prepass_seconds", r.prepass_seconds},
          {"read_seconds", r.read_seconds},
          {"extract_seconds", r.extract_seconds},
          {"write_seconds", r.write_seconds},
          {"slab_seconds", r.slab_seconds()},
          {"seconds", r.seconds}};
}

}  // namespace

int run_extract_distributed(const ExtractArgs& args, const std::vector<double>& isos, const std::vector<fs::path>& outputs,
                            const MeshWriteOptions& mesh_options, const ExtractOptions& options,
                            std::uint64_t split_vertices,
                            const std::function<void(const VolumeInfo&)>& check_input) {
  distributed::Session session;
  distributed::Options run;
  std::vector<distributed::Target> targets;
  session.agree([&] {
    if (const std::string what = undistributable(args, mesh_options); !what.empty())
      throw Error(ErrorCode::usage, "mpirun",
                  fmt::format("{} cannot be combined with a distributed run, which writes binary PLY or STL files "
                              "that every rank reads and writes a slab of",
                              what),
                  "run saddle without mpirun for it");
    if (!args.memory_limit.empty()) run.memory_limit = parse_memory_size(args.memory_limit);
    run.split_vertices = split_vertices;
    run.check_input = check_input;
    for (std::size_t i = 0; i < isos.size(); ++i) targets.push_back({isos[i], outputs[i], *mesh_options.format});
  });
  const distributed::Stats st = distributed::extract(session, args.input, to_layout(args.layout), targets, options, run);
  const bool lead = session.rank() == 0;
  if (lead && !args.quiet) {
    for (std::size_t i = 0; i < isos.size(); ++i) {
      // As one process says it: the first and the last part, and a part of an earlier run with
      // more parts, which is left alone, named.
      const std::vector<StreamPart>* parts = split_vertices ? &st.parts[i] : nullptr;
      const std::string where =
          !parts ? outputs[i].string()
          : parts->size() == 1
              ? fmt::format("{} (1 part)", parts->front().path.string())
              : fmt::format("{} ... {} ({} parts)", parts->front().path.string(), parts->back().path.string(), parts->size());
      eprint("saddle: {} vertices, {} triangles in {:.3f} s ({}, iso {}) -> {}\n", group_digits(st.vertices[i]),
             group_digits(st.triangles[i]), st.seconds, method_name(options.method), format_number(isos[i]), where);
      if (parts && fs::exists(part_path(outputs[i], parts->size())))
        eprint("saddle: warning: {} is not part of this mesh ({} part{}); it was left as it was\n",
               part_path(outputs[i], parts->size()).string(), parts->size(), parts->size() == 1 ? "" : "s");
      if (st.triangles[i] == 0)
        eprint("saddle: warning: no surface at iso {}; the threshold may lie outside the value range (see 'saddle info')\n",
               format_number(isos[i]));
    }
    eprint("saddle: {} ranks; load imbalance {:.3f} (slowest rank's slab time over the mean)\n", session.size(),
           st.imbalance);
  }
  // The statistics file is rank 0's to write; its failure is every rank's.
  session.agree([&] {
    if (!lead || args.stats_path.empty()) return;
    nlohmann::ordered_json per_rank = nlohmann::ordered_json::array();
    for (std::size_t r = 0; r < st.ranks.size(); ++r) per_rank.push_back(rank_json(st.ranks[r], static_cast<int>(r)));
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < isos.size(); ++i) {
      const ExtractStats& s = st.surfaces[i];
      list.push_back({{"input", args.input},
                      {"output", outputs[i].string()},
                      {"method", std::string(method_name(options.method))},
                      {"iso", isos[i]},
                      {"extract_seconds", st.seconds},
                      {"vertices", st.vertices[i]},
                      {"triangles", st.triangles[i]},
                      {"crossed_cells", s.crossed_cells},
                      {"ambiguous_cells", s.ambiguous_cells},
                      {"interior_vertices", s.interior_vertices},
                      {"max_triangles_per_cell", s.max_triangles_per_cell},
                      {"bytes_written", st.bytes_written[i]},
                      {"mpi", {{"ranks", session.size()}, {"imbalance", st.imbalance}, {"per_rank", per_rank}}}});
      if (split_vertices) {
        nlohmann::ordered_json parts = nlohmann::ordered_json::array();
        for (const StreamPart& p : st.parts[i])
          parts.push_back({{"output", p.path.string()},
                           {"vertices", p.vertices},
                           {"triangles", p.triangles},
                           {"cell_layers", {p.first_layer, p.end_layer}},
                           {"bytes_written", p.bytes_written}});
        list.back()["split_vertices"] = split_vertices;
        list.back()["parts"] = std::move(parts);
      }
    }
    const nlohmann::ordered_json& document = isos.size() > 1 ? list : list.front();
    write_text_atomic(args.stats_path, document.dump(2) + "\n");
  });
  return 0;
}

}  // namespace saddle::cli

// saddle verify — check any mesh (ours or another program's) against a volume and threshold.
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "console.hpp"
#include "output_guard.hpp"
#include "progress.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace saddle::cli {

CLI::App* add_verify_command(CLI::App& app, VerifyArgs& args) {
  CLI::App* command = app.add_subcommand(
      "verify", "Check a mesh against the isosurface of a volume (exit 1 if a check fails)");
  command->add_option("VOLUME", args.volume, "Volume file (any format 'extract' reads)")
      ->type_name("")
      ->required();
  command->add_option("MESH", args.mesh, "Mesh file (.ply .obj .stl .off)")
      ->type_name("")
      ->required();
  add_layout_options(*command, args.layout);
  command->add_option("--iso", args.iso, "Threshold the mesh was extracted at")
      ->type_name("T")
      ->required();
  command
      ->add_option("--json", args.json_path,
                   "Also write the report as JSON to REPORT ('-': to stdout, instead of the "
                   "text report)")
      ->type_name("REPORT");
  CLI::Option* frame =
      command
          ->add_option("--frame", args.frame,
                       "Coordinates of the mesh positions: world (what 'extract' writes), "
                       "axis-aligned or index (see 'extract --frame')")
          ->type_name("F")
          ->check(CLI::IsMember({"world", "axis-aligned", "index"}).description(""))
          ->capture_default_str();
  command->add_flag("--index-coords", args.index_coords, "Same as --frame index")->excludes(frame);
  command
      ->add_option("--tolerance", args.tolerance,
                   "Largest distance, in cells, of a vertex from the grid edge it sits on "
                   "(0 <= X < 0.25; default 0.001)")
      ->type_name("X")
      ->check(CLI::Range(0.0, 0.25).description(""));
  command
      ->add_option("--normals", args.normals,
                   "Expected normal direction: decreasing (saddle's default), increasing "
                   "(extract --flip) or either")
      ->type_name("DIR")
      ->check(CLI::IsMember({"decreasing", "increasing", "either"}).description(""))
      ->capture_default_str();
  command
      ->add_option("--max-displacement", args.max_displacement,
                   "Fail the geometry check when a vertex is farther than X cells from the "
                   "trilinear surface (default: no limit; the largest displacement is reported)")
      ->type_name("X")
      ->check(CLI::Range(0.0, 1e300).description(""));
  command->add_flag("--skip-geometry", args.skip_geometry,
                    "Check topology only, not vertex positions");
  command->add_flag("--skip-self-intersections", args.skip_self_intersections,
                    "Do not test triangle pairs for intersections");
  command->add_flag("--closed", args.closed,
                    "The mesh is a closed solid (extract --closed): check the caps, closedness and "
                    "the enclosed volume too");
  command->add_flag("--subset", args.subset,
                    "The mesh holds only some components (extract --largest, --min-triangles, "
                    "--min-volume): skip the checks against the whole surface");
  command->add_option("--threads", args.threads, "Worker threads (0: all hardware threads)")
      ->type_name("N")
      ->check(at_least(0))
      ->capture_default_str();
  command->footer(exit_code_footer());
  return command;
}

int run_verify(const VerifyArgs& args) {
  require_finite_threshold(args.iso);
  // The report must not replace what it reports on: checked before, and (for the volume's
  // data files, known only once its header is read) after reading, before any writing.
  std::vector<NamedFile> outputs;
  if (!args.json_path.empty()) {
    outputs.push_back({"--json", args.json_path});
    require_output_directory(args.json_path);
  }
  const NamedFile mesh_input{"the mesh", args.mesh};
  require_outputs_spare_inputs(outputs, {{"the input volume", args.volume}, mesh_input});

  // Progress goes to stderr (a terminal only): stdout carries the report.
  ProgressBar read_bar(fmt::format("saddle: reading {}", args.volume), true);
  VolumeInfo info;
  const Volume volume = read_volume(args.volume, to_layout(args.layout), &info, read_bar.callback());
  read_bar.finish();
  std::vector<NamedFile> inputs = volume_inputs(args.volume, info.files);
  inputs.push_back(mesh_input);
  require_outputs_spare_inputs(outputs, inputs);
  const Mesh mesh = read_mesh(args.mesh);

  VerifyOptions options;
  options.frame = args.index_coords ? Frame::index : *parse_frame(args.frame);
  if (args.tolerance) options.edge_tolerance = *args.tolerance;
  options.check_geometry = !args.skip_geometry;
  if (args.max_displacement) options.max_displacement = *args.max_displacement;
  options.check_self_intersections = !args.skip_self_intersections;
  options.threads = args.threads;
  options.closed = args.closed;
  options.subset = args.subset;
  options.normals = args.normals == "increasing" ? NormalDirection::toward_increasing
                    : args.normals == "either"   ? NormalDirection::either
                                                 : NormalDirection::toward_decreasing;
  ProgressBar verify_bar("saddle: verifying", true);
  options.progress = verify_bar.callback();
  const VerifyReport report = verify_mesh(volume, args.iso, mesh, options);
  verify_bar.finish();

  std::string text = report.text();
  if (text.empty() || text.back() != '\n') text.push_back('\n');
  // With --json -, stdout carries the JSON alone, so that it can be piped into a parser.
  if (!is_stdout(args.json_path)) print_out(text);
  if (!args.json_path.empty()) {
    std::string json = report.json();
    if (json.empty() || json.back() != '\n') json.push_back('\n');
    write_text_atomic(args.json_path, json);
  }
  return report.passed() ? 0 : 1;
}

}  // namespace saddle::cli

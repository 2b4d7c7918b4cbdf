// saddle extract — volume in, one mesh file per threshold out.
//
// Order of work is chosen so that nothing is written unless it can be written whole: first
// every option is checked (thresholds, method, output names and directories), then the volume
// is read and scanned for NaN/Inf (by the Extractor or the plain scan), and only then are meshes extracted and
// written, each atomically by saddle::write_mesh.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstdio>
#include <cctype>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#ifdef SADDLE_MPI
#include "cli_distributed.hpp"
#include "saddle/distributed.hpp"
#endif
#include "console.hpp"
#include "mesh_capabilities.hpp"
#include "output_guard.hpp"
#include "progress.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "measures_report.hpp"
#include "saddle/io.hpp"
#include "saddle/measure.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace saddle::cli {

namespace fs = std::filesystem;

namespace {

// The demo field is designed around this level (see make_demo_volume).
constexpr double kDemoThreshold = 0.0;
// From this many thresholds on, the min-max octree is built once and queried per threshold.
constexpr std::size_t kOctreeThresholds = 2;
constexpr const char* kIsoPlaceholder = "{iso}";

// "{iso}" in the pattern is replaced by the threshold; otherwise, when there are several
// thresholds, "-iso<T>" goes before the extension (surface.ply -> surface-iso100.ply).
fs::path output_for(const std::string& pattern, double iso, bool several) {
  if (is_stdout(pattern)) return pattern;  // every mesh to stdout: refused as two outputs
  const std::string value = format_number(iso);
  std::string name = pattern;
  bool replaced = false;
  for (std::size_t at = name.find(kIsoPlaceholder); at != std::string::npos;
       at = name.find(kIsoPlaceholder, at + value.size())) {
    name.replace(at, std::string_view(kIsoPlaceholder).size(), value);
    replaced = true;
  }
  if (replaced || !several) return name;
  const fs::path path(name);
  return path.parent_path() / (path.stem().string() + "-iso" + value + path.extension().string());
}

bool layout_given(const LayoutArgs& layout) {
  for (const CLI::Option* option :
       {layout.dims_option, layout.type_option, layout.endian_option, layout.header_skip_option,
        layout.spacing_option, layout.origin_option}) {
    if (option->count() > 0) return true;
  }
  return false;
}

std::vector<double> thresholds(const ExtractArgs& args) {
  std::vector<double> isos = args.isos;
  if (isos.empty()) {
    if (!args.input.empty()) {
      throw Error(ErrorCode::usage, "--iso", "a threshold is required when extracting from a file",
                  fmt::format("add --iso T; 'saddle info {}' shows the value range", args.input));
    }
    isos.push_back(kDemoThreshold);
  }
  for (double iso : isos) require_finite_threshold(iso);
  std::vector<double> sorted = isos;
  std::sort(sorted.begin(), sorted.end());
  if (auto dup = std::adjacent_find(sorted.begin(), sorted.end()); dup != sorted.end()) {
    throw Error(ErrorCode::usage, "--iso",
                fmt::format("threshold {} is given more than once", format_number(*dup)));
  }
  return isos;
}

std::optional<MeshFormat> format_named(const std::string& name) {
  if (name == "ply") return MeshFormat::ply;
  if (name == "obj") return MeshFormat::obj;
  if (name == "stl") return MeshFormat::stl;
  if (name == "off") return MeshFormat::off;
  if (name == "vtp") return MeshFormat::vtp;
  if (name == "glb") return MeshFormat::glb;
  return std::nullopt;
}

MeshWriteOptions write_options(const ExtractArgs& args) {
  // --format wins over the extension; standard output has none, so it needs --format.
  const std::optional<MeshFormat> format =
      !args.format.empty() ? format_named(args.format) : mesh_format_from_path(args.output);
  if (!format && is_stdout(args.output)) {
    throw Error(ErrorCode::usage, "-o -", "standard output has no extension to tell the format",
                "add --format ply, obj, stl, off, vtp or glb");
  }
  if (!format) {
    throw Error(ErrorCode::usage, args.output, "cannot tell the mesh format from the file name",
                "end it in .ply, .obj, .stl, .off, .vtp or .glb, or give --format");
  }
  require_format_supports(*format, {args.normals, args.values, args.ascii, args.components});
  // Binary bytes on a terminal garble it (and may send it control sequences) and help no one;
  // a user who really wants them there can pipe through cat.
  const bool binary = *format == MeshFormat::stl || *format == MeshFormat::vtp ||
                      *format == MeshFormat::glb || (*format == MeshFormat::ply && !args.ascii);
  if (binary && is_stdout(args.output) && ::isatty(STDOUT_FILENO) == 1) {
    throw Error(ErrorCode::usage, "-o -",
                fmt::format("standard output is a terminal and {} output is binary; nothing was "
                            "written",
                            args.format),
                "redirect it to a file (> mesh) or a pipe, or choose text: --format obj, off, or "
                "ply with --ascii");
  }
  MeshWriteOptions options;
  options.format = format;
  options.ascii = args.ascii && *format == MeshFormat::ply;
  return options;
}

Volume read_input(const ExtractArgs& args, VolumeInfo& info) {
  if (args.input.empty()) return make_demo_volume();
  ProgressBar bar(fmt::format("saddle: reading {}", args.input), !args.quiet);
  Volume volume = read_volume(args.input, to_layout(args.layout), &info, bar.callback());
  bar.finish();
  // World coordinates follow the direction matrix; the axis-aligned frame drops it, which
  // places a flipped or rotated scan elsewhere than its world position: say so.
  if (info.dicom && info.dicom->series.size() > 1 && args.layout.dicom_series.empty() && !args.quiet) {
    eprint("saddle: note: {}: {} series; built {} (pick another with --series UID, listed by 'saddle info')\n",
           args.input, info.dicom->series.size(), info.dicom->chosen_uid);
  }
  const bool identity = volume.direction() == std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1};
  if (args.frame == "axis-aligned" && !identity && !args.quiet) {
    eprint("saddle: warning: {} has a direction matrix that --frame axis-aligned ignores; "
           "the mesh is not at its world position (see 'saddle info')\n",
           args.input);
  }
  return volume;
}

// --iso takes every value up to the next option, so in `--iso 100 150 head.nrrd` it also
// receives the input file; a last value that is not a number is that file when no other INPUT
// was given (options run after the positional INPUT has been stored).
void parse_isos(const std::vector<std::string>& texts, ExtractArgs& args) {
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const std::string& text = texts[i];
    char* end = nullptr;
    const double value = text.empty() ? 0.0 : std::strtod(text.c_str(), &end);
    if (!text.empty() && *end == '\0') {
      args.isos.push_back(value);
      continue;
    }
    if (i + 1 == texts.size() && i > 0 && args.input.empty()) {
      args.input = text;
      continue;
    }
    throw CLI::ValidationError("--iso", fmt::format("'{}' is not a number", text));
  }
}

int resolved_threads(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// What streaming cannot do (the whole mesh at once, or formats without a streaming writer);
// empty when the request can stream.
std::string unstreamable_option(const ExtractArgs& args, const MeshWriteOptions& mesh_options) {
  if (args.input.empty()) return "the demo volume";
  if (args.input == "-") return "standard input";
  if (args.closed) return "--closed";
  if (args.smooth != 0) return "--smooth";
  if (args.interpolant != "trilinear") return "--interpolant";
  if (args.largest > 0 || args.min_triangles > 0 || args.min_volume > 0.0) return "component filters";
  if (args.components) return "--components";
  if (args.verify) return "--verify";
  if (mesh_options.format == MeshFormat::vtp || mesh_options.format == MeshFormat::glb) return "VTP and GLB output";
  return {};
}

// The memory the in-memory path needs, roughly: the samples, and for the mesh and the
// counting pass's records about 1.5 bytes per cell (the 1024^3 uint8 gyroid, 60.9 M
// triangles, peaks at 2.5 GB).
std::uint64_t in_memory_estimate(const VolumeView& g) {
  const std::uint64_t samples = g.sample_count();
  return samples * scalar_size(g.type) + samples + samples / 2;
}

// MemAvailable, or SADDLE_AVAILABLE_MEMORY (bytes) when set: the tests' way to stand for a
// machine that is smaller than the volume.
std::uint64_t available_memory() {
  if (const char* text = std::getenv("SADDLE_AVAILABLE_MEMORY"); text && *text)
    return std::strtoull(text, nullptr, 10);
  return available_memory_bytes();
}

// What every extraction of the command shares, in memory or in slabs: method, attributes,
// orientation, frame, threads.
ExtractOptions extraction_options_of(const ExtractArgs& args, Method method) {
  ExtractOptions options;
  options.method = method;
  options.normals = args.normals;
  options.values = args.values;
  options.flip = args.flip;
  options.frame = *parse_frame(args.frame);
  options.threads = args.threads;
  return options;
}

// --split-vertices: 0 when absent, else the most vertices a part holds.
std::uint64_t split_vertices_of(const ExtractArgs& args) {
  if (args.split_vertices.empty()) return 0;
  const std::uint64_t most = max_mesh_vertices();
  if (args.split_vertices == "max") return most;
  const std::string& text = args.split_vertices;
  const bool digits = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const std::uint64_t n = digits && text.size() <= 19 ? std::strtoull(text.c_str(), nullptr, 10) : 0;
  if (n == 0 || n > most)
    throw Error(ErrorCode::usage, "--split-vertices",
                fmt::format("'{}' is not a vertex count from 1 to {}", text, group_digits(most)),
                "give a count, or 'max' for the most 32-bit indices number");
  return n;
}

// A split writes NAME-partK.EXT for K = 0, 1, ...: none of them may be an input or another
// output. The number of parts is known only once written, so every file of the form is
// compared (the names that exist now).
void require_parts_spare(const std::vector<fs::path>& outputs, const std::vector<NamedFile>& files) {
  for (const fs::path& out : outputs) {
    const std::string prefix = out.stem().string() + "-part", ext = out.extension().string();
    for (const NamedFile& f : files) {
      const std::string name = f.path.filename().string();
      if (name.size() <= prefix.size() + ext.size() || name.compare(0, prefix.size(), prefix) != 0 ||
          name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
        continue;
      const std::string number = name.substr(prefix.size(), name.size() - prefix.size() - ext.size());
      if (!std::all_of(number.begin(), number.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
      std::error_code ec;
      if (!fs::equivalent(f.path.parent_path().empty() ? "." : f.path.parent_path(),
                          out.parent_path().empty() ? "." : out.parent_path(), ec))
        continue;
      throw Error(ErrorCode::usage, f.path.string(),
                  fmt::format("{} would be overwritten by a part of -o {} (--split-vertices writes {}-partK{})", f.role,
                              out.string(), out.stem().string(), ext),
                  "choose another -o");
    }
  }
}

// The samples of a volume held in memory, served a slab at a time: a split of a volume that
// was read whole (standard input, the demo volume, the formats that cannot stream) goes
// through the same pass as a streamed one, hence the same parts.
class ViewSlabSource final : public SlabSource {
 public:
  ViewSlabSource(const Volume& volume, VolumeInfo info) : view_(volume.view()), info_(std::move(info)) {
    geometry_ = view_;
    geometry_.data = nullptr;
  }
  const VolumeView& geometry() const noexcept override { return geometry_; }
  const VolumeInfo& info() const noexcept override { return info_; }
  void read(std::int64_t k0, std::int64_t k1, std::byte* out) override {
    const std::uint64_t layer = static_cast<std::uint64_t>(view_.dims[0] * view_.dims[1]) * scalar_size(view_.type);
    std::memcpy(out, view_.data + static_cast<std::uint64_t>(k0) * layer, static_cast<std::uint64_t>(k1 - k0) * layer);
  }
  std::uint64_t working_bytes() const noexcept override { return 0; }

 private:
  VolumeView view_, geometry_;
  VolumeInfo info_;
};

int run_extract_stream(const ExtractArgs& args, const std::vector<double>& isos, const std::vector<fs::path>& outputs,
                       const std::vector<NamedFile>& named_outputs, SlabSource& source, std::uint64_t memory_limit,
                       const MeshWriteOptions& mesh_options, Method method) {
  require_outputs_spare_inputs(named_outputs, volume_inputs(args.input, source.info().files));
  const std::uint64_t split = split_vertices_of(args);
  if (split) require_parts_spare(outputs, volume_inputs(args.input, source.info().files));
  std::vector<StreamTarget> targets;
  for (std::size_t i = 0; i < isos.size(); ++i) {
    StreamTarget t;
    t.iso = isos[i];
    t.write = mesh_options;
    t.write.progress = {};
    if (is_stdout(outputs[i].string())) {
      t.fd = STDOUT_FILENO;
      t.path = "standard output";
    } else {
      t.path = outputs[i];
    }
    targets.push_back(std::move(t));
  }
  ExtractOptions options = extraction_options_of(args, method);
  StreamOptions stream;
  stream.memory_limit = memory_limit;
  stream.split_vertices = split;
  ProgressBar bar(isos.size() > 1 ? fmt::format("saddle: {} surfaces: extracting in slabs", isos.size())
                                  : fmt::format("saddle: iso {}: extracting in slabs", format_number(isos.front())),
                  !args.quiet);
  options.progress = bar.callback();
  const StreamStats st = extract_stream(source, targets, options, stream);
  bar.finish();
  const std::uint64_t peak = peak_resident_bytes();
  const VolumeView& g = source.geometry();
  nlohmann::ordered_json stats_list = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < isos.size(); ++i) {
    const ExtractStats& s = st.surfaces[i];
    const std::vector<StreamPart>* parts = split ? &st.parts[i] : nullptr;
    if (!args.quiet) {
      const std::string where =
          !parts ? outputs[i].string()
          : parts->size() == 1
              ? fmt::format("{} (1 part)", parts->front().path.string())
              : fmt::format("{} ... {} ({} parts)", parts->front().path.string(), parts->back().path.string(), parts->size());
      eprint("saddle: {} vertices, {} triangles in {:.3f} s ({}, iso {}) -> {}\n", group_digits(st.vertices[i]),
             group_digits(st.triangles[i]), st.seconds, method_name(method), format_number(isos[i]), where);
      // A part of an earlier run with more parts is left alone, but named: it is not of this mesh.
      if (parts && fs::exists(part_path(outputs[i], parts->size())))
        eprint("saddle: warning: {} is not part of this mesh ({} part{}); it was left as it was\n",
               part_path(outputs[i], parts->size()).string(), parts->size(), parts->size() == 1 ? "" : "s");
      if (st.triangles[i] == 0)
        eprint("saddle: warning: no surface at iso {}; the threshold may lie outside the value range (see 'saddle info')\n",
               format_number(isos[i]));
    }
    stats_list.push_back({
        {"input", args.input},
        {"output", outputs[i].string()},
        {"method", std::string(method_name(method))},
        {"iso", isos[i]},
        {"threads", resolved_threads(args.threads)},
        {"dims", g.dims},
        {"type", std::string(scalar_name(g.type))},
        {"read_seconds", st.read_seconds},
        {"extract_seconds", st.seconds},
        {"write_seconds", st.write_seconds},
        {"vertices", st.vertices[i]},
        {"triangles", st.triangles[i]},
        {"crossed_cells", s.crossed_cells},
        {"ambiguous_cells", s.ambiguous_cells},
        {"interior_vertices", s.interior_vertices},
        {"max_triangles_per_cell", s.max_triangles_per_cell},
        {"streaming",
         {{"memory_limit", memory_limit},
          {"slab_layers", st.plan.slab_layers},
          {"slabs", st.slabs},
          {"bytes_read", st.bytes_read},
          {"bytes_written", st.bytes_written[i]},
          {"estimated_peak_bytes", st.plan.estimated_peak},
          {"hold_bytes", st.plan.hold_bytes},
          {"held_bytes", st.held_bytes[i]},
          {"spooled_bytes", st.spooled_bytes[i]},
          {"held_peak_bytes", st.held_peak_bytes},
          {"finish_seconds", st.finish_seconds},
          {"write_wait_seconds", st.write_wait_seconds}}},
        {"peak_rss_bytes", peak},
    });
    if (parts) {
      nlohmann::ordered_json list = nlohmann::ordered_json::array();
      for (const StreamPart& p : *parts)
        list.push_back({{"output", p.path.string()},
                        {"vertices", p.vertices},
                        {"triangles", p.triangles},
                        {"cell_layers", {p.first_layer, p.end_layer}},
                        {"bytes_written", p.bytes_written}});
      stats_list.back()["split_vertices"] = split;
      stats_list.back()["parts"] = std::move(list);
    }
  }
  if (!args.quiet)
    eprint("saddle: streamed {} slab{} of up to {} layers{}; peak resident memory {}\n", st.slabs, st.slabs == 1 ? "" : "s",
           st.plan.slab_layers,
           memory_limit ? fmt::format(" under a memory limit of {}", human_bytes(memory_limit)) : std::string(),
           human_bytes(peak));
  if (!args.stats_path.empty()) {
    const nlohmann::ordered_json& document = isos.size() > 1 ? stats_list : stats_list.front();
    write_text_atomic(args.stats_path, document.dump(2) + "\n");
  }
  return 0;
}

}  // namespace

CLI::App* add_extract_command(CLI::App& app, ExtractArgs& args) {
  CLI::App* command = app.add_subcommand(
      "extract",
      "Extract isosurfaces from a volume (without INPUT: from the built-in demo volume)");
  command
      ->add_option("INPUT", args.input,
                   "Volume: raw (needs --dims and --type), .nrrd/.nhdr, .mha/.mhd, .vtk, .vti, "
                   ".nii/.nii.gz")
      ->type_name("");
  add_layout_options(*command, args.layout);
  command
      ->add_option_function<std::vector<std::string>>(
          "--iso", [&args](const std::vector<std::string>& texts) { parse_isos(texts, args); },
          "Threshold(s): --iso 100 150 or --iso 100 --iso 150, one surface each "
          "(required with INPUT; demo: 0)")
      ->type_name("T")
      ->expected(1, CLI::detail::expected_max_vector_size)
      ->allow_extra_args(true);
  command
      ->add_option("-o,--output", args.output,
                   "Mesh file (.ply .obj .stl .off .vtp .glb; '-': stdout, with --format); with several "
                   "--iso put {iso} in the name, or -iso<T> is inserted before the extension")
      ->type_name("OUT")
      ->capture_default_str();
  command
      ->add_option("--format", args.format,
                   "Mesh format, overriding the extension; required with -o - (stdout)")
      ->type_name("ply|obj|stl|off|vtp|glb")
      ->check(CLI::IsMember({"ply", "obj", "stl", "off", "vtp", "glb"}).description(""));
  command->add_option("--method", args.method, "mc, greedy or saddle (topologically correct)")
      ->type_name("M")
      ->check(method_validator())
      ->capture_default_str();
  command->add_flag("--normals", args.normals,
                    "Write per-vertex normals from the gradient (.ply .obj .vtp .glb)");
  command->add_flag("--values", args.values,
                    "Write each vertex's interpolated value, i.e. T up to edge clamping (.ply .vtp .glb)");
  command->add_flag("--flip", args.flip, "Reverse orientation: normals toward increasing values");
  command
      ->add_option("--smooth", args.smooth,
                   "Constrained Taubin smoothing, N iterations: vertices stay on their grid "
                   "edges and in their cells, the topology is kept (normals then from the mesh)")
      ->type_name("N")
      ->check(at_least(0))
      ->capture_default_str();
  command
      ->add_option("--interpolant", args.interpolant,
                   "Surface the vertices lie on: trilinear, or smoothstep (a C1 trimonotonic "
                   "interpolant; same topology)")
      ->type_name("I")
      ->check(CLI::IsMember({"trilinear", "smoothstep"}).description(""))
      ->capture_default_str();
  command
      ->add_option("--frame", args.frame,
                   "Coordinates of the mesh: world (origin + direction * (spacing * index), in "
                   "the file's own space), axis-aligned (origin + spacing * index, direction "
                   "ignored) or index")
      ->type_name("F")
      ->check(CLI::IsMember({"world", "axis-aligned", "index"}).description(""))
      ->capture_default_str();
  command->add_flag("--ascii", args.ascii,
                    "ASCII PLY instead of binary little-endian (.obj .off are text; not .stl .vtp .glb)");
  command->add_option("--threads", args.threads, "Worker threads (0: all hardware threads)")
      ->type_name("N")
      ->check(at_least(0))
      ->capture_default_str();
  command->add_flag("-q,--quiet", args.quiet,
                    "No progress bar, summary line or warnings (errors and verify failures "
                    "are still printed)");
  command->add_flag("--verify", args.verify,
                    "Check each mesh with saddle's independent verifier; exit 1 if one fails");
  command
      ->add_option("--stats", args.stats_path,
                   "Write timings and counts as JSON (an array when several --iso; '-': stdout)")
      ->type_name("FILE");
  command->add_flag("--closed", args.closed,
                    "Close the surface on the volume's box faces: every component a closed solid "
                    "(not with --method mc)");
  command->add_option("--largest", args.largest, "Keep the N components of largest area")
      ->type_name("N")
      ->check(CLI::PositiveNumber.description(""));
  command->add_option("--min-triangles", args.min_triangles, "Keep components of at least K triangles")
      ->type_name("K");
  command
      ->add_option("--min-volume", args.min_volume,
                   "Keep closed components enclosing at least V (world units cubed; needs --closed)")
      ->type_name("V")
      ->check(CLI::NonNegativeNumber.description(""));
  command->add_flag("--components", args.components,
                    "Write each vertex's and face's component id (PLY property 'component')");
  command
      ->add_option("--memory-limit", args.memory_limit,
                   "Extract in z-slabs read on demand, keeping peak memory under SIZE (e.g. 2G, 512M); "
                   "meshes stream to their files (.ply .stl .obj .off). Without it, saddle streams by "
                   "itself when the volume would not fit in available memory")
      ->type_name("SIZE");
  command
      ->add_option("--split-vertices", args.split_vertices,
                   "Write each surface as parts by z-range of at most N vertices each (or 'max': "
                   "4,294,967,294, what 32-bit indices number), OUT-part0.EXT, OUT-part1.EXT, ...; the "
                   "vertices on a cut are in both parts")
      ->type_name("N|max");
  command->footer(exit_code_footer());
  return command;
}

int run_extract(const ExtractArgs& args) {
  // Everything that can be checked without the volume is checked before reading it.
  const std::vector<double> isos = thresholds(args);
  if (args.input.empty() && layout_given(args.layout)) {
    throw Error(ErrorCode::usage, "extract",
                "layout flags describe an INPUT file, but none is given",
                "name the volume file, or drop the layout flags to use the demo volume");
  }
  const Method method = *parse_method(args.method);
  if (args.closed && method == Method::mc) {
    throw Error(ErrorCode::usage, "--closed", "the mc method can crack on ambiguous faces, so its mesh cannot be closed into a solid",
                "use --method saddle (the default) or greedy");
  }
  if (args.min_volume > 0.0 && !args.closed) {
    throw Error(ErrorCode::usage, "--min-volume", "only closed components enclose a volume",
                "add --closed, or filter with --largest or --min-triangles");
  }
  ComponentFilter filter;
  filter.largest = args.largest;
  filter.min_triangles = args.min_triangles;
  filter.min_volume = args.min_volume;
  const MeshWriteOptions mesh_options = write_options(args);
  const bool several = isos.size() > 1;
  if (several && is_stdout(args.output)) {
    throw Error(ErrorCode::usage, "-o -",
                fmt::format("{} thresholds make {} meshes, but standard output holds one; "
                            "nothing was written",
                            isos.size(), isos.size()),
                "give -o a file name (with {iso} where the threshold goes), or run saddle once "
                "per threshold");
  }
  std::vector<fs::path> outputs;
  std::vector<NamedFile> named_outputs;
  for (double iso : isos) {
    outputs.push_back(output_for(args.output, iso, several));
    require_output_directory(outputs.back());
    named_outputs.push_back(
        {several ? fmt::format("-o (iso {})", format_number(iso)) : "-o", outputs.back()});
  }
  if (!args.stats_path.empty()) {
    require_output_directory(args.stats_path);
    named_outputs.push_back({"--stats", args.stats_path});
  }
  // No output may overwrite another or an input: the volume itself before reading it, its
  // detached data files (named in its header) once read, and all of it before any writing.
  require_distinct_outputs(named_outputs);
  if (!args.input.empty()) {
    require_outputs_spare_inputs(named_outputs, {{"the input volume", args.input}});
  }

  const std::uint64_t split = split_vertices_of(args);
  if (split) {
    if (is_stdout(args.output))
      throw Error(ErrorCode::usage, "--split-vertices", "a mesh split into parts needs a file name for each part",
                  "give -o a file name");
    std::string fixed = unstreamable_option(args, mesh_options);
    if (fixed == "the demo volume" || fixed == "standard input") fixed.clear();
    if (!fixed.empty())
      throw Error(ErrorCode::usage, "--split-vertices",
                  fmt::format("{} cannot be combined with a split into parts (it needs the whole mesh)", fixed),
                  "drop --split-vertices, or " + fixed);
    std::vector<NamedFile> others;
    for (const NamedFile& f : named_outputs)
      if (f.role == "--stats") others.push_back(f);
    if (!args.input.empty()) others.push_back({"the input volume", args.input});
    require_parts_spare(outputs, others);
  }

#ifdef SADDLE_MPI
  // Started by mpirun or srun: every rank meshes its slab into the same files.
  if (distributed::launched())
    return run_extract_distributed(args, isos, outputs, mesh_options, extraction_options_of(args, method), split,
                                   [&](const VolumeInfo& info) {
                                     require_outputs_spare_inputs(named_outputs, volume_inputs(args.input, info.files));
                                     if (split) require_parts_spare(outputs, volume_inputs(args.input, info.files));
                                   });
#endif

  // Out-of-core: asked for with --memory-limit, or chosen when the in-memory path would not
  // fit in the memory available now.
  std::unique_ptr<SlabSource> source;
  std::uint64_t memory_limit = 0;
  const std::string unstreamable = unstreamable_option(args, mesh_options);
  if (!args.memory_limit.empty()) {
    memory_limit = parse_memory_size(args.memory_limit);
    if (!unstreamable.empty())
      throw Error(ErrorCode::usage, "--memory-limit",
                  fmt::format("{} cannot be combined with extraction in slabs", unstreamable),
                  "drop --memory-limit to extract in memory");
    source = open_slab_source(args.input, to_layout(args.layout));
  } else if (unstreamable.empty()) {
    std::unique_ptr<SlabSource> candidate;
    try {
      candidate = open_slab_source(args.input, to_layout(args.layout));
    } catch (const Error&) {
      // Not streamable (or not readable: the in-memory reader says why).
    }
    const std::uint64_t available = available_memory();
    if (candidate && available > 0 && in_memory_estimate(candidate->geometry()) > available) {
      memory_limit = available / 4 * 3;
      if (!args.quiet)
        eprint("saddle: note: {} needs about {} in memory but {} is available: extracting in slabs under a "
               "memory limit of {} (choose one with --memory-limit)\n",
               args.input, human_bytes(in_memory_estimate(candidate->geometry())), human_bytes(available),
               human_bytes(memory_limit));
      source = std::move(candidate);
    }
  }
  if (source) return run_extract_stream(args, isos, outputs, named_outputs, *source, memory_limit, mesh_options, method);

  const Stopwatch read_clock;
  VolumeInfo volume_info;
  const Volume volume = read_input(args, volume_info);
  const double read_seconds = read_clock.seconds();
  if (!args.input.empty()) {
    require_outputs_spare_inputs(named_outputs, volume_inputs(args.input, volume_info.files));
  }
  if (split) {
    ViewSlabSource held(volume, volume_info);
    return run_extract_stream(args, isos, outputs, named_outputs, held, 0, mesh_options, method);
  }

  // The library only knows the volume, the user knows the file: a problem with the samples
  // (NaN/Inf, found by the scan before any extraction) names the input.
  const auto name_input = [&](const Error& e) {
    return Error(e.code(), args.input,
                 e.context().empty() || e.context() == "volume" ? e.problem()
                                                                : e.context() + ": " + e.problem(),
                 e.hint());
  };
  // Building the min-max octree is a pass over every sample that costs more than the plain
  // scan's classification of every cell, the most it can save per threshold (bench/README.md,
  // "One-shot extraction"): it is built only for enough thresholds to pay it back. Both paths
  // give the same bytes (tests/cli/cli_oneshot_test.cpp).
  std::optional<Extractor> extractor;
  if (isos.size() >= kOctreeThresholds) {
    try {
      extractor.emplace(volume, args.threads);
    } catch (const Error& e) {
      if (args.input.empty() || e.context() == args.input) throw;
      throw name_input(e);
    }
  }

  nlohmann::ordered_json stats_list = nlohmann::ordered_json::array();
  bool all_passed = true;
  for (std::size_t i = 0; i < isos.size(); ++i) {
    const double iso = isos[i];
    ExtractOptions options = extraction_options_of(args, method);
    options.smooth = args.smooth;
    options.interpolant = *parse_interpolant(args.interpolant);
    options.closed = args.closed;
    const std::string phase = fmt::format("saddle: iso {}: ", format_number(iso));
    ProgressBar bar(phase + "extracting", !args.quiet);
    options.progress = bar.callback();

    ExtractStats stats;
    const Stopwatch extract_clock;
    Mesh full = [&] {
      if (extractor) return extractor->extract(iso, options, &stats);
      try {
        return extract(volume, iso, options, &stats);
      } catch (const Error& e) {
        if (args.input.empty() || e.context() != "volume") throw;
        throw name_input(e);
      }
    }();
    const double extract_seconds = extract_clock.seconds();
    bar.finish();
    // The filters keep or drop whole components; --verify (below, after writing) certifies
    // the complete surface, which leaves every property of the components kept as it was.
    FilterSummary filtered;
    std::optional<Mesh> kept;
    if (filter.active()) kept = filter_components(full, filter, &filtered);
    Mesh& mesh = kept ? *kept : full;
    if (args.components) attach_components(mesh);

    ProgressBar write_bar(phase + "writing", !args.quiet);
    MeshWriteOptions write_with_progress = mesh_options;
    write_with_progress.progress = write_bar.callback();
    const Stopwatch write_clock;
    if (is_stdout(outputs[i].string())) {
      write_mesh_to_descriptor(mesh, STDOUT_FILENO, "standard output", write_with_progress);
    } else {
      write_mesh(mesh, outputs[i], write_with_progress);
    }
    const double write_seconds = write_clock.seconds();
    write_bar.finish();

    nlohmann::ordered_json entry = {
        {"input", args.input.empty() ? "(demo)" : args.input},
        {"output", outputs[i].string()},
        {"method", std::string(method_name(method))},
        {"iso", iso},
        {"threads", resolved_threads(args.threads)},
        {"dims", volume.dims()},
        {"type", std::string(scalar_name(volume.type()))},
        {"read_seconds", read_seconds},
        {"octree_build_seconds", extractor ? extractor->octree_build_seconds() : 0.0},
        {"octree_bytes", extractor ? extractor->octree_bytes() : std::uint64_t{0}},
        {"extract_seconds", extract_seconds},
        {"write_seconds", write_seconds},
        {"vertices", mesh.vertex_count()},
        {"triangles", mesh.triangle_count()},
        {"crossed_cells", stats.crossed_cells},
        {"ambiguous_cells", stats.ambiguous_cells},
        {"interior_vertices", stats.interior_vertices},
        {"max_triangles_per_cell", stats.max_triangles_per_cell},
        {"visited_bricks", stats.visited_bricks},
        {"total_bricks", stats.total_bricks},
        {"interpolant", args.interpolant},
        {"smooth_iterations", args.smooth},
        {"smooth_seconds", stats.smooth_seconds},
        {"held_vertices", stats.held_vertices},
    };

    entry["closed"] = args.closed;
    if (filter.active()) {
      entry["kept_components"] = filtered.kept_components;
      entry["dropped_components"] = filtered.dropped_components;
      entry["dropped_triangles"] = filtered.dropped_triangles;
    }
    // Measuring sorts every edge: only when the statistics are asked for.
    if (!args.stats_path.empty()) entry["measures"] = measures_json(measure_mesh(mesh));

    std::string verdict;
    if (args.verify) {
      VerifyOptions verify_options;
      verify_options.threads = args.threads;
      verify_options.frame = options.frame;
      verify_options.closed = args.closed;
      verify_options.normals =
          args.flip ? NormalDirection::toward_increasing : NormalDirection::toward_decreasing;
      ProgressBar verify_bar(phase + "verifying", !args.quiet);
      verify_options.progress = verify_bar.callback();
      const Stopwatch verify_clock;
      const VerifyReport report = verify_mesh(volume, iso, full, verify_options);
      verify_bar.finish();
      entry["verify_seconds"] = verify_clock.seconds();
      entry["verify_passed"] = report.passed();
      verdict = report.passed() ? ", verified" : ", VERIFY FAILED";
      if (!report.passed()) {
        all_passed = false;
        // The failure report is the reason for the exit status, so --quiet does not hide it.
        eprint("saddle: verify failed for iso {} ({}):\n{}\n", format_number(iso),
               outputs[i].string(), report.text());
      }
    }
    entry["peak_rss_bytes"] = peak_rss_bytes();
    stats_list.push_back(std::move(entry));

    if (!args.quiet) {
      eprint("saddle: {} vertices, {} triangles in {:.3f} s ({}, iso {}){} -> {}\n",
             group_digits(mesh.vertex_count()), group_digits(mesh.triangle_count()),
             extract_seconds, method_name(method), format_number(iso), verdict,
             outputs[i].string());
      if (filter.active()) {
        eprint("saddle: kept {} of {} components ({} triangles dropped)\n", group_digits(filtered.kept_components),
               group_digits(filtered.kept_components + filtered.dropped_components),
               group_digits(filtered.dropped_triangles));
      }
      if (mesh.triangle_count() == 0) {
        eprint(
            "saddle: warning: no surface at iso {}; the threshold may lie outside "
            "the value range (see 'saddle info')\n",
            format_number(iso));
      }
    }
  }

  if (!args.stats_path.empty()) {
    const nlohmann::ordered_json& document = several ? stats_list : stats_list.front();
    write_text_atomic(args.stats_path, document.dump(2) + "\n");
  }
  return all_passed ? 0 : 1;
}

}  // namespace saddle::cli

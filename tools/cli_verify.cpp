// saddle verify — check any mesh (ours or another program's) against a volume and threshold.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "console.hpp"
#include "output_guard.hpp"
#include "progress.hpp"
#include "saddle/error.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh_passes.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace saddle::cli {
namespace {

// Vertex and face counts from a PLY header, so that the limit is checked before the mesh is
// read; nullopt for any other file (those are read whole first).
struct MeshCounts {
  std::uint64_t vertices = 0, triangles = 0;
};
std::optional<MeshCounts> ply_header_counts(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r")) return std::nullopt;
  MeshCounts counts;
  bool have_vertices = false, have_faces = false;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "end_header") {
      if (have_vertices && have_faces) return counts;
      return std::nullopt;
    }
    unsigned long long count = 0;
    char name[32] = {};
    if (std::sscanf(line.c_str(), "element %31s %llu", name, &count) == 2) {
      if (std::string(name) == "vertex") {
        counts.vertices = count;
        have_vertices = true;
      } else if (std::string(name) == "face") {
        counts.triangles = count;
        have_faces = true;
      }
    }
  }
  return std::nullopt;
}

// What verify holds under --memory-limit: the volume's samples, the mesh (12 bytes per vertex
// and per triangle) and the checks' working memory.
std::uint64_t verify_total_bytes(const Index3& dims, std::size_t sample_size, const MeshCounts& mesh, bool closed) {
  const std::uint64_t samples = static_cast<std::uint64_t>(dims[0]) * static_cast<std::uint64_t>(dims[1]) *
                                static_cast<std::uint64_t>(dims[2]);
  return samples * sample_size + 12 * mesh.vertices + 12 * mesh.triangles +
         verify_memory_estimate(dims, mesh.vertices, mesh.triangles, closed);
}

std::string gib_text(std::uint64_t bytes) {
  // Rounded up, so that a minimum printed this way is enough.
  const double gib = static_cast<double>(bytes) / static_cast<double>(std::uint64_t{1} << 30);
  if (gib >= 1.0) return fmt::format("{:.1f}G", std::ceil(gib * 10.0) / 10.0);
  if (bytes < (std::uint64_t{1} << 20))
    return fmt::format("{:.0f}K", std::ceil(static_cast<double>(bytes) / static_cast<double>(std::uint64_t{1} << 10)));
  return fmt::format("{:.0f}M", std::ceil(static_cast<double>(bytes) / static_cast<double>(std::uint64_t{1} << 20)));
}

// The mesh as read, held whole for the checks: its arrays as allocated (12 bytes per vertex
// and per triangle, 12 more per vertex with normals, 4 with values).
std::uint64_t mesh_bytes(const Mesh& mesh) {
  return sizeof(Vec3f) * (mesh.positions.capacity() + mesh.normals.capacity()) +
         sizeof(float) * mesh.values.capacity() + sizeof(Triangle) * mesh.triangles.capacity() +
         sizeof(std::uint32_t) * (mesh.vertex_component.capacity() + mesh.triangle_component.capacity());
}

// What reading the mesh holds at its peak besides the finished arrays. PLY, OBJ, STL and OFF
// are read through a window of about 1 MiB (taken as 4 MiB, for a long record); PLY and OFF
// size their arrays from the header, while OBJ and STL grow theirs (the last growth holds the
// old array beside the new one: half the final size more) and STL welds through a table of 4
// bytes per slot, at most four slots per vertex, six while the table grows (old and new). VTP and GLB, and files whose format is
// recognised only from their bytes, are mapped whole.
std::uint64_t reading_extra_bytes(const std::string& path, const Mesh& mesh, std::uint64_t file_size) {
  constexpr std::uint64_t kWindow = std::uint64_t{4} << 20;
  const std::optional<MeshFormat> format = mesh_format_from_path(path);
  if (!format || *format == MeshFormat::vtp || *format == MeshFormat::glb) return file_size;
  if (*format == MeshFormat::ply || *format == MeshFormat::off) return kWindow;
  const std::uint64_t growth = mesh_bytes(mesh) / 2;
  const std::uint64_t table = *format == MeshFormat::stl ? 24 * static_cast<std::uint64_t>(mesh.positions.size()) : 0;
  return kWindow + growth + table;
}

// What a streamed verification holds besides the library's working memory: the mesh, the
// source's decoder and the program itself (code, libraries, the thread pool: measured at
// about 20 MB resident, taken as 32 MiB).
std::uint64_t streamed_held_bytes(const Mesh& mesh, const SlabSource& source) {
  return mesh_bytes(mesh) + source.working_bytes() + (std::uint64_t{32} << 20);
}

int print_report(const VerifyReport& report, const VerifyArgs& args);

bool spill_forced() {
  const char* forced = std::getenv("SADDLE_VERIFY_SPILL");
  return forced != nullptr && std::string(forced) == "1";
}

// It is spilled without being read whole first when its arrays would take more than half the
// limit, or when holding them with what the held checks need at least (the program, the
// volume's reader, OBJ's, GLB's and STL's growth while read, STL's weld table, VTP's mapped
// file, a slab's fixed 64 MiB) would not fit; SADDLE_VERIFY_SPILL=1 spills every mesh that reads in passes
// (tests).
bool spill_first(const std::string& path, const MeshPassReader& reader, const SlabSource& source, std::uint64_t limit) {
  if (spill_forced()) return true;
  const std::uint64_t arrays = 12 * reader.vertex_count() + 12 * reader.face_count();
  if (arrays > limit / 2) return true;
  const std::uint64_t mesh = reader.mesh_vertex_bytes() * reader.vertex_count() + 12 * reader.face_count();
  // OBJ, GLB and STL grow their arrays while read (reading_extra_bytes): half the mesh more at
  // the last growth; STL's weld table besides.
  const MeshFormat format = reader.format();
  const std::uint64_t growth =
      format == MeshFormat::obj || format == MeshFormat::glb || format == MeshFormat::stl ? mesh / 2 : 0;
  const std::uint64_t table = format == MeshFormat::stl ? 24 * reader.vertex_count() : 0;
  // A VTP read whole maps the file and decodes each array beside the mesh (counted as the
  // file and half the mesh more).
  std::uint64_t mapped = 0;
  if (format == MeshFormat::vtp) {
    std::error_code error;
    mapped = std::filesystem::file_size(path, error) + mesh / 2;
    if (error) mapped = mesh;
  }
  const std::uint64_t held = mesh + growth + table + mapped + reader.held_bytes() + source.working_bytes() +
                             (std::uint64_t{32} << 20) + (std::uint64_t{64} << 20);
  return held > limit;
}

// Where the spill and an STL's weld put their temporary files: $TMPDIR, or /tmp.
std::string spill_directory() {
  const char* tmp = std::getenv("TMPDIR");
  return tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
}

// An STL mesh is welded on disk before it can be read in passes (MeshPassReader), which costs a
// sort of its corners; one that surely fits held is read whole without it: the held bound of
// spill_first with the most triangles and vertices the file's size allows (binary: the
// header's count and three vertices per triangle; ASCII: a corner per 13 bytes, the shortest
// "vertex 0 0 0" line).
bool stl_surely_fits_whole(const std::string& path, const SlabSource& source, std::uint64_t limit) {
  if (spill_forced() || mesh_format_from_path(path) != MeshFormat::stl) return false;
  std::error_code error;
  const std::uint64_t size = std::filesystem::file_size(path, error);
  if (error) return false;
  std::uint64_t triangles = size / 13, vertices = size / 13;
  char head[84] = {};
  std::ifstream in(path, std::ios::binary);
  if (size >= 84 && in.read(head, 84)) {
    std::uint32_t count = 0;
    std::memcpy(&count, head + 80, 4);  // little-endian, as the format (and every host saddle runs on)
    if (size == 84 + 50 * std::uint64_t{count}) {
      triangles = count;
      vertices = 3 * std::uint64_t{count};
    }
  }
  const std::uint64_t arrays = 12 * vertices + 12 * triangles;
  const std::uint64_t held = arrays + arrays / 2 + 24 * vertices + source.working_bytes() + (std::uint64_t{96} << 20);
  return arrays <= limit / 2 && held <= limit;
}

// What an STL's weld may hold: half of the limit left besides the program and the volume's
// reader (at least 1 MiB, at most 512 MiB).
MeshPassOptions pass_options(const SlabSource& source, std::uint64_t limit) {
  const std::uint64_t held = source.working_bytes() + (std::uint64_t{36} << 20);
  const std::uint64_t budget = limit > held ? (limit - held) / 2 : 0;
  return {std::clamp<std::uint64_t>(budget, std::uint64_t{1} << 20, std::uint64_t{512} << 20), spill_directory()};
}

// The spilled verification: the mesh is read in passes, each slab's part of it written to an
// unnamed temporary file in $TMPDIR (or /tmp) and read back; the limit covers the vertices' z
// (4 bytes each), the spill buffers and one slab, besides the program and the volume's reader.
int verify_spilling(const VerifyArgs& args, SlabSource& source, VerifyOptions options, std::uint64_t limit,
                    const MeshPassReader& reader) {
  const std::string directory = spill_directory();
  eprint("saddle: note: {}: the mesh ({} vertices, {} faces) is spilled to a temporary file in {} while it is "
         "checked, not held in memory\n",
         args.mesh, reader.vertex_count(), reader.face_count(), directory);
  // The program (32 MiB, as streamed_held_bytes), the volume's decoder, the mesh reader's
  // window and chunks (counted as 4 MiB) and what the reader holds throughout (a VTP's XML).
  const std::uint64_t held = source.working_bytes() + (std::uint64_t{36} << 20) + reader.held_bytes();
  VerifyMeshPasses passes;
  passes.name = args.mesh;
  passes.vertices = reader.vertex_count();
  passes.read = [&](const VerifyMeshPasses::Vertices& vertices, const VerifyMeshPasses::Triangles& triangles) {
    reader.read({vertices, triangles});
  };
  passes.read_whole = [&] { return read_mesh(args.mesh); };
  passes.whole_vertex_bytes = reader.mesh_vertex_bytes();
  passes.held_elsewhere = held;
  passes.spill_directory = directory;
  options.memory_limit = limit;
  ProgressBar verify_bar("saddle: verifying", true);
  options.progress = verify_bar.callback();
  const VerifyReport report = verify_mesh(
      source.geometry(),
      [&](std::int64_t k0, std::int64_t k1, void* out) { source.read(k0, k1, static_cast<std::byte*>(out)); }, args.iso,
      passes, options);
  verify_bar.finish();
  return print_report(report, args);
}

// The mesh alone does not fit: the streamed checks hold it whole (it is not spilled to disk).
// `needed`: the whole need once the mesh is read, or (from a PLY header, before) nullopt.
[[noreturn]] void refuse_mesh(const std::string& mesh_path, const MeshCounts& counts, std::uint64_t mesh,
                              std::optional<std::uint64_t> needed, std::uint64_t limit) {
  throw Error(ErrorCode::too_large, mesh_path,
              fmt::format("the mesh is held whole while it is checked: {} vertices and {} triangles take {} "
                          "(12 bytes per vertex and per triangle, more with normals or values), over "
                          "--memory-limit {}",
                          counts.vertices, counts.triangles, gib_text(mesh), gib_text(limit)),
              needed ? fmt::format("use --memory-limit {} or more", gib_text(*needed))
                     : fmt::format("use --memory-limit {} or more; the checks' slabs come on top", gib_text(mesh)));
}

[[noreturn]] void refuse_limit(const std::string& mesh_path, std::uint64_t needed, std::uint64_t limit) {
  throw Error(ErrorCode::too_large, mesh_path,
              fmt::format("verifying needs about {} of memory (volume, mesh and checks), over --memory-limit {}",
                          gib_text(needed), gib_text(limit)),
              fmt::format("use --memory-limit {} or more", gib_text(needed)));
}

}  // namespace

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
  command
      ->add_option("--memory-limit", args.memory_limit,
                   "Refuse (exit 4, naming the minimum) a verification that would need more memory than "
                   "SIZE (e.g. 2G; K, M, G, T are powers of 1024)")
      ->type_name("SIZE");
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

  const std::uint64_t limit = args.memory_limit.empty() ? 0 : parse_memory_size(args.memory_limit);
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

  // Under --memory-limit a volume that opens for slab reading is checked a slab at a time
  // (VerifyOptions::memory_limit); the limit then covers the mesh, the slabs and the checks.
  std::unique_ptr<SlabSource> source;
  if (limit != 0 && !args.closed) {
    try {
      source = open_slab_source(args.volume, to_layout(args.layout));
    } catch (const Error&) {
      // Not readable a slab at a time: read whole below, the limit refusing what would not fit.
    }
  }
  if (source) {
    std::vector<NamedFile> inputs = volume_inputs(args.volume, source->info().files);
    inputs.push_back(mesh_input);
    require_outputs_spare_inputs(outputs, inputs);
    // A mesh that reads in passes (every format: PLY, OFF, OBJ, GLB, STL, VTP) tells its size
    // before it is held (a header; OBJ, GLB, VTP: one pass over the file; STL: the weld on disk,
    // skipped for a file small enough to fit held whatever it holds): one that would take much
    // of the limit is spilled to disk instead of held.
    const bool passes = mesh_reads_in_passes(args.mesh);
    std::unique_ptr<MeshPassReader> reader;
    if (passes && !stl_surely_fits_whole(args.mesh, *source, limit)) {
      reader = std::make_unique<MeshPassReader>(args.mesh, pass_options(*source, limit));
      if (spill_first(args.mesh, *reader, *source, limit)) return verify_spilling(args, *source, options, limit, *reader);
    }
    {
      // The minimum depends on where the triangles lie: judged once the mesh is read. A mesh
      // that reads in passes and does not fit held is spilled (once this copy is gone).
      const Mesh mesh = read_mesh(args.mesh);
      const std::uint64_t held = streamed_held_bytes(mesh, *source);
      std::error_code size_error;
      const std::uint64_t file = std::filesystem::file_size(args.mesh, size_error);
      const std::uint64_t reading = held + reading_extra_bytes(args.mesh, mesh, size_error ? 0 : file);
      const std::uint64_t needed =
          std::max(reading, held + verify_streaming_minimum(source->geometry(), mesh, options));
      if (needed > limit && !passes) {
        const MeshCounts read_counts{mesh.positions.size(), mesh.triangles.size()};
        if (mesh_bytes(mesh) > limit) refuse_mesh(args.mesh, read_counts, mesh_bytes(mesh), needed, limit);
        refuse_limit(args.mesh, needed, limit);
      }
      if (needed <= limit) {
        options.memory_limit = limit - held;
        ProgressBar verify_bar("saddle: verifying", true);
        options.progress = verify_bar.callback();
        const VerifyReport report = verify_mesh(
            source->geometry(),
            [&](std::int64_t k0, std::int64_t k1, void* out) { source->read(k0, k1, static_cast<std::byte*>(out)); },
            args.iso, mesh, options);
        verify_bar.finish();
        return print_report(report, args);
      }
    }
    if (!reader) reader = std::make_unique<MeshPassReader>(args.mesh, pass_options(*source, limit));
    return verify_spilling(args, *source, options, limit, *reader);
  }

  // Otherwise the need is judged from the headers before anything large is read where the
  // formats allow (a volume that opens for slab reading, a PLY mesh), and again from what was
  // read.
  std::optional<MeshCounts> header_counts;
  if (limit != 0) {
    std::optional<VolumeView> geometry;
    try {
      geometry = open_slab_source(args.volume, to_layout(args.layout))->geometry();
    } catch (const Error&) {
      // Not readable a slab at a time: its size is known once it is read.
    }
    header_counts = ply_header_counts(args.mesh);
    const std::optional<MeshCounts>& counts = header_counts;
    if (geometry && counts) {
      const std::uint64_t needed = verify_total_bytes(geometry->dims, scalar_size(geometry->type), *counts, args.closed);
      if (needed > limit) refuse_limit(args.mesh, needed, limit);
    }
  }

  // Progress goes to stderr (a terminal only): stdout carries the report.
  ProgressBar read_bar(fmt::format("saddle: reading {}", args.volume), true);
  VolumeInfo info;
  const Volume volume = read_volume(args.volume, to_layout(args.layout), &info, read_bar.callback());
  read_bar.finish();
  std::vector<NamedFile> inputs = volume_inputs(args.volume, info.files);
  inputs.push_back(mesh_input);
  require_outputs_spare_inputs(outputs, inputs);
  if (limit != 0 && header_counts) {
    const std::uint64_t needed = verify_total_bytes(volume.dims(), scalar_size(volume.type()), *header_counts, args.closed);
    if (needed > limit) refuse_limit(args.mesh, needed, limit);
  }
  const Mesh mesh = read_mesh(args.mesh);
  std::uint64_t working_limit = 0;
  if (limit != 0) {
    const MeshCounts counts{mesh.positions.size(), mesh.triangles.size()};
    const std::uint64_t needed = verify_total_bytes(volume.dims(), scalar_size(volume.type()), counts, args.closed);
    if (needed > limit) refuse_limit(args.mesh, needed, limit);
    const std::uint64_t held = verify_total_bytes(volume.dims(), scalar_size(volume.type()), counts, args.closed) -
                               verify_memory_estimate(volume.dims(), counts.vertices, counts.triangles, args.closed);
    working_limit = limit - held;
  }

  options.memory_limit = working_limit;
  ProgressBar verify_bar("saddle: verifying", true);
  options.progress = verify_bar.callback();
  const VerifyReport report = verify_mesh(volume, args.iso, mesh, options);
  verify_bar.finish();
  return print_report(report, args);
}

namespace {

int print_report(const VerifyReport& report, const VerifyArgs& args) {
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

}  // namespace

}  // namespace saddle::cli

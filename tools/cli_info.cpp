// saddle info — what a volume file holds, before choosing a threshold.
#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_dicom.hpp"
#include "commands.hpp"
#include "console.hpp"
#include "measures_report.hpp"
#include "saddle/io.hpp"
#include "saddle/measure.hpp"
#include "saddle/volume.hpp"

namespace saddle::cli {

namespace {

constexpr int kHistogramWidth = 40;  // characters of the longest histogram bar

bool is_identity(const std::array<double, 9>& d) {
  return d == std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1};
}

// Column `axis` of the row-major direction matrix: the world direction of that index axis.
Vec3d axis_direction(const std::array<double, 9>& d, int axis) {
  return {d[static_cast<std::size_t>(axis)], d[static_cast<std::size_t>(3 + axis)],
          d[static_cast<std::size_t>(6 + axis)]};
}

std::string format_vec(const Vec3d& v) {
  return fmt::format("{} {} {}", format_number(v[0]), format_number(v[1]), format_number(v[2]));
}

std::string describe_direction(const Volume& volume) {
  const auto& d = volume.direction();
  if (is_identity(d)) return "identity (index axes are the world axes)";
  std::string axes;
  const char* names[] = {"i", "j", "k"};
  for (int axis = 0; axis < 3; ++axis) {
    axes += fmt::format("{}{} -> ({})", axis > 0 ? ", " : "", names[axis],
                        format_vec(axis_direction(d, axis)));
  }
  if (volume.axis_aligned()) return "axis-aligned with flipped or permuted axes: " + axes;
  return "OBLIQUE: " + axes;
}

// The world-frame bounding box of the sample grid (the 8 corner samples through
// origin + direction * (spacing * index)): where a default 'extract' mesh can lie.
std::array<Vec3d, 2> world_box(const Volume& volume) {
  const FrameTransform frame = frame_transform(volume, Frame::world);
  std::array<Vec3d, 2> box{};
  for (int corner = 0; corner < 8; ++corner) {
    Vec3d index{};
    for (int a = 0; a < 3; ++a)
      index[static_cast<std::size_t>(a)] =
          (corner >> a) & 1 ? static_cast<double>(volume.dims()[static_cast<std::size_t>(a)] - 1) : 0.0;
    const Vec3d p = frame.to_frame(index);
    for (std::size_t a = 0; a < 3; ++a) {
      box[0][a] = corner == 0 ? p[a] : std::min(box[0][a], p[a]);
      box[1][a] = corner == 0 ? p[a] : std::max(box[1][a], p[a]);
    }
  }
  return box;
}

std::string describe_world_box(const Volume& volume) {
  const auto box = world_box(volume);
  return fmt::format("x {} .. {}, y {} .. {}, z {} .. {}", format_number(box[0][0]), format_number(box[1][0]),
                     format_number(box[0][1]), format_number(box[1][1]), format_number(box[0][2]),
                     format_number(box[1][2]));
}

Index3 index3(const Volume& volume, std::uint64_t linear) {
  const auto nx = static_cast<std::uint64_t>(volume.dims()[0]);
  const auto ny = static_cast<std::uint64_t>(volume.dims()[1]);
  return {static_cast<std::int64_t>(linear % nx), static_cast<std::int64_t>((linear / nx) % ny),
          static_cast<std::int64_t>(linear / (nx * ny))};
}

bool has_finite_samples(const Volume& volume, const VolumeStats& stats) {
  return stats.nan_count + stats.inf_count < volume.sample_count();
}

// The whole report as one string, so that it reaches stdout in one checked write.
std::string text_report(const InfoArgs& args, const Volume& volume, const VolumeInfo& info,
                        const VolumeStats& stats) {
  std::string text;
  auto out = std::back_inserter(text);
  const Index3& dims = volume.dims();
  fmt::format_to(out, "file:        {}\n", args.input);
  fmt::format_to(out, "format:      {}, {} encoding\n", volume_format_name(info.format),
                 info.encoding.empty() ? "raw" : info.encoding);
  fmt::format_to(out, "dims:        {} x {} x {} ({} samples, {})\n", dims[0], dims[1],
                 dims[2], group_digits(volume.sample_count()), human_bytes(volume.byte_count()));
  fmt::format_to(out, "type:        {}\n", scalar_name(volume.type()));
  fmt::format_to(out, "spacing:     {}\n", format_vec(volume.spacing()));
  fmt::format_to(out, "origin:      {}\n", format_vec(volume.origin()));
  fmt::format_to(out, "direction:   {}\n", describe_direction(volume));
  fmt::format_to(out, "space:       {}\n", info.space.empty() ? "not named by the file" : info.space);
  fmt::format_to(out, "world box:   {}\n", describe_world_box(volume));
  if (info.rescale) {
    const double intercept = info.rescale->intercept;
    fmt::format_to(out, "rescale:     value = {} * stored {} {} ({}); stored {}, read as {}\n",
                   format_number(info.rescale->slope), intercept < 0 ? '-' : '+',
                   format_number(std::abs(intercept)), info.rescale->source,
                   scalar_name(info.rescale->stored_type), scalar_name(volume.type()));
  }
  if (info.dicom) text += dicom_text(*info.dicom);
  if (!info.notes.empty()) fmt::format_to(out, "notes:       {}\n", info.notes);
  if (has_finite_samples(volume, stats)) {
    fmt::format_to(out, "range:       {} .. {}\n", format_number(stats.min),
                   format_number(stats.max));
  } else {
    fmt::format_to(out, "range:       none (no finite samples)\n");
  }
  if (stats.nan_count + stats.inf_count == 0) {
    fmt::format_to(out, "non-finite:  none\n");
  } else {
    const Index3 first = index3(volume, stats.first_nonfinite.value_or(0));
    fmt::format_to(
        out,
        "non-finite:  {} NaN, {} Inf; first at (i={}, j={}, k={}) (extract refuses this "
        "volume)\n",
        group_digits(stats.nan_count), group_digits(stats.inf_count), first[0], first[1], first[2]);
  }

  if (stats.histogram.empty() || !has_finite_samples(volume, stats)) return text;
  const std::uint64_t tallest = *std::max_element(stats.histogram.begin(), stats.histogram.end());
  const double width = (stats.max - stats.min) / static_cast<double>(stats.histogram.size());
  fmt::format_to(out, "histogram:   {} bins over the finite range\n", stats.histogram.size());
  for (std::size_t bin = 0; bin < stats.histogram.size(); ++bin) {
    const double low = stats.min + width * static_cast<double>(bin);
    const std::uint64_t count = stats.histogram[bin];
    // A non-empty bin always shows at least one mark, so that rare values stay visible.
    std::size_t marks =
        tallest == 0 ? 0
                     : static_cast<std::size_t>(static_cast<double>(count) * kHistogramWidth /
                                                static_cast<double>(tallest));
    if (count > 0 && marks == 0) marks = 1;
    fmt::format_to(out, "  {:>12.6g}  {:<{}} {}\n", low, std::string(marks, '#'),
                   kHistogramWidth, group_digits(count));
  }
  return text;
}

nlohmann::ordered_json rescale_json(const VolumeInfo& info) {
  if (!info.rescale) return nullptr;
  return {{"slope", info.rescale->slope},
          {"intercept", info.rescale->intercept},
          {"stored_type", std::string(scalar_name(info.rescale->stored_type))},
          {"source", info.rescale->source}};
}

// `saddle info FILE.h5` without a dataset: the datasets, so that one can be named.
int list_datasets(const InfoArgs& args) {
  const std::vector<VolumeDataset> datasets = list_volume_datasets(args.input);
  auto shape_text = [](const std::vector<std::uint64_t>& shape) {
    std::string s;
    for (std::size_t i = 0; i < shape.size(); ++i) s += fmt::format("{}{}", i ? " x " : "", shape[i]);
    return shape.empty() ? std::string("scalar") : s;
  };
  if (args.json) {
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& d : datasets) {
      list.push_back({{"path", d.path}, {"shape", d.shape}, {"type", d.type}, {"readable", d.readable}});
    }
    print_out(nlohmann::ordered_json{{"file", args.input}, {"format", "hdf5"}, {"datasets", list}}.dump(2) + "\n");
    return 0;
  }
  std::string text = fmt::format("file:        {}\nformat:      hdf5\n", args.input);
  std::size_t readable = 0;
  for (const auto& d : datasets) readable += d.readable ? 1 : 0;
  fmt::format_to(std::back_inserter(text), "3D datasets: {} (of {} datasets; read one as FILE:/path)\n", readable,
                 datasets.size());
  for (const auto& d : datasets) {
    if (!d.readable) continue;
    fmt::format_to(std::back_inserter(text), "  {}  shape {} (z y x)  {}\n", d.path, shape_text(d.shape), d.type);
  }
  print_out(text);
  return 0;
}

nlohmann::ordered_json to_json(const InfoArgs& args, const Volume& volume, const VolumeInfo& info,
                               const VolumeStats& stats) {
  const bool finite = has_finite_samples(volume, stats);
  nlohmann::ordered_json first = nullptr;
  if (stats.first_nonfinite) first = index3(volume, *stats.first_nonfinite);
  return {
      {"file", args.input},
      {"format", std::string(volume_format_name(info.format))},
      {"encoding", info.encoding},
      {"notes", info.notes},
      {"dims", volume.dims()},
      {"type", std::string(scalar_name(volume.type()))},
      {"samples", volume.sample_count()},
      {"bytes", volume.byte_count()},
      {"spacing", volume.spacing()},
      {"origin", volume.origin()},
      {"direction", volume.direction()},
      {"axis_aligned", volume.axis_aligned()},
      {"space", info.space},
      {"rescale", rescale_json(info)},
      {"world_box", world_box(volume)},
      {"min", finite ? nlohmann::ordered_json(stats.min) : nlohmann::ordered_json(nullptr)},
      {"max", finite ? nlohmann::ordered_json(stats.max) : nlohmann::ordered_json(nullptr)},
      {"nan_count", stats.nan_count},
      {"inf_count", stats.inf_count},
      {"first_nonfinite", first},
      {"histogram", {{"min", stats.min}, {"max", stats.max}, {"counts", stats.histogram}}},
      {"dicom", info.dicom ? dicom_json(*info.dicom) : nlohmann::ordered_json(nullptr)},
  };
}

}  // namespace

CLI::App* add_info_command(CLI::App& app, InfoArgs& args) {
  CLI::App* command =
      app.add_subcommand("info", "Describe a volume file (layout, range, histogram) or a mesh file (components and their measures)");
  command->add_option("FILE", args.input, "Volume file (any format 'extract' reads), or a mesh (.ply .obj .stl .off)")
      ->type_name("")
      ->required();
  add_layout_options(*command, args.layout);
  command->add_flag("--json", args.json, "Print one JSON object instead of text");
  command->add_option("--bins", args.bins, "Histogram bins")
      ->type_name("N")
      ->check(CLI::Range(1, 1000).description(""))
      ->capture_default_str();
  command->footer(exit_code_footer());
  return command;
}

namespace {

const char* mesh_format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::ply: return "ply";
    case MeshFormat::obj: return "obj";
    case MeshFormat::stl: return "stl";
    case MeshFormat::off: return "off";
    case MeshFormat::vtp: return "vtp";
    case MeshFormat::glb: return "glb";
  }
  return "?";
}

// A mesh file: its size, then its components and their measures (saddle/measure.hpp).
int run_info_mesh(const InfoArgs& args, MeshFormat format) {
  const Mesh mesh = read_mesh(args.input);
  const MeshMeasures measures = measure_mesh(mesh);
  if (args.json) {
    nlohmann::ordered_json doc = {{"file", args.input},
                                  {"format", mesh_format_name(format)},
                                  {"vertices", mesh.vertex_count()},
                                  {"triangles", mesh.triangle_count()}};
    const nlohmann::ordered_json measured = measures_json(measures);
    for (const auto& [key, value] : measured.items()) doc[key] = value;
    print_out(doc.dump(2) + "\n");
  } else {
    print_out(fmt::format("file:        {}\nformat:      {} mesh\nvertices:    {}\ntriangles:   {}\n", args.input,
                          mesh_format_name(format), group_digits(mesh.vertex_count()),
                          group_digits(mesh.triangle_count())) +
              measures_text(measures));
  }
  return 0;
}

}  // namespace

int run_info(const InfoArgs& args) {
  if (const std::optional<MeshFormat> format = mesh_format_from_path(args.input)) return run_info_mesh(args, *format);
  std::error_code ec;
  if (std::filesystem::is_regular_file(args.input, ec) && is_hdf5_input(args.input)) return list_datasets(args);
  VolumeInfo info;
  const Volume volume = read_volume(args.input, to_layout(args.layout), &info);
  const VolumeStats stats = compute_stats(volume, args.bins);
  if (args.json) {
    print_out(to_json(args, volume, info, stats).dump(2) + "\n");
  } else {
    print_out(text_report(args, volume, info, stats));
  }
  return 0;
}

}  // namespace saddle::cli

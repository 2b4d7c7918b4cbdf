#include "cli_common.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <initializer_list>
#include <utility>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "console.hpp"
#include "output_guard.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"
#include "saddle/extract.hpp"

namespace saddle::cli {

namespace fs = std::filesystem;

namespace {
// Accepts a whole number from `minimum` to INT64_MAX, written as one; the message repeats the
// text given (CLI11 alone would clamp 99999999999999999999 to INT64_MAX without a word).
CLI::Validator whole_number_at_least(std::int64_t minimum) {
  return CLI::Validator(
      [minimum](std::string& text) -> std::string {
        std::int64_t value = 0;
        const char* first = text.data();
        const char* last = first + text.size();
        if (first != last && *first == '+') ++first;
        const auto [end, ec] = std::from_chars(first, last, value);
        if (ec == std::errc() && end == last && value >= minimum) return {};
        return fmt::format("{} is not a whole number from {} to {}", saddle::printable(text, 60), minimum,
                           std::numeric_limits<std::int64_t>::max());
      },
      "", "at least");
}
}  // namespace

void add_layout_options(CLI::App& command, LayoutArgs& args) {
  const std::string group = "Volume layout (required for raw files, overrides file headers)";
  args.dims_option =
      command.add_option("--dims", args.dims, "Samples along x, y, z (x fastest in memory)")
          ->type_name("NX NY NZ")
          ->check(whole_number_at_least(2))
          ->group(group);
  args.type_option = command
                         .add_option("--type", args.type,
                                     "Sample type: uint8 int8 uint16 int16 uint32 int32 "
                                     "float32 float64 (aliases: uchar, short, float, ...)")
                         ->type_name("T")
                         ->check(scalar_type_validator())
                         ->group(group);
  args.endian_option =
      command.add_option("--endian", args.endian, "Byte order of raw samples (default little)")
          ->type_name("little|big")
          ->check(CLI::IsMember({"little", "big"}).description(""))
          ->group(group);
  args.header_skip_option =
      command.add_option("--header-skip", args.header_skip, "Bytes to skip before the samples")
          ->type_name("BYTES")
          ->check(at_least(0))
          ->group(group);
  args.spacing_option = command.add_option("--spacing", args.spacing, "Sample spacing (> 0)")
                            ->type_name("SX SY SZ")
                            ->check(at_least(0, false))
                            ->group(group);
  args.origin_option = command.add_option("--origin", args.origin, "World position of sample 0")
                           ->type_name("OX OY OZ")
                           ->group(group);
  const std::string dicom = "DICOM";
  command.add_option("--series", args.dicom_series, "SeriesInstanceUID to read from a DICOM directory (default: the largest)")
      ->type_name("UID")
      ->group(dicom);
  command.add_flag("--accept-tilt", args.dicom_accept_tilt,
                   "Build a gantry-tilted DICOM series with a sheared direction matrix instead of refusing it")
      ->group(dicom);
}

VolumeLayout to_layout(const LayoutArgs& args) {
  VolumeLayout layout;
  if (args.dims_option->count() > 0) layout.dims = args.dims;
  if (args.type_option->count() > 0) layout.type = parse_scalar_type(args.type);
  if (args.endian_option->count() > 0) {
    layout.endian = args.endian == "big" ? Endian::big : Endian::little;
  }
  if (args.header_skip_option->count() > 0) layout.header_skip = args.header_skip;
  if (args.spacing_option->count() > 0) layout.spacing = args.spacing;
  if (args.origin_option->count() > 0) layout.origin = args.origin;
  layout.dicom_series = args.dicom_series;
  layout.dicom_accept_tilt = args.dicom_accept_tilt;
  return layout;
}

std::string exit_code_footer() {
  return "Exit status:\n"
         "  0  success\n"
         "  1  usage error (bad option, NaN threshold, ...); for 'verify' also: a check failed\n"
         "  2  bad input (missing, unreadable or malformed file; NaN/Inf samples)\n"
         "  3  output failure (unwritable directory, full disk); no partial file is left\n"
         "  4  too large (input or mesh exceeds what can be represented or allocated)\n"
         "  5  internal error (a bug in saddle; please report it)";
}

CLI::Validator scalar_type_validator() {
  return CLI::Validator(
      [](std::string& name) -> std::string {
        if (parse_scalar_type(name)) return {};
        return fmt::format(
            "unknown sample type '{}' (use uint8, int8, uint16, int16, uint32, "
            "int32, float32 or float64)",
            name);
      },
      "", "sample type");
}

CLI::Validator method_validator() {
  return CLI::Validator(
      [](std::string& name) -> std::string {
        if (parse_method(name)) return {};
        return fmt::format("unknown method '{}' (use mc, greedy or saddle)", name);
      },
      "", "method");
}

CLI::Validator at_least(double minimum, bool inclusive) {
  return CLI::Validator(
      [minimum, inclusive](std::string& text) -> std::string {
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        const bool parsed = end != text.c_str() && *end == '\0' && !std::isnan(value);
        if (parsed && (inclusive ? value >= minimum : value > minimum)) return {};
        return fmt::format("{} is not a number {} {}", text, inclusive ? ">=" : ">",
                           format_number(minimum));
      },
      "", inclusive ? "at least" : "greater than");
}

void require_finite_threshold(double value) {
  if (!std::isfinite(value)) {
    throw Error(ErrorCode::usage, "--iso",
                fmt::format("threshold {} is not a finite number", value),
                "give a finite value such as --iso 100");
  }
}

void require_output_directory(const fs::path& path) {
  if (is_stdout(path.string())) {
    require_stdout_open();
    return;
  }
  // A symbolic link is replaced in its target's directory: that is the one that must exist.
  const OutputDestination destination = resolve_output(path);
  if (destination.in_place) return;
  const fs::path& file = destination.file;
  const fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (!fs::exists(status)) {
    throw Error(ErrorCode::output, path.string(),
                fmt::format("directory '{}' does not exist", dir.string()),
                "create it first or choose another output path");
  }
  if (!fs::is_directory(status)) {
    throw Error(ErrorCode::output, path.string(),
                fmt::format("'{}' is not a directory", dir.string()));
  }
  if (fs::is_directory(fs::status(path, ec))) {
    throw Error(ErrorCode::output, path.string(), "is a directory, not a file name",
                "name a file, e.g. " + (path / "isosurface.ply").string());
  }
}

void write_text_atomic(const fs::path& path, std::string_view contents) {
  if (is_stdout(path.string())) {
    print_out(contents);
    return;
  }
  write_text_file(path, contents);
}

std::uint64_t peak_rss_bytes() {
  rusage usage{};
  if (::getrusage(RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<std::uint64_t>(usage.ru_maxrss) * 1024u;
}

std::string group_digits(std::uint64_t value) {
  std::string digits = std::to_string(value);
  std::string out;
  out.reserve(digits.size() + digits.size() / 3);
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return out;
}

std::string format_number(double value) { return fmt::format("{}", value); }

// "2G", "512M", "64MiB", "1.5G", "1000000" (bytes); K, M, G, T are powers of 1024.
std::uint64_t parse_memory_size(const std::string& text) {
  std::size_t used = 0;
  double value = -1;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  std::string unit = text.substr(used);
  std::transform(unit.begin(), unit.end(), unit.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  double scale = 0;
  for (const auto& [name, factor] : std::initializer_list<std::pair<std::string_view, double>>{
           {"", 1.0}, {"B", 1.0}, {"K", 0x1p10}, {"KB", 0x1p10}, {"KIB", 0x1p10}, {"M", 0x1p20}, {"MB", 0x1p20},
           {"MIB", 0x1p20}, {"G", 0x1p30}, {"GB", 0x1p30}, {"GIB", 0x1p30}, {"T", 0x1p40}, {"TB", 0x1p40},
           {"TIB", 0x1p40}})
    if (unit == name) scale = factor;
  if (used == 0 || scale == 0 || !(value > 0) || value * scale < 1.0 || value * scale > 0x1p62)
    throw Error(ErrorCode::usage, "--memory-limit", fmt::format("'{}' is not a memory size", text),
                "give bytes, or a number with K, M, G or T for powers of 1024, e.g. 2G");
  return static_cast<std::uint64_t>(value * scale);
}

std::string human_bytes(std::uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024.0 && unit < 4) {
    value /= 1024.0;
    ++unit;
  }
  return unit == 0 ? fmt::format("{} B", bytes) : fmt::format("{:.1f} {}", value, units[unit]);
}

}  // namespace saddle::cli

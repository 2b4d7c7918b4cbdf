// saddle CLI — what every subcommand shares: the raw-layout flags, the exit-code epilogue,
// atomic text output, number formatting and resource measurements.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>

#include "saddle/io.hpp"

namespace saddle::cli {

// The flags that describe how to read a volume (required for raw files, overrides for the
// others). Kept as parsed values plus the options themselves, because "given" and "default"
// must stay distinguishable for the reader.
struct LayoutArgs {
  std::array<std::int64_t, 3> dims{};
  std::string type;
  std::string endian;
  std::uint64_t header_skip = 0;
  std::array<double, 3> spacing{};
  std::array<double, 3> origin{};
  std::string dicom_series;
  bool dicom_accept_tilt = false;

  CLI::Option* dims_option = nullptr;
  CLI::Option* type_option = nullptr;
  CLI::Option* endian_option = nullptr;
  CLI::Option* header_skip_option = nullptr;
  CLI::Option* spacing_option = nullptr;
  CLI::Option* origin_option = nullptr;
};

void add_layout_options(CLI::App& command, LayoutArgs& args);
VolumeLayout to_layout(const LayoutArgs& args);

// Epilogue for every --help: the exit codes, so that scripts need not read docs/cli.md.
std::string exit_code_footer();

// Validators that defer to the library's own parsers, so the CLI accepts exactly the names
// the library does.
CLI::Validator scalar_type_validator();
CLI::Validator method_validator();
// Numbers below `minimum` (or equal to it, unless `inclusive`) are rejected with a message that
// says what the limit is; CLI11's own range checks print the full double range instead.
CLI::Validator at_least(double minimum, bool inclusive = true);

// Throws Error(usage) unless `value` is finite; NaN would otherwise colour every corner white.
void require_finite_threshold(double value);

// Fails early, before any expensive work, when `path` cannot be created because its directory
// (for a symbolic link: its target's directory) is missing or is not a directory, or when
// `path` is "-" and stdout is closed. Throws Error(output).
void require_output_directory(const std::filesystem::path& path);

// Writes `contents` to a temporary file in the target's directory and renames it into place,
// so a reader never sees a half-written file and a failure leaves nothing behind ("-": to
// stdout; links and devices as saddle::write_text_file). Throws Error(output).
void write_text_atomic(const std::filesystem::path& path, std::string_view contents);

// Peak resident set size of this process so far (Linux ru_maxrss is in KiB).
std::uint64_t peak_rss_bytes();

// 1234567 -> "1,234,567": counts in summaries are read by people.
std::string group_digits(std::uint64_t value);

// Shortest text that reads back as the same double (100 -> "100", 0.5 -> "0.5"); used in
// file names and messages so that they match what the user typed in the common cases.
std::string format_number(double value);

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

// --memory-limit: bytes, or a number with K, M, G or T (powers of 1024, an optional B or iB
// after them), e.g. 2G, 512M, 1.5GiB. Throws Error(usage) for anything else or below 1 byte.
std::uint64_t parse_memory_size(const std::string& text);
// "2.0 GiB", "200.0 MiB", "512 B": binary units, one decimal.
std::string human_bytes(std::uint64_t bytes);
}  // namespace saddle::cli

#include "cli_common.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <limits>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <vector>

#include <fmt/format.h>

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
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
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

namespace {

// Removes the temporary file unless the rename succeeded.
class TempFile {
 public:
  explicit TempFile(std::string name) : name_(std::move(name)) {}
  ~TempFile() {
    if (!name_.empty()) ::unlink(name_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  void release() { name_.clear(); }

 private:
  std::string name_;
};

[[noreturn]] void throw_output(const fs::path& path, std::string_view what, int err) {
  throw Error(ErrorCode::output, path.string(), fmt::format("{}: {}", what, std::strerror(err)));
}

}  // namespace

void write_text_atomic(const fs::path& path, std::string_view contents) {
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::string name = (dir / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw_output(path, "cannot create a temporary file next to it", errno);
  TempFile temp(name);

  // mkstemp creates 0600; give the file the permissions a plain open() would have given it.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd, static_cast<mode_t>(0666 & ~mask));

  const char* data = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw_output(path, "write failed", err);
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    throw_output(path, "write failed", err);
  }
  if (::close(fd) != 0) throw_output(path, "write failed", errno);
  if (::rename(name.c_str(), path.c_str()) != 0)
    throw_output(path, "cannot rename into place", errno);
  temp.release();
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

}  // namespace saddle::cli

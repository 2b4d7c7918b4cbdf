// Checks and conversions shared by the volume readers: layout overrides, size checks before
// allocation, byte order, ASCII sample parsing, orientation, and small text helpers.
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "core/dispatch.hpp"
#include "io/read_progress.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

std::uint64_t physical_memory_bytes() noexcept {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page_size = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page_size <= 0) return std::numeric_limits<std::uint64_t>::max();
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page_size);
}

std::string vec_text(const Vec3d& v) { return fmt::format("{} {} {}", v[0], v[1], v[2]); }
std::string dims_text(const Index3& d) { return fmt::format("{} {} {}", d[0], d[1], d[2]); }

template <class T>
void swap_samples(T* p, std::uint64_t n) {
  using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                               std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
  auto* u = reinterpret_cast<unsigned char*>(p);
  for (std::uint64_t i = 0; i < n; ++i) {
    U v;
    std::memcpy(&v, u + i * sizeof(T), sizeof(T));
    if constexpr (sizeof(T) == 2) v = static_cast<U>((v >> 8) | (v << 8));
    if constexpr (sizeof(T) == 4) v = __builtin_bswap32(v);
    if constexpr (sizeof(T) == 8) v = __builtin_bswap64(v);
    std::memcpy(u + i * sizeof(T), &v, sizeof(T));
  }
}

template <class T>
std::optional<T> parse_sample(std::string_view token) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if constexpr (std::is_floating_point_v<T>) {
    T value{};
    const char* end = token.data() + token.size();
    auto r = std::from_chars(token.data(), end, value);
    if (r.ec == std::errc::result_out_of_range && r.ptr == end) {
      // A value beyond the type's range (or below its smallest subnormal) is still a number;
      // read it wider and let the conversion round it to +-inf or 0, as a C library would.
      using Wider = std::conditional_t<std::is_same_v<T, float>, double, long double>;
      Wider wide{};
      r = std::from_chars(token.data(), end, wide);
      if (r.ec == std::errc::result_out_of_range) {
        // Beyond even long double: the sign and the exponent's sign decide.
        const bool negative = token.front() == '-';
        const bool tiny = token.find("e-") != std::string_view::npos || token.find("E-") != std::string_view::npos;
        const T inf = std::numeric_limits<T>::infinity();
        return tiny ? (negative ? -T{0} : T{0}) : (negative ? -inf : inf);
      }
      if (r.ec != std::errc{} || r.ptr != end) return std::nullopt;
      return static_cast<T>(wide);
    }
    if (r.ec != std::errc{} || r.ptr != end) return std::nullopt;
    return value;
  } else {
    std::int64_t value = 0;
    const auto r = std::from_chars(token.data(), token.data() + token.size(), value);
    if (r.ec != std::errc{} || r.ptr != token.data() + token.size()) return std::nullopt;
    if (value < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
        value > static_cast<std::int64_t>(std::numeric_limits<T>::max()))
      return std::nullopt;
    return static_cast<T>(value);
  }
}

}  // namespace

Endian host_endian() noexcept {
  return std::endian::native == std::endian::little ? Endian::little : Endian::big;
}

void add_note(VolumeInfo& info, std::string_view sentence) {
  if (!info.notes.empty()) info.notes += ' ';
  info.notes += sentence;
}

std::int64_t caller_skip(const VolumeLayout& layout, std::int64_t header_value, std::string_view field,
                         const std::string& context, VolumeInfo& info) {
  if (!layout.header_skip) return header_value;
  add_note(info, fmt::format("{} {} given by the caller replaces the header's {}.", field, *layout.header_skip,
                             header_value));
  if (*layout.header_skip > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    throw Error(ErrorCode::bad_input, context, "the header skip is too large");
  }
  return static_cast<std::int64_t>(*layout.header_skip);
}

void apply_layout(GridHeader& header, const VolumeLayout& layout, VolumeInfo& info) {
  if (layout.dims && *layout.dims != header.dims) {
    add_note(info, fmt::format("Dims {} given by the caller replace the header's {}.", dims_text(*layout.dims),
                               dims_text(header.dims)));
    header.dims = *layout.dims;
  }
  if (layout.type && *layout.type != header.type) {
    add_note(info, fmt::format("Type {} given by the caller replaces the header's {}.", scalar_name(*layout.type),
                               scalar_name(header.type)));
    header.type = *layout.type;
  }
  if (layout.endian && *layout.endian != header.endian) {
    add_note(info, fmt::format("Byte order {} given by the caller replaces the header's.",
                               *layout.endian == Endian::big ? "big-endian" : "little-endian"));
    header.endian = *layout.endian;
  }
  if (layout.spacing && *layout.spacing != header.spacing) {
    add_note(info, fmt::format("Spacing {} given by the caller replaces the header's {}.", vec_text(*layout.spacing),
                               vec_text(header.spacing)));
    header.spacing = *layout.spacing;
  }
  if (layout.origin && *layout.origin != header.origin) {
    add_note(info, fmt::format("Origin {} given by the caller replaces the header's {}.", vec_text(*layout.origin),
                               vec_text(header.origin)));
    header.origin = *layout.origin;
  }
}

void require_dims(const Index3& dims, const std::string& context, std::string_view where) {
  for (std::size_t a = 0; a < 3; ++a) {
    if (dims[a] < 2) {
      fail(context, fmt::format("{} gives {} samples along {} ({}); every dimension must be at least 2", where,
                                dims[a], "xyz"[a], dims_text(dims)));
    }
  }
}

std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, const std::string& context, std::string_view what) {
  constexpr std::uint64_t limit = std::uint64_t{1} << 62;
  if (a != 0 && b > limit / a) {
    throw Error(ErrorCode::too_large, context, fmt::format("{} overflows 64 bits ({} x {})", what, a, b));
  }
  return a * b;
}

std::uint64_t checked_byte_count(const Index3& dims, ScalarType type, const std::string& context) {
  constexpr std::uint64_t limit = std::uint64_t{1} << 62;
  std::uint64_t n = scalar_size(type);
  for (std::size_t a = 0; a < 3; ++a) {
    if (dims[a] < 0) fail(context, fmt::format("dimension {} is negative ({})", "xyz"[a], dims[a]));
    const auto d = static_cast<std::uint64_t>(dims[a]);
    if (d != 0 && n > limit / d) {
      throw Error(ErrorCode::too_large, context,
                  fmt::format("dimensions {} of {} overflow a 64-bit byte count", dims_text(dims), scalar_name(type)));
    }
    n *= d;
  }
  return n;
}

void require_data(const std::string& context, std::uint64_t needed, std::uint64_t available, std::string_view have,
                  std::string_view claim) {
  if (needed <= available) return;
  const ErrorCode code = needed > physical_memory_bytes() ? ErrorCode::too_large : ErrorCode::bad_input;
  throw Error(code, context, fmt::format("{} {} bytes of data, {}", claim, needed, have),
              code == ErrorCode::too_large ? "the header's dimensions are probably corrupt"
                                           : "the data is truncated or the header's sizes or type are wrong");
}

void require_exact_data(const std::string& context, std::uint64_t needed, std::uint64_t available,
                        std::string_view have, std::string_view claim, std::string_view hint) {
  require_data(context, needed, available, have, claim);
  if (available == needed) return;
  const std::uint64_t extra = available - needed;
  fail(context,
       fmt::format("{} {} bytes of data, {}: {} byte{} beyond the samples", claim, needed, have, extra,
                   extra == 1 ? "" : "s"),
       hint.empty() ? std::string("the header's sizes or type are wrong, or the file holds more than this volume")
                    : std::string(hint));
}

void require_text_end(ByteCursor& cursor, const std::string& context, std::uint64_t samples) {
  cursor.skip_whitespace();
  if (cursor.at_end()) return;
  fail(context, fmt::format("data beyond the samples: more text follows the {} samples, at byte {}", samples,
                            cursor.offset()),
       "the header's sizes are wrong, or the file holds more than this volume");
}

Volume make_volume(const GridHeader& header, const std::string& context) {
  require_dims(header.dims, context, "the header");
  require_valid_direction(header.direction, context);
  const std::uint64_t bytes = checked_byte_count(header.dims, header.type, context);
  const std::uint64_t memory = physical_memory_bytes();
  if (bytes > memory) {
    throw Error(ErrorCode::too_large, context,
                fmt::format("the volume needs {} bytes, more than this machine's {} bytes of memory", bytes, memory));
  }
  Volume v(header.dims, header.type, context);
  read_progress_total(bytes);
  v.set_spacing(header.spacing, context);
  v.set_origin(header.origin, context);
  v.set_direction(header.direction, context);
  return v;
}

void to_host_order(Volume& volume, Endian stored) {
  if (stored == host_endian() || scalar_size(volume.type()) == 1) return;
  dispatch_scalar(volume.type(), [&](auto tag) {
    using T = typename decltype(tag)::type;
    if constexpr (sizeof(T) > 1) swap_samples(volume.data<T>(), volume.sample_count());
  });
}

void to_host_order(std::byte* samples, ScalarType type, std::uint64_t count, Endian stored) {
  if (stored == host_endian() || scalar_size(type) == 1) return;
  dispatch_scalar(type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    if constexpr (sizeof(T) > 1) swap_samples(reinterpret_cast<T*>(samples), count);
  });
}

void read_ascii_samples(ByteCursor& cursor, std::byte* dst, ScalarType type, std::uint64_t count,
                        const std::string& context, std::uint64_t first_index) {
  dispatch_scalar(type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    std::string_view token;
    for (std::uint64_t i = 0; i < count; ++i) {
      const std::uint64_t at = cursor.offset();
      if (!cursor.next_token(token)) {
        fail(context, fmt::format("truncated: the ascii data ends after {} of {} samples", first_index + i,
                                  first_index + count));
      }
      const std::optional<T> v = parse_sample<T>(token);
      if (!v) {
        fail(context, fmt::format("sample {} ({} near byte {}) is not a valid {} value", first_index + i,
                                  quote_value(token), at, scalar_name(type)));
      }
      std::memcpy(dst + i * sizeof(T), &*v, sizeof(T));
      if ((i + 1) % 65536 == 0) read_progress_add(65536 * sizeof(T));
    }
  });
}

void require_ascii_capacity(const std::string& context, std::uint64_t samples, std::uint64_t text_bytes) {
  const std::uint64_t capacity = text_bytes / 2 + 1;
  if (samples <= capacity) return;
  const ErrorCode code = samples > physical_memory_bytes() ? ErrorCode::too_large : ErrorCode::bad_input;
  throw Error(code, context,
              fmt::format("header says {} samples, but {} bytes of ascii text hold at most {}", samples, text_bytes,
                          capacity),
              "the data is truncated or the header's sizes are wrong");
}

void set_axes_from_vectors(GridHeader& header, const std::array<Vec3d, 3>& axes, const std::string& context,
                           std::string_view where) {
  for (std::size_t a = 0; a < 3; ++a) {
    const Vec3d& v = axes[a];
    const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!std::isfinite(len) || !(len > 0.0)) {
      fail(context, fmt::format("{}: the vector for axis {} ({}) has no usable length", where, "xyz"[a], vec_text(v)));
    }
    header.spacing[a] = len;
    // Components below 1e-6 of the axis length are rounding left by single-precision headers
    // (a NIfTI quaternion for a 90° turn gives 3e-8, not 0); keep them and every such file
    // would be called oblique.
    Vec3d unit{};
    double kept = 0;
    for (std::size_t r = 0; r < 3; ++r) {
      unit[r] = std::abs(v[r]) < 1e-6 * len ? 0.0 : v[r] / len;
      kept += unit[r] * unit[r];
    }
    for (std::size_t r = 0; r < 3; ++r) header.direction[3 * r + a] = unit[r] / std::sqrt(kept);
  }
}

void note_orientation(const Direction& d, VolumeInfo& info) {
  if (d == identity_direction) return;
  bool diagonal = true, permutation = true;
  for (std::size_t c = 0; c < 3; ++c) {
    int nonzero = 0;
    for (std::size_t r = 0; r < 3; ++r) {
      if (d[3 * r + c] != 0.0) ++nonzero;
      if (r != c && d[3 * r + c] != 0.0) diagonal = false;
    }
    if (nonzero != 1) permutation = false;
  }
  const auto column = [&](std::size_t c) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", d[c], d[3 + c], d[6 + c]); };
  if (diagonal) {
    std::string flipped;
    for (std::size_t a = 0; a < 3; ++a) {
      if (d[4 * a] < 0) flipped += flipped.empty() ? std::string(1, "xyz"[a]) : std::string(", ") + "xyz"[a];
    }
    add_note(info, fmt::format("Index axis {} points along negative world axes; the direction matrix records the "
                               "sign and meshes are written in world coordinates, origin + direction * (spacing * "
                               "index).", flipped));
    return;
  }
  add_note(info, fmt::format("{} orientation: the index axes x, y, z point along {}, {}, {} in world space; the "
                             "direction matrix records it and meshes are written in world coordinates, origin + "
                             "direction * (spacing * index).", permutation ? "Permuted" : "Oblique", column(0),
                             column(1), column(2)));
}

std::string_view trim(std::string_view s) noexcept {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_words(std::string_view s) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; };
  while (i < s.size()) {
    while (i < s.size() && space(s[i])) ++i;
    const std::size_t start = i;
    while (i < s.size() && !space(s[i])) ++i;
    if (i > start) words.push_back(s.substr(start, i - start));
  }
  return words;
}

std::string lowercase(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

bool iequals(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

bool istarts_with(std::string_view s, std::string_view prefix) noexcept {
  return s.size() >= prefix.size() && iequals(s.substr(0, prefix.size()), prefix);
}

std::optional<std::int64_t> parse_int(std::string_view s) noexcept {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc{} || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<double> parse_double(std::string_view s) noexcept {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc{} || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string quote_value(std::string_view s) {
  std::string out(1, '\'');
  out += printable(s, 60);
  out += '\'';
  return out;
}

std::string format_numbered_name(std::string_view pattern, std::int64_t number, const std::string& context,
                                 std::string_view field) {
  std::string out;
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    // %[0][width](d|i|u): parsed by hand; a file-supplied format string never reaches printf.
    std::size_t j = i + 1;
    bool zero = false;
    if (j < pattern.size() && pattern[j] == '0') {
      zero = true;
      ++j;
    }
    int width = 0;
    while (j < pattern.size() && pattern[j] >= '0' && pattern[j] <= '9') {
      width = width * 10 + (pattern[j] - '0');
      if (width > 64) fail(context, fmt::format("{}: the field width in {} is too large", field, quote_value(pattern)));
      ++j;
    }
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i' && pattern[j] != 'u')) {
      fail(context,
           fmt::format("{}: {} is not a file name pattern with one %d conversion", field, quote_value(pattern)));
    }
    if (++conversions > 1) {
      fail(context, fmt::format("{}: {} has more than one % conversion", field, quote_value(pattern)));
    }
    std::string digits =
        std::to_string(number < 0 ? -static_cast<std::uint64_t>(number) : static_cast<std::uint64_t>(number));
    const std::size_t sign = number < 0 ? 1 : 0;
    if (static_cast<std::size_t>(width) > digits.size() + sign) {
      const std::size_t pad = static_cast<std::size_t>(width) - digits.size() - sign;
      if (zero) {
        digits.insert(0, pad, '0');
      } else {
        out.append(pad, ' ');
      }
    }
    if (sign) out += '-';
    out += digits;
    i = j;
  }
  if (conversions == 0) {
    fail(context, fmt::format("{}: {} has no %d conversion for the file number", field, quote_value(pattern)));
  }
  return out;
}

std::vector<std::int64_t> numbered_range(std::int64_t min, std::int64_t max, std::int64_t step,
                                         std::uint64_t max_count, const std::string& context, std::string_view field) {
  if (step == 0) fail(context, fmt::format("{}: the step is 0", field));
  if ((step > 0 && max < min) || (step < 0 && max > min)) {
    fail(context, fmt::format("{}: step {} does not lead from {} to {}", field, step, min, max));
  }
  // Span and count in unsigned arithmetic: max - min can exceed the int64 range.
  const std::uint64_t span = step > 0 ? static_cast<std::uint64_t>(max) - static_cast<std::uint64_t>(min)
                                      : static_cast<std::uint64_t>(min) - static_cast<std::uint64_t>(max);
  const std::uint64_t stride = step > 0 ? static_cast<std::uint64_t>(step) : -static_cast<std::uint64_t>(step);
  // Compared before adding 1: the full int64 range would wrap the count to 0.
  if (span / stride >= max_count) {
    fail(context, fmt::format("{}: the files from {} to {} step {} are more than the {} the sizes allow", field, min,
                              max, step, max_count));
  }
  const std::uint64_t count = span / stride + 1;
  std::vector<std::int64_t> numbers;
  numbers.reserve(static_cast<std::size_t>(count));
  std::uint64_t value = static_cast<std::uint64_t>(min);
  for (std::uint64_t n = 0; n < count; ++n) {
    numbers.push_back(static_cast<std::int64_t>(value));
    value = step > 0 ? value + stride : value - stride;
  }
  return numbers;
}

}  // namespace saddle::io_detail

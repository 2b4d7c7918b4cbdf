#include "saddle/error.hpp"

#include "saddle/printable.hpp"

#include <algorithm>
#include <cstdint>
#include <utility>

namespace saddle {
namespace {
std::string compose(const std::string& context, const std::string& problem, const std::string& hint) {
  std::string s = context.empty() ? problem : context + ": " + problem;
  if (!hint.empty()) s += " (hint: " + hint + ")";
  return s;
}

// Length of the valid UTF-8 sequence starting at s[i] (a code point that is not a C1
// control), or 0 when the bytes there are not one.
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  std::size_t n = 0;
  std::uint32_t cp = 0;
  if (b0 >= 0xc2 && b0 <= 0xdf) {
    n = 2, cp = b0 & 0x1fu;
  } else if (b0 >= 0xe0 && b0 <= 0xef) {
    n = 3, cp = b0 & 0x0fu;
  } else if (b0 >= 0xf0 && b0 <= 0xf4) {
    n = 4, cp = b0 & 0x07u;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if ((b & 0xc0u) != 0x80u) return 0;
    cp = (cp << 6) | (b & 0x3fu);
  }
  // Overlong forms, surrogates, code points past U+10FFFF, and the C1 controls U+0080..U+009F
  // (which some terminals obey as escape sequences).
  if ((n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000) || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff) ||
      (cp >= 0x80 && cp <= 0x9f))
    return 0;
  return n;
}

constexpr char kHex[] = "0123456789abcdef";
}  // namespace

std::string printable(std::string_view text, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(text.size(), max_bytes) + 8);
  std::size_t i = 0;
  while (i < text.size()) {
    if (i >= max_bytes) {
      out += "...";
      break;
    }
    const auto b = static_cast<unsigned char>(text[i]);
    if (b >= 0x20 && b < 0x7f) {
      out += text[i++];
      continue;
    }
    if (b >= 0x80) {
      if (const std::size_t n = utf8_length(text, i); n > 0) {
        out.append(text.substr(i, n));
        i += n;
        continue;
      }
    }
    out += "\\x";
    out += kHex[b >> 4];
    out += kHex[b & 0xfu];
    ++i;
  }
  return out;
}

// The parts are escaped where they are stored, so what(), context(), problem() and hint() all
// show the same safe text (saddle/printable.hpp).
Error::Error(ErrorCode code, std::string context, std::string problem, std::string hint)
    : std::runtime_error(compose(printable(context, 512), printable(problem, 1024), printable(hint, 1024))),
      code_(code),
      context_(printable(context, 512)),
      problem_(printable(problem, 1024)),
      hint_(printable(hint, 1024)) {}

}  // namespace saddle

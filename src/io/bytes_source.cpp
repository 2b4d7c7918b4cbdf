// Bounded byte access for the volume readers: files read on demand, memory buffers, a text
// cursor, zlib/gzip inflation (RFC 1950 / RFC 1952 via zlib) and base64 (RFC 4648 §4).
#include "io/bytes_source.hpp"

#include "io/read_progress.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <system_error>

#include "saddle/error.hpp"
#include "saddle/mesh.hpp"
#include "saddle/printable.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

bool is_space(int c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// ByteSource

namespace {
// `what` names the file in messages: "volume file" for the input itself (whose path is the
// context), "data file '<path>'" for a file a header points to (the header is the context).
ByteSource open_regular_file(const std::filesystem::path& path, std::string context, const std::string& what) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec == std::errc::too_many_symbolic_link_levels) {
    fail(context, fmt::format("{} is a symbolic link loop (a link that leads back to itself)", what));
  }
  if (ec && ec != std::errc::no_such_file_or_directory) {
    fail(context, fmt::format("cannot open the {}: {}", what, ec.message()));
  }
  if (ec || !std::filesystem::exists(status)) fail(context, fmt::format("{} does not exist", what));
  // Only regular files: a FIFO or a device named in a header could block or never end.
  if (!std::filesystem::is_regular_file(status)) fail(context, fmt::format("{} is not a regular file", what));
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) fail(context, fmt::format("cannot read the size of the {}: {}", what, ec.message()));
  auto file = std::make_shared<std::ifstream>(path, std::ios::binary);
  if (!*file) fail(context, fmt::format("cannot open the {} for reading (permission denied?)", what));
  return ByteSource::from_stream(path, std::move(file), size);
}
}  // namespace

ByteSource ByteSource::from_stream(std::filesystem::path path, std::shared_ptr<std::ifstream> file,
                                   std::uint64_t size) {
  ByteSource s;
  s.path_ = std::move(path);
  s.context_ = s.path_.string();
  s.size_ = size;
  s.file_ = std::move(file);
  return s;
}

ByteSource ByteSource::open_file(const std::filesystem::path& path, std::string_view role) {
  ByteSource s = open_regular_file(path, path.string(), std::string(role));
  s.opened_ = std::make_shared<std::vector<std::filesystem::path>>(1, path);
  return s;
}

ByteSource ByteSource::from_memory(std::string_view bytes, std::filesystem::path name) {
  ByteSource s;
  s.path_ = std::move(name);
  s.context_ = s.path_.string();
  s.size_ = bytes.size();
  s.memory_ = bytes;
  return s;
}

std::size_t ByteSource::read_some(std::uint64_t offset, void* dst, std::size_t n) const {
  if (offset >= size_ || n == 0) return 0;
  const auto available = static_cast<std::size_t>(std::min<std::uint64_t>(n, size_ - offset));
  if (!file_) {
    std::memcpy(dst, memory_.data() + offset, available);
    return available;
  }
  file_->clear();
  file_->seekg(static_cast<std::streamoff>(offset));
  file_->read(static_cast<char*>(dst), static_cast<std::streamsize>(available));
  const auto got = static_cast<std::size_t>(file_->gcount());
  if (got != available) {
    fail(context_, fmt::format("read error at byte {} (the file changed or the disk failed)", offset + got));
  }
  return got;
}

void ByteSource::read_exact(std::uint64_t offset, void* dst, std::uint64_t n, std::string_view what) const {
  if (offset > size_ || n > size_ - offset) {
    fail(context_, fmt::format("truncated: {} needs {} bytes from byte {}, but the file has {} bytes", what, n,
                               offset, size_));
  }
  // A large read fills memory nothing has touched yet (a new volume's samples).
  if (file_) detail::advise_huge_pages(dst, n);
  auto* out = static_cast<char*>(dst);
  // Chunked so that a multi-gigabyte read never asks the stream for more than it can count,
  // and so that read_volume's progress moves during one large read.
  constexpr std::uint64_t chunk = std::uint64_t{1} << 24;
  while (n > 0) {
    const auto step = static_cast<std::size_t>(std::min(n, chunk));
    read_some(offset, out, step);
    read_progress_add(step);
    out += step;
    offset += step;
    n -= step;
  }
}

std::string ByteSource::read_prefix(std::uint64_t offset, std::size_t max_bytes) const {
  if (offset >= size_) return {};
  std::string s(static_cast<std::size_t>(std::min<std::uint64_t>(max_bytes, size_ - offset)), '\0');
  s.resize(read_some(offset, s.data(), s.size()));
  return s;
}

ByteSource ByteSource::open_detached(std::string_view name, std::string_view role) const {
  if (name.empty()) fail(context_, fmt::format("the {} name is empty", role));
  if (!file_) {
    fail(context_, fmt::format("{} '{}' cannot be opened: the header was given as a memory buffer", role,
                               printable(name, 200)));
  }
  std::filesystem::path p{std::string(name)};
  if (p.is_relative()) p = path_.parent_path() / p;
  // The name comes from the header: escaped and cut, as any value quoted from a file.
  ByteSource s = open_regular_file(p, context_, fmt::format("{} '{}'", role, printable(p.string(), 200)));
  s.opened_ = opened_;
  if (opened_) opened_->push_back(p);
  return s;
}

// ---------------------------------------------------------------------------------------------
// ByteCursor

ByteCursor::ByteCursor(const ByteSource& source, std::uint64_t offset)
    : source_(&source), buffer_(64 * 1024), buffer_start_(std::min(offset, source.size())) {}

bool ByteCursor::fill() {
  if (pos_ < end_) return true;
  buffer_start_ += end_;
  pos_ = end_ = 0;
  end_ = source_->read_some(buffer_start_, buffer_.data(), buffer_.size());
  return end_ > 0;
}

bool ByteCursor::at_end() { return !fill(); }

int ByteCursor::peek() {
  if (!fill()) return -1;
  return static_cast<unsigned char>(buffer_[pos_]);
}

int ByteCursor::get() {
  const int c = peek();
  if (c >= 0) ++pos_;
  return c;
}

bool ByteCursor::read_line(std::string& line, std::size_t max_len) {
  line.clear();
  if (!fill()) return false;
  while (fill()) {
    const char* begin = buffer_.data() + pos_;
    const auto* nl = static_cast<const char*>(std::memchr(begin, '\n', end_ - pos_));
    const std::size_t take = nl ? static_cast<std::size_t>(nl - begin) : end_ - pos_;
    if (line.size() + take > max_len) {
      fail(source_->context(), fmt::format("line starting near byte {} is longer than {} bytes; this is not a "
                                           "text header", offset(), max_len));
    }
    line.append(begin, take);
    pos_ += take;
    if (nl) {
      ++pos_;
      break;
    }
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

bool ByteCursor::skip_line() {
  if (!fill()) return false;
  while (fill()) {
    const char* begin = buffer_.data() + pos_;
    const auto* nl = static_cast<const char*>(std::memchr(begin, '\n', end_ - pos_));
    if (nl) {
      pos_ += static_cast<std::size_t>(nl - begin) + 1;
      return true;
    }
    pos_ = end_;
  }
  return true;
}

void ByteCursor::seek(std::uint64_t offset) {
  offset = std::min(offset, source_->size());
  if (offset >= buffer_start_ && offset < buffer_start_ + end_) {
    pos_ = static_cast<std::size_t>(offset - buffer_start_);
    return;
  }
  buffer_start_ = offset;
  pos_ = end_ = 0;
}

void ByteCursor::skip_whitespace() {
  for (int c = peek(); c >= 0 && is_space(c); c = peek()) ++pos_;
}

bool ByteCursor::next_token(std::string_view& token) {
  skip_whitespace();
  token_.clear();
  for (int c = peek(); c >= 0 && !is_space(c); c = peek()) {
    if (token_.size() >= 4096) {
      fail(source_->context(), fmt::format("a value near byte {} is longer than 4096 characters", offset()));
    }
    token_.push_back(static_cast<char>(c));
    ++pos_;
  }
  token = token_;
  return !token_.empty();
}

// ---------------------------------------------------------------------------------------------
// Inflater

Inflater::Inflater(const ByteSource& source, std::uint64_t offset, std::uint64_t length, std::string_view input)
    : source_(&source),
      next_in_(std::min(offset, source.size())),
      end_in_(std::min(source.size(), next_in_ + std::min(length, source.size() - next_in_))),
      in_(64 * 1024),
      input_(input) {
  // 15 + 32: maximum window, and accept either a zlib or a gzip header.
  if (inflateInit2(&stream_, 15 + 32) != Z_OK) {
    throw Error(ErrorCode::internal, source.context(), "zlib could not be initialised");
  }
  unsigned char magic[2] = {0, 0};
  gzip_ = end_in_ - next_in_ >= 2 && source.read_some(next_in_, magic, 2) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
}

Inflater::~Inflater() { inflateEnd(&stream_); }

std::size_t Inflater::read_some(unsigned char* dst, std::size_t n, std::string_view what) {
  std::size_t produced = 0;
  while (produced < n && !finished_) {
    if (stream_.avail_in == 0) {
      if (next_in_ >= end_in_) {
        fail(source_->context(), fmt::format("truncated: the compressed stream ends after {} bytes of {}, "
                                             "before the data was complete", produced_ + produced, what));
      }
      const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(in_.size(), end_in_ - next_in_));
      const std::size_t got = source_->read_some(next_in_, in_.data(), want);
      next_in_ += got;
      stream_.next_in = in_.data();
      stream_.avail_in = static_cast<uInt>(got);
    }
    const auto chunk = static_cast<uInt>(std::min<std::size_t>(n - produced, 1u << 30));
    stream_.next_out = dst + produced;
    stream_.avail_out = chunk;
    const int rc = inflate(&stream_, Z_NO_FLUSH);
    produced += chunk - stream_.avail_out;
    if (rc == Z_STREAM_END) {
      // A gzip file may hold several members; continue if another gzip header follows.
      // The next member's magic may straddle the input buffer, so look at the source itself.
      const std::uint64_t at = next_in_ - stream_.avail_in;
      unsigned char magic[2] = {0, 0};
      const bool more_gzip = gzip_ && end_in_ - at >= 2 && source_->read_some(at, magic, 2) == 2 && magic[0] == 0x1f &&
                             magic[1] == 0x8b;
      if (more_gzip) {
        inflateReset(&stream_);
      } else {
        finished_ = true;
      }
    } else if (rc == Z_BUF_ERROR && stream_.avail_in == 0) {
      continue;  // needs more input; the next loop iteration supplies it or reports truncation
    } else if (rc != Z_OK) {
      const std::uint64_t at = next_in_ - stream_.avail_in;
      fail(source_->context(), fmt::format("corrupt compressed data in {} near byte {} of the {}: {}", what, at,
                                           input_, stream_.msg ? stream_.msg : "invalid deflate stream"));
    }
  }
  produced_ += produced;
  return produced;
}

void Inflater::read_exact(void* dst, std::uint64_t n, std::string_view what) {
  auto* out = static_cast<unsigned char*>(dst);
  while (n > 0) {
    const auto step = static_cast<std::size_t>(std::min<std::uint64_t>(n, std::uint64_t{1} << 24));
    const std::size_t got = read_some(out, step, what);
    read_progress_add(got);
    if (got < step) {
      fail(source_->context(), fmt::format("truncated: the compressed stream holds {} bytes of {}, {} short of what "
                                           "the header says", produced_, what, n - got));
    }
    out += got;
    n -= got;
  }
}

void Inflater::skip(std::uint64_t n, std::string_view what) {
  unsigned char scratch[16 * 1024];
  while (n > 0) {
    const auto step = static_cast<std::size_t>(std::min<std::uint64_t>(n, sizeof scratch));
    read_exact(scratch, step, what);
    n -= step;
  }
}

void Inflater::finish(std::string_view what) {
  // One byte more than the samples: a stream that still produces data is refused here, without
  // inflating the rest (a few kilobytes of deflate can stand for gigabytes of zeros).
  unsigned char extra = 0;
  if (read_some(&extra, 1, what) > 0) {
    fail(source_->context(),
         fmt::format("data beyond the samples: {} holds more than the {} bytes the header describes",
                     what == "the sample data" ? std::string_view("the compressed stream") : what, produced_ - 1),
         "the header's sizes or type are wrong, or the stream holds more than this volume");
  }
  // The stream has ended (zlib has checked its CRC-32 / Adler-32); it must end its input too.
  const std::uint64_t used = next_in_ - stream_.avail_in;
  if (used < end_in_) {
    fail(source_->context(),
         fmt::format("data beyond the samples: {} byte{} follow{} the end of the compressed stream at byte {} of the {}",
                     end_in_ - used, end_in_ - used == 1 ? "" : "s", end_in_ - used == 1 ? "s" : "", used, input_),
         "the file holds more than one compressed stream, or it is damaged");
  }
}

// ---------------------------------------------------------------------------------------------
// Base64Reader

Base64Reader::Base64Reader(std::string_view text, std::string context, std::uint64_t text_offset)
    : text_(text), context_(std::move(context)), text_offset_(text_offset) {}

namespace {
int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}
}  // namespace

bool Base64Reader::decode_quantum() {
  int values[4];
  int count = 0, pads = 0;
  std::size_t first = text_.size();
  while (count + pads < 4 && pos_ < text_.size()) {
    const char c = text_[pos_];
    if (is_space(static_cast<unsigned char>(c))) {
      ++pos_;
      continue;
    }
    if (first == text_.size()) first = pos_;
    if (c == '=') {
      if (count < 2) fail(context_, fmt::format("invalid base64 padding at byte {}", text_offset_ + pos_));
      ++pads;
    } else {
      const int v = base64_value(c);
      if (v < 0 || pads > 0) {
        fail(context_, fmt::format("invalid base64 character '{}' at byte {}", c, text_offset_ + pos_));
      }
      values[count++] = v;
    }
    ++pos_;
  }
  if (count == 0 && pads == 0) return false;
  if (count < 2) {
    fail(context_, fmt::format("base64 data ends in the middle of a group at byte {}", text_offset_ + first));
  }
  // A group of 2 or 3 characters without padding at the very end is tolerated: the bits are
  // unambiguous and some writers omit the '='.
  const std::uint32_t bits = (static_cast<std::uint32_t>(values[0]) << 18) |
                             (static_cast<std::uint32_t>(values[1]) << 12) |
                             (count > 2 ? static_cast<std::uint32_t>(values[2]) << 6 : 0u) |
                             (count > 3 ? static_cast<std::uint32_t>(values[3]) : 0u);
  pending_[0] = static_cast<unsigned char>(bits >> 16);
  pending_[1] = static_cast<unsigned char>(bits >> 8);
  pending_[2] = static_cast<unsigned char>(bits);
  pending_count_ = count - 1;
  pending_pos_ = 0;
  return true;
}

void Base64Reader::read_exact(void* dst, std::uint64_t n, std::string_view what) {
  auto* out = static_cast<unsigned char*>(dst);
  std::uint64_t done = 0;
  while (done < n) {
    if (pending_pos_ == pending_count_) {
      if (!decode_quantum()) {
        fail(context_, fmt::format("truncated: the base64 text ends after {} of the {} bytes of {}", done, n, what));
      }
      continue;
    }
    // Fast path for whole groups of 4 characters with no whitespace or padding.
    if (pending_pos_ == 0 && pending_count_ == 3 && n - done >= 3) {
      out[done++] = pending_[0];
      out[done++] = pending_[1];
      out[done++] = pending_[2];
      pending_pos_ = 3;
      continue;
    }
    out[done++] = pending_[pending_pos_++];
  }
}

std::uint64_t Base64Reader::read_some(void* dst, std::uint64_t n) {
  auto* out = static_cast<unsigned char*>(dst);
  std::uint64_t done = 0;
  while (done < n) {
    if (pending_pos_ == pending_count_) {
      if (!decode_quantum()) break;
      continue;
    }
    out[done++] = pending_[pending_pos_++];
  }
  return done;
}

}  // namespace saddle::io_detail

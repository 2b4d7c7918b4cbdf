// Bounded access to untrusted input bytes, shared by every volume reader.
//
// Readers never index a buffer directly with a number taken from a file: they ask a ByteSource
// for a range (which fails cleanly past the end), walk text with a ByteCursor, and decode with
// Inflater (zlib/gzip) or Base64Reader, each of which throws saddle::Error naming the input
// instead of reading past what it was given. A ByteSource is either a file, read on demand so
// that a 2 GB volume is not held twice, or a memory buffer (what the fuzzers feed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <zlib.h>

namespace saddle::io_detail {

class ByteSource {
 public:
  // Opens a regular file; throws Error(bad_input) when it is missing, not a regular file
  // (a directory, a device) or unreadable. `role` words the message ("data file", ...).
  static ByteSource open_file(const std::filesystem::path& path, std::string_view role = "file");
  // Wraps bytes that outlive the source. `name` is used as the context of errors, and its
  // extension may guide format detection; detached files cannot be opened from memory.
  static ByteSource from_memory(std::string_view bytes, std::filesystem::path name);

  const std::filesystem::path& path() const noexcept { return path_; }
  const std::string& context() const noexcept { return context_; }
  std::uint64_t size() const noexcept { return size_; }
  bool in_memory() const noexcept { return !file_; }

  // Copies up to `n` bytes at `offset` into `dst`; returns how many were available.
  std::size_t read_some(std::uint64_t offset, void* dst, std::size_t n) const;
  // Copies exactly `n` bytes or throws Error(bad_input) saying the input ends early; `what`
  // names the part being read ("the sample data", "the NIfTI header").
  void read_exact(std::uint64_t offset, void* dst, std::uint64_t n, std::string_view what) const;
  // Returns up to `max_bytes` bytes starting at `offset` (for headers and magic numbers).
  std::string read_prefix(std::uint64_t offset, std::size_t max_bytes) const;

  // Opens a detached file named in this source's header. Relative names are taken relative to
  // this file's folder, as every detached-header format specifies.
  ByteSource open_detached(std::string_view name, std::string_view role) const;

  // The files opened so far through this source and the detached sources it opened, each as
  // it was opened (duplicates included): the header first. Empty for a memory buffer.
  std::vector<std::filesystem::path> opened_files() const { return opened_ ? *opened_ : std::vector<std::filesystem::path>{}; }

  // For open_file: wraps an opened stream.
  static ByteSource from_stream(std::filesystem::path path, std::shared_ptr<std::ifstream> file, std::uint64_t size);

 private:
  std::filesystem::path path_;
  std::string context_;
  std::uint64_t size_ = 0;
  std::string_view memory_;
  std::shared_ptr<std::ifstream> file_;
  std::shared_ptr<std::vector<std::filesystem::path>> opened_;  // shared with detached sources
};

// Sequential reading of text (headers, ASCII samples) from a ByteSource through a buffer.
class ByteCursor {
 public:
  explicit ByteCursor(const ByteSource& source, std::uint64_t offset = 0);

  std::uint64_t offset() const noexcept { return buffer_start_ + pos_; }
  bool at_end();
  int peek();  // next byte, or -1 at the end
  int get();   // consumes the byte peek() returns
  // Reads through the next '\n' (or the end) and returns the line without "\n" / "\r\n".
  // Returns false when nothing is left. Throws Error(bad_input) for a line over `max_len` bytes.
  bool read_line(std::string& line, std::size_t max_len = 1 << 20);
  // Consumes through the next '\n' (or the end) without keeping the bytes; false at the end.
  bool skip_line();
  // Moves to an absolute offset (clamped to the end).
  void seek(std::uint64_t offset);
  // Skips whitespace and returns the next run of non-whitespace bytes (valid until the next
  // call); false at the end. Throws for a token over 4096 bytes.
  bool next_token(std::string_view& token);
  void skip_whitespace();

 private:
  bool fill();
  const ByteSource* source_;
  std::vector<char> buffer_;
  std::uint64_t buffer_start_ = 0;
  std::size_t pos_ = 0, end_ = 0;
  std::string token_;
};

// Streaming inflate of one zlib or gzip stream (detected from its first bytes) that lies in
// bytes [offset, offset + length) of a source. Concatenated gzip members are read as one
// stream, as gunzip does.
class Inflater {
 public:
  // `input` names what the offsets in error messages count in ("file", "decoded array").
  Inflater(const ByteSource& source, std::uint64_t offset, std::uint64_t length, std::string_view input = "file");
  ~Inflater();
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;

  // Fills `dst` with exactly `n` decompressed bytes or throws Error(bad_input): a corrupt
  // stream (with the compressed byte offset) or one that ends early (with the byte counts).
  void read_exact(void* dst, std::uint64_t n, std::string_view what);
  void skip(std::uint64_t n, std::string_view what);
  // Ends the stream after the bytes read so far, so that zlib checks its CRC-32 / Adler-32
  // (damage inside the data read so far is only detected there). Throws Error(bad_input) when
  // the stream holds more data ("data beyond the samples": found after inflating one byte
  // more, never the rest) or when input bytes follow the stream's end.
  void finish(std::string_view what);
  std::uint64_t produced() const noexcept { return produced_; }

 private:
  std::size_t read_some(unsigned char* dst, std::size_t n, std::string_view what);
  const ByteSource* source_;
  std::uint64_t next_in_ = 0, end_in_ = 0, produced_ = 0;
  std::vector<unsigned char> in_;
  z_stream stream_{};
  bool finished_ = false;
  bool gzip_ = false;
  std::string input_;
};

// Deflate cannot expand data by more than about 1032:1; a header that asks for more
// decompressed bytes than that from its compressed size is refused before allocating.
constexpr std::uint64_t max_inflate_ratio = 1032;

// Decodes base64 text (whitespace ignored). A '=' pad ends one encoded run and the next run
// starts fresh, so separately encoded pieces written back to back (VTK writes a compressed
// array's header and its data that way) decode as one byte sequence.
class Base64Reader {
 public:
  Base64Reader(std::string_view text, std::string context, std::uint64_t text_offset);
  // Decodes exactly `n` bytes into `dst` or throws Error(bad_input) naming the file offset.
  void read_exact(void* dst, std::uint64_t n, std::string_view what);
  // Decodes up to `n` bytes into `dst`: fewer only where the text ends. Throws read_exact's
  // errors for malformed text.
  std::uint64_t read_some(void* dst, std::uint64_t n);
  // Characters of the text consumed so far.
  std::size_t position() const noexcept { return pos_; }
  // An upper bound on the bytes still decodable (3 per 4 remaining characters).
  std::uint64_t max_remaining() const noexcept { return (text_.size() - pos_) / 4 * 3 + 3; }

 private:
  bool decode_quantum();
  std::string_view text_;
  std::string context_;
  std::uint64_t text_offset_;
  std::size_t pos_ = 0;
  unsigned char pending_[3]{};
  int pending_count_ = 0, pending_pos_ = 0;
};

}  // namespace saddle::io_detail

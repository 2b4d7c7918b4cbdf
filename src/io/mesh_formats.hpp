// saddle — what the mesh readers and writers share (private to src/io).
//
// Each format lives in its own file (mesh_ply.cpp, mesh_obj.cpp, mesh_stl.cpp, mesh_off.cpp)
// with one reader and one writer; mesh_read.cpp and mesh_write.cpp choose among them. The
// helpers here exist so that every reader parses numbers the same way (locale-free, exact,
// no allocation) and reports errors in the same words, with a line number or byte offset.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "io/atomic_file.hpp"
#include "saddle/error.hpp"
#include "saddle/mesh_passes.hpp"
#include "saddle/mesh.hpp"

namespace saddle::io {

// ---- input ------------------------------------------------------------------------------

// An open mesh file. The PLY, OBJ, STL and OFF readers go through it front to back with a
// ChunkReader, holding a bounded window of it (mesh_read_chunk_bytes(), plus the longest line
// or record) rather than the whole file, so that reading a mesh costs its arrays and little
// more; VTP and GLB, whose readers jump around the file, take bytes(): the whole file,
// memory-mapped on first use (or, where the file system cannot map it, read). Throws
// Error(bad_input) when the file cannot be opened or read, or is not a regular file (a FIFO,
// a device such as /dev/zero).
class InputFile {
 public:
  explicit InputFile(const std::filesystem::path& path);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // The size the file had when it was opened.
  std::uint64_t size() const noexcept { return size_; }
  // The whole file (mapped on the first call).
  std::string_view bytes() const;
  // The first min(n, size()) bytes, read now (for telling formats apart).
  std::string head(std::size_t n) const;
  // Reads up to `n` bytes at `offset` into `out`; returns how many (0 at the end of the file).
  // Throws Error(bad_input) when the read fails.
  std::size_t read_at(std::uint64_t offset, char* out, std::size_t n) const;
  // Gives back the pages of a mapped bytes() that lie wholly within [data, data + n): they leave
  // the process's resident memory and are read from the file again if touched. A reader that
  // walks a large mapped file this way keeps its resident memory bounded. Nothing when the
  // bytes were read rather than mapped.
  void release(const char* data, std::size_t n) const noexcept;
  // The path as the user gave it, for error messages.
  const std::string& name() const noexcept { return name_; }

 private:
  std::string name_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
  mutable const char* data_ = nullptr;  // bytes(), once asked for
  mutable std::size_t mapped_size_ = 0;
  mutable void* mapping_ = nullptr;     // non-null when data_ is an mmap
  mutable std::string owned_;           // the bytes, when they were read instead of mapped
};

// The window a ChunkReader reads ahead (1 MiB); tests set it smaller to put chunk boundaries
// everywhere (0: back to the default).
std::size_t& mesh_read_chunk_bytes() noexcept;

// Reads an InputFile front to back through a buffer of mesh_read_chunk_bytes(), grown only to
// hold a single longer line or record.
class ChunkReader {
 public:
  explicit ChunkReader(const InputFile& file, std::uint64_t start = 0);

  // The next min(n, bytes left) bytes from offset(), valid until the next call. Fewer than n
  // only at the end of the file (or where the file shrank since it was opened).
  std::string_view peek(std::size_t n) {
    if (end_ - pos_ < n) fill(n);
    return {buffer_.data() + pos_, std::min(n, end_ - pos_)};
  }
  // Past n bytes of what peek() returned.
  void advance(std::size_t n) noexcept { pos_ += n; }
  // Past n bytes, buffered or not.
  void skip(std::uint64_t n);
  // The complete lines buffered from offset() on (up to and including the last '\n'; the
  // rest of the file at its end), reading on until there is at least one; empty at the end
  // of the file. offset() moves past them.
  std::string_view lines();
  // The file offset of the next byte peek() returns.
  std::uint64_t offset() const noexcept { return base_ + pos_; }
  const InputFile& file() const noexcept { return file_; }

 private:
  void fill(std::size_t n);  // reads until n bytes from pos_ are buffered or the file ends

  const InputFile& file_;
  std::string buffer_;
  std::size_t pos_ = 0, end_ = 0;  // buffered bytes are [pos_, end_) of buffer_
  std::uint64_t base_ = 0;         // file offset of buffer_[0]
  bool at_end_ = false;            // the file ended at base_ + end_
};

// Throws Error(bad_input) for `file`.
[[noreturn]] inline void bad_input(const InputFile& file, std::string problem,
                                   std::string hint = {}) {
  throw Error(ErrorCode::bad_input, file.name(), std::move(problem), std::move(hint));
}

// Locale-independent, exact number parsing of a whole token. A leading '+' is accepted (some
// writers emit it); "nan" and "inf" are accepted for floats (they round-trip what we write).
bool parse_number(std::string_view token, float& out) noexcept;
bool parse_number(std::string_view token, double& out) noexcept;
bool parse_number(std::string_view token, std::int64_t& out) noexcept;
bool parse_number(std::string_view token, std::uint64_t& out) noexcept;

// Narrows a double to float without undefined behaviour: values beyond the float range become
// infinities of the same sign (as a float parse of the same decimal text would give).
inline float to_float(double value) noexcept {
  constexpr double kMax = static_cast<double>(std::numeric_limits<float>::max());
  if (value > kMax) return std::numeric_limits<float>::infinity();
  if (value < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(value);
}

constexpr bool is_space(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

// Hands out the lines of a text one at a time, without their line terminator ("\n" or
// "\r\n"), counting them from 1 for error messages.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text, std::size_t first_line = 1) noexcept
      : text_(text), next_line_(first_line) {}

  bool next(std::string_view& line) noexcept {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    line_ = next_line_++;
    return true;
  }
  // The number of the line last returned by next().
  std::size_t line() const noexcept { return line_; }
  // Bytes consumed so far (the offset of the next line).
  std::size_t offset() const noexcept { return pos_; }
  std::size_t remaining() const noexcept { return text_.size() - pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
  std::size_t next_line_;
};

// Splits one line into whitespace-separated tokens.
class Tokens {
 public:
  explicit Tokens(std::string_view line) noexcept : line_(line) {}
  bool next(std::string_view& token) noexcept {
    while (pos_ < line_.size() && is_space(line_[pos_])) ++pos_;
    if (pos_ >= line_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < line_.size() && !is_space(line_[pos_])) ++pos_;
    token = line_.substr(start, pos_ - start);
    return true;
  }
  // What is left of the line, leading whitespace removed.
  std::string_view rest() noexcept {
    while (pos_ < line_.size() && is_space(line_[pos_])) ++pos_;
    return line_.substr(pos_);
  }

 private:
  std::string_view line_;
  std::size_t pos_ = 0;
};

// Whitespace-separated tokens across lines (PLY ASCII bodies, ASCII STL), tracking the line
// each token came from.
class TokenStream {
 public:
  explicit TokenStream(std::string_view text, std::size_t first_line = 1) noexcept
      : text_(text), line_(first_line), token_line_(first_line) {}
  bool next(std::string_view& token) noexcept {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (!is_space(c)) {
        break;
      }
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n' && !is_space(text_[pos_])) ++pos_;
    token = text_.substr(start, pos_ - start);
    token_line_ = line_;
    return true;
  }
  // The line of the token last returned by next() (or of the end of the text after a failed
  // next()).
  std::size_t line() const noexcept { return pos_ >= text_.size() ? line_ : token_line_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_;
  std::size_t token_line_;
};

// LineCursor over a whole file read through a ChunkReader: the same lines, numbered the
// same way.
class ChunkedLines {
 public:
  explicit ChunkedLines(ChunkReader& reader, std::size_t first_line = 1) noexcept
      : reader_(reader), cursor_({}, first_line), next_line_(first_line) {}

  bool next(std::string_view& line) {
    while (!cursor_.next(line)) {
      const std::string_view block = reader_.lines();
      if (block.empty()) return false;
      cursor_ = LineCursor(block, next_line_);
    }
    next_line_ = cursor_.line() + 1;
    line_ = cursor_.line();
    return true;
  }
  // The number of the line last returned by next().
  std::size_t line() const noexcept { return line_; }
  // The file offset of the next line, and the bytes of the file from there on.
  std::uint64_t offset() const noexcept { return reader_.offset() - cursor_.remaining(); }
  std::uint64_t remaining() const noexcept { return reader_.file().size() - offset(); }

 private:
  ChunkReader& reader_;
  LineCursor cursor_;
  std::size_t next_line_;
  std::size_t line_ = 0;
};

// TokenStream over the rest of a file read through a ChunkReader (a token never spans a
// line, so never two of its blocks).
class ChunkedTokens {
 public:
  ChunkedTokens(ChunkReader& reader, std::size_t first_line) noexcept : reader_(reader), tokens_({}, first_line) {}
  bool next(std::string_view& token) {
    while (!tokens_.next(token)) {
      const std::string_view block = reader_.lines();
      if (block.empty()) return false;
      tokens_ = TokenStream(block, tokens_.line());  // exhausted: the line the block starts on
    }
    return true;
  }
  std::size_t line() const noexcept { return tokens_.line(); }

 private:
  ChunkReader& reader_;
  TokenStream tokens_;
};

// Quotes a token for an error message: saddle::printable() cut at 40 bytes (fuzzed input can
// hold megabyte tokens).
std::string quote(std::string_view token);

// Case-insensitive ASCII comparison (STL keywords, file extensions).
bool iequals(std::string_view a, std::string_view b) noexcept;

// ---- byte order -------------------------------------------------------------------------

template <class T>
T byteswap(T value) noexcept {
  static_assert(std::is_trivially_copyable_v<T>);
  auto bytes = std::bit_cast<std::array<unsigned char, sizeof(T)>>(value);
  for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(bytes[i], bytes[sizeof(T) - 1 - i]);
  return std::bit_cast<T>(bytes);
}

// Loads a T stored little- or big-endian at `p` (which need not be aligned).
template <class T>
T load(const char* p, bool big_endian) noexcept {
  T value;
  std::memcpy(&value, p, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) value = byteswap(value);
  return value;
}

template <class T>
void store_le(char* p, T value) noexcept {
  if constexpr (std::endian::native == std::endian::big) value = byteswap(value);
  std::memcpy(p, &value, sizeof(T));
}

// ---- output -----------------------------------------------------------------------------

// Gathers output in about a megabyte of memory and hands it to the AtomicFile in large
// writes: binary records are packed with memcpy into a claimed span, text goes through
// fmt::format_to. Both keep the cost per number far below the cost of a syscall.
class OutputBuffer {
 public:
  static constexpr std::size_t kFlushAt = std::size_t{1} << 20;

  explicit OutputBuffer(AtomicFile& file) : file_(file) { buffer_.reserve(kFlushAt + 4096); }

  // A writable span of `n` bytes at the end of the buffer. What the buffer holds is handed on
  // first when the span would not fit in its room, which it would otherwise grow into fresh
  // (page-faulting) memory while copying itself.
  char* claim(std::size_t n) {
    if (buffer_.size() + n > buffer_.capacity() && buffer_.size() > 0) flush();
    const std::size_t old = buffer_.size();
    buffer_.resize(old + n);
    return buffer_.data() + old;
  }
  fmt::memory_buffer& text() noexcept { return buffer_; }
  auto appender() noexcept { return fmt::appender(buffer_); }
  void append(std::string_view s) { buffer_.append(s.data(), s.data() + s.size()); }

  void flush_if_full() {
    if (buffer_.size() >= kFlushAt) flush();
  }
  void flush() {
    file_.write(buffer_.data(), buffer_.size());
    buffer_.clear();
  }
  // Bytes that are already laid out as the file wants them (a mesh array): straight to the
  // file, after what the buffer holds, without passing through the buffer.
  void write_through(const char* data, std::size_t size) {
    flush();
    file_.write(data, size);
  }

 private:
  AtomicFile& file_;
  fmt::memory_buffer buffer_;
};

// Records handled between two flush_if_full() calls by the writers' packing loops.
inline constexpr std::size_t kRecordsPerBatch = 1 << 16;
// Text records (at most a few hundred bytes each) handled between two flush_if_full() calls.
inline constexpr std::size_t kTextRecordsPerBatch = 1 << 12;

// ---- the formats ------------------------------------------------------------------------

Mesh read_ply(const InputFile& file);
Mesh read_obj(const InputFile& file);
Mesh read_stl(const InputFile& file);
Mesh read_off(const InputFile& file);
Mesh read_glb(const InputFile& file);  // mesh_glb.cpp
Mesh read_vtp(const InputFile& file);  // mesh_vtp.cpp

// The format read_mesh reads `file` as: from the extension of `path`, else from its first bytes.
std::optional<MeshFormat> mesh_file_format(const InputFile& file, const std::filesystem::path& path);

// ---- reading in passes (MeshPassReader, mesh_passes.cpp) -----------------------------------

// One format's reader of a mesh in passes: each read() hands out what read_mesh would hold —
// the positions and triangles, in input order, in consecutive chunks — or throws read_mesh's
// error for the file, without holding the mesh (a window of the file and a chunk of each).
class MeshPasses {
 public:
  virtual ~MeshPasses() = default;
  virtual std::uint64_t vertex_count() const = 0;
  virtual std::uint64_t face_count() const = 0;       // faces (polygons) in the file
  virtual std::uint64_t mesh_vertex_bytes() const = 0;  // read_mesh's bytes per vertex
  virtual void read(const PlyPassReader::Chunks& chunks) const = 0;
  // Bytes the reader holds for as long as it lives, besides a pass's window and chunks (a
  // VTP's XML and its DOM).
  virtual std::uint64_t held_bytes() const { return 0; }
};
// Each reads what it needs of `file` now (a header; OBJ and GLB: one pass, which finds the
// counts and read_mesh's errors), throwing read_mesh's error when that is malformed.
std::unique_ptr<MeshPasses> off_passes(const InputFile& file);
std::unique_ptr<MeshPasses> obj_passes(const InputFile& file);
std::unique_ptr<MeshPasses> glb_passes(const InputFile& file);
// STL: one pass parses the corners and welds them, within options' budget, to read_stl's
// vertices and triangles in a temporary file (mesh_stl.cpp), which each read() reads back.
// VTP: the XML parsed and held, every array decoded through once (mesh_vtp.cpp); a pass decodes
// the appended or inline arrays a piece at a time.
std::unique_ptr<MeshPasses> vtp_passes(const InputFile& file);
std::unique_ptr<MeshPasses> stl_passes(const InputFile& file, const MeshPassOptions& options);

// Gathers what a parser hands out vertex by vertex and polygon by polygon into chunks: the
// vertices pending are handed out before any triangles, so that a file whose vertices come
// first (every writer's order) gives every vertex before the first triangle.
class PassChunks {
 public:
  static constexpr std::size_t kChunk = std::size_t{1} << 16;  // records per chunk handed out
  explicit PassChunks(const PlyPassReader::Chunks& chunks) : chunks_(chunks) {
    positions_.reserve(kChunk);
    triangles_.reserve(kChunk + 64);
  }
  void vertex(const Vec3f& p) {
    positions_.push_back(p);
    if (positions_.size() == kChunk) flush_vertices();
  }
  // A polygon, fanned as append_fan does.
  void polygon(const std::uint32_t* corners, std::size_t count) {
    for (std::size_t i = 1; i + 1 < count; ++i) {
      triangles_.push_back({corners[0], corners[i], corners[i + 1]});
      if (triangles_.size() >= kChunk) flush_triangles();
    }
  }
  void finish() {
    flush_vertices();
    flush_triangles();
  }

 private:
  void flush_vertices() {
    if (positions_.empty()) return;
    chunks_.vertices(vertex_base_, positions_.data(), positions_.size());
    vertex_base_ += positions_.size();
    positions_.clear();
  }
  void flush_triangles() {
    flush_vertices();
    if (triangles_.empty()) return;
    chunks_.triangles(triangle_base_, triangles_.data(), triangles_.size());
    triangle_base_ += triangles_.size();
    triangles_.clear();
  }

  const PlyPassReader::Chunks& chunks_;
  Buffer<Vec3f> positions_;
  Buffer<Triangle> triangles_;
  std::uint64_t vertex_base_ = 0, triangle_base_ = 0;
};

// Writers receive a mesh already checked by write_mesh (normals and values empty or one per
// vertex, every triangle index < vertex_count()); write_ply with `check_indices` checks the
// indices itself, a batch at a time just before encoding it (check_triangle_indices), which
// spares write_mesh a pass over the whole triangle array when a failure can only discard a
// temporary file.
void write_ply(const Mesh& mesh, AtomicFile& file, bool ascii, bool check_indices = false);
// Throws write_mesh's Error(usage) naming `context` when a triangle in [first, last) refers to
// a vertex the mesh does not have.
void check_triangle_indices(const Mesh& mesh, std::size_t first, std::size_t last, const std::filesystem::path& context);
void write_obj(const Mesh& mesh, AtomicFile& file);
void write_stl(const Mesh& mesh, AtomicFile& file);
void write_off(const Mesh& mesh, AtomicFile& file);
void write_vtp(const Mesh& mesh, AtomicFile& file);  // mesh_vtp.cpp
void write_glb(const Mesh& mesh, AtomicFile& file);  // mesh_glb.cpp

// Appends the fan (v0, v[i], v[i+1]) of a polygon to `triangles`: the triangulation every
// reader uses for faces of more than three corners. Polygons of fewer than three are skipped.
void append_fan(Buffer<Triangle>& triangles, const std::uint32_t* corners,
                std::size_t count);

// The vertex limit of Mesh (32-bit indices): throws Error(too_large) past it.
void check_vertex_count(const InputFile& file, std::uint64_t count);

// A short text written into the files saddle produces (PLY comment, OBJ/OFF comment).
std::string_view writer_banner() noexcept;

}  // namespace saddle::io

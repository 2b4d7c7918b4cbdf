// saddle — read_mesh: choosing the mesh reader, and what all readers share (reading the file
// in chunks, parsing numbers, fanning polygons).
//
// The format comes from the extension (mesh_format_from_path); a file with an unknown
// extension is recognised by its first bytes ("ply", "OFF", "solid", a binary STL whose size
// matches its triangle count, OBJ statements) so that `mesh.txt` or a temporary name still
// loads. The per-format parsers live in mesh_ply.cpp, mesh_obj.cpp, mesh_stl.cpp and
// mesh_off.cpp.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <new>
#include <optional>
#include <system_error>

#include "io/mesh_formats.hpp"
#include "saddle/io.hpp"
#include "saddle/printable.hpp"

namespace saddle {
namespace io {
namespace {

std::string describe(int error_number) { return std::generic_category().message(error_number); }

// Closes a descriptor on every path out of the InputFile constructor.
struct FdGuard {
  int fd;
  ~FdGuard() {
    if (fd >= 0) ::close(fd);
  }
};

template <class T>
bool parse_with_from_chars(std::string_view token, T& out) noexcept {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
    token.remove_prefix(1);
  }
  const char* first = token.data();
  const char* last = first + token.size();
  const auto result = std::from_chars(first, last, out);
  return result.ec == std::errc() && result.ptr == last;
}

// The first word of the first line that is neither blank nor a "#" comment (for sniffing).
std::string_view first_statement(std::string_view bytes) {
  LineCursor lines(bytes.substr(0, std::min<std::size_t>(bytes.size(), 4096)));
  std::string_view line;
  while (lines.next(line)) {
    Tokens tokens(line);
    std::string_view word;
    if (!tokens.next(word) || word[0] == '#') continue;
    return word;
  }
  return {};
}

std::optional<MeshFormat> sniff_format(std::string_view bytes, std::uint64_t file_size) {
  if (bytes.substr(0, 4) == "ply\n" || bytes.substr(0, 5) == "ply\r\n") return MeshFormat::ply;
  if (bytes.substr(0, 4) == "glTF") return MeshFormat::glb;
  if (bytes.substr(0, 1) == "<" && bytes.substr(0, 4096).find("<VTKFile") != std::string_view::npos &&
      bytes.substr(0, 4096).find("PolyData") != std::string_view::npos) {
    return MeshFormat::vtp;
  }
  if (bytes.size() >= 84) {
    const auto count = load<std::uint32_t>(bytes.data() + 80, false);
    if (file_size == 84 + std::uint64_t{50} * count) return MeshFormat::stl;
  }
  const std::string_view word = first_statement(bytes);
  if (word.ends_with("OFF")) return MeshFormat::off;
  if (iequals(word, "solid")) return MeshFormat::stl;
  for (std::string_view obj_word : {"v", "vn", "vt", "f", "o", "g", "mtllib", "usemtl", "s"}) {
    if (word == obj_word) return MeshFormat::obj;
  }
  return std::nullopt;
}

}  // namespace

InputFile::InputFile(const std::filesystem::path& path) : name_(path.string()) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer before it can be refused below.
  FdGuard guard{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK)};
  if (guard.fd < 0) {
    const int e = errno;
    if (e == ELOOP) {
      throw Error(ErrorCode::bad_input, name_, "cannot open: a symbolic link loop (a link that leads back to itself)",
                  "point the link at a file");
    }
    throw Error(ErrorCode::bad_input, name_, fmt::format("cannot open: {}", describe(e)),
                e == ENOENT ? "check the path" : "check the file's permissions");
  }
  struct stat info {};
  if (::fstat(guard.fd, &info) != 0) {
    const int e = errno;
    throw Error(ErrorCode::bad_input, name_, fmt::format("cannot stat: {}", describe(e)));
  }
  if (S_ISDIR(info.st_mode)) {
    throw Error(ErrorCode::bad_input, name_, "is a directory, not a mesh file");
  }
  // Only regular files: a FIFO may never end and /dev/zero would be read until memory runs
  // out, so neither can be a mesh; the volume readers make the same rule.
  if (!S_ISREG(info.st_mode)) {
    throw Error(ErrorCode::bad_input, name_, "not a regular file",
                "give a mesh file, not a device or a pipe");
  }
  size_ = static_cast<std::uint64_t>(info.st_size);
  fd_ = guard.fd;
  guard.fd = -1;
  // Readers walk the file front to back once: ask the kernel to read ahead.
  ::posix_fadvise(fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
}

InputFile::~InputFile() {
  if (mapping_ != nullptr) ::munmap(mapping_, mapped_size_);
  if (fd_ >= 0) ::close(fd_);
}

std::size_t InputFile::read_at(std::uint64_t offset, char* out, std::size_t n) const {
  for (;;) {
    const ssize_t got = ::pread(fd_, out, n, static_cast<off_t>(offset));
    if (got >= 0) return static_cast<std::size_t>(got);
    if (errno == EINTR) continue;
    const int e = errno;
    throw Error(ErrorCode::bad_input, name_, fmt::format("reading failed after {} bytes: {}", offset, describe(e)));
  }
}

void InputFile::release(const char* data, std::size_t n) const noexcept {
  if (mapping_ == nullptr || n == 0) return;
  const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const auto from = (reinterpret_cast<std::uintptr_t>(data) + page - 1) / page * page;
  const auto to = (reinterpret_cast<std::uintptr_t>(data) + n) / page * page;
  const auto begin = reinterpret_cast<std::uintptr_t>(mapping_), end = begin + mapped_size_;
  if (from < to && from >= begin && to <= end) ::madvise(reinterpret_cast<void*>(from), to - from, MADV_DONTNEED);
}

std::string InputFile::head(std::size_t n) const {
  std::string out(static_cast<std::size_t>(std::min<std::uint64_t>(n, size_)), '\0');
  std::size_t used = 0;
  while (used < out.size()) {
    const std::size_t got = read_at(used, out.data() + used, out.size() - used);
    if (got == 0) break;
    used += got;
  }
  out.resize(used);
  return out;
}

std::string_view InputFile::bytes() const {
  if (data_ != nullptr || size_ == 0) return {data_, mapped_size_};
  const auto size = static_cast<std::size_t>(size_);
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd_, 0);
  if (map != MAP_FAILED) {
    ::madvise(map, size, MADV_SEQUENTIAL);
    mapping_ = map;
    mapped_size_ = size;
    data_ = static_cast<const char*>(map);
    return {data_, mapped_size_};
  }
  // Not mappable (a file system without mmap): read it, never more than its size.
  try {
    owned_.resize(size);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, name_, fmt::format("out of memory: cannot hold the {} bytes of the file", size));
  }
  std::size_t used = 0;
  while (used < size) {
    const std::size_t got = read_at(used, owned_.data() + used, size - used);
    if (got == 0) break;
    used += got;
  }
  owned_.resize(used);
  data_ = owned_.data();
  mapped_size_ = used;
  return {data_, mapped_size_};
}

std::size_t& mesh_read_chunk_bytes() noexcept {
  static std::size_t bytes = 0;
  return bytes;
}

namespace {
constexpr std::size_t kDefaultChunk = std::size_t{1} << 20;
std::size_t chunk_bytes() noexcept {
  const std::size_t set = mesh_read_chunk_bytes();
  return set == 0 ? kDefaultChunk : set;
}
}  // namespace

ChunkReader::ChunkReader(const InputFile& file, std::uint64_t start) : file_(file), base_(start) {
  at_end_ = start >= file.size();
}

void ChunkReader::fill(std::size_t n) {
  // Keep only what is not consumed, at the front.
  if (pos_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + pos_, end_ - pos_);
    base_ += pos_;
    end_ -= pos_;
    pos_ = 0;
  }
  // A window of the chunk size (or of n bytes), never more than what is left of the file.
  const std::uint64_t file_left = file_.size() - std::min(file_.size(), base_);
  const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(std::max(n, chunk_bytes()), file_left));
  if (buffer_.size() < want) buffer_.resize(want);
  // Never past the size the file had when opened (what a mapping of it would have shown).
  while (!at_end_ && end_ < n) {
    const std::uint64_t left = file_.size() - std::min(file_.size(), base_ + end_);
    const std::size_t room = static_cast<std::size_t>(std::min<std::uint64_t>(buffer_.size() - end_, left));
    const std::size_t got = room == 0 ? 0 : file_.read_at(base_ + end_, buffer_.data() + end_, room);
    if (got == 0) at_end_ = true;
    end_ += got;
  }
}

void ChunkReader::skip(std::uint64_t n) {
  if (n <= end_ - pos_) {
    pos_ += static_cast<std::size_t>(n);
    return;
  }
  base_ += end_ + (n - (end_ - pos_));
  pos_ = end_ = 0;
  at_end_ = base_ >= file_.size();
}

std::string_view ChunkReader::lines() {
  if (pos_ == end_) fill(chunk_bytes());
  std::size_t searched = 0;  // bytes from pos_ already known to hold no line end
  for (;;) {
    const std::string_view buffered(buffer_.data() + pos_, end_ - pos_);
    const std::size_t last = buffered.substr(searched).rfind('\n');
    if (last != std::string_view::npos || at_end_) {
      const std::size_t size = last == std::string_view::npos ? buffered.size() : searched + last + 1;
      pos_ += size;
      return buffered.substr(0, size);
    }
    // No line ends in what is buffered: read on, doubling the window (a line longer than it
    // grows it, in as few reads as the line's length allows).
    searched = buffered.size();
    fill(buffered.size() + std::max(buffered.size(), chunk_bytes()));
  }
}

bool parse_number(std::string_view token, float& out) noexcept {
  if (parse_with_from_chars(token, out)) return true;
  // from_chars<float> rejects values beyond the float range (1e-50, 1e39) that a
  // double-precision writer may legitimately produce; such values round to 0 or infinity.
  double wide = 0;
  if (!parse_with_from_chars(token, wide)) return false;
  out = to_float(wide);
  return true;
}
bool parse_number(std::string_view token, double& out) noexcept {
  return parse_with_from_chars(token, out);
}
bool parse_number(std::string_view token, std::int64_t& out) noexcept {
  return parse_with_from_chars(token, out);
}
bool parse_number(std::string_view token, std::uint64_t& out) noexcept {
  return parse_with_from_chars(token, out);
}

std::string quote(std::string_view token) {
  std::string out(1, '\'');
  out += printable(token, 40);
  out += '\'';
  return out;
}

bool iequals(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i];
    char y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

void append_fan(Buffer<Triangle>& triangles, const std::uint32_t* corners,
                std::size_t count) {
  for (std::size_t i = 1; i + 1 < count; ++i) {
    triangles.push_back({corners[0], corners[i], corners[i + 1]});
  }
}

void check_vertex_count(const InputFile& file, std::uint64_t count) {
  if (count > std::numeric_limits<std::uint32_t>::max()) {
    throw Error(ErrorCode::too_large, file.name(),
                fmt::format("the mesh has {} vertices; saddle meshes hold at most {}", count,
                            std::numeric_limits<std::uint32_t>::max()));
  }
}

// read_mesh after the file is open: picks the reader and runs it.
Mesh read_mesh_file(const InputFile& file, const std::filesystem::path& path);

std::optional<MeshFormat> mesh_file_format(const InputFile& file, const std::filesystem::path& path) {
  if (const std::optional<MeshFormat> format = mesh_format_from_path(path)) return format;
  return sniff_format(file.head(4096), file.size());
}

}  // namespace io

Mesh read_mesh(const std::filesystem::path& path) {
  const io::InputFile file(path);
  try {
    return io::read_mesh_file(file, path);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, file.name(),
                fmt::format("out of memory while reading the mesh ({} bytes of file)", file.size()),
                "use a machine with more memory");
  }
}

namespace io {
Mesh read_mesh_file(const InputFile& file, const std::filesystem::path& path) {
  const std::optional<MeshFormat> format = mesh_file_format(file, path);
  if (!format) {
    throw Error(ErrorCode::bad_input, file.name(), "unsupported mesh format",
                "saddle reads .ply, .obj, .stl, .off, .vtp and .glb meshes");
  }
  switch (*format) {
    case MeshFormat::ply: return io::read_ply(file);
    case MeshFormat::obj: return io::read_obj(file);
    case MeshFormat::stl: return io::read_stl(file);
    case MeshFormat::off: return io::read_off(file);
    case MeshFormat::vtp: return io::read_vtp(file);
    case MeshFormat::glb: return io::read_glb(file);
  }
  throw Error(ErrorCode::internal, file.name(), "unhandled mesh format");
}
}  // namespace io

}  // namespace saddle

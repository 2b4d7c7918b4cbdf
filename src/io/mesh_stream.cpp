// saddle — the streaming mesh writer (mesh_stream.hpp): one spool per section, then the
// header and the spools into the output.
#include "io/mesh_stream.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"
#include "saddle/error.hpp"

namespace saddle::io {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kCopyBuffer = std::size_t{1} << 20;

// Sections in file order after the header.
std::size_t section_count(MeshFormat format, bool normals) {
  switch (format) {
    case MeshFormat::ply: return 2;                 // vertices, faces
    case MeshFormat::obj: return normals ? 3 : 2;   // v, vn, f
    case MeshFormat::off: return 2;                 // vertices, faces
    case MeshFormat::stl: return 1;                 // facets
    case MeshFormat::vtp: case MeshFormat::glb: break;
  }
  return 0;
}

// Appends the bytes of `spool` (flushed) to `out`.
void append_spool(AtomicFile& spool, AtomicFile& out) {
  spool.flush();
  const int fd = ::open(spool.temporary().c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    throw Error(ErrorCode::output, out.target().string(),
                fmt::format("cannot read back the spool '{}': {}", spool.temporary().string(), std::strerror(e)));
  }
  std::unique_ptr<char[]> buffer(new char[kCopyBuffer]);
  for (;;) {
    const ssize_t n = ::read(fd, buffer.get(), kCopyBuffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw Error(ErrorCode::output, out.target().string(),
                  fmt::format("cannot read back the spool '{}': {}", spool.temporary().string(), std::strerror(e)));
    }
    if (n == 0) break;
    out.write(buffer.get(), static_cast<std::size_t>(n));
  }
  ::close(fd);
}

}  // namespace

std::uint64_t MeshStreamWriter::buffer_bytes() noexcept {
  // Up to three spools' AtomicFile buffers (1 MiB each).
  return 3 * (std::uint64_t{1} << 20);
}

std::uint64_t MeshStreamWriter::shared_buffer_bytes() noexcept {
  // One part is encoded at a time, whatever the writer: an OutputBuffer filled to its flush
  // point plus one batch of binary records (at most 32 bytes each), or commit()'s copy buffer.
  return OutputBuffer::kFlushAt + kRecordsPerBatch * 32 + kCopyBuffer;
}

MeshStreamWriter::MeshStreamWriter(const fs::path& target, MeshFormat format, bool ascii, bool normals, bool values,
                                   int fd)
    : target_(target), format_(format), ascii_(ascii && format == MeshFormat::ply), normals_(normals),
      values_(values), fd_(fd) {
  const std::size_t sections = section_count(format, normals);
  if (sections == 0)
    throw Error(ErrorCode::usage, target.string(), "VTP and GLB files cannot be written while the mesh is made in slabs",
                "write .ply, .stl, .obj or .off, or extract in memory");
  // Beside the output, so that the spools share its file system; a device or descriptor
  // output has no directory of its own to use.
  fs::path spool_target = target;
  if (fd >= 0 || resolve_output(target).in_place) spool_target = fs::temp_directory_path() / "saddle-mesh-spool";
  for (std::size_t s = 0; s < sections; ++s) spools_.push_back(std::make_unique<AtomicFile>(spool_target));
}

MeshStreamWriter::~MeshStreamWriter() = default;  // uncommitted spools remove themselves

void MeshStreamWriter::add(Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices) {
  const std::size_t triangles = chunk.triangles.size();
  switch (format_) {
    case MeshFormat::ply: {
      // The body encoders write a mesh's vertices then its faces: lend them one at a time.
      Mesh part;
      part.positions = std::move(chunk.positions);
      part.normals = std::move(chunk.normals);
      part.values = std::move(chunk.values);
      part.positions.resize(vertices);
      if (normals_) part.normals.resize(vertices);
      if (values_) part.values.resize(vertices);
      {
        OutputBuffer out(*spools_[0]);
        ascii_ ? write_ply_ascii_body(part, out) : write_ply_binary_body(part, out);
        out.flush();
      }
      chunk.positions = std::move(part.positions);
      chunk.normals = std::move(part.normals);
      chunk.values = std::move(part.values);
      part = Mesh{};
      part.triangles = std::move(chunk.triangles);
      {
        OutputBuffer out(*spools_[1]);
        ascii_ ? write_ply_ascii_body(part, out) : write_ply_binary_body(part, out);
        out.flush();
      }
      chunk.triangles = std::move(part.triangles);
      break;
    }
    case MeshFormat::obj: {
      {
        OutputBuffer out(*spools_[0]);
        write_obj_positions(out, chunk.positions.data(), vertices);
        out.flush();
      }
      if (normals_) {
        OutputBuffer out(*spools_[1]);
        write_obj_normals(out, chunk.normals.data(), vertices);
        out.flush();
      }
      OutputBuffer out(*spools_.back());
      write_obj_faces(out, chunk.triangles.data(), triangles, normals_);
      out.flush();
      break;
    }
    case MeshFormat::off: {
      {
        OutputBuffer out(*spools_[0]);
        write_off_positions(out, chunk.positions.data(), vertices);
        out.flush();
      }
      OutputBuffer out(*spools_[1]);
      write_off_faces(out, chunk.triangles.data(), triangles);
      out.flush();
      break;
    }
    case MeshFormat::stl: {
      OutputBuffer out(*spools_[0]);
      write_stl_facets(out, chunk.positions.data(), first_vertex, chunk.triangles.data(), triangles);
      out.flush();
      break;
    }
    case MeshFormat::vtp: case MeshFormat::glb: break;
  }
  vertices_ += vertices;
  triangles_ += triangles;
}

void MeshStreamWriter::commit() {
  std::unique_ptr<AtomicFile> file =
      fd_ >= 0 ? std::make_unique<AtomicFile>(fd_, target_.string()) : std::make_unique<AtomicFile>(target_);
  {
    OutputBuffer out(*file);
    switch (format_) {
      case MeshFormat::ply: write_ply_header(out, vertices_, triangles_, normals_, values_, false, ascii_); break;
      case MeshFormat::obj: write_obj_header(out, vertices_, triangles_); break;
      case MeshFormat::off: write_off_header(out, vertices_, triangles_); break;
      case MeshFormat::stl: write_stl_header(out, triangles_, *file); break;
      case MeshFormat::vtp: case MeshFormat::glb: break;
    }
    out.flush();
  }
  for (auto& spool : spools_) append_spool(*spool, *file);
  bytes_ = file->bytes_written();
  file->commit();
  spools_.clear();
}

}  // namespace saddle::io

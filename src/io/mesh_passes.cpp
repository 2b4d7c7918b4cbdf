// saddle — MeshPassReader: a mesh file read in passes, whatever its format (PLY through
// PlyPassReader, OFF, OBJ, GLB, STL and VTP through the parsers read_mesh uses, mesh_off.cpp,
// mesh_obj.cpp, mesh_glb.cpp, mesh_stl.cpp and mesh_vtp.cpp), for verifying a mesh larger
// than memory.
#include "io/mesh_formats.hpp"
#include "saddle/mesh_passes.hpp"

namespace saddle {
namespace io {
namespace {

bool reads_in_passes(MeshFormat format) {
  return format == MeshFormat::ply || format == MeshFormat::off || format == MeshFormat::obj ||
         format == MeshFormat::glb || format == MeshFormat::stl || format == MeshFormat::vtp;
}

class PlyPasses final : public MeshPasses {
 public:
  explicit PlyPasses(const std::filesystem::path& path) : reader_(path) {}
  std::uint64_t vertex_count() const override { return reader_.vertex_count(); }
  std::uint64_t face_count() const override { return reader_.face_count(); }
  std::uint64_t mesh_vertex_bytes() const override { return reader_.mesh_vertex_bytes(); }
  void read(const PlyPassReader::Chunks& chunks) const override { reader_.read(chunks); }

 private:
  PlyPassReader reader_;
};

}  // namespace
}  // namespace io

struct MeshPassReader::Impl {
  Impl(const std::filesystem::path& path, const MeshPassOptions& options) : file(path) {
    const std::optional<MeshFormat> found = io::mesh_file_format(file, path);
    if (!found || !io::reads_in_passes(*found)) {
      throw Error(ErrorCode::bad_input, file.name(), "this mesh format is not read in passes",
                  "PLY, OFF, OBJ, GLB, STL and VTP meshes are");
    }
    format = *found;
    switch (format) {
      case MeshFormat::ply: passes = std::make_unique<io::PlyPasses>(path); break;
      case MeshFormat::off: passes = io::off_passes(file); break;
      case MeshFormat::glb: passes = io::glb_passes(file); break;
      case MeshFormat::stl: passes = io::stl_passes(file, options); break;
      case MeshFormat::vtp: passes = io::vtp_passes(file); break;
      default: passes = io::obj_passes(file); break;
    }
  }
  io::InputFile file;
  MeshFormat format = MeshFormat::ply;
  std::unique_ptr<io::MeshPasses> passes;
};

MeshPassReader::MeshPassReader(const std::filesystem::path& path, const MeshPassOptions& options)
    : impl_(std::make_unique<Impl>(path, options)) {}
MeshPassReader::~MeshPassReader() = default;

MeshFormat MeshPassReader::format() const noexcept { return impl_->format; }
std::uint64_t MeshPassReader::vertex_count() const noexcept { return impl_->passes->vertex_count(); }
std::uint64_t MeshPassReader::face_count() const noexcept { return impl_->passes->face_count(); }
std::uint64_t MeshPassReader::mesh_vertex_bytes() const noexcept { return impl_->passes->mesh_vertex_bytes(); }
std::uint64_t MeshPassReader::held_bytes() const noexcept { return impl_->passes->held_bytes(); }
void MeshPassReader::read(const Chunks& chunks) const { impl_->passes->read(chunks); }

bool mesh_reads_in_passes(const std::filesystem::path& path) {
  try {
    const io::InputFile file(path);
    const std::optional<MeshFormat> format = io::mesh_file_format(file, path);
    return format && io::reads_in_passes(*format);
  } catch (const Error&) {
    return false;
  }
}

}  // namespace saddle

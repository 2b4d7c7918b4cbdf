// saddle — write_mesh: choosing the mesh writer and checking the mesh once before any byte
// is written, so that a malformed mesh never produces a file a reader would reject.
//
// Every writer goes through AtomicFile (atomic_file.hpp): the target appears complete or not
// at all. The per-format writers live in mesh_ply.cpp, mesh_obj.cpp, mesh_stl.cpp,
// mesh_off.cpp, mesh_vtp.cpp and mesh_glb.cpp.
#include <algorithm>
#include <cctype>

#include "io/mesh_formats.hpp"
#include "io/write_progress.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace io {

std::string_view writer_banner() noexcept {
#ifdef SADDLE_VERSION_STRING
  return "written by saddle " SADDLE_VERSION_STRING;
#else
  return "written by saddle";
#endif
}

namespace {

// The arrays agree with each other (normals, values and component ids empty or one per vertex
// and triangle).
void check_mesh_arrays(const Mesh& mesh, const std::filesystem::path& path) {
  const std::size_t vertices = mesh.vertex_count();
  if (mesh.has_normals() && mesh.normals.size() != vertices) {
    throw Error(ErrorCode::usage, path.string(),
                fmt::format("the mesh has {} normals for {} vertices", mesh.normals.size(),
                            vertices),
                "normals must be empty or one per vertex");
  }
  if (mesh.has_values() && mesh.values.size() != vertices) {
    throw Error(ErrorCode::usage, path.string(),
                fmt::format("the mesh has {} values for {} vertices", mesh.values.size(),
                            vertices),
                "values must be empty or one per vertex");
  }
  if (mesh.has_components() && (mesh.vertex_component.size() != vertices ||
                                 mesh.triangle_component.size() != mesh.triangle_count())) {
    throw Error(ErrorCode::usage, path.string(),
                fmt::format("the mesh has {} vertex and {} triangle component ids for {} vertices and {} triangles",
                            mesh.vertex_component.size(), mesh.triangle_component.size(), vertices,
                            mesh.triangle_count()),
                "component ids must be empty or one per vertex and one per triangle");
  }
}

void write_format(const Mesh& mesh, MeshFormat format, bool ascii, AtomicFile& file, bool check_indices) {
  switch (format) {
    case MeshFormat::ply: write_ply(mesh, file, ascii, check_indices); return;
    case MeshFormat::obj: write_obj(mesh, file); return;
    case MeshFormat::stl: write_stl(mesh, file); return;
    case MeshFormat::off: write_off(mesh, file); return;
    case MeshFormat::vtp: write_vtp(mesh, file); return;
    case MeshFormat::glb: write_glb(mesh, file); return;
  }
}

// Outputs of at least this many bytes are written with write_in_background(): the encoding
// (and the copy into the write buffers) on the caller, the write calls on a thread of their
// own. Below it the thread would cost more than it saves.
constexpr std::uint64_t kBackgroundBytes = std::uint64_t{8} << 20;

}  // namespace

// One pass over the indices costs far less than writing them; it guarantees that every file
// saddle writes can be read back.
void check_triangle_indices(const Mesh& mesh, std::size_t first, std::size_t last, const std::filesystem::path& context) {
  const std::size_t vertices = mesh.vertex_count();
  const Triangle* begin = mesh.triangles.data();
  const Triangle* bad = std::find_if(begin + first, begin + last, [vertices](const Triangle& t) {
    return t[0] >= vertices || t[1] >= vertices || t[2] >= vertices;
  });
  if (bad != begin + last) {
    const std::uint32_t index = std::max({(*bad)[0], (*bad)[1], (*bad)[2]});
    throw Error(ErrorCode::usage, context.string(),
                fmt::format("triangle {} refers to vertex {}, but the mesh has {} vertices", bad - begin, index,
                            vertices));
  }
}

}  // namespace io

std::optional<MeshFormat> mesh_format_from_path(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension == ".ply") return MeshFormat::ply;
  if (extension == ".obj") return MeshFormat::obj;
  if (extension == ".stl") return MeshFormat::stl;
  if (extension == ".off") return MeshFormat::off;
  if (extension == ".vtp") return MeshFormat::vtp;
  if (extension == ".glb") return MeshFormat::glb;
  return std::nullopt;
}

void write_mesh(const Mesh& mesh, const std::filesystem::path& path,
                const MeshWriteOptions& options) {
  const std::optional<MeshFormat> format =
      options.format ? options.format : mesh_format_from_path(path);
  if (!format) {
    throw Error(ErrorCode::usage, path.string(),
                fmt::format("cannot tell the mesh format from the extension '{}'",
                            path.extension().string()),
                "use one of .ply, .obj, .stl, .off, .vtp, .glb");
  }
  io::check_mesh_arrays(mesh, path);
  // A binary PLY checks its indices batch by batch as it encodes them (the triangles are read
  // once, not twice) when a bad one can only discard the temporary file; a device or a FIFO
  // takes the bytes as they come, so there, and for the other formats, every index is checked
  // before the first byte.
  const bool check_while_writing = *format == MeshFormat::ply && !options.ascii && !resolve_output(path).in_place;
  if (!check_while_writing) io::check_triangle_indices(mesh, 0, mesh.triangle_count(), path);
  const std::uint64_t expected = io::estimated_file_bytes(mesh, *format, options.ascii);
  io::WriteProgress progress(options.progress, expected);
  io::write_file_atomically(path, [&](io::AtomicFile& file) {
    const bool checked_here = check_while_writing && file.positional();
    if (check_while_writing && !checked_here) io::check_triangle_indices(mesh, 0, mesh.triangle_count(), path);
    if (expected >= io::kBackgroundBytes) file.write_in_background();
    progress.attach(file);
    io::write_format(mesh, *format, options.ascii, file, checked_here);
  });
  progress.done();
}

void write_mesh_to_descriptor(const Mesh& mesh, int fd, const std::string& name,
                              const MeshWriteOptions& options) {
  if (!options.format) {
    throw Error(ErrorCode::usage, name, "no mesh format given for a destination without a name",
                "set MeshWriteOptions::format (saddle extract: --format)");
  }
  io::check_mesh_arrays(mesh, name);
  io::check_triangle_indices(mesh, 0, mesh.triangle_count(), name);
  const std::uint64_t expected = io::estimated_file_bytes(mesh, *options.format, options.ascii);
  io::WriteProgress progress(options.progress, expected);
  io::AtomicFile file(fd, name);
  if (expected >= io::kBackgroundBytes) file.write_in_background();
  progress.attach(file);
  io::write_format(mesh, *options.format, options.ascii, file, false);
  file.commit();
  progress.done();
}

}  // namespace saddle

#include "mesh_capabilities.hpp"

#include <fmt/format.h>

#include "saddle/error.hpp"

namespace saddle::cli {

namespace {

const char* extension(MeshFormat format) {
  switch (format) {
    case MeshFormat::ply: return ".ply";
    case MeshFormat::obj: return ".obj";
    case MeshFormat::stl: return ".stl";
    case MeshFormat::off: return ".off";
    case MeshFormat::vtp: return ".vtp";
    case MeshFormat::glb: return ".glb";
  }
  return "?";
}

}  // namespace

void require_format_supports(MeshFormat format, const MeshRequest& request) {
  // STL keeps one normal per facet, computed from the triangle; saddle writes plain OFF
  // (NOFF is unknown to many readers): neither has a place for the gradient normals.
  if (request.normals && (format == MeshFormat::stl || format == MeshFormat::off)) {
    throw Error(ErrorCode::usage, "--normals",
                fmt::format("{} files cannot store per-vertex normals", extension(format)),
                "write .ply, .obj, .vtp or .glb, or drop --normals");
  }
  if (request.values && format != MeshFormat::ply && format != MeshFormat::vtp &&
      format != MeshFormat::glb) {
    throw Error(ErrorCode::usage, "--values",
                fmt::format("{} files cannot store per-vertex values", extension(format)),
                "write .ply, .vtp or .glb, or drop --values");
  }
  if (request.components && format != MeshFormat::ply) {
    throw Error(ErrorCode::usage, "--components",
                fmt::format("{} files cannot store per-vertex and per-face component ids", extension(format)),
                "write .ply, or drop --components ('saddle info MESH' lists the components of any mesh)");
  }
  if (request.ascii && (format == MeshFormat::stl || format == MeshFormat::vtp ||
                        format == MeshFormat::glb)) {
    throw Error(ErrorCode::usage, "--ascii",
                fmt::format("{} files are written in binary only", extension(format)),
                "write .ply with --ascii, or .obj or .off (always text), or drop --ascii");
  }
}

}  // namespace saddle::cli

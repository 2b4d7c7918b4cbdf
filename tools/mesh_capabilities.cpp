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
                "write .ply or .obj, or drop --normals");
  }
  if (request.values && format != MeshFormat::ply) {
    throw Error(ErrorCode::usage, "--values",
                fmt::format("{} files cannot store per-vertex values", extension(format)),
                "write .ply, or drop --values");
  }
  if (request.components && format != MeshFormat::ply) {
    throw Error(ErrorCode::usage, "--components",
                fmt::format("{} files cannot store per-vertex and per-face component ids", extension(format)),
                "write .ply, or drop --components ('saddle info MESH' lists the components of any mesh)");
  }
  if (request.ascii && format == MeshFormat::stl) {
    throw Error(ErrorCode::usage, "--ascii", ".stl files are written in binary only",
                "write .ply with --ascii, or .obj or .off (always text), or drop --ascii");
  }
}

}  // namespace saddle::cli

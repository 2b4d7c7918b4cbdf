// saddle — reading volumes and reading/writing meshes.
//
// Volume formats (chosen by extension, then by magic bytes): raw (no header), NRRD (.nrrd,
// .nhdr), MetaImage (.mha, .mhd), VTK legacy STRUCTURED_POINTS (.vtk), VTK XML ImageData (.vti),
// NIfTI-1 (.nii, .nii.gz). Mesh formats (chosen by extension): PLY, OBJ, STL, OFF.
// Every failure throws saddle::Error naming the file and the problem; nothing reads out of
// bounds whatever the bytes.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle {

enum class Endian : std::uint8_t { little, big };

// How to read a raw file; for every other format these override what the header says.
struct VolumeLayout {
  std::optional<Index3> dims;
  std::optional<ScalarType> type;
  std::optional<Endian> endian;           // raw default: little
  std::optional<std::uint64_t> header_skip;  // bytes to skip before the samples (raw)
  std::optional<Vec3d> spacing;
  std::optional<Vec3d> origin;
};

enum class VolumeFormat : std::uint8_t { raw, nrrd, metaimage, vtk_legacy, vtk_xml, nifti };
std::string_view volume_format_name(VolumeFormat f);

// What a reader learnt beyond the samples (for `saddle info`).
struct VolumeInfo {
  VolumeFormat format = VolumeFormat::raw;
  std::string encoding;   // "raw", "gzip", "zlib", "ascii", "base64", "appended", ...
  std::string notes;      // e.g. "Index axis x points along negative world axes; ..."
  // The world space the header names, in which direction and origin (and so world-frame
  // meshes) are expressed: "LPS (NRRD space left-posterior-superior)", "RAS (NIfTI sform, code
  // 1: scanner)", ...; empty when the file names none. saddle never converts between spaces.
  std::string space;
};

// Reads any supported volume. Format: by extension (.raw/.bin/other with --dims => raw), then
// by magic. Throws Error(bad_input) on any problem, Error(too_large) on absurd sizes.
Volume read_volume(const std::filesystem::path& path, const VolumeLayout& layout = {},
                   VolumeInfo* info = nullptr);

enum class MeshFormat : std::uint8_t { ply, obj, stl, off };
// By extension (.ply, .obj, .stl, .off, case-insensitive); nullopt if unknown.
std::optional<MeshFormat> mesh_format_from_path(const std::filesystem::path& path);

struct MeshWriteOptions {
  std::optional<MeshFormat> format;  // default: from the extension
  bool ascii = false;                // PLY only: ASCII instead of binary little-endian
};

// Writes atomically: a temporary file in the same directory, then rename. On any failure
// (unwritable directory, full disk) throws Error(output) and leaves no file behind.
void write_mesh(const Mesh& mesh, const std::filesystem::path& path,
                const MeshWriteOptions& options = {});

// Reads PLY (ASCII or binary, either endianness, any common property types; faces with more
// than 3 vertices are fanned), OBJ (v/f, negative indices, v/vt/vn forms), STL (binary or
// ASCII; vertices are welded by exact position) and OFF. Throws Error(bad_input).
Mesh read_mesh(const std::filesystem::path& path);

}  // namespace saddle

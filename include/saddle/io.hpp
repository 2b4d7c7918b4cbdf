// saddle — reading volumes and reading/writing meshes.
//
// Volume formats (chosen by extension, then by magic bytes): raw (no header), NRRD (.nrrd,
// .nhdr), MetaImage (.mha, .mhd), VTK legacy STRUCTURED_POINTS (.vtk), VTK XML ImageData (.vti),
// NIfTI-1 (.nii, .nii.gz). Mesh formats (chosen by extension): PLY, OBJ, STL, OFF, VTK XML
// PolyData (.vtp) and glTF 2.0 binary (.glb).
// Every failure throws saddle::Error naming the file and the problem; nothing reads out of
// bounds whatever the bytes.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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
  // Every file the reader opened, each once, in the order opened: the file given, then the
  // detached data files its header names (NRRD "data file", MetaImage ElementDataFile,
  // numbered series and LISTs included). A program uses it to refuse outputs that would
  // overwrite an input.
  std::vector<std::filesystem::path> files;
  // The world space the header names, in which direction and origin (and so world-frame
  // meshes) are expressed: "LPS (NRRD space left-posterior-superior)", "RAS (NIfTI sform, code
  // 1: scanner)", ...; empty when the file names none. saddle never converts between spaces.
  std::string space;
};

// Reads any supported volume. Format: by extension (.raw/.bin/other with --dims => raw), then
// by magic. Throws Error(bad_input) on any problem, Error(too_large) on absurd sizes.
// `progress`, when set, is called on the calling thread with fractions of the sample data
// read, non-decreasing from 0 to 1; the last call, with 1, comes once the volume is complete.
Volume read_volume(const std::filesystem::path& path, const VolumeLayout& layout = {},
                   VolumeInfo* info = nullptr, const std::function<void(double)>& progress = {});

enum class MeshFormat : std::uint8_t { ply, obj, stl, off, vtp, glb };
// By extension (.ply, .obj, .stl, .off, .vtp, .glb, case-insensitive); nullopt if unknown.
std::optional<MeshFormat> mesh_format_from_path(const std::filesystem::path& path);

struct MeshWriteOptions {
  std::optional<MeshFormat> format;  // default: from the extension
  bool ascii = false;                // PLY only: ASCII instead of binary little-endian
  // When set, called on the calling thread with the fraction written, non-decreasing from 0
  // to 1 (1 once the file is in place). Text sizes are estimated, so the last step may jump.
  std::function<void(double)> progress;
};

// Writes atomically: a temporary file in the same directory, then rename. On any failure
// (unwritable directory, full disk) throws Error(output) and leaves no file behind.
void write_mesh(const Mesh& mesh, const std::filesystem::path& path,
                const MeshWriteOptions& options = {});

// Writes a mesh to an open descriptor (standard output) without closing it; options.format is
// required. `name` stands for the destination in error messages. Throws Error(output) when a
// write fails; what was written before the failure stays written.
void write_mesh_to_descriptor(const Mesh& mesh, int fd, const std::string& name,
                              const MeshWriteOptions& options);

// Writes `contents` as the whole of `path` with write_mesh's guarantees (atomic replacement,
// links followed, devices written in place). Throws Error(output).
void write_text_file(const std::filesystem::path& path, std::string_view contents);

// Where write_mesh and write_text_file put the bytes for `path`.
struct OutputDestination {
  // `path` with every symbolic link followed (a dangling last link: the file it names); `path`
  // itself when `in_place`.
  std::filesystem::path file;
  bool exists = false;  // `file` exists now
  // Written directly, never renamed over: an existing non-regular file (device, FIFO, socket,
  // terminal) or anything reached through a /proc magic link (/dev/stdout, /dev/fd/N).
  bool in_place = false;
};
// Throws Error(output) for a symbolic-link loop (more than 40 links).
OutputDestination resolve_output(const std::filesystem::path& path);

// Removes every temporary file that write_mesh or write_text_file has open in this process.
// Async-signal-safe: for a SIGINT/SIGTERM handler that then ends the process with _exit, so
// that an interrupted write leaves nothing behind (the files are not closed or renamed).
void remove_unfinished_outputs() noexcept;

// Reads PLY (ASCII or binary, either endianness, any common property types; faces with more
// than 3 vertices are fanned), OBJ (v/f, negative indices, v/vt/vn forms), STL (binary or
// ASCII; vertices are welded by exact position), OFF, VTP (one piece of polygons, any
// DataArray encoding) and GLB (triangle primitives with their buffer in the file, nodes
// without transforms). Throws Error(bad_input).
Mesh read_mesh(const std::filesystem::path& path);

}  // namespace saddle

// saddle — reading volumes and reading/writing meshes.
//
// Volume formats (chosen by extension, then by magic bytes): raw (no header), NRRD (.nrrd,
// .nhdr), MetaImage (.mha, .mhd), VTK legacy STRUCTURED_POINTS (.vtk), VTK XML ImageData (.vti),
// NIfTI-1 and NIfTI-2 (.nii, .nii.gz) and Analyze-style .hdr/.img pairs, TIFF (a multi-page
// file, a directory or a printf-style pattern of 2D files), HDF5 (FILE.h5:/path/to/dataset),
// DICOM (a file, or a directory of series; docs/formats.md),
// and "-" for a raw or NRRD stream on standard input. Mesh formats (chosen by extension): PLY, OBJ,
// STL, OFF, VTK XML PolyData (.vtp) and glTF 2.0 binary (.glb).
// Every failure throws saddle::Error naming the file and the problem; nothing reads out of
// bounds whatever the bytes.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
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
  // DICOM: the SeriesInstanceUID to build when a directory holds several series (empty: the
  // only one, or the one with the most images), and whether a stack whose slices step
  // sideways (gantry tilt) is built with a sheared direction matrix instead of refused.
  std::string dicom_series;
  bool dicom_accept_tilt = false;
};

enum class VolumeFormat : std::uint8_t { raw, nrrd, metaimage, vtk_legacy, vtk_xml, nifti, tiff, hdf5, dicom };
std::string_view volume_format_name(VolumeFormat f);

// One DICOM series found in the input (a file or a directory).
struct DicomSeries {
  std::string uid;          // SeriesInstanceUID
  std::string modality;     // CT, MR, RTDOSE, ...
  std::string description;  // SeriesDescription (may be empty)
  std::uint64_t images = 0; // 2D images: one per file, or the frames of multi-frame files
  Index3 dims{0, 0, 0};     // columns, rows, images
  std::uint64_t files = 0;
};

// What the DICOM reader found and did: every series, the one built, and the rescale applied.
struct DicomInfo {
  std::vector<DicomSeries> series;  // ordered by UID
  std::string chosen_uid;           // the series the volume is
  // The stored-to-real map value = slope * stored + intercept (RescaleSlope/Intercept, or
  // DoseGridScaling for RT dose); per-frame values that differ are listed by range.
  double slope_min = 1, slope_max = 1, intercept_min = 0, intercept_max = 0;
  bool rescaled = false;            // the samples are the rescaled values (not the identity)
  std::string stored_type;          // sample type of the pixel data before rescaling
  bool tilted = false;              // the slices step sideways: a sheared direction matrix
};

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
  // A linear map the reader applied to the stored samples, value = slope * stored + intercept
  // (NIfTI scl_slope/scl_inter); absent when the samples are as stored. The volume's type is
  // the stored one when the results are integers that fit it, else wider (docs/formats.md).
  struct Rescale {
    double slope = 1.0;
    double intercept = 0.0;
    ScalarType stored_type = ScalarType::u8;
    std::string source;  // the header fields, e.g. "NIfTI scl_slope, scl_inter"
  };
  std::optional<Rescale> rescale;
  std::optional<DicomInfo> dicom;  // set by the DICOM reader only
};

// One dataset of an HDF5 file, as `saddle info FILE.h5` lists them.
struct VolumeDataset {
  std::string path;                    // "/group/name"
  std::vector<std::uint64_t> shape;    // HDF5 order: slowest axis first
  std::string type;                    // "uint16", "float32", or what HDF5 calls an unsupported one
  bool readable = false;               // 3D, of a sample type saddle keeps
};
// Every dataset of an HDF5 file, in name order. Throws Error(bad_input) when the file is not
// one HDF5 can open.
std::vector<VolumeDataset> list_volume_datasets(const std::filesystem::path& file);
// True when `path` names an HDF5 file (by its signature), with or without ":/dataset".
bool is_hdf5_input(const std::filesystem::path& path);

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

// A PLY mesh read front to back as often as asked, never held: for checking a mesh larger
// than memory (verify_mesh with VerifyMeshPasses, saddle/verify.hpp). Each read() hands out
// the positions and the triangles read_mesh would give (any encoding and element layout,
// polygons fanned, strips unrolled), in input order and in the file's element order, in
// chunks of 65536 (the triangles of one more polygon at most); normals, values and other properties are read past. It throws the
// Error(bad_input) read_mesh throws for the same file, at the same place (the header's
// errors from the constructor). A read holds the ChunkReader's window (about 1 MiB) and two
// chunks (1.5 MiB).
class PlyPassReader {
 public:
  struct Chunks {
    std::function<void(std::uint64_t first, const Vec3f* positions, std::size_t count)> vertices;
    std::function<void(std::uint64_t first, const Triangle* triangles, std::size_t count)> triangles;
  };
  explicit PlyPassReader(const std::filesystem::path& path);
  ~PlyPassReader();
  PlyPassReader(const PlyPassReader&) = delete;
  PlyPassReader& operator=(const PlyPassReader&) = delete;

  std::uint64_t vertex_count() const noexcept;
  std::uint64_t face_count() const noexcept;  // faces declared (triangles: once read)
  // Bytes per vertex of read_mesh's Mesh for this file: 12, 12 more with normals, 4 with values.
  std::uint64_t mesh_vertex_bytes() const noexcept;
  void read(const Chunks& chunks) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- Reading a volume a slab of z-layers at a time (out-of-core extraction) ------------------

// A volume file opened for reading layers on demand instead of all at once. The samples, type,
// geometry and VolumeInfo are exactly those read_volume gives for the same path and layout
// (rescaling included), so any extraction from slabs can reproduce the in-memory result.
class SlabSource {
 public:
  virtual ~SlabSource() = default;
  // The whole volume's type, dims, spacing, origin and direction; data is nullptr and strides
  // are {1, nx, nx*ny} (the layout read() fills).
  virtual const VolumeView& geometry() const noexcept = 0;
  // What the reader learnt (format, encoding, notes, every file opened, space, rescale).
  virtual const VolumeInfo& info() const noexcept = 0;
  // Reads layers [k0, k1), 0 <= k0 < k1 <= nz, into `out`: (k1 - k0) * nx * ny samples of
  // geometry().type, x fastest, in host byte order; nothing outside them is written. Any
  // order of calls is allowed; reading forward is cheapest (a compressed stream read
  // backwards is decoded again from its start). Throws Error(bad_input) naming the file when
  // its bytes are short or corrupt (a compressed stream's CRC and end are checked on the read
  // that reaches its last sample), Error(internal) for layers outside [0, nz). One source
  // serves one thread at a time: open one per thread to read in parallel.
  virtual void read(std::int64_t k0, std::int64_t k1, std::byte* out) = 0;
  // A hint that layers [k0, k1) are read next: stored samples are then read ahead by the
  // kernel (posix_fadvise WILLNEED) while the caller works. Never throws; the default and a
  // compressed stream ignore it.
  virtual void prefetch(std::int64_t k0, std::int64_t k1) noexcept {
    (void)k0;
    (void)k1;
  }
  // Memory the source holds besides the caller's buffer (decoder state, read buffers), for the
  // caller's memory accounting: a few hundred bytes for stored samples, about 130 KiB with a
  // gzip/zlib decoder, plus the file list of a multi-file series; constant while reading.
  virtual std::uint64_t working_bytes() const noexcept = 0;
};

// Opens `path` for slab reading: raw, NRRD (raw or gzip, detached and multi-file data
// included), MetaImage (raw or zlib), NIfTI (.nii, .nii.gz), VTK legacy binary and VTI with
// appended raw data (docs/formats.md, "Reading a slab at a time"). Reads only the header(s)
// now, except for a NIfTI rescale that keeps integers: its type depends on the stored range, so
// the samples are decoded once here (through a 1 MiB buffer) to find it. Throws
// Error(bad_input) naming the file when the format or its encoding cannot be read a slab at a
// time (problem "<what> cannot be read a slab at a time", e.g. "a TIFF file ...", "NRRD ascii
// encoding ...", with a hint to read it whole), or on the same header problems, with the same
// messages, as read_volume.
std::unique_ptr<SlabSource> open_slab_source(const std::filesystem::path& path, const VolumeLayout& layout = {});

}  // namespace saddle

// The volume readers' shared internals: one entry point per format over a ByteSource (a file
// or, for the fuzzers, a memory buffer) and the checks every reader makes in the same order:
// parse the header, apply the caller's layout overrides, check the byte count for overflow and
// against the data actually present, and only then allocate and read.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/bytes_source.hpp"
#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::io_detail {

using Direction = std::array<double, 9>;  // row-major; columns are the index axes in world space
inline constexpr Direction identity_direction{1, 0, 0, 0, 1, 0, 0, 0, 1};

// What a header says about the grid.
struct GridHeader {
  Index3 dims{0, 0, 0};
  ScalarType type = ScalarType::u8;
  Endian endian = Endian::little;
  Vec3d spacing{1, 1, 1};
  Vec3d origin{0, 0, 0};
  Direction direction = identity_direction;
};

// Where a reader found the samples, for reading them a slab at a time (slab_source.cpp): the
// readers of the formats that stream fill one when given it, after every check they make
// before allocating, and then return an empty Volume instead of reading.
struct SamplePiece {
  std::filesystem::path file;   // the file holding it (as opened: a detached name resolved)
  std::uint64_t start = 0;      // its first byte there: of the samples, or of the compressed stream
  std::uint64_t length = 0;     // file bytes from `start`: the samples, or the compressed stream
  std::uint64_t skip = 0;       // compressed only: decoded bytes before the samples (NRRD byte skip)
  std::uint64_t bytes = 0;      // sample bytes it holds
};
struct SamplePlan {
  GridHeader grid;                 // the final grid (caller's layout applied); endian as stored
  bool compressed = false;         // zlib or gzip pieces, each one stream ending at its samples
  // Why the samples cannot be read a slab at a time ("ascii encoding"); empty when they can.
  std::string refusal;
  std::vector<SamplePiece> pieces;  // their samples, concatenated, are the volume's (x fastest)
  // The "what" of Inflater messages; "compressed block" numbers VTI's blocks ("compressed block 3").
  std::string what = "the sample data";
  std::string skip_what = "the skipped bytes";  // the same for SamplePiece::skip
  // NIfTI scl_slope/scl_inter: the map apply_rescale would apply, and the fields it names.
  struct Rescale {
    double slope = 1, intercept = 0;
    std::string fields;
  };
  std::optional<Rescale> rescale;
};

// ---- the readers (each in its own volume_<format>.cpp) ---------------------------------------
// The grid a raw layout describes (dims and type given: the caller checked), its dims checked;
// records the raw format in `info`. Shared by the raw file and raw stream readers.
GridHeader raw_header(const VolumeLayout& layout, const std::string& context, VolumeInfo& info);
Volume read_raw(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                SamplePlan* plan = nullptr);
Volume read_nrrd(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                 SamplePlan* plan = nullptr);
Volume read_metaimage(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                      SamplePlan* plan = nullptr);
Volume read_vtk_legacy(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                       SamplePlan* plan = nullptr);
Volume read_vti(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                SamplePlan* plan = nullptr);
Volume read_nifti(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info,
                  SamplePlan* plan = nullptr);
// TIFF and HDF5 are read by reader modules loaded on first use (reader_module.hpp,
// reader_modules.cpp); telling their inputs apart needs no module (volume_detect.cpp).
// TIFF: a single- or multi-page TIFF file; a directory or printf-style pattern of 2D TIFF
// files (is_tiff_stack_input says whether a path is one; is_tiff_name: a .tif/.tiff name).
Volume read_tiff(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info);
bool is_tiff_stack_input(const std::filesystem::path& path);
bool is_tiff_name(const std::filesystem::path& path);
Volume read_tiff_stack(const std::filesystem::path& path, const VolumeLayout& layout, VolumeInfo& info);
// HDF5: one dataset of an HDF5 file (`dataset` empty: the only 3D one).
Volume read_hdf5(const ByteSource& source, const std::string& dataset, const VolumeLayout& layout, VolumeInfo& info);
bool has_hdf5_signature(const ByteSource& source);
// "FILE.h5:/path" -> (FILE.h5, "/path") when FILE.h5 is an existing regular file.
std::optional<std::pair<std::filesystem::path, std::string>> split_hdf5_input(const std::filesystem::path& path);
// volume_stdin.cpp: raw or NRRD from a descriptor that cannot seek; `context` names it.
Volume read_volume_stream(int fd, const std::string& context, const VolumeLayout& layout, VolumeInfo& info);

// The type apply_rescale gives samples of `stored` type whose range is [stored_min, stored_max].
ScalarType rescaled_type(ScalarType stored, double slope, double intercept, double stored_min, double stored_max);
// Returns the samples as slope * stored + intercept, in rescaled_type's type, and records the
// map in info.rescale and info.notes (`fields` names the header fields it came from).
Volume apply_rescale(Volume stored, double slope, double intercept, std::string_view fields,
                     const std::string& context, VolumeInfo& info);
// What apply_rescale records: info.rescale and the note saying stored `from`, read as `to`.
void record_rescale(double slope, double intercept, std::string_view fields, ScalarType from, ScalarType to,
                    VolumeInfo& info);

// The format a file's name implies (case-insensitive, ".nii.gz" included), if any.
std::optional<VolumeFormat> volume_format_from_extension(const std::filesystem::path& path);
// The format a file's first bytes imply, if any.
std::optional<VolumeFormat> sniff_volume_format(const ByteSource& source);
// The format read_volume reads a file as: by extension, then by magic, then raw when the caller
// gave dims and type; Error(bad_input) when none applies.
VolumeFormat volume_format_of(const ByteSource& source, const VolumeLayout& layout);
// read_volume over an already opened source: what read_volume and the fuzzers call.
Volume read_volume_source(const ByteSource& source, const VolumeLayout& layout, VolumeInfo* info);

// ---- checks shared by the readers -------------------------------------------------------------
Endian host_endian() noexcept;

// Appends one sentence to info.notes.
void add_note(VolumeInfo& info, std::string_view sentence);

// Replaces header values with the caller's (--dims, --type, --endian, --spacing, --origin) and
// records each replacement in info.notes. header_skip is format-specific and left to readers.
void apply_layout(GridHeader& header, const VolumeLayout& layout, VolumeInfo& info);

// The data offset to use: the caller's header_skip when given (noted in info as replacing the
// header's `field`, e.g. "Byte skip"), else `header_value`.
std::int64_t caller_skip(const VolumeLayout& layout, std::int64_t header_value, std::string_view field,
                         const std::string& context, VolumeInfo& info);

// Throws Error(bad_input) unless every dimension is >= 2, naming `where` ("sizes", "DimSize").
void require_dims(const Index3& dims, const std::string& context, std::string_view where);
// nx*ny*nz*sizeof(type), or Error(too_large) if it does not fit in 63 bits.
std::uint64_t checked_byte_count(const Index3& dims, ScalarType type, const std::string& context);
// a*b, or Error(too_large) when it overflows; `what` names the quantity.
std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, const std::string& context, std::string_view what);

// Refuses, before anything is allocated, a header whose data cannot be present:
// "header says N bytes of data, <have>" (`have` e.g. "file has 1024"). The code is too_large
// when N exceeds this machine's memory as well (no file could make that readable here),
// otherwise bad_input (the data is truncated or the header is wrong).
// `claim` replaces "header says" where the sizes came from elsewhere (raw: the caller's dims).
void require_data(const std::string& context, std::uint64_t needed, std::uint64_t available, std::string_view have,
                  std::string_view claim = "header says");

// The one rule for data beyond the samples (docs/formats.md): require_data, and then refuses
// `available` > `needed` with "<claim> N bytes of data, <have>: K bytes beyond the samples".
void require_exact_data(const std::string& context, std::uint64_t needed, std::uint64_t available,
                        std::string_view have, std::string_view claim = "header says", std::string_view hint = {});
// After text samples (ascii, hex) only whitespace may follow; refuses anything else, naming
// the byte where it starts.
void require_text_end(ByteCursor& cursor, const std::string& context, std::uint64_t samples);

// Allocates the volume (Error(too_large) if memory runs out) and sets spacing, origin and
// direction, validating them.
Volume make_volume(const GridHeader& header, const std::string& context);

// Byte-swaps every sample in place when the data was stored in the other byte order.
void to_host_order(Volume& volume, Endian stored);
void to_host_order(std::byte* samples, ScalarType type, std::uint64_t count, Endian stored);

// Parses `count` whitespace-separated numbers into samples of `type` at `dst`, from the cursor.
// Errors name the sample index and byte offset of a bad or out-of-range value, or the count
// found when the text ends early. `first_index` offsets the reported indices.
void read_ascii_samples(ByteCursor& cursor, std::byte* dst, ScalarType type, std::uint64_t count,
                        const std::string& context, std::uint64_t first_index = 0);
// ASCII data needs at least two bytes per sample (a digit and a separator): refuses a header
// that asks for more samples than `text_bytes` can hold.
void require_ascii_capacity(const std::string& context, std::uint64_t samples, std::uint64_t text_bytes);

// Splits three axis vectors (world-space step per index, as NRRD "space directions") into
// spacing (their lengths) and direction (unit columns). Throws for a zero or non-finite vector.
void set_axes_from_vectors(GridHeader& header, const std::array<Vec3d, 3>& axes, const std::string& context,
                           std::string_view where);
// Adds a note when the direction is not the identity: sign flips, permutations, oblique axes.
void note_orientation(const Direction& direction, VolumeInfo& info);

// ---- text helpers ----------------------------------------------------------------------------
std::string_view trim(std::string_view s) noexcept;
std::vector<std::string_view> split_words(std::string_view s);
std::string lowercase(std::string_view s);
bool iequals(std::string_view a, std::string_view b) noexcept;
bool istarts_with(std::string_view s, std::string_view prefix) noexcept;
// Whole-token parsers: nullopt unless the entire (trimmed) text is one number.
std::optional<std::int64_t> parse_int(std::string_view s) noexcept;
std::optional<double> parse_double(std::string_view s) noexcept;
// Quotes a value taken from a file for an error message: saddle::printable() cut at 60 bytes.
std::string quote_value(std::string_view s);

// A numbered file name pattern ("quarter.%d", "slice%03d.raw"): exactly one %d/%i/%u
// conversion with optional 0 flag and width; "%%" for a literal percent sign.
// Throws Error(bad_input) naming `field` for anything else.
std::string format_numbered_name(std::string_view pattern, std::int64_t number, const std::string& context,
                                 std::string_view field);
// The numbers min, min+step, ... up to max (inclusive), for multi-file data. Throws when step
// is 0, points away from max, or the count exceeds `max_count`.
std::vector<std::int64_t> numbered_range(std::int64_t min, std::int64_t max, std::int64_t step,
                                         std::uint64_t max_count, const std::string& context, std::string_view field);

}  // namespace saddle::io_detail

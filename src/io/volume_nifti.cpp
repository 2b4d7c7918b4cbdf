// NIfTI reader: NIfTI-1 (.nii, .nii.gz; nifti1.h, NIfTI DFWG, https://nifti.nimh.nih.gov/nifti-1),
// NIfTI-2 (nifti2.h: the same fields, widened to 64 bits, in a 540-byte header) and the
// .hdr/.img pairs of NIfTI-1 ("ni1"), NIfTI-2 ("ni2") and plain Analyze 7.5 (a 348-byte header
// without a NIfTI magic).
//
// The first four bytes (sizeof_hdr, 348 or 540 in either byte order) give the header's version
// and byte order. Every header is first converted into one set of fields (NiftiFields), so that
// the rules below are written once:
//  - dim[0] is 3, or more with every extra dimension 1; datatype is one of the eight scalar
//    types saddle keeps (RGB, complex, 64-bit and 128-bit types are refused);
//  - pixdim[1..3] are the spacings (absolute values); the world origin and axes come from the
//    sform when sform_code > 0, else from the qform quaternion when qform_code > 0 (method 2 and
//    3 of nifti1.h). Analyze 7.5 has neither (the bytes hold "orient" and "originator"), so its
//    codes are taken as 0, as nifti1_io does;
//  - samples start at vox_offset: in a single file at least after the header and its 4
//    extension bytes (352 or 544), in a pair at vox_offset of the .img file (0 usually);
//  - scl_slope/scl_inter are applied when the slope is finite and non-zero and the pair is not
//    (1, 0) (apply_rescale: the type rule of docs/formats.md). Analyze's bytes at the same
//    place (SPM's "funused1" scale) are read the same way, as nifti1_io does.
// Gzip input (.nii.gz) is inflated as a stream with zlib (inflate in gzip mode rather than
// gzread, so that the same code reads files and the fuzzers' memory buffers).
#include <fmt/format.h>
#include <nifti1.h>
#include <nifti2.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

static_assert(sizeof(nifti_1_header) == 348, "nifti1.h header layout");
static_assert(sizeof(nifti_2_header) == 540, "nifti2.h header layout");

// The NIFTI_XFORM_* meaning of a qform_code or sform_code, for `saddle info`.
std::string xform_name(std::int64_t code) {
  switch (code) {
    case 1: return ": scanner";
    case 2: return ": aligned";
    case 3: return ": Talairach";
    case 4: return ": MNI-152";
    case 5: return ": template";
    default: return "";
  }
}

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

template <class T>
void swap_field(T& v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  std::memcpy(&v, b, sizeof(T));
}

template <class T, std::size_t N>
void swap_field(T (&a)[N]) {
  for (T& v : a) swap_field(v);
}

// Byte-swaps every multi-byte field that the reader uses.
template <class H>
void swap_header(H& h) {
  swap_field(h.sizeof_hdr);
  swap_field(h.dim);
  swap_field(h.datatype);
  swap_field(h.bitpix);
  swap_field(h.pixdim);
  swap_field(h.vox_offset);
  swap_field(h.scl_slope);
  swap_field(h.scl_inter);
  swap_field(h.qform_code);
  swap_field(h.sform_code);
  swap_field(h.quatern_b);
  swap_field(h.quatern_c);
  swap_field(h.quatern_d);
  swap_field(h.qoffset_x);
  swap_field(h.qoffset_y);
  swap_field(h.qoffset_z);
  swap_field(h.srow_x);
  swap_field(h.srow_y);
  swap_field(h.srow_z);
}

struct DataType {
  short code;
  std::optional<ScalarType> type;
  const char* name;
};

constexpr DataType datatypes[] = {
    {DT_UINT8, ScalarType::u8, "uint8"},       {DT_INT8, ScalarType::i8, "int8"},
    {DT_UINT16, ScalarType::u16, "uint16"},    {DT_INT16, ScalarType::i16, "int16"},
    {DT_UINT32, ScalarType::u32, "uint32"},    {DT_INT32, ScalarType::i32, "int32"},
    {DT_FLOAT32, ScalarType::f32, "float32"},  {DT_FLOAT64, ScalarType::f64, "float64"},
    {DT_BINARY, std::nullopt, "binary (1 bit)"}, {DT_COMPLEX64, std::nullopt, "complex64"},
    {DT_RGB24, std::nullopt, "RGB24"},         {DT_INT64, std::nullopt, "int64"},
    {DT_UINT64, std::nullopt, "uint64"},       {DT_FLOAT128, std::nullopt, "float128"},
    {DT_COMPLEX128, std::nullopt, "complex128"}, {DT_COMPLEX256, std::nullopt, "complex256"},
    {DT_RGBA32, std::nullopt, "RGBA32"},
};

enum class Flavour : std::uint8_t { nifti1, nifti2, analyze };

// One header, whatever its version, in the widest types of the two.
struct NiftiFields {
  Flavour flavour = Flavour::nifti1;
  bool pair = false;  // the samples are in a separate .img file
  std::uint64_t header_bytes = 348;
  std::int64_t dim[8]{};
  std::int64_t datatype = 0, bitpix = 0;
  double pixdim[8]{};
  double vox_offset = 0;
  double scl_slope = 0, scl_inter = 0;
  std::int64_t qform_code = 0, sform_code = 0;
  double quatern[3]{}, qoffset[3]{};
  double srow[3][4]{};
};

template <class H>
void copy_fields(const H& h, NiftiFields& f) {
  for (int i = 0; i < 8; ++i) {
    f.dim[i] = h.dim[i];
    f.pixdim[i] = h.pixdim[i];
  }
  f.datatype = h.datatype;
  f.bitpix = h.bitpix;
  f.vox_offset = static_cast<double>(h.vox_offset);
  f.scl_slope = h.scl_slope;
  f.scl_inter = h.scl_inter;
  f.qform_code = h.qform_code;
  f.sform_code = h.sform_code;
  f.quatern[0] = h.quatern_b;
  f.quatern[1] = h.quatern_c;
  f.quatern[2] = h.quatern_d;
  f.qoffset[0] = h.qoffset_x;
  f.qoffset[1] = h.qoffset_y;
  f.qoffset[2] = h.qoffset_z;
  for (int c = 0; c < 4; ++c) {
    f.srow[0][c] = h.srow_x[c];
    f.srow[1][c] = h.srow_y[c];
    f.srow[2][c] = h.srow_z[c];
  }
}

std::string magic_text(const char* magic, std::size_t n) {
  return quote_value(std::string_view(magic, n));
}

bool has_extension(const std::filesystem::path& p, std::string_view ext) {
  return iequals(p.extension().string(), ext);
}

// `name` with its extension replaced by `ext` in the same letter case (X.HDR -> X.IMG).
std::string partner_name(const std::filesystem::path& p, std::string_view lower_ext) {
  const std::string old = p.extension().string();
  std::string ext(lower_ext);
  const bool upper = old.size() > 1 && std::isupper(static_cast<unsigned char>(old[1]));
  if (upper) {
    for (char& c : ext) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  std::filesystem::path q = p.filename();
  q.replace_extension(ext);
  return q.string();
}

}  // namespace

Volume read_nifti(const ByteSource& given, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  info.format = VolumeFormat::nifti;
  // A pair named by its .img: the header is the .hdr beside it.
  std::optional<ByteSource> header_file;
  if (has_extension(given.path(), ".img")) header_file = given.open_detached(partner_name(given.path(), ".hdr"), "header file");
  const ByteSource& source = header_file ? *header_file : given;
  const std::string& context = source.context();
  const bool named_pair = has_extension(source.path(), ".hdr");

  unsigned char magic[2] = {0, 0};
  const bool gzip = source.read_some(0, magic, 2) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  info.encoding = gzip ? "gzip" : "raw";

  // ---- the header: sizeof_hdr first, then the rest of a 348- or 540-byte header
  std::optional<Inflater> inflater;
  if (gzip) inflater.emplace(source, 0, source.size());
  auto read_header = [&](void* dst, std::uint64_t offset, std::uint64_t n, std::string_view what) {
    if (inflater) {
      inflater->read_exact(dst, n, what);
    } else {
      source.read_exact(offset, dst, n, what);
    }
  };
  union {
    nifti_1_header v1;
    nifti_2_header v2;
  } raw{};
  read_header(&raw, 0, 4, "the NIfTI header");
  std::int32_t sizeof_hdr = 0, swapped = 0;
  std::memcpy(&sizeof_hdr, &raw, 4);
  swapped = sizeof_hdr;
  swap_field(swapped);
  const bool swap = sizeof_hdr != 348 && sizeof_hdr != 540 && (swapped == 348 || swapped == 540);
  const std::int32_t hdr_size = swap ? swapped : sizeof_hdr;
  if (hdr_size != 348 && hdr_size != 540) {
    fail(context, fmt::format("not a NIfTI file: sizeof_hdr is {}, expected 348 (NIfTI-1, Analyze) or 540 "
                              "(NIfTI-2) in either byte order", sizeof_hdr));
  }
  const Endian endian = swap ? (host_endian() == Endian::little ? Endian::big : Endian::little) : host_endian();
  NiftiFields f;
  f.header_bytes = static_cast<std::uint64_t>(hdr_size);
  read_header(reinterpret_cast<unsigned char*>(&raw) + 4, 4, f.header_bytes - 4,
              hdr_size == 348 ? "the NIfTI header (NIfTI header needs 348 bytes)"
                              : "the NIfTI-2 header (NIfTI-2 header needs 540 bytes)");
  if (hdr_size == 348) {
    nifti_1_header& h = raw.v1;
    if (swap) swap_header(h);
    if (std::memcmp(h.magic, "n+1\0", 4) == 0) {
      f.flavour = Flavour::nifti1;
    } else if (std::memcmp(h.magic, "ni1\0", 4) == 0) {
      f.flavour = Flavour::nifti1;
      f.pair = true;
    } else if (named_pair) {
      f.flavour = Flavour::analyze;
      f.pair = true;
    } else {
      fail(context, fmt::format("the NIfTI magic at byte 344 is {}, expected \"n+1\" (an Analyze 7.5 header is read "
                                "as a .hdr file beside its .img)", magic_text(h.magic, 4)));
    }
    copy_fields(h, f);
    if (f.flavour == Flavour::analyze) f.qform_code = f.sform_code = 0;
  } else {
    nifti_2_header& h = raw.v2;
    if (swap) swap_header(h);
    if (std::memcmp(h.magic, "n+2\0\r\n\032\n", 8) == 0) {
      f.flavour = Flavour::nifti2;
    } else if (std::memcmp(h.magic, "ni2\0\r\n\032\n", 8) == 0) {
      f.flavour = Flavour::nifti2;
      f.pair = true;
    } else {
      fail(context, fmt::format("the NIfTI-2 magic at byte 4 is {}, expected \"n+2\" or \"ni2\" followed by "
                                "\\0\\r\\n\\032\\n", magic_text(h.magic, 8)));
    }
    copy_fields(h, f);
  }
  if (f.pair && !named_pair) {
    fail(context, "the magic (\"ni1\" or \"ni2\") says this is the header of a .hdr/.img pair, but the file is not "
                  "named .hdr", "name the header .hdr, next to its .img file");
  }
  const char* version = f.flavour == Flavour::nifti1 ? "NIfTI-1" : f.flavour == Flavour::nifti2 ? "NIfTI-2"
                                                                                                 : "Analyze 7.5";
  if (f.flavour != Flavour::nifti1 || f.pair) {
    add_note(info, fmt::format("{} {}.", version, f.pair ? "header with its .img file" : "single file"));
  }

  // ---- dimensions and type
  const std::int64_t ndim = f.dim[0];
  if (ndim < 3 || ndim > 7) {
    fail(context, fmt::format("dim[0] is {}; saddle reads 3D volumes (dim[0] = 3)", ndim));
  }
  for (std::int64_t d = 4; d <= ndim; ++d) {
    const auto i = static_cast<std::size_t>(d);
    if (f.dim[i] != 1) {
      fail(context,
           fmt::format("dim[{}] is {}: this is a {}D image, and saddle reads one 3D volume", d, f.dim[i], ndim),
           "extract one volume first (e.g. fslroi or nibabel)");
    }
  }
  GridHeader grid;
  grid.endian = endian;
  for (std::size_t a = 0; a < 3; ++a) grid.dims[a] = f.dim[a + 1];
  require_dims(grid.dims, context, "dim[1..3]");
  const DataType* dt = nullptr;
  for (const auto& d : datatypes) {
    if (d.code == f.datatype) dt = &d;
  }
  if (!dt) fail(context, fmt::format("datatype {} is not a NIfTI-1 data type", f.datatype));
  if (!dt->type) {
    fail(context, fmt::format("datatype {} ({}) is not supported; saddle reads scalar 8-, 16- and 32-bit integers, "
                              "float32 and float64", f.datatype, dt->name));
  }
  grid.type = *dt->type;
  if (f.bitpix != static_cast<std::int64_t>(8 * scalar_size(grid.type))) {
    fail(context, fmt::format("bitpix is {}, but datatype {} ({}) has {} bits", f.bitpix, f.datatype, dt->name,
                              8 * scalar_size(grid.type)));
  }

  // ---- geometry
  for (std::size_t a = 0; a < 3; ++a) {
    const double s = f.pixdim[a + 1];
    if (!std::isfinite(s) || s == 0.0) {
      fail(context, fmt::format("pixdim[{}] is {}; spacings must be finite and non-zero", a + 1, s));
    }
    grid.spacing[a] = std::abs(s);
  }
  if (f.sform_code > 0) {
    std::array<Vec3d, 3> axes{};
    for (std::size_t r = 0; r < 3; ++r) {
      for (std::size_t a = 0; a < 3; ++a) axes[a][r] = f.srow[r][a];
      grid.origin[r] = f.srow[r][3];
    }
    const Vec3d pixdim_spacing = grid.spacing;
    set_axes_from_vectors(grid, axes, context, "the sform (srow_x, srow_y, srow_z)");
    // The sform is the whole index-to-world map (method 3 of nifti1.h), its scale included:
    // the spacing is its axis lengths, so that world coordinates are the sform's. pixdim may
    // disagree (it is not part of method 3); say so.
    for (std::size_t a = 0; a < 3; ++a) {
      if (std::abs(grid.spacing[a] - pixdim_spacing[a]) > 1e-4 * pixdim_spacing[a]) {
        add_note(info, fmt::format("The sform's axis lengths {:.6g} {:.6g} {:.6g} differ from pixdim {:.6g} {:.6g} "
                                   "{:.6g}; the spacing is taken from the sform.", grid.spacing[0], grid.spacing[1],
                                   grid.spacing[2], pixdim_spacing[0], pixdim_spacing[1], pixdim_spacing[2]));
        break;
      }
    }
    info.space = fmt::format("RAS (NIfTI sform, code {}{})", f.sform_code, xform_name(f.sform_code));
  } else if (f.qform_code > 0) {
    const double b = f.quatern[0], c = f.quatern[1], d = f.quatern[2];
    double a2 = 1.0 - (b * b + c * c + d * d);
    if (!std::isfinite(a2)) fail(context, "the qform quaternion is not finite");
    // nifti1.h: a rounding error can make a^2 slightly negative; the quaternion is then 180°.
    const double a = a2 > 0 ? std::sqrt(a2) : 0.0;
    const double qfac = f.pixdim[0] < 0 ? -1.0 : 1.0;
    const double R[3][3] = {{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                            {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                            {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
    std::array<Vec3d, 3> axes{};
    for (std::size_t r = 0; r < 3; ++r) {
      for (std::size_t col = 0; col < 3; ++col) axes[col][r] = R[r][col] * (col == 2 ? qfac : 1.0);
    }
    const Vec3d spacing = grid.spacing;
    set_axes_from_vectors(grid, axes, context, "the qform quaternion");
    grid.spacing = spacing;
    grid.origin = {f.qoffset[0], f.qoffset[1], f.qoffset[2]};
    for (double o : grid.origin) {
      if (!std::isfinite(o)) fail(context, "qoffset_x/y/z is not finite");
    }
    info.space = fmt::format("RAS (NIfTI qform, code {}{})", f.qform_code, xform_name(f.qform_code));
  } else if (f.flavour == Flavour::analyze) {
    info.space = "none (Analyze 7.5 names no world space: index coordinates times pixdim)";
  } else {
    info.space = "none (NIfTI qform_code and sform_code are 0: index coordinates times pixdim)";
  }
  if (grid.direction != identity_direction) {
    add_note(info, "NIfTI world coordinates are RAS+ (x right, y anterior, z superior).");
  }

  // ---- data location
  if (!std::isfinite(f.vox_offset) || f.vox_offset < 0 || f.vox_offset > 1e15) {
    fail(context, fmt::format("vox_offset {} is not a byte offset", f.vox_offset));
  }
  std::uint64_t offset = static_cast<std::uint64_t>(f.vox_offset);
  if (static_cast<double>(offset) != f.vox_offset) {
    fail(context, fmt::format("vox_offset {} is not a whole number of bytes", f.vox_offset));
  }
  // nifti1.h/nifti2.h: in a single file, the samples follow the header and the 4 extension
  // bytes at least (a smaller vox_offset means that minimum).
  const std::uint64_t minimum = f.pair ? 0 : f.header_bytes + 4;
  if (offset < minimum) offset = minimum;
  if (layout.header_skip) {
    add_note(info,
             fmt::format("Data offset {} given by the caller replaces vox_offset {}.", *layout.header_skip, offset));
    offset = *layout.header_skip;
    if (offset > (std::uint64_t{1} << 60)) fail(context, fmt::format("the data offset {} is too large", offset));
    if (!f.pair && offset < f.header_bytes) {
      fail(context, fmt::format("the data offset {} is inside the {}-byte header", offset, f.header_bytes));
    }
  }

  apply_layout(grid, layout, info);
  require_dims(grid.dims, context, "the dims");
  const std::uint64_t bytes = checked_byte_count(grid.dims, grid.type, context);

  // The samples: after the header in the same stream, or in the .img beside the .hdr.
  std::optional<ByteSource> image_file;
  if (f.pair) {
    image_file = header_file ? given : source.open_detached(partner_name(source.path(), ".img"), "image file");
    if (inflater) inflater->finish("the header");
  }
  const ByteSource& data = image_file ? *image_file : source;
  const std::string& data_context = data.context();
  unsigned char data_magic[2] = {0, 0};
  const bool data_gzip = f.pair ? data.read_some(0, data_magic, 2) == 2 && data_magic[0] == 0x1f &&
                                      data_magic[1] == 0x8b
                                : gzip;
  if (f.pair) info.encoding = data_gzip ? "gzip" : "raw";
  std::optional<Inflater> data_inflater;
  std::uint64_t consumed = 0;  // bytes of the stream before the samples already read
  if (f.pair) {
    if (data_gzip) data_inflater.emplace(data, 0, data.size());
  } else if (gzip) {
    consumed = f.header_bytes;
  }
  Inflater* stream = f.pair ? (data_inflater ? &*data_inflater : nullptr) : (inflater ? &*inflater : nullptr);
  if (stream) {
    const std::uint64_t bound =
        data.size() > UINT64_MAX / max_inflate_ratio ? UINT64_MAX : data.size() * max_inflate_ratio;
    require_data(data_context, bytes + offset, bound,
                 fmt::format("{} compressed bytes inflate to at most {}", data.size(), bound));
  } else {
    const std::uint64_t rest = offset < data.size() ? data.size() - offset : 0;
    require_exact_data(data_context, bytes, rest, fmt::format("file has {} after vox_offset {}", rest, offset));
  }
  if (plan) {
    if (stream && offset < consumed) fail(context, fmt::format("the data offset {} is inside the header", offset));
    plan->grid = grid;
    plan->compressed = stream != nullptr;
    plan->skip_what = "the header extensions";
    plan->pieces.push_back(stream ? SamplePiece{data.path(), 0, data.size(), offset, bytes}
                                  : SamplePiece{data.path(), offset, bytes, 0, bytes});
    note_orientation(grid.direction, info);
    if (std::isfinite(f.scl_slope) && f.scl_slope != 0.0 && !(f.scl_slope == 1.0 && f.scl_inter == 0.0)) {
      if (!std::isfinite(f.scl_inter)) fail(context, fmt::format("scl_inter is {}", f.scl_inter));
      plan->rescale = SamplePlan::Rescale{f.scl_slope, f.scl_inter,
                                          f.flavour == Flavour::analyze ? "Analyze scale factor (SPM funused1)"
                                                                        : "NIfTI scl_slope, scl_inter"};
    }
    return {};
  }
  Volume volume = make_volume(grid, data_context);
  if (stream) {
    if (offset < consumed) fail(context, fmt::format("the data offset {} is inside the header", offset));
    stream->skip(offset - consumed, "the header extensions");
    stream->read_exact(volume.bytes(), bytes, "the sample data");
    stream->finish("the sample data");
  } else {
    data.read_exact(offset, volume.bytes(), bytes, "the sample data");
  }
  to_host_order(volume, grid.endian);
  note_orientation(grid.direction, info);

  if (std::isfinite(f.scl_slope) && f.scl_slope != 0.0 && !(f.scl_slope == 1.0 && f.scl_inter == 0.0)) {
    if (!std::isfinite(f.scl_inter)) fail(context, fmt::format("scl_inter is {}", f.scl_inter));
    volume = apply_rescale(std::move(volume), f.scl_slope, f.scl_inter,
                           f.flavour == Flavour::analyze ? "Analyze scale factor (SPM funused1)"
                                                         : "NIfTI scl_slope, scl_inter",
                           context, info);
  }
  return volume;
}

}  // namespace saddle::io_detail

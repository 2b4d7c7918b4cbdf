// NIfTI-1 reader (.nii, .nii.gz), following the NIfTI-1 header definition in nifti1.h
// (NIfTI DFWG, https://nifti.nimh.nih.gov/nifti-1): a 348-byte header whose sizeof_hdr field
// (348 in either byte order) gives the byte order, magic "n+1" for a single file, the samples
// at vox_offset (352 at least). dim[0] is 3, or more with every extra dimension 1; datatype is
// one of the eight scalar types saddle keeps (RGB, complex, 64-bit and 128-bit types are
// refused); pixdim[1..3] are the spacings (absolute values); the world origin and axes come
// from the sform when sform_code > 0, else from the qform quaternion when qform_code > 0
// (method 2 and 3 of nifti1.h). scl_slope/scl_inter are reported, never applied: the samples
// stay as stored. Gzip input (.nii.gz) is inflated as a stream with zlib (inflate in gzip
// mode rather than gzread, so that the same code reads files and the fuzzers' memory buffers).
#include <fmt/format.h>
#include <nifti1.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

static_assert(sizeof(nifti_1_header) == 348, "nifti1.h header layout");

// The NIFTI_XFORM_* meaning of a qform_code or sform_code, for `saddle info`.
std::string xform_name(short code) {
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
void swap_header(nifti_1_header& h) {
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

}  // namespace

Volume read_nifti(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info) {
  const std::string& context = source.context();
  info.format = VolumeFormat::nifti;
  unsigned char magic[2] = {0, 0};
  const bool gzip = source.read_some(0, magic, 2) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  info.encoding = gzip ? "gzip" : "raw";

  nifti_1_header h{};
  std::optional<Inflater> inflater;
  if (gzip) {
    inflater.emplace(source, 0, source.size());
    inflater->read_exact(&h, sizeof h, "the NIfTI header");
  } else {
    source.read_exact(0, &h, sizeof h, "the NIfTI header");
  }
  Endian endian = host_endian();
  if (h.sizeof_hdr != 348) {
    std::int32_t swapped = h.sizeof_hdr;
    swap_field(swapped);
    if (swapped == 540 || h.sizeof_hdr == 540) {
      fail(context, "this is a NIfTI-2 file; saddle reads NIfTI-1", "convert it with nifti_tool or nibabel");
    }
    if (swapped != 348) {
      fail(context, fmt::format("not a NIfTI-1 file: sizeof_hdr is {}, expected 348 in either byte order",
                                h.sizeof_hdr));
    }
    swap_header(h);
    endian = host_endian() == Endian::little ? Endian::big : Endian::little;
  }
  if (std::memcmp(h.magic, "n+1\0", 4) != 0) {
    if (std::memcmp(h.magic, "ni1\0", 4) == 0) {
      fail(context, "this is the header of a .hdr/.img pair (magic \"ni1\"); saddle reads single-file .nii",
           "convert the pair to .nii (e.g. nifti_tool -copy_im)");
    }
    fail(context, fmt::format("the NIfTI magic at byte 344 is {}, expected \"n+1\" (an Analyze 7.5 file?)",
                              quote_value(std::string_view(h.magic, 4))));
  }

  // ---- dimensions and type
  const short ndim = h.dim[0];
  if (ndim < 3 || ndim > 7) {
    fail(context, fmt::format("dim[0] is {}; saddle reads 3D volumes (dim[0] = 3)", ndim));
  }
  for (int d = 4; d <= ndim; ++d) {
    if (h.dim[d] != 1) {
      fail(context,
           fmt::format("dim[{}] is {}: this is a {}D image, and saddle reads one 3D volume", d, h.dim[d], ndim),
           "extract one volume first (e.g. fslroi or nibabel)");
    }
  }
  GridHeader grid;
  grid.endian = endian;
  for (std::size_t a = 0; a < 3; ++a) grid.dims[a] = h.dim[a + 1];
  require_dims(grid.dims, context, "dim[1..3]");
  const DataType* dt = nullptr;
  for (const auto& d : datatypes) {
    if (d.code == h.datatype) dt = &d;
  }
  if (!dt) fail(context, fmt::format("datatype {} is not a NIfTI-1 data type", h.datatype));
  if (!dt->type) {
    fail(context, fmt::format("datatype {} ({}) is not supported; saddle reads scalar 8-, 16- and 32-bit integers, "
                              "float32 and float64", h.datatype, dt->name));
  }
  grid.type = *dt->type;
  if (h.bitpix != static_cast<short>(8 * scalar_size(grid.type))) {
    fail(context, fmt::format("bitpix is {}, but datatype {} ({}) has {} bits", h.bitpix, h.datatype, dt->name,
                              8 * scalar_size(grid.type)));
  }

  // ---- geometry
  for (std::size_t a = 0; a < 3; ++a) {
    const double s = h.pixdim[a + 1];
    if (!std::isfinite(s) || s == 0.0) {
      fail(context, fmt::format("pixdim[{}] is {}; spacings must be finite and non-zero", a + 1, s));
    }
    grid.spacing[a] = std::abs(s);
  }
  if (h.sform_code > 0) {
    const float* rows[3] = {h.srow_x, h.srow_y, h.srow_z};
    std::array<Vec3d, 3> axes{};
    for (std::size_t r = 0; r < 3; ++r) {
      for (std::size_t a = 0; a < 3; ++a) axes[a][r] = rows[r][a];
      grid.origin[r] = rows[r][3];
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
    info.space = fmt::format("RAS (NIfTI sform, code {}{})", h.sform_code, xform_name(h.sform_code));
  } else if (h.qform_code > 0) {
    const double b = h.quatern_b, c = h.quatern_c, d = h.quatern_d;
    double a2 = 1.0 - (b * b + c * c + d * d);
    if (!std::isfinite(a2)) fail(context, "the qform quaternion is not finite");
    // nifti1.h: a rounding error can make a^2 slightly negative; the quaternion is then 180°.
    const double a = a2 > 0 ? std::sqrt(a2) : 0.0;
    const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;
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
    grid.origin = {h.qoffset_x, h.qoffset_y, h.qoffset_z};
    for (double o : grid.origin) {
      if (!std::isfinite(o)) fail(context, "qoffset_x/y/z is not finite");
    }
    info.space = fmt::format("RAS (NIfTI qform, code {}{})", h.qform_code, xform_name(h.qform_code));
  } else {
    info.space = "none (NIfTI qform_code and sform_code are 0: index coordinates times pixdim)";
  }
  if (grid.direction != identity_direction) {
    add_note(info, "NIfTI world coordinates are RAS+ (x right, y anterior, z superior).");
  }
  if (std::isfinite(h.scl_slope) && h.scl_slope != 0.0f && !(h.scl_slope == 1.0f && h.scl_inter == 0.0f)) {
    add_note(info, fmt::format("The file asks for value = {:.9g} * stored + {:.9g} (scl_slope, scl_inter); the samples "
                               "are kept as stored and thresholds apply to stored values.", h.scl_slope, h.scl_inter));
  }

  // ---- data location
  if (!std::isfinite(h.vox_offset) || h.vox_offset < 0 || h.vox_offset > 1e15f) {
    fail(context, fmt::format("vox_offset {} is not a byte offset", h.vox_offset));
  }
  std::uint64_t offset = static_cast<std::uint64_t>(h.vox_offset);
  if (static_cast<float>(offset) != h.vox_offset) {
    fail(context, fmt::format("vox_offset {} is not a whole number of bytes", h.vox_offset));
  }
  // nifti1.h: in a .nii file a vox_offset below 352 means 352.
  if (offset < 352) offset = 352;
  if (layout.header_skip) {
    add_note(info,
             fmt::format("Data offset {} given by the caller replaces vox_offset {}.", *layout.header_skip, offset));
    offset = *layout.header_skip;
    if (offset > (std::uint64_t{1} << 60)) fail(context, fmt::format("the data offset {} is too large", offset));
    if (offset < sizeof h) fail(context, fmt::format("the data offset {} is inside the 348-byte header", offset));
  }

  apply_layout(grid, layout, info);
  require_dims(grid.dims, context, "the dims");
  const std::uint64_t bytes = checked_byte_count(grid.dims, grid.type, context);
  if (gzip) {
    const std::uint64_t bound =
        source.size() > UINT64_MAX / max_inflate_ratio ? UINT64_MAX : source.size() * max_inflate_ratio;
    require_data(context, bytes + offset, bound,
                 fmt::format("{} compressed bytes inflate to at most {}", source.size(), bound));
  } else {
    const std::uint64_t rest = offset < source.size() ? source.size() - offset : 0;
    require_exact_data(context, bytes, rest, fmt::format("file has {} after vox_offset {}", rest, offset));
  }
  Volume volume = make_volume(grid, context);
  if (gzip) {
    inflater->skip(offset - sizeof h, "the header extensions");
    inflater->read_exact(volume.bytes(), bytes, "the sample data");
    inflater->finish("the sample data");
  } else {
    source.read_exact(offset, volume.bytes(), bytes, "the sample data");
  }
  to_host_order(volume, grid.endian);
  note_orientation(grid.direction, info);
  return volume;
}

}  // namespace saddle::io_detail

// saddle — a uniform grid of samples, kept in its own scalar type.
//
// A volume is dims (each >= 2), spacing (finite, > 0), origin, an orientation matrix, and
// nx*ny*nz samples stored x fastest, then y, then z. Samples stay in the type they were read
// in (a 2 GB uint16 CT stays 2 GB); kernels are instantiated per type.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace saddle {

enum class ScalarType : std::uint8_t { u8, i8, u16, i16, u32, i32, f32, f64 };

constexpr std::size_t scalar_size(ScalarType t) {
  switch (t) {
    case ScalarType::u8: case ScalarType::i8: return 1;
    case ScalarType::u16: case ScalarType::i16: return 2;
    case ScalarType::u32: case ScalarType::i32: case ScalarType::f32: return 4;
    case ScalarType::f64: return 8;
  }
  return 0;
}
constexpr bool is_floating(ScalarType t) { return t == ScalarType::f32 || t == ScalarType::f64; }

// "uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64".
std::string_view scalar_name(ScalarType t);
// Accepts the names above and common aliases (uchar, char, ushort, short, uint, int, float,
// double, u8, f32, ...). Returns nullopt for anything else.
std::optional<ScalarType> parse_scalar_type(std::string_view name);

// The ScalarType of a C++ sample type; any other type does not compile.
template <class T>
constexpr ScalarType scalar_type_of() {
  using U = std::remove_cv_t<T>;
  if constexpr (std::is_same_v<U, std::uint8_t>) return ScalarType::u8;
  else if constexpr (std::is_same_v<U, std::int8_t>) return ScalarType::i8;
  else if constexpr (std::is_same_v<U, std::uint16_t>) return ScalarType::u16;
  else if constexpr (std::is_same_v<U, std::int16_t>) return ScalarType::i16;
  else if constexpr (std::is_same_v<U, std::uint32_t>) return ScalarType::u32;
  else if constexpr (std::is_same_v<U, std::int32_t>) return ScalarType::i32;
  else if constexpr (std::is_same_v<U, float>) return ScalarType::f32;
  else if constexpr (std::is_same_v<U, double>) return ScalarType::f64;
  else static_assert(sizeof(U) == 0, "not a sample type: use one of ScalarType's C++ types, or bytes()");
}

namespace detail {
// Prints what was asked and what is stored, then aborts: reading samples as the wrong type is
// a programming error no caller can recover from (see Volume::data).
[[noreturn]] void sample_type_mismatch(ScalarType stored, ScalarType requested) noexcept;
}  // namespace detail

using Index3 = std::array<std::int64_t, 3>;
using Vec3d = std::array<double, 3>;

// Samples someone else owns, seen as a volume: no copy, no ownership. Sample (i, j, k),
// 0 <= i < dims[0] ..., is the `type` value at
//     data + (i * strides[0] + j * strides[1] + k * strides[2]) * scalar_size(type)
// so `data` points at sample (0, 0, 0) and strides count ELEMENTS (not bytes). Strides may have
// either sign and any order: x fastest ({1, nx, nx*ny}, what Volume stores), Fortran or C
// order, every second sample, a transposed or a reversed axis. Spacing, origin and direction
// mean what they mean for Volume (index (i, j, k) lies at origin + D · (spacing ∘ (i, j, k))).
// The kernels read through the strides; the contiguous case (strides[0] == 1) keeps their
// vectorised row loops, other views cost a gather per sample. The view must stay valid and
// unchanged while a call (or an Extractor) uses it. Check one from outside the program with
// require_valid_view; the entry points that take a view do so themselves.
struct VolumeView {
  const std::byte* data = nullptr;
  ScalarType type = ScalarType::f32;
  Index3 dims{0, 0, 0};
  std::array<std::int64_t, 3> strides{0, 0, 0};
  Vec3d spacing{1.0, 1.0, 1.0};
  Vec3d origin{0.0, 0.0, 0.0};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};

  // Samples stored x fastest, then y, then z (a std::vector<float> of nx*ny*nz, say).
  template <class T>
  static VolumeView contiguous(const T* samples, Index3 dims) noexcept {
    return strided(samples, dims, {1, dims[0], dims[0] * dims[1]});
  }
  template <class T>
  static VolumeView strided(const T* samples, Index3 dims, std::array<std::int64_t, 3> strides) noexcept {
    VolumeView v;
    v.data = reinterpret_cast<const std::byte*>(samples);
    v.type = scalar_type_of<T>();
    v.dims = dims;
    v.strides = strides;
    return v;
  }

  std::uint64_t sample_count() const noexcept {
    return static_cast<std::uint64_t>(dims[0]) * static_cast<std::uint64_t>(dims[1]) *
           static_cast<std::uint64_t>(dims[2]);
  }
  // Strides {1, nx, nx*ny}: the layout of Volume.
  bool contiguous() const noexcept {
    return strides[0] == 1 && strides[1] == dims[0] && strides[2] == dims[0] * dims[1];
  }
  // Offset of sample (i, j, k) from `data`, in elements.
  std::int64_t offset(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return i * strides[0] + j * strides[1] + k * strides[2];
  }
  // Slow, type-dispatched access for tests and tools; kernels read typed pointers.
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept;
};

// Throws Error(bad_input) naming `context` unless the view can be read: data not null, every
// dimension >= 2, every stride non-zero, the sample count and the farthest sample's byte
// offset within 2^62 (Error(too_large) beyond), spacing finite and > 0, origin finite, and a
// direction matrix require_valid_direction accepts.
void require_valid_view(const VolumeView& v, std::string_view context);

class Volume {
 public:
  Volume() = default;
  // Allocates nx*ny*nz samples of `type` (uninitialised). Throws Error(bad_input) when a
  // dimension is < 2 and Error(too_large) when the byte count overflows 64 bits.
  // `context` names the source (a path) in those messages.
  Volume(Index3 dims, ScalarType type, std::string_view context = "volume");

  const Index3& dims() const noexcept { return dims_; }
  ScalarType type() const noexcept { return type_; }
  std::uint64_t sample_count() const noexcept;
  std::uint64_t byte_count() const noexcept { return sample_count() * scalar_size(type_); }

  const Vec3d& spacing() const noexcept { return spacing_; }
  const Vec3d& origin() const noexcept { return origin_; }
  // Row-major 3x3 matrix D whose columns are the world directions of the x, y, z index axes
  // (unit length as the readers store them; not necessarily orthogonal: a sheared NRRD keeps
  // its shear). Identity unless the file said otherwise. The sample at index (i, j, k) lies at
  //     world = origin + D · (spacing ∘ (i, j, k))
  // in the file's own world space: LPS for NRRD (space left-posterior-superior), MetaImage and
  // DICOM-derived files, RAS for NIfTI. saddle never converts between spaces; meshes are
  // written in this one by default (see Frame and docs/formats.md).
  const std::array<double, 9>& direction() const noexcept { return direction_; }
  // Every column has exactly one non-zero entry (identity, flips and permutations).
  bool axis_aligned() const noexcept;

  // Throw Error(bad_input) unless every component is finite and (spacing) > 0.
  void set_spacing(const Vec3d& s, std::string_view context = "volume");
  void set_origin(const Vec3d& o, std::string_view context = "volume");
  // Throws what require_valid_direction throws.
  void set_direction(const std::array<double, 9>& d, std::string_view context = "volume");

  // The samples as a contiguous view (strides {1, nx, ny*nx}) with this volume's spacing,
  // origin and direction; valid while the volume lives and is not assigned to.
  VolumeView view() const noexcept;

  std::byte* bytes() noexcept { return data_.get(); }
  const std::byte* bytes() const noexcept { return data_.get(); }
  // The samples as T, which must match type(): checked in builds without NDEBUG (a mismatch
  // aborts with both type names); T must be a sample type in every build.
  template <class T> T* data() noexcept {
    check_type<T>();
    return reinterpret_cast<T*>(data_.get());
  }
  template <class T> const T* data() const noexcept {
    check_type<T>();
    return reinterpret_cast<const T*>(data_.get());
  }

  std::uint64_t linear_index(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return static_cast<std::uint64_t>(i + dims_[0] * (j + dims_[1] * k));
  }
  // Slow, type-dispatched access for tests and tools; kernels use data<T>().
  double value(std::uint64_t linear) const noexcept;
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return value(linear_index(i, j, k));
  }
  void set_value(std::uint64_t linear, double v) noexcept;  // converts to the sample type

 private:
  template <class T> void check_type() const noexcept {
    constexpr ScalarType requested = scalar_type_of<T>();
#ifndef NDEBUG
    if (requested != type_) detail::sample_type_mismatch(type_, requested);
#endif
    (void)requested;
  }
  struct FreeBytes { void operator()(std::byte* p) const noexcept; };
  Index3 dims_{0, 0, 0};
  ScalarType type_ = ScalarType::f32;
  Vec3d spacing_{1.0, 1.0, 1.0};
  Vec3d origin_{0.0, 0.0, 0.0};
  std::array<double, 9> direction_{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::unique_ptr<std::byte[], FreeBytes> data_;
};

// Throws Error(bad_input) naming `context` when a direction matrix has a non-finite entry or
// is singular or nearly so (colinear or coplanar axes: |det| of the column-normalised matrix
// below 1e-6), which would map the grid onto a plane or a line.
void require_valid_direction(const std::array<double, 9>& d, std::string_view context);

// The coordinate frame of mesh positions (what extract writes and verify reads back).
enum class Frame : std::uint8_t {
  world,         // origin + D · (spacing ∘ index): the file's world space (the default)
  axis_aligned,  // origin + spacing ∘ index: the direction matrix ignored (saddle's frame
                 // before world coordinates; equal to world when D is the identity)
  index,         // (i, j, k) sample indices
};
std::string_view frame_name(Frame f);                   // "world", "axis-aligned", "index"
std::optional<Frame> parse_frame(std::string_view name);

// The affine map from index coordinates to a frame, p = offset + R · (scale ∘ index), with R
// the direction matrix (world frame) or the identity. Kept in this factored form so that an
// identity R reproduces origin + index * spacing bit for bit.
struct FrameTransform {
  Vec3d offset{0, 0, 0};
  Vec3d scale{1, 1, 1};
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // R, row-major
  std::array<double, 9> inverse{1, 0, 0, 0, 1, 0, 0, 0, 1};   // R^-1, row-major
  bool mirrored = false;  // det R < 0: the map reverses orientation

  Vec3d to_frame(const Vec3d& index) const noexcept;
  Vec3d to_index(const Vec3d& p) const noexcept;
  // An index-space covector (a gradient) in the frame: R^-T · (g / scale).
  Vec3d covector(const Vec3d& g) const noexcept;
  // A index-space displacement in the frame: R · (scale ∘ d).
  Vec3d vector(const Vec3d& d) const noexcept;
};
FrameTransform frame_transform(const VolumeView& v, Frame f);
FrameTransform frame_transform(const Volume& v, Frame f);

// One pass over the samples.
struct VolumeStats {
  double min = 0.0, max = 0.0;            // over finite samples
  std::uint64_t nan_count = 0, inf_count = 0;
  std::optional<std::uint64_t> first_nonfinite;  // linear index
  std::vector<std::uint64_t> histogram;   // `bins` equal bins over [min, max]
};
VolumeStats compute_stats(const VolumeView& v, int bins = 16);  // linear index i + nx*(j + ny*k)
VolumeStats compute_stats(const Volume& v, int bins = 16);

// Throws Error(bad_input) naming `context` and the first NaN/Inf sample (as i j k) if any.
// Integer volumes pass without a scan.
void require_finite(const VolumeView& v, std::string_view context);
void require_finite(const Volume& v, std::string_view context);
// The same scan for long calls: between blocks of samples it polls `poll` (saddle/progress.hpp)
// and throws Error(cancelled) naming `context` when the callback asked to stop.
class ProgressPoll;
void require_finite(const VolumeView& v, std::string_view context, ProgressPoll& poll);

// Built-in default volume for `saddle extract` with no input: a procedural field with
// interesting topology (a gyroid blended with a sphere, plus a few ambiguous features).
Volume make_demo_volume(std::int64_t n = 64);

}  // namespace saddle

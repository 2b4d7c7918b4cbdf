// Volume storage, validation at the boundary (spacing, origin, NaN/Inf) and statistics.
#include "saddle/volume.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <cstring>
#include <new>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "saddle/error.hpp"
#include "saddle/progress.hpp"
#include "core/dispatch.hpp"

namespace saddle {

std::string_view scalar_name(ScalarType t) {
  switch (t) {
    case ScalarType::u8: return "uint8";
    case ScalarType::i8: return "int8";
    case ScalarType::u16: return "uint16";
    case ScalarType::i16: return "int16";
    case ScalarType::u32: return "uint32";
    case ScalarType::i32: return "int32";
    case ScalarType::f32: return "float32";
    case ScalarType::f64: return "float64";
  }
  return "unknown";
}

std::optional<ScalarType> parse_scalar_type(std::string_view name) {
  struct Alias { std::string_view name; ScalarType type; };
  static constexpr Alias aliases[] = {
      {"uint8", ScalarType::u8},    {"u8", ScalarType::u8},      {"uchar", ScalarType::u8},
      {"unsigned char", ScalarType::u8},
      {"int8", ScalarType::i8},     {"i8", ScalarType::i8},      {"char", ScalarType::i8},
      {"signed char", ScalarType::i8},
      {"uint16", ScalarType::u16},  {"u16", ScalarType::u16},    {"ushort", ScalarType::u16},
      {"unsigned short", ScalarType::u16},
      {"int16", ScalarType::i16},   {"i16", ScalarType::i16},    {"short", ScalarType::i16},
      {"uint32", ScalarType::u32},  {"u32", ScalarType::u32},    {"uint", ScalarType::u32},
      {"unsigned int", ScalarType::u32},
      {"int32", ScalarType::i32},   {"i32", ScalarType::i32},    {"int", ScalarType::i32},
      {"float32", ScalarType::f32}, {"f32", ScalarType::f32},    {"float", ScalarType::f32},
      {"float64", ScalarType::f64}, {"f64", ScalarType::f64},    {"double", ScalarType::f64},
  };
  for (const auto& a : aliases)
    if (a.name == name) return a.type;
  return std::nullopt;
}

void Volume::FreeBytes::operator()(std::byte* p) const noexcept { ::operator delete[](p, std::align_val_t{64}); }

Volume::Volume(Index3 dims, ScalarType type, std::string_view context) : dims_(dims), type_(type) {
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 2)
      throw Error(ErrorCode::bad_input, std::string(context),
                  fmt::format("dimension {} is {}; every dimension must be at least 2", "xyz"[a], dims[a]));
  }
  // 2^62 bytes is far beyond any machine; the point is to refuse sizes whose product wraps.
  constexpr std::uint64_t limit = std::uint64_t{1} << 62;
  std::uint64_t n = 1;
  for (int a = 0; a < 3; ++a) {
    const auto d = static_cast<std::uint64_t>(dims[a]);
    if (n > limit / d)
      throw Error(ErrorCode::too_large, std::string(context),
                  fmt::format("dimensions {} x {} x {} overflow a 64-bit sample count", dims[0], dims[1], dims[2]));
    n *= d;
  }
  if (n > limit / scalar_size(type))
    throw Error(ErrorCode::too_large, std::string(context),
                fmt::format("{} samples of {} overflow a 64-bit byte count", n, scalar_name(type)));
  try {
    data_.reset(static_cast<std::byte*>(::operator new[](n * scalar_size(type), std::align_val_t{64})));
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, std::string(context),
                fmt::format("cannot allocate {} bytes for {} x {} x {} {} samples", n * scalar_size(type),
                            dims[0], dims[1], dims[2], scalar_name(type)));
  }
}

std::uint64_t Volume::sample_count() const noexcept {
  return static_cast<std::uint64_t>(dims_[0]) * static_cast<std::uint64_t>(dims_[1]) *
         static_cast<std::uint64_t>(dims_[2]);
}

bool Volume::axis_aligned() const noexcept {
  // Each column has exactly one non-zero entry.
  for (int c = 0; c < 3; ++c) {
    int nonzero = 0;
    for (int r = 0; r < 3; ++r) nonzero += direction_[static_cast<std::size_t>(3 * r + c)] != 0.0;
    if (nonzero != 1) return false;
  }
  return true;
}

void Volume::set_spacing(const Vec3d& s, std::string_view context) {
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(s[static_cast<std::size_t>(a)]) || !(s[static_cast<std::size_t>(a)] > 0.0))
      throw Error(ErrorCode::bad_input, std::string(context),
                  fmt::format("spacing {} {} {} is invalid; each spacing must be finite and > 0", s[0], s[1], s[2]));
  spacing_ = s;
}

void Volume::set_origin(const Vec3d& o, std::string_view context) {
  for (double c : o)
    if (!std::isfinite(c))
      throw Error(ErrorCode::bad_input, std::string(context),
                  fmt::format("origin {} {} {} is not finite", o[0], o[1], o[2]));
  origin_ = o;
}

double Volume::value(std::uint64_t linear) const noexcept {
  return dispatch_scalar(type_, [&](auto tag) -> double {
    using T = typename decltype(tag)::type;
    return static_cast<double>(data<T>()[linear]);
  });
}

void Volume::set_value(std::uint64_t linear, double v) noexcept {
  dispatch_scalar(type_, [&](auto tag) {
    using T = typename decltype(tag)::type;
    data<T>()[linear] = static_cast<T>(v);
  });
}

VolumeView Volume::view() const noexcept {
  VolumeView v;
  v.data = data_.get();
  v.type = type_;
  v.dims = dims_;
  v.strides = {1, dims_[0], dims_[0] * dims_[1]};
  v.spacing = spacing_;
  v.origin = origin_;
  v.direction = direction_;
  return v;
}

double VolumeView::value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
  return dispatch_scalar(type, [&](auto tag) -> double {
    using T = typename decltype(tag)::type;
    return static_cast<double>(reinterpret_cast<const T*>(data)[offset(i, j, k)]);
  });
}

void require_valid_view(const VolumeView& v, std::string_view context) {
  const std::string where(context);
  if (v.data == nullptr) throw Error(ErrorCode::bad_input, where, "the volume view has no data (a null pointer)");
  for (int a = 0; a < 3; ++a) {
    if (v.dims[a] < 2)
      throw Error(ErrorCode::bad_input, where,
                  fmt::format("dimension {} is {}; every dimension must be at least 2", "xyz"[a], v.dims[a]));
    if (v.strides[a] == 0)
      throw Error(ErrorCode::bad_input, where,
                  fmt::format("the stride of axis {} is 0; every stride must be non-zero (a broadcast axis "
                              "repeats one sample)", "xyz"[a]),
                  "copy a broadcast array before extracting");
  }
  constexpr std::uint64_t limit = std::uint64_t{1} << 62;
  std::uint64_t n = 1, reach = 0;
  for (int a = 0; a < 3; ++a) {
    const auto d = static_cast<std::uint64_t>(v.dims[a]);
    if (n > limit / d)
      throw Error(ErrorCode::too_large, where,
                  fmt::format("dimensions {} x {} x {} overflow a 64-bit sample count", v.dims[0], v.dims[1], v.dims[2]));
    n *= d;
    // The farthest sample along this axis, in elements; a stride is at most 2^62 in size
    // after this check, so the sum below cannot wrap.
    const std::uint64_t s = v.strides[a] < 0 ? 0 - static_cast<std::uint64_t>(v.strides[a])
                                             : static_cast<std::uint64_t>(v.strides[a]);
    if (s > limit / (d - 1) || reach > limit - s * (d - 1))
      throw Error(ErrorCode::too_large, where,
                  fmt::format("strides {} {} {} over {} x {} x {} samples overflow a 64-bit offset", v.strides[0],
                              v.strides[1], v.strides[2], v.dims[0], v.dims[1], v.dims[2]));
    reach += s * (d - 1);
  }
  if (reach > limit / scalar_size(v.type))
    throw Error(ErrorCode::too_large, where,
                fmt::format("strides {} {} {} of {} samples overflow a 64-bit byte offset", v.strides[0], v.strides[1],
                            v.strides[2], scalar_name(v.type)));
  for (double s : v.spacing)
    if (!std::isfinite(s) || !(s > 0.0))
      throw Error(ErrorCode::bad_input, where,
                  fmt::format("spacing {} {} {} is invalid; each spacing must be finite and > 0", v.spacing[0],
                              v.spacing[1], v.spacing[2]));
  for (double c : v.origin)
    if (!std::isfinite(c))
      throw Error(ErrorCode::bad_input, where,
                  fmt::format("origin {} {} {} is not finite", v.origin[0], v.origin[1], v.origin[2]));
  require_valid_direction(v.direction, context);
}

namespace {

// Calls row(p, stride, count, first) over the samples in linear order i + nx*(j + ny*k): once
// for the whole volume when it is contiguous (one long row), else once per (j, k) row.
template <class T, class Row>
void for_rows(const VolumeView& v, Row&& row) {
  const T* p = reinterpret_cast<const T*>(v.data);
  if (v.contiguous()) {
    row(p, std::int64_t{1}, static_cast<std::int64_t>(v.sample_count()), std::uint64_t{0});
    return;
  }
  for (std::int64_t k = 0; k < v.dims[2]; ++k)
    for (std::int64_t j = 0; j < v.dims[1]; ++j)
      if (!row(p + v.offset(0, j, k), v.strides[0], v.dims[0],
               static_cast<std::uint64_t>(v.dims[0] * (j + v.dims[1] * k))))
        return;
}

}  // namespace

VolumeStats compute_stats(const Volume& v, int bins) {
  if (v.sample_count() == 0) return {};
  return compute_stats(v.view(), bins);
}

VolumeStats compute_stats(const VolumeView& v, int bins) {
  VolumeStats s;
  if (v.sample_count() == 0) return s;
  dispatch_scalar(v.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for_rows<T>(v, [&](const T* p, std::int64_t stride, std::int64_t n, std::uint64_t first) {
      for (std::int64_t i = 0; i < n; ++i) {
        const double x = static_cast<double>(p[i * stride]);
        if constexpr (std::is_floating_point_v<T>) {
          if (!std::isfinite(x)) {
            if (std::isnan(x)) ++s.nan_count; else ++s.inf_count;
            if (!s.first_nonfinite) s.first_nonfinite = first + static_cast<std::uint64_t>(i);
            continue;
          }
        }
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
      return true;
    });
    if (lo > hi) { lo = hi = 0.0; }
    s.min = lo;
    s.max = hi;
    if (bins > 0) {
      s.histogram.assign(static_cast<std::size_t>(bins), 0);
      const double width = (hi - lo) / bins;
      for_rows<T>(v, [&](const T* p, std::int64_t stride, std::int64_t n, std::uint64_t) {
        for (std::int64_t i = 0; i < n; ++i) {
          const double x = static_cast<double>(p[i * stride]);
          if (!std::isfinite(x)) continue;
          auto b = width > 0 ? static_cast<std::int64_t>((x - lo) / width) : 0;
          b = std::clamp<std::int64_t>(b, 0, bins - 1);
          ++s.histogram[static_cast<std::size_t>(b)];
        }
        return true;
      });
    }
  });
  return s;
}

namespace {

void scan_finite(const VolumeView& v, std::string_view context, ProgressPoll* poll) {
  if (!is_floating(v.type)) return;
  dispatch_scalar(v.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    if constexpr (std::is_floating_point_v<T>) {
      // Blocked scan on the bit patterns: a value is NaN or infinite exactly when its
      // exponent bits are all ones, i.e. when |bits| exceeds the largest finite value's. The
      // common case (all finite) is one vectorised pass of integer compares.
      using Bits = std::conditional_t<sizeof(T) == 4, std::int32_t, std::int64_t>;
      const Bits magnitude = std::numeric_limits<Bits>::max();
      Bits largest;
      const T max_finite = std::numeric_limits<T>::max();
      std::memcpy(&largest, &max_finite, sizeof largest);
      constexpr std::int64_t block = 4096;
      // Between polls: 64 blocks, a fraction of a millisecond.
      std::uint64_t blocks = 0;
      for_rows<T>(v, [&](const T* p, std::int64_t stride, std::int64_t n, std::uint64_t first) {
        for (std::int64_t b = 0; b < n; b += block) {
          const std::int64_t e = std::min(n, b + block);
          if (poll && ++blocks % 64 == 0 && !poll->poll(poll->in_stage())) return false;
          Bits bad = 0;
          if (stride == 1) {
            std::int64_t i = b;
#if defined(__SSE2__)
            if constexpr (sizeof(T) == 4) {
              // The same test, sixteen samples per step: four words at a time, the flags ORed.
              const __m128i mag = _mm_set1_epi32(magnitude), big = _mm_set1_epi32(largest);
              __m128i any = _mm_setzero_si128();
              for (; i + 16 <= e; i += 16) {
                const auto* q = reinterpret_cast<const __m128i*>(p + i);
                const __m128i x0 = _mm_and_si128(_mm_loadu_si128(q), mag), x1 = _mm_and_si128(_mm_loadu_si128(q + 1), mag);
                const __m128i x2 = _mm_and_si128(_mm_loadu_si128(q + 2), mag), x3 = _mm_and_si128(_mm_loadu_si128(q + 3), mag);
                any = _mm_or_si128(any, _mm_or_si128(_mm_or_si128(_mm_cmpgt_epi32(x0, big), _mm_cmpgt_epi32(x1, big)),
                                                     _mm_or_si128(_mm_cmpgt_epi32(x2, big), _mm_cmpgt_epi32(x3, big))));
              }
              bad |= static_cast<Bits>(_mm_movemask_epi8(any) != 0);
            }
#endif
            for (; i < e; ++i) {
              Bits x;
              std::memcpy(&x, p + i, sizeof x);
              bad |= static_cast<Bits>((x & magnitude) > largest);
            }
          } else {
            for (std::int64_t i = b; i < e; ++i) {
              Bits x;
              std::memcpy(&x, p + i * stride, sizeof x);
              bad |= static_cast<Bits>((x & magnitude) > largest);
            }
          }
          if (!bad) continue;
          for (std::int64_t i = b; i < e; ++i) {
            const T x = p[i * stride];
            if (std::isfinite(x)) continue;
            const std::uint64_t at = first + static_cast<std::uint64_t>(i);
            const auto nx = static_cast<std::uint64_t>(v.dims[0]), ny = static_cast<std::uint64_t>(v.dims[1]);
            throw Error(ErrorCode::bad_input, std::string(context),
                        fmt::format("sample {} at index (i={}, j={}, k={}) is {}; isosurfaces need finite samples",
                                    at, at % nx, (at / nx) % ny, at / (nx * ny), std::isnan(x) ? "NaN" : "infinite"),
                        "replace non-finite values (e.g. with the background value) before extracting");
          }
        }
        return true;
      });
    }
  });
  if (poll) poll->throw_if_stopped(context);
}

}  // namespace

void require_finite(const VolumeView& v, std::string_view context) { scan_finite(v, context, nullptr); }
void require_finite(const VolumeView& v, std::string_view context, ProgressPoll& poll) {
  scan_finite(v, context, &poll);
}
void require_finite(const Volume& v, std::string_view context) {
  if (v.sample_count() == 0) return;
  scan_finite(v.view(), context, nullptr);
}

}  // namespace saddle

namespace saddle::detail {

void sample_type_mismatch(ScalarType stored, ScalarType requested) noexcept {
  std::fprintf(stderr, "saddle: Volume::data<%.*s>() called on a volume of %.*s samples\n",
               static_cast<int>(scalar_name(requested).size()), scalar_name(requested).data(),
               static_cast<int>(scalar_name(stored).size()), scalar_name(stored).data());
  std::abort();
}

}  // namespace saddle::detail

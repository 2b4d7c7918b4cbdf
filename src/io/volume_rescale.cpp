// The linear rescale some headers ask for (value = slope * stored + intercept: NIfTI
// scl_slope/scl_inter), applied once after reading, with the type rule of docs/formats.md:
//  - a slope of 1 and an integer intercept on integer samples keep integers: the stored type
//    when every result fits it, else the first of int16, int32 at least as wide that holds the
//    results' range (so that a uint8 or uint16 CT shifted by -1024 becomes int16 Hounsfield
//    units), else float64;
//  - any other map gives float32 for 8- and 16-bit samples and float32 samples, float64 for
//    32-bit integers (float32 would round them) and float64 samples.
// The results' range comes from the samples themselves, so the choice is exact, not a guess
// from the type's limits.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/dispatch.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

std::pair<double, double> type_range(ScalarType t) {
  return dispatch_scalar(t, [](auto tag) {
    using T = typename decltype(tag)::type;
    return std::pair<double, double>{static_cast<double>(std::numeric_limits<T>::lowest()),
                                     static_cast<double>(std::numeric_limits<T>::max())};
  });
}

}  // namespace

ScalarType rescaled_type(ScalarType stored, double slope, double intercept, double stored_min, double stored_max) {
  if (is_floating(stored)) return stored;
  if (slope == 1.0 && std::floor(intercept) == intercept) {
    const double lo = stored_min + intercept, hi = stored_max + intercept;
    for (ScalarType t : {stored, ScalarType::i16, ScalarType::i32}) {
      if (scalar_size(t) < scalar_size(stored)) continue;
      const auto [tmin, tmax] = type_range(t);
      if (lo >= tmin && hi <= tmax) return t;
    }
    return ScalarType::f64;
  }
  return scalar_size(stored) == 4 ? ScalarType::f64 : ScalarType::f32;
}

void record_rescale(double slope, double intercept, std::string_view fields, ScalarType from, ScalarType to,
                    VolumeInfo& info) {
  info.rescale = VolumeInfo::Rescale{slope, intercept, from, std::string(fields)};
  add_note(info, fmt::format("Samples are value = {:.9g} * stored {} {:.9g} ({}): stored {}, read as {}.", slope,
                             intercept < 0 ? '-' : '+', std::abs(intercept), fields, scalar_name(from),
                             scalar_name(to)));
}

Volume apply_rescale(Volume stored, double slope, double intercept, std::string_view fields,
                     const std::string& context, VolumeInfo& info) {
  const ScalarType from = stored.type();
  double lo = 0, hi = 0;
  dispatch_scalar(from, [&](auto tag) {
    using T = typename decltype(tag)::type;
    const T* p = stored.data<T>();
    const auto [mn, mx] = std::minmax_element(p, p + stored.sample_count());
    lo = static_cast<double>(*mn);
    hi = static_cast<double>(*mx);
  });
  const ScalarType to = rescaled_type(from, slope, intercept, lo, hi);
  record_rescale(slope, intercept, fields, from, to, info);
  const std::uint64_t n = stored.sample_count();
  auto convert = [&](Volume& out) {
    dispatch_scalar(from, [&](auto in_tag) {
      using In = typename decltype(in_tag)::type;
      const In* src = stored.data<In>();
      dispatch_scalar(to, [&](auto out_tag) {
        using Out = typename decltype(out_tag)::type;
        Out* dst = out.data<Out>();
        for (std::uint64_t i = 0; i < n; ++i) {
          // Integer results are exact in double (|value| < 2^53); float results round once.
          dst[i] = static_cast<Out>(slope * static_cast<double>(src[i]) + intercept);
        }
      });
    });
  };
  if (to == from) {
    convert(stored);  // in place: each sample is read before it is written
    return stored;
  }
  Volume out(stored.dims(), to, context);
  out.set_spacing(stored.spacing(), context);
  out.set_origin(stored.origin(), context);
  out.set_direction(stored.direction(), context);
  convert(out);
  return out;
}

}  // namespace saddle::io_detail

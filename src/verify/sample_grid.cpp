// The sampled field as verify sees it: typed samples read as double, corner colours, and the
// trilinear interpolant of docs/algorithms.md (evaluated as nested linear interpolation, which is
// the same polynomial as the monomial form).
#include <algorithm>
#include <cmath>
#include <thread>

#include "verify/internal.hpp"

namespace saddle::verify_detail {

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

ProgressPoll*& active_poll() noexcept {
  thread_local ProgressPoll* poll = nullptr;
  return poll;
}

SampleGrid::SampleGrid(const VolumeView& volume, double iso)
    : bytes_(volume.data),
      type_(volume.type),
      dims_(volume.dims),
      strides_(volume.strides),
      contiguous_(volume.contiguous()),
      iso_(iso),
      layers_(volume.dims[2]) {}

SampleGrid::SampleGrid(const VolumeView& slab, double iso, const Index3& dims, std::int64_t first_layer)
    : bytes_(slab.data),
      type_(slab.type),
      dims_(dims),
      strides_(slab.strides),
      contiguous_(slab.contiguous()),
      iso_(iso),
      first_layer_(first_layer),
      layers_(slab.dims[2]),
      base_(first_layer * slab.strides[2]) {}

std::uint64_t SampleGrid::cell_count() const noexcept {
  return static_cast<std::uint64_t>(dims_[0] - 1) * static_cast<std::uint64_t>(dims_[1] - 1) *
         static_cast<std::uint64_t>(dims_[2] - 1);
}

Index3 SampleGrid::cell_of_index(std::uint64_t cell) const noexcept {
  const auto cx = static_cast<std::uint64_t>(dims_[0] - 1), cy = static_cast<std::uint64_t>(dims_[1] - 1);
  return {static_cast<std::int64_t>(cell % cx), static_cast<std::int64_t>((cell / cx) % cy),
          static_cast<std::int64_t>(cell / (cx * cy))};
}

Index3 SampleGrid::point_of_index(std::uint64_t point) const noexcept {
  const auto px = static_cast<std::uint64_t>(dims_[0]), py = static_cast<std::uint64_t>(dims_[1]);
  return {static_cast<std::int64_t>(point % px), static_cast<std::int64_t>((point / px) % py),
          static_cast<std::int64_t>(point / (px * py))};
}

double SampleGrid::sample(std::int64_t offset) const noexcept {
  // The switch is on the same type every call, so it predicts perfectly; verify is not the
  // place to spend compile time on per-type kernels.
  const std::byte* p = bytes_ + offset * static_cast<std::int64_t>(scalar_size(type_));
  switch (type_) {
    case ScalarType::u8: return static_cast<double>(*reinterpret_cast<const std::uint8_t*>(p));
    case ScalarType::i8: return static_cast<double>(*reinterpret_cast<const std::int8_t*>(p));
    case ScalarType::u16: return static_cast<double>(*reinterpret_cast<const std::uint16_t*>(p));
    case ScalarType::i16: return static_cast<double>(*reinterpret_cast<const std::int16_t*>(p));
    case ScalarType::u32: return static_cast<double>(*reinterpret_cast<const std::uint32_t*>(p));
    case ScalarType::i32: return static_cast<double>(*reinterpret_cast<const std::int32_t*>(p));
    case ScalarType::f32: return static_cast<double>(*reinterpret_cast<const float*>(p));
    case ScalarType::f64: return *reinterpret_cast<const double*>(p);
  }
  return 0.0;
}

std::array<double, 8> SampleGrid::cell_values(const Index3& c) const noexcept {
  std::array<double, 8> v{};
  for (int n = 0; n < 8; ++n)
    v[static_cast<std::size_t>(n)] = value(c[0] + (n & 1), c[1] + ((n >> 1) & 1), c[2] + ((n >> 2) & 1));
  return v;
}

int SampleGrid::case_index(const std::array<double, 8>& values, double iso) noexcept {
  int index = 0;
  for (int n = 0; n < 8; ++n)
    if (values[static_cast<std::size_t>(n)] >= iso) index |= 1 << n;
  return index;
}

Index3 SampleGrid::cell_containing(const std::array<double, 3>& p) const noexcept {
  Index3 c{};
  for (std::size_t a = 0; a < 3; ++a) {
    const double f = std::floor(p[a]);
    const double hi = static_cast<double>(dims_[a] - 2);
    c[a] = static_cast<std::int64_t>(std::clamp(f, 0.0, hi));
  }
  return c;
}

double SampleGrid::interpolate(const std::array<double, 3>& p) const noexcept {
  const Index3 c = cell_containing(p);
  const std::array<double, 8> v = cell_values(c);
  std::array<double, 3> t{};
  for (std::size_t a = 0; a < 3; ++a)
    t[a] = std::clamp(p[a] - static_cast<double>(c[a]), 0.0, 1.0);
  const double x00 = v[0] + (v[1] - v[0]) * t[0], x10 = v[2] + (v[3] - v[2]) * t[0];
  const double x01 = v[4] + (v[5] - v[4]) * t[0], x11 = v[6] + (v[7] - v[6]) * t[0];
  const double y0 = x00 + (x10 - x00) * t[1], y1 = x01 + (x11 - x01) * t[1];
  return y0 + (y1 - y0) * t[2];
}

std::array<double, 3> SampleGrid::gradient(const std::array<double, 3>& p) const noexcept {
  const Index3 c = cell_containing(p);
  const std::array<double, 8> v = cell_values(c);
  std::array<double, 3> t{};
  for (std::size_t a = 0; a < 3; ++a)
    t[a] = std::clamp(p[a] - static_cast<double>(c[a]), 0.0, 1.0);
  // dF/d(axis) = bilinear interpolation, over the two other axes, of the differences along it.
  std::array<double, 3> g{};
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    auto diff = [&](int bu, int bw) {
      const int lo = (bu << u) | (bw << w);
      return v[static_cast<std::size_t>(lo | (1 << axis))] - v[static_cast<std::size_t>(lo)];
    };
    const double tu = t[static_cast<std::size_t>(u)], tw = t[static_cast<std::size_t>(w)];
    const double d0 = diff(0, 0) + (diff(1, 0) - diff(0, 0)) * tu;
    const double d1 = diff(0, 1) + (diff(1, 1) - diff(0, 1)) * tu;
    g[static_cast<std::size_t>(axis)] = d0 + (d1 - d0) * tw;
  }
  return g;
}

}  // namespace saddle::verify_detail

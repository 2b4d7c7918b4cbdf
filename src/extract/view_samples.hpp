// saddle — Volume-style sample access over a VolumeView, for the passes after the pipeline
// (closing caps, vertex moves), which index samples by logical position and use the logical
// linear index i + nx * (j + ny * k) as a key whatever the view's strides.
#pragma once

#include <cstdint>

#include "saddle/volume.hpp"

namespace saddle::extract_detail {

class ViewSamples {
 public:
  explicit ViewSamples(const VolumeView& v) noexcept : v_(v) {}
  const Index3& dims() const noexcept { return v_.dims; }
  const VolumeView& view() const noexcept { return v_; }
  std::uint64_t linear_index(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return static_cast<std::uint64_t>(i + v_.dims[0] * (j + v_.dims[1] * k));
  }
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept { return v_.value(i, j, k); }
  double value(std::uint64_t linear) const noexcept {
    const auto nx = static_cast<std::uint64_t>(v_.dims[0]), ny = static_cast<std::uint64_t>(v_.dims[1]);
    return v_.value(static_cast<std::int64_t>(linear % nx), static_cast<std::int64_t>((linear / nx) % ny),
                    static_cast<std::int64_t>(linear / (nx * ny)));
  }

 private:
  VolumeView v_;
};

}  // namespace saddle::extract_detail

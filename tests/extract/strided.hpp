// Strided layouts of a volume's samples, for the VolumeView tests: the same logical samples
// (i, j, k) stored every `step` elements, in any axis order, with axes reversed. Slots the
// view does not reach hold NaN (floating types) or the type's maximum, so that a kernel
// reading outside the view changes the result.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/dispatch.hpp"
#include "saddle/volume.hpp"

namespace saddle::testing {

struct Layout {
  std::string name;
  std::array<int, 3> order{0, 1, 2};  // order[m]: the logical axis that is m-th fastest in memory
  std::array<std::int64_t, 3> step{1, 1, 1};
  std::array<bool, 3> reversed{false, false, false};
};

// numpy terms for a volume whose saddle x, y, z are array axes 0, 1, 2.
inline std::vector<Layout> strided_layouts() {
  return {
      {"every_second_x_third_z", {0, 1, 2}, {2, 1, 3}, {false, false, false}},  // vol[::2, :, ::3]
      {"c_order", {2, 1, 0}, {1, 1, 1}, {false, false, false}},                 // x slowest in memory
      {"transposed_yx", {1, 0, 2}, {1, 1, 1}, {false, false, false}},           // vol.transpose(1,0,2)
      {"reversed_y", {0, 1, 2}, {1, 1, 1}, {false, true, false}},               // vol[:, ::-1]
      {"reversed_all_c_order_stepped", {2, 0, 1}, {1, 2, 1}, {true, true, true}},
  };
}

// Owns the storage of one layout and views it.
class StridedCopy {
 public:
  StridedCopy(const Volume& v, const Layout& layout) {
    const std::size_t size = scalar_size(v.type());
    std::array<std::int64_t, 3> memory_stride{};  // per memory axis, in elements
    std::int64_t total = 1;
    for (int m = 0; m < 3; ++m) {
      const auto a = static_cast<std::size_t>(layout.order[static_cast<std::size_t>(m)]);
      memory_stride[static_cast<std::size_t>(m)] = total;
      total *= v.dims()[a] * layout.step[a];
    }
    storage_.resize(static_cast<std::size_t>(total) * size + 8);
    std::array<std::int64_t, 3> stride{};
    std::int64_t origin = 0;
    for (int m = 0; m < 3; ++m) {
      const auto a = static_cast<std::size_t>(layout.order[static_cast<std::size_t>(m)]);
      stride[a] = memory_stride[static_cast<std::size_t>(m)] * layout.step[a] * (layout.reversed[a] ? -1 : 1);
      if (layout.reversed[a]) origin += (v.dims()[a] - 1) * memory_stride[static_cast<std::size_t>(m)] * layout.step[a];
    }
    dispatch_scalar(v.type(), [&](auto tag) {
      using T = typename decltype(tag)::type;
      T* base = reinterpret_cast<T*>(storage_.data());
      const T filler = std::numeric_limits<T>::has_quiet_NaN ? std::numeric_limits<T>::quiet_NaN()
                                                             : std::numeric_limits<T>::max();
      for (std::int64_t e = 0; e < total; ++e) base[e] = filler;
      T* at = base + origin;
      for (std::int64_t k = 0; k < v.dims()[2]; ++k)
        for (std::int64_t j = 0; j < v.dims()[1]; ++j)
          for (std::int64_t i = 0; i < v.dims()[0]; ++i)
            at[i * stride[0] + j * stride[1] + k * stride[2]] = v.data<T>()[v.linear_index(i, j, k)];
    });
    view_ = v.view();
    view_.data = storage_.data() + origin * static_cast<std::int64_t>(size);
    view_.strides = stride;
  }
  const VolumeView& view() const { return view_; }

 private:
  // Over-aligned for every sample type: a vector of doubles holds the bytes.
  struct Bytes {
    std::vector<double> words;
    void resize(std::size_t n) { words.resize((n + 7) / 8); }
    std::byte* data() { return reinterpret_cast<std::byte*>(words.data()); }
  } storage_;
  VolumeView view_;
};

}  // namespace saddle::testing

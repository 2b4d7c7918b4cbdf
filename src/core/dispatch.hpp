// Maps a runtime ScalarType to a compile-time sample type. Kernels are templates over the
// sample type, instantiated once per type through this switch.
#pragma once

#include <cstdint>

#include "saddle/volume.hpp"

namespace saddle {

template <class T> struct TypeTag { using type = T; };

template <class F>
decltype(auto) dispatch_scalar(ScalarType t, F&& f) {
  switch (t) {
    case ScalarType::u8: return f(TypeTag<std::uint8_t>{});
    case ScalarType::i8: return f(TypeTag<std::int8_t>{});
    case ScalarType::u16: return f(TypeTag<std::uint16_t>{});
    case ScalarType::i16: return f(TypeTag<std::int16_t>{});
    case ScalarType::u32: return f(TypeTag<std::uint32_t>{});
    case ScalarType::i32: return f(TypeTag<std::int32_t>{});
    case ScalarType::f32: return f(TypeTag<float>{});
    case ScalarType::f64: break;
  }
  return f(TypeTag<double>{});
}

}  // namespace saddle

// Shared body of the volume reader fuzz targets (libFuzzer, llvm.org/docs/LibFuzzer).
//
// The readers parse from a ByteSource, so each input is read straight from memory under a file
// name whose extension selects the reader; detached data files cannot be opened from memory
// and are refused, which keeps runs deterministic. Every outcome other than a volume or a
// saddle::Error with code bad_input or too_large is a bug: a crash, a sanitizer report, a
// different exception, or a volume whose size does not match its dims and type.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "io/bytes_source.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::fuzz {

inline int read_volume_bytes(const std::uint8_t* data, std::size_t size, const char* name,
                             const VolumeLayout& layout = {}) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto source = io_detail::ByteSource::from_memory(bytes, name);
  try {
    VolumeInfo info;
    const Volume v = io_detail::read_volume_source(source, layout, &info);
    std::uint64_t expected = scalar_size(v.type());
    for (std::int64_t d : v.dims()) {
      if (d < 2) std::abort();
      expected *= static_cast<std::uint64_t>(d);
    }
    if (v.byte_count() != expected) std::abort();
    // Touch every byte, so that the sanitizer sees the whole allocation used.
    unsigned char sum = 0;
    for (std::uint64_t i = 0; i < v.byte_count(); ++i) {
      sum = static_cast<unsigned char>(sum + static_cast<unsigned char>(v.bytes()[i]));
    }
    static volatile unsigned char sink;
    sink = sum;
  } catch (const Error& e) {
    if (e.code() != ErrorCode::bad_input && e.code() != ErrorCode::too_large) std::abort();
    if (e.context() != source.context() || e.problem().empty()) std::abort();
  }
  return 0;
}

}  // namespace saddle::fuzz

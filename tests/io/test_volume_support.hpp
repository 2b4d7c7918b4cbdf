// Helpers shared by the volume reader tests: fixture paths, the "ramp" fixture values (mirrored
// from tests/data/volumes/make_fixtures.py), checksums, and an assertion that a read fails with
// one saddle::Error whose code, context and problem are the expected ones.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "saddle/error.hpp"
#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::test {

inline std::string volume_fixture(std::string_view relative) {
  return std::string(SADDLE_TEST_DATA) + "/volumes/" + std::string(relative);
}

inline std::string shared_volume(std::string_view relative) {
  return std::string(SADDLE_TEST_DATA) + "/real/" + std::string(relative);
}

// Sample i of the 3 x 2 x 2 ramp fixtures, per type (make_fixtures.py: ramp()).
inline double ramp_value(ScalarType type, int i) {
  switch (type) {
    case ScalarType::u8: return i * 20;
    case ScalarType::i8: return i * 10 - 60;
    case ScalarType::u16: return i * 5000;
    case ScalarType::i16: return i * 1000 - 5000;
    case ScalarType::u32: return i * 300000000.0;
    case ScalarType::i32: return i * 100000000.0 - 500000000.0;
    case ScalarType::f32: return (i - 5) * 0.25;
    case ScalarType::f64: return (i - 5) * 0.125;
  }
  return 0;
}

inline ::testing::AssertionResult is_ramp(const Volume& v, ScalarType type) {
  if (v.dims() != Index3{3, 2, 2}) {
    return ::testing::AssertionFailure() << "dims " << v.dims()[0] << " " << v.dims()[1] << " " << v.dims()[2];
  }
  if (v.type() != type) {
    return ::testing::AssertionFailure() << "type " << scalar_name(v.type()) << ", expected " << scalar_name(type);
  }
  for (int i = 0; i < 12; ++i) {
    if (v.value(static_cast<std::uint64_t>(i)) != ramp_value(type, i)) {
      return ::testing::AssertionFailure() << "sample " << i << " is " << v.value(static_cast<std::uint64_t>(i))
                                           << ", expected " << ramp_value(type, i);
    }
  }
  return ::testing::AssertionSuccess();
}

// 64-bit FNV-1a of the samples' bytes in host order (little-endian on the test machines).
inline std::uint64_t fnv1a(const Volume& v) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const auto* p = reinterpret_cast<const unsigned char*>(v.bytes());
  for (std::uint64_t i = 0; i < v.byte_count(); ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

// Sum of all samples as doubles, accumulated in memory order (as real_checksums.py does).
inline double sample_sum(const Volume& v) {
  double s = 0;
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) s += v.value(i);
  return s;
}

// Reading `path` must throw one saddle::Error with `code`, whose context is `context` and whose
// problem contains every phrase.
inline ::testing::AssertionResult read_fails_naming(const std::string& path, const std::string& context,
                                                    ErrorCode code, const std::vector<std::string_view>& phrases,
                                                    const VolumeLayout& layout = {}) {
  try {
    read_volume(path, layout);
  } catch (const Error& e) {
    if (e.code() != code) {
      return ::testing::AssertionFailure() << "code " << static_cast<int>(e.code()) << ", expected "
                                           << static_cast<int>(code) << ": " << e.what();
    }
    if (e.context() != context) return ::testing::AssertionFailure() << "context is '" << e.context() << "'";
    for (std::string_view p : phrases) {
      if (e.problem().find(p) == std::string::npos) {
        return ::testing::AssertionFailure() << "problem '" << e.problem() << "' does not mention '" << p << "'";
      }
    }
    return ::testing::AssertionSuccess() << e.what();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw a non-saddle exception: " << e.what();
  }
  return ::testing::AssertionFailure() << "read succeeded";
}

// The same, with the path as the context.
inline ::testing::AssertionResult read_fails(const std::string& path, ErrorCode code,
                                             const std::vector<std::string_view>& phrases,
                                             const VolumeLayout& layout = {}) {
  return read_fails_naming(path, path, code, phrases, layout);
}

struct BadFixture {
  const char* file;
  ErrorCode code;
  std::vector<std::string_view> phrases;
};

}  // namespace saddle::test

// Volume::data<T>() checks T against the stored sample type in builds without NDEBUG.
//
// The check lives in an inline header function, so this file turns it on for itself whatever
// the build type: the calls below are compiled (and inlined) here with the check, and run in
// Release builds too. The library's own calls follow the library's build type.
#ifdef NDEBUG
#undef NDEBUG
#endif

#include <cstdint>
#include <type_traits>

#include <gtest/gtest.h>

#include "saddle/volume.hpp"

namespace saddle {
namespace {

static_assert(scalar_type_of<std::uint8_t>() == ScalarType::u8);
static_assert(scalar_type_of<std::int16_t>() == ScalarType::i16);
static_assert(scalar_type_of<const float>() == ScalarType::f32);
static_assert(scalar_type_of<double>() == ScalarType::f64);

TEST(VolumeAccess, MatchingTypeReadsTheSamples) {
  Volume v({2, 2, 2}, ScalarType::u16);
  v.set_value(5, 1234.0);
  EXPECT_EQ(v.data<std::uint16_t>()[5], 1234);
  const Volume& c = v;
  EXPECT_EQ(c.data<std::uint16_t>()[5], 1234);
}

TEST(VolumeAccessDeathTest, WrongTypeAbortsNamingBothTypes) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  Volume v({2, 2, 2}, ScalarType::u8);
  EXPECT_DEATH(v.data<float>(), R"(Volume::data<float32>\(\) called on a volume of uint8 samples)");
  const Volume& c = v;
  EXPECT_DEATH(c.data<std::int8_t>(), R"(Volume::data<int8>\(\) called on a volume of uint8 samples)");
  Volume f({2, 2, 2}, ScalarType::f32);
  EXPECT_DEATH(f.data<double>(), R"(Volume::data<float64>\(\) called on a volume of float32 samples)");
}

}  // namespace
}  // namespace saddle

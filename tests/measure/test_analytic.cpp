// Measures of extracted surfaces against analytic values, and known genera.
#include <gtest/gtest.h>

#include <cmath>

#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "saddle/measure.hpp"

namespace saddle {
namespace {

using testing::make_volume;

constexpr std::int64_t kN = 128;
constexpr double kC = 0.5 * (kN - 1);

// Positive inside a torus around the z axis through the centre (tube radius r, ring R), or
// inside the union of two such tori `offset` apart along x.
double torus_field(double x, double y, double z, double ring, double tube) {
  const double q = std::sqrt(x * x + y * y) - ring;
  return tube - std::sqrt(q * q + z * z);
}
Volume tori(double ring, double tube, double offset) {
  return make_volume({kN, kN, kN}, ScalarType::f32, [&](auto i, auto j, auto k) {
    const double x = static_cast<double>(i) - kC, y = static_cast<double>(j) - kC, z = static_cast<double>(k) - kC;
    if (offset == 0.0) return torus_field(x, y, z, ring, tube);
    return std::max(torus_field(x - offset / 2, y, z, ring, tube), torus_field(x + offset / 2, y, z, ring, tube));
  });
}

ComponentMeasures only_component(const Mesh& m) {
  const MeshMeasures mm = measure_mesh(m);
  EXPECT_EQ(mm.components.size(), 1u);
  return mm.components.at(0);
}

TEST(MeasureAnalytic, SphereAreaAndVolumeWithinHalfAPercentAt128) {
  const double r = 50.0;
  const ComponentMeasures c = only_component(extract(testing::sphere(kN, r), 0.0));
  const double area = 4.0 * M_PI * r * r, volume = 4.0 / 3.0 * M_PI * r * r * r;
  ASSERT_TRUE(c.volume);
  std::printf("sphere r=%g: area %.6g (%.4f%%), volume %.6g (%.4f%%)\n", r, c.area, 100 * (c.area / area - 1),
              *c.volume, 100 * (*c.volume / volume - 1));
  EXPECT_NEAR(c.area, area, 0.005 * area);
  EXPECT_NEAR(*c.volume, volume, 0.005 * volume);
  EXPECT_EQ(c.genus, 0);
  EXPECT_EQ(c.euler, 2);
}

TEST(MeasureAnalytic, TorusAreaAndVolumeWithinHalfAPercentAndGenusOne) {
  const double ring = 38.0, tube = 16.0;
  const ComponentMeasures c = only_component(extract(tori(ring, tube, 0.0), 0.0));
  const double area = 4.0 * M_PI * M_PI * ring * tube, volume = 2.0 * M_PI * M_PI * ring * tube * tube;
  ASSERT_TRUE(c.volume);
  std::printf("torus R=%g r=%g: area %.6g (%.4f%%), volume %.6g (%.4f%%)\n", ring, tube, c.area,
              100 * (c.area / area - 1), *c.volume, 100 * (*c.volume / volume - 1));
  EXPECT_NEAR(c.area, area, 0.005 * area);
  EXPECT_NEAR(*c.volume, volume, 0.005 * volume);
  EXPECT_EQ(c.genus, 1);
  EXPECT_EQ(c.euler, 0);
}

TEST(MeasureAnalytic, TwoMergedToriAreADoubleTorus) {
  const ComponentMeasures c = only_component(extract(tori(22.0, 8.0, 44.0), 0.0));
  EXPECT_TRUE(c.closed);
  EXPECT_EQ(c.genus, 2);
  EXPECT_EQ(c.euler, -2);
}

}  // namespace
}  // namespace saddle

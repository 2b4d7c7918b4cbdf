// Extraction from a VolumeView reads the samples in place, through any strides: every method,
// with normals and values, for any thread count or slab partition, and through the Extractor,
// gives byte for byte the mesh of a contiguous copy of the same samples.
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/dispatch.hpp"
#include "extract/pipeline.hpp"
#include "extract/strided.hpp"
#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

template <class Array>
bool same_bytes(const Array& a, const Array& b) {
  return a.size() == b.size() && (a.size() == 0 || std::memcmp(a.data(), b.data(), a.size() * sizeof(*a.data())) == 0);
}

void expect_identical(const Mesh& a, const Mesh& b, const std::string& what) {
  ASSERT_GT(a.triangle_count(), 0u) << what << ": a weak test";
  EXPECT_TRUE(same_bytes(a.positions, b.positions)) << what << ": positions";
  EXPECT_TRUE(same_bytes(a.triangles, b.triangles)) << what << ": triangles";
  EXPECT_TRUE(same_bytes(a.normals, b.normals)) << what << ": normals";
  EXPECT_TRUE(same_bytes(a.values, b.values)) << what << ": values";
}

// Non-cubic, so that a mixed-up axis changes the mesh; the hash term makes ambiguous faces
// and interiors (saddle's decisions read the corner values).
Volume wavy(ScalarType type) {
  Volume v = testing::make_volume({19, 13, 23}, type, [](auto x, auto y, auto z) {
    const double X = double(x), Y = double(y), Z = double(z);
    const auto h = static_cast<std::uint32_t>(x * 73856093u ^ y * 19349663u ^ z * 83492791u) % 1000u;
    return 40.0 * (std::sin(0.9 * X) * std::cos(0.7 * Y) + std::sin(0.8 * Z + 0.3 * X)) + 0.03 * double(h);
  });
  v.set_spacing({0.5, 1.25, 2.0});
  v.set_origin({-3.0, 7.0, 1.5});
  v.set_direction({0, 1, 0, 1, 0, 0, 0, 0, -1});  // a mirroring permutation
  return v;
}

TEST(VolumeViews, StridedViewsGiveTheContiguousMeshForEveryMethodAndThreadCount) {
  for (ScalarType type : {ScalarType::f32, ScalarType::i16, ScalarType::f64}) {
    const Volume volume = wavy(type);
    for (const testing::Layout& layout : testing::strided_layouts()) {
      const testing::StridedCopy copy(volume, layout);
      ASSERT_FALSE(copy.view().contiguous()) << layout.name;
      for (Method method : {Method::mc, Method::greedy, Method::saddle}) {
        ExtractOptions options;
        options.method = method;
        options.normals = true;
        options.values = true;
        const std::string what = layout.name + " " + std::string(scalar_name(type)) + " " +
                                 std::string(method_name(method));
        const Mesh expected = extract(volume, 0.0, options);
        for (int threads : {1, 2}) {
          options.threads = threads;
          expect_identical(extract(copy.view(), 0.0, options), expected, what + " threads " + std::to_string(threads));
        }
        expect_identical(pipeline::run(copy.view(), 0.0, options, nullptr, nullptr, pipeline::Partition{7}), expected,
                         what + " 7 slabs");
      }
    }
  }
}

TEST(VolumeViews, ExtractorOnAViewGivesTheExtractorMeshOfTheCopy) {
  const Volume volume = wavy(ScalarType::f32);
  const Extractor reference(volume);
  for (const testing::Layout& layout : testing::strided_layouts()) {
    const testing::StridedCopy copy(volume, layout);
    const Extractor ex(copy.view(), 2);
    for (double iso : {-20.0, 0.0, 35.0}) {
      ExtractOptions options;
      options.normals = true;
      options.values = true;
      ExtractStats a, b;
      expect_identical(ex.extract(iso, options, &a), reference.extract(iso, options, &b), layout.name);
      EXPECT_EQ(a.visited_bricks, b.visited_bricks) << layout.name << ": the octree saw other samples";
    }
  }
}

// Contiguous rows are coloured by SSE2 compares in the samples' own type, strided rows by the
// scalar threshold test (pipeline.cpp, BlackBits and BlackTest). For every sample type, with
// samples at both ends of the type's range and thresholds on, between and beyond them, a
// contiguous volume gives the bytes of the same samples read every second element along x:
// rows of 71 samples (whole 16-sample groups and a tail in two words), 40 (a short span with a
// tail), 16 (one group) and 9 (fewer than a group).
TEST(VolumeViews, ContiguousRowsColourAsStridedRowsForEverySampleTypeAndThreshold) {
  const testing::Layout every_second_x{"every_second_x", {0, 1, 2}, {2, 1, 1}, {false, false, false}};
  for (ScalarType type : {ScalarType::u8, ScalarType::i8, ScalarType::u16, ScalarType::i16, ScalarType::u32,
                          ScalarType::i32, ScalarType::f32, ScalarType::f64}) {
    dispatch_scalar(type, [&](auto tag) {
      using T = typename decltype(tag)::type;
      const bool integral = std::is_integral_v<T>;
      const double lo = integral ? static_cast<double>(std::numeric_limits<T>::lowest()) : -1000.0;
      const double hi = integral ? static_cast<double>(std::numeric_limits<T>::max()) : 1000.0;
      const double mid = std::floor(0.5 * lo + 0.5 * hi);
      const double samples[] = {lo, lo + 1, mid, mid + 1, hi - 1, hi, std::floor(lo + 0.3 * (hi - lo))};
      int nonempty = 0;
      for (const Index3 dims : {Index3{71, 9, 6}, Index3{40, 7, 5}, Index3{16, 5, 4}, Index3{9, 6, 5}}) {
        const Volume volume = testing::make_volume(dims, type, [&](auto x, auto y, auto z) {
          const auto h = static_cast<std::uint32_t>(x * 73856093u ^ y * 19349663u ^ z * 83492791u);
          return samples[(h >> 3) % 7];
        });
        const testing::StridedCopy copy(volume, every_second_x);
        ASSERT_NE(copy.view().strides[0], 1);
        for (const double iso : {-1e300, lo - 1, lo, lo + 0.5, lo + 1, mid, mid + 0.5, mid + 1, hi - 1, hi - 0.5, hi,
                                 hi + 1, 1e300}) {
          ExtractOptions options;
          options.normals = true;
          const Mesh a = extract(volume, iso, options), b = extract(copy.view(), iso, options);
          const std::string what = std::string(scalar_name(type)) + " " + std::to_string(dims[0]) + " wide at " +
                                   std::to_string(iso);
          EXPECT_EQ(a.triangle_count(), b.triangle_count()) << what;
          EXPECT_TRUE(same_bytes(a.positions, b.positions)) << what << ": positions";
          EXPECT_TRUE(same_bytes(a.triangles, b.triangles)) << what << ": triangles";
          EXPECT_TRUE(same_bytes(a.normals, b.normals)) << what << ": normals";
          // Below the range every sample is black, above it none is: no surface either way.
          if (iso < lo || iso > hi) {
            EXPECT_EQ(a.triangle_count(), 0u) << what;
          }
          nonempty += a.triangle_count() > 0;
        }
      }
      // Every threshold from lo + 0.5 to hi - 0.5 (and lo + 1 .. hi: integers) meets a surface.
      EXPECT_GE(nonempty, 4 * 7) << scalar_name(type);
    });
  }
}

TEST(VolumeViews, ViewOfAVolumeIsContiguousAndCarriesItsFrame) {
  const Volume volume = wavy(ScalarType::f32);
  const VolumeView view = volume.view();
  EXPECT_TRUE(view.contiguous());
  EXPECT_EQ(view.strides, (std::array<std::int64_t, 3>{1, 19, 19 * 13}));
  EXPECT_EQ(view.data, volume.bytes());
  EXPECT_EQ(view.spacing, volume.spacing());
  EXPECT_EQ(view.origin, volume.origin());
  EXPECT_EQ(view.direction, volume.direction());
  EXPECT_EQ(view.value(3, 4, 5), volume.value(3, 4, 5));
}

// The README's example: a view over a std::vector<float>, no copy.
TEST(VolumeViews, ViewOverAStdVectorExtractsLikeAVolumeWithTheSameSamples) {
  const std::int64_t nx = 32, ny = 24, nz = 16;
  std::vector<float> samples(static_cast<std::size_t>(nx * ny * nz));
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i)
        samples[static_cast<std::size_t>(i + nx * (j + ny * k))] =
            static_cast<float>(9.0 - std::hypot(double(i) - 15.5, double(j) - 11.5, double(k) - 7.5));
  saddle::VolumeView view = saddle::VolumeView::contiguous(samples.data(), {nx, ny, nz});
  view.spacing = {0.5, 0.5, 1.0};
  const saddle::Mesh mesh = saddle::extract(view, 0.0);

  Volume volume({nx, ny, nz}, ScalarType::f32);
  std::memcpy(volume.bytes(), samples.data(), samples.size() * sizeof(float));
  volume.set_spacing({0.5, 0.5, 1.0});
  expect_identical(mesh, extract(volume, 0.0), "std::vector");
  EXPECT_EQ(view.data, reinterpret_cast<const std::byte*>(samples.data()));
}

// The README's second example: a C-order array a[z][y][x] read backwards along y.
TEST(VolumeViews, NegativeYStrideReadsTheArrayBackwardsAlongY) {
  static float a[16][24][32];
  Volume reversed({32, 24, 16}, ScalarType::f32);
  for (std::int64_t k = 0; k < 16; ++k)
    for (std::int64_t j = 0; j < 24; ++j)
      for (std::int64_t i = 0; i < 32; ++i) {
        const auto v = static_cast<float>(std::sin(0.4 * double(i)) + std::cos(0.3 * double(j * k)) + 0.01 * double(j));
        a[k][j][i] = v;
        reversed.data<float>()[reversed.linear_index(i, 23 - j, k)] = v;
      }
  const saddle::VolumeView flipped = saddle::VolumeView::strided(&a[0][23][0], {32, 24, 16}, {1, -32, 32 * 24});
  expect_identical(extract(flipped, 0.2), extract(reversed, 0.2), "README flipped");
}

TEST(VolumeViews, ExtractorKeepsItsOwnerAliveAndLetsGoWhenDestroyed) {
  auto samples = std::make_shared<std::vector<float>>(16 * 16 * 16);
  for (std::size_t n = 0; n < samples->size(); ++n) (*samples)[n] = static_cast<float>(n % 7) - 3.0f;
  const VolumeView view = VolumeView::contiguous(samples->data(), {16, 16, 16});
  const std::weak_ptr<std::vector<float>> watch = samples;
  auto ex = std::make_unique<Extractor>(view, 1, std::move(samples));
  EXPECT_FALSE(watch.expired());
  const Mesh mesh = ex->extract(0.5);  // reads the samples only the Extractor still owns
  EXPECT_GT(mesh.triangle_count(), 0u);
  EXPECT_EQ(ex->volume().data, view.data);
  ex.reset();
  EXPECT_TRUE(watch.expired());
}

TEST(VolumeViews, InvalidViewsAreRefusedBeforeAnyWork) {
  std::vector<float> samples(4 * 4 * 4, 1.0f);
  const VolumeView good = VolumeView::contiguous(samples.data(), {4, 4, 4});
  VolumeView zero = good;
  zero.strides[1] = 0;
  try {
    extract(zero, 0.5);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), "volume");
    EXPECT_EQ(e.problem(), "the stride of axis y is 0; every stride must be non-zero (a broadcast axis repeats one sample)");
  }
  VolumeView thin = good;
  thin.dims[2] = 1;
  try {
    Extractor ex(thin);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.problem(), "the volume has 4 x 4 x 1 samples; extraction needs at least 2 along each axis");
  }
}

}  // namespace
}  // namespace saddle

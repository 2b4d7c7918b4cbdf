// extract_array_order (saddle/extract.hpp): extract()'s mesh in (k, j, i) columns with
// scikit-image's winding, normals and values, written in that layout; the values checked
// against their definition, computed here the slow way (per triangle, from its cell).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "extract/volumes.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle {
namespace {

// Non-cubic, with a hash term that makes ambiguous faces and interiors; the surface reaches the
// box faces, so edges on the grid's border are met.
Volume wavy(ScalarType type, Index3 dims = {19, 13, 23}) {
  return testing::make_volume(dims, type, [](auto x, auto y, auto z) {
    const double X = double(x), Y = double(y), Z = double(z);
    const auto h = static_cast<std::uint32_t>(x * 73856093u ^ y * 19349663u ^ z * 83492791u) % 1000u;
    return 60.0 + 40.0 * (std::sin(0.9 * X) * std::cos(0.7 * Y) + std::sin(0.8 * Z + 0.3 * X)) + 0.03 * double(h);
  });
}

// The cell a triangle of an index-frame mesh lies in: the floor of its centroid.
std::array<std::int64_t, 3> cell_of(const Mesh& index_mesh, const Triangle& t, const Index3& dims) {
  std::array<std::int64_t, 3> c{};
  for (std::size_t a = 0; a < 3; ++a) {
    const double centroid = (double(index_mesh.positions[t[0]][a]) + double(index_mesh.positions[t[1]][a]) +
                             double(index_mesh.positions[t[2]][a])) / 3.0;
    c[a] = std::clamp(static_cast<std::int64_t>(std::floor(centroid)), std::int64_t{0}, dims[a] - 2);
  }
  return c;
}

// scikit-image's spread of a cell: max(0, max(v - iso)) - min(0, min(v - iso)), v as float32.
float spread(const VolumeView& v, const std::array<std::int64_t, 3>& c, double iso) {
  double lo = 0.0, hi = 0.0;
  for (int n = 0; n < 8; ++n) {
    const double s = double(float(v.value(c[0] + (n & 1), c[1] + ((n >> 1) & 1), c[2] + (n >> 2)))) - iso;
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  return float(hi - lo);
}

// The expected array-order mesh, from extract() in the index frame: the kept triangles (mask
// at the cell's highest corner), the vertices they use in order, columns reversed, values by
// definition.
Mesh expected(const VolumeView& v, double iso, Method method, bool descent, const VolumeView* mask) {
  ExtractOptions o;
  o.method = method;
  o.normals = true;
  o.frame = Frame::index;
  const Mesh m = extract(v, iso, o);
  std::vector<std::uint32_t> renumber(m.vertex_count(), 0xFFFFFFFFu);
  std::vector<float> value(m.vertex_count(), 0.0f);
  Mesh out;
  for (const Triangle& t : m.triangles) {
    const auto c = cell_of(m, t, v.dims);
    if (mask && mask->value(c[0] + 1, c[1] + 1, c[2] + 1) == 0) continue;
    out.triangles.push_back(descent ? t : Triangle{t[0], t[2], t[1]});
    for (std::uint32_t x : t) {
      renumber[x] = 0;
      value[x] = std::max(value[x], spread(v, c, iso));
    }
  }
  std::uint32_t next = 0;
  for (std::size_t x = 0; x < m.vertex_count(); ++x) {
    if (renumber[x] != 0) continue;
    renumber[x] = next++;
    const Vec3f& p = m.positions[x];
    const Vec3f& n = m.normals[x];
    out.positions.push_back({p[2], p[1], p[0]});
    out.normals.push_back({n[2], n[1], n[0]});
    out.values.push_back(value[x]);
  }
  for (Triangle& t : out.triangles)
    for (std::uint32_t& x : t) x = renumber[x];
  return out;
}

void expect_equal(const Mesh& got, const Mesh& want, const std::string& what) {
  ASSERT_GT(want.triangle_count(), 0u) << what << ": a weak test";
  ASSERT_EQ(got.vertex_count(), want.vertex_count()) << what;
  ASSERT_EQ(got.triangle_count(), want.triangle_count()) << what;
  EXPECT_TRUE(got.positions == want.positions) << what << ": positions";
  EXPECT_TRUE(got.triangles == want.triangles) << what << ": triangles";
  EXPECT_TRUE(got.values == want.values) << what << ": values";
  ASSERT_EQ(got.normals.size(), want.normals.size()) << what;
  for (std::size_t i = 0; i < got.normals.size(); ++i)
    for (std::size_t a = 0; a < 3; ++a)
      ASSERT_NEAR(got.normals[i][a], want.normals[i][a], 1e-6f) << what << ": normal " << i;
}

TEST(ArrayOrder, IsTheExtractMeshInReversedColumnsWithScikitImageValuesForEveryMethodAndType) {
  for (ScalarType type : {ScalarType::u8, ScalarType::i16, ScalarType::f32, ScalarType::f64}) {
    const Volume vol = wavy(type);
    for (Method method : {Method::saddle, Method::greedy, Method::mc})
      for (bool descent : {true, false}) {
        ArrayOrderOptions o;
        o.method = method;
        o.descent = descent;
        const std::string what = std::string(scalar_name(type)) + " " + std::string(method_name(method)) +
                                 (descent ? " descent" : " ascent");
        expect_equal(extract_array_order(vol.view(), 60.5, o), expected(vol.view(), 60.5, method, descent, nullptr),
                     what);
      }
  }
}

// The normals are extract()'s index-frame normals (toward decreasing values), bit for bit, with
// their columns reversed, for both windings (the 'ascent' run is flipped and its normals
// negated back), on the grid's faces too, where the pass takes its general path.
TEST(ArrayOrder, NormalsAreExtractsIndexFrameNormalsBitForBitInReversedColumns) {
  for (ScalarType type : {ScalarType::u8, ScalarType::u32, ScalarType::f32, ScalarType::f64}) {
    const Volume vol = wavy(type);
    ExtractOptions e;
    e.normals = true;
    e.frame = Frame::index;
    const Mesh ref = extract(vol.view(), 60.5, e);
    for (bool descent : {true, false}) {
      ArrayOrderOptions o;
      o.descent = descent;
      const Mesh m = extract_array_order(vol.view(), 60.5, o);
      ASSERT_EQ(m.vertex_count(), ref.vertex_count());
      bool same = true;
      for (std::size_t v = 0; v < m.vertex_count(); ++v)
        for (std::size_t a = 0; a < 3; ++a) {
          const float want = ref.normals[v][2 - a];
          same = same && std::memcmp(&m.normals[v][a], &want, sizeof want) == 0 &&
                 m.positions[v][a] == ref.positions[v][2 - a];
        }
      EXPECT_TRUE(same) << scalar_name(type) << (descent ? " descent" : " ascent");
    }
  }
}

// The same where the normal has no length or its arithmetic overflows: a checkerboard has a
// zero central difference at every interior sample (normal_from's zero vector), and with
// samples of +-1.7e308 whose sign turns at z = 4 the differences across that layer and the
// one-sided ones on the faces are infinite (a NaN after the zero terms of the frame's product,
// a zero normal again), while finite squares overflow the length (signed zeros). 'descent' is
// extract()'s normals, 'ascent' the flipped extract()'s negated, bit for bit (so its zero
// vectors are -0).
TEST(ArrayOrder, NormalsWithoutLengthOrOverflowingAreExtractsBitForBit) {
  for (ScalarType type : {ScalarType::i16, ScalarType::f32, ScalarType::f64}) {
    const double a = type == ScalarType::f64 ? 1.7e308 : type == ScalarType::f32 ? 3e38 : 3000.0;
    const Volume vol = testing::make_volume({9, 8, 10}, type, [&](auto x, auto y, auto z) {
      const double sign = ((x + y + z) % 2 == 0) == (z < 4) ? 1.0 : -1.0;
      return sign * (z % 3 == 1 ? a : 0.5 * a);
    });
    for (bool descent : {true, false}) {
      ExtractOptions e;
      e.normals = true;
      e.frame = Frame::index;
      e.flip = !descent;
      const Mesh ref = extract(vol.view(), 0.0, e);
      ASSERT_GT(ref.vertex_count(), 500u) << scalar_name(type);
      bool zero = false;
      for (const Vec3f& n : ref.normals) zero = zero || (n[0] == 0.0f && n[1] == 0.0f && n[2] == 0.0f);
      EXPECT_TRUE(zero) << scalar_name(type) << ": no zero normal, a weak test";
      ArrayOrderOptions o;
      o.descent = descent;
      const Mesh m = extract_array_order(vol.view(), 0.0, o);
      ASSERT_EQ(m.vertex_count(), ref.vertex_count());
      std::size_t differ = 0;
      for (std::size_t v = 0; v < m.vertex_count(); ++v)
        for (std::size_t c = 0; c < 3; ++c) {
          const float want = descent ? ref.normals[v][2 - c] : -ref.normals[v][2 - c];
          differ += std::memcmp(&m.normals[v][c], &want, sizeof want) != 0 || m.positions[v][c] != ref.positions[v][2 - c];
        }
      EXPECT_EQ(differ, 0u) << scalar_name(type) << (descent ? " descent" : " ascent");
    }
  }
}

TEST(ArrayOrder, TheSameMeshForAnyThreadCount) {
  const Volume vol = testing::gyroid(40);
  ArrayOrderOptions o;
  o.threads = 1;
  const Mesh one = extract_array_order(vol.view(), 0.1, o);
  o.threads = 2;
  const Mesh two = extract_array_order(vol.view(), 0.1, o);
  EXPECT_TRUE(one.positions == two.positions && one.triangles == two.triangles && one.normals == two.normals &&
              one.values == two.values);
  EXPECT_GT(one.triangle_count(), 10000u);
}

// The writer takes each crossed cell's spread once and gives a vertex the largest of its four
// cells' (four cells at a time for float samples of x stride 1, one at a time otherwise, and
// from the samples again at the first layer a worker meshes): the values of views whose x
// stride is not 1 (transposed, reversed) and of one, two and three threads are their definition.
TEST(ArrayOrder, ValuesAreTheirDefinitionForEveryStrideAndThreadCount) {
  const Volume vol = wavy(ScalarType::f32, {21, 17, 25});
  const VolumeView v = vol.view();
  const auto* f = reinterpret_cast<const float*>(v.data);
  const Index3 d = v.dims;
  const std::int64_t sy = v.strides[1], sz = v.strides[2];
  const VolumeView views[] = {
      v,
      VolumeView::strided(f, {d[1], d[0], d[2]}, {sy, 1, sz}),                          // x and y swapped
      VolumeView::strided(f + (d[0] - 1), d, {-1, sy, sz}),                             // x reversed
      VolumeView::strided(f + (d[2] - 1) * sz, {d[0], d[1], d[2]}, {1, sy, -sz}),       // z reversed
  };
  const char* names[] = {"contiguous", "x and y swapped", "x reversed", "z reversed"};
  for (std::size_t n = 0; n < std::size(views); ++n)
    for (int threads : {1, 2, 3}) {
      ArrayOrderOptions o;
      o.threads = threads;
      expect_equal(extract_array_order(views[n], 60.5, o), expected(views[n], 60.5, Method::saddle, true, nullptr),
                   std::string(names[n]) + ", threads " + std::to_string(threads));
    }
}

TEST(ArrayOrder, NormalsPointTowardDecreasingValuesWhateverTheWinding) {
  const Volume ball = testing::sphere(24, 8.0);  // positive inside
  for (bool descent : {true, false}) {
    ArrayOrderOptions o;
    o.descent = descent;
    const Mesh m = extract_array_order(ball.view(), 0.0, o);
    ASSERT_GT(m.vertex_count(), 0u);
    double outward = 0.0, right_hand = 0.0;
    for (std::size_t v = 0; v < m.vertex_count(); ++v) {
      const Vec3f& p = m.positions[v];
      for (std::size_t a = 0; a < 3; ++a) outward += (double(p[a]) - 11.5) * m.normals[v][a];
    }
    for (const Triangle& t : m.triangles) {
      const Vec3f &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
      const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
      for (std::size_t k = 0; k < 3; ++k) right_hand += n[k] * (double(a[k]) - 11.5);
    }
    EXPECT_GT(outward, 0.0);  // values decrease outward
    // descent: right-hand normals toward increasing values (inward) in (k, j, i) columns.
    EXPECT_EQ(right_hand < 0.0, descent);
  }
}

TEST(ArrayOrder, AMaskKeepsTheCellsWhoseHighestCornerIsSetAndTheVerticesTheyUse) {
  const Volume vol = wavy(ScalarType::f32);
  Volume mask = testing::make_volume(vol.dims(), ScalarType::u8, [](auto x, auto y, auto z) {
    return (x >= 4 && x < 15 && y >= 3 && y < 11 && z >= 2 && z < 20 && !(x == 8 && y == 6 && z == 9)) ? 1.0 : 0.0;
  });
  const VolumeView mv = mask.view();
  for (bool descent : {true, false}) {
    ArrayOrderOptions o;
    o.mask = &mv;
    o.descent = descent;
    const Mesh got = extract_array_order(vol.view(), 60.5, o);
    expect_equal(got, expected(vol.view(), 60.5, Method::saddle, descent, &mv), descent ? "descent" : "ascent");
    EXPECT_LT(got.triangle_count(), extract(vol.view(), 60.5).triangle_count());
  }
  // An all-set mask changes nothing (its path reads each vertex's place from the pipeline's
  // carriers, the plain path from the vertex's position).
  Volume all = testing::make_volume(vol.dims(), ScalarType::u8, [](auto, auto, auto) { return 1.0; });
  const VolumeView av = all.view();
  ArrayOrderOptions o;
  const Mesh plain = extract_array_order(vol.view(), 60.5, o);
  o.mask = &av;
  const Mesh masked = extract_array_order(vol.view(), 60.5, o);
  EXPECT_TRUE(plain.positions == masked.positions && plain.triangles == masked.triangles &&
              plain.values == masked.values && plain.normals == masked.normals);
}

TEST(ArrayOrder, AnAxisLongerThanFloat32PlacesAreExactStillGetsEveryValueFromItsPlace) {
  // 2^15 + 3 samples along x: positions there are no longer exact enough to tell a vertex's
  // place, which the vertex writer knows (the edge or cell it makes the vertex on).
  const Volume vol = testing::make_volume({(1 << 15) + 3, 3, 2}, ScalarType::f32, [](auto x, auto y, auto z) {
    return std::sin(0.37 * double(x)) + 0.3 * double(y) - 0.2 * double(z);
  });
  expect_equal(extract_array_order(vol.view(), 0.05, {}), expected(vol.view(), 0.05, Method::saddle, true, nullptr),
               "long x axis");
}

TEST(ArrayOrder, ScaleMultipliesThePositionsInFloat32) {
  const Volume vol = wavy(ScalarType::f32);
  ArrayOrderOptions o;
  const Mesh one = extract_array_order(vol.view(), 60.5, o);
  o.scale = 3.0;
  const Mesh three = extract_array_order(vol.view(), 60.5, o);
  ASSERT_EQ(one.vertex_count(), three.vertex_count());
  for (std::size_t v = 0; v < one.vertex_count(); ++v)
    for (std::size_t a = 0; a < 3; ++a) ASSERT_EQ(three.positions[v][a], one.positions[v][a] * 3.0f);
  EXPECT_TRUE(one.values == three.values && one.normals == three.normals && one.triangles == three.triangles);
}

TEST(ArrayOrder, BadScalesAndMasksAreRefusedNamingThem) {
  const Volume vol = wavy(ScalarType::f32);
  ArrayOrderOptions o;
  o.scale = 0.0;
  try {
    (void)extract_array_order(vol.view(), 60.5, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_STREQ(e.what(), "scale: 0 is not a finite positive scale");
  }
  o.scale = 1.0;
  Volume small({4, 4, 4}, ScalarType::u8);
  const VolumeView sv = small.view();
  o.mask = &sv;
  try {
    (void)extract_array_order(vol.view(), 60.5, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_STREQ(e.what(), "mask: the mask has 4 x 4 x 4 samples and the volume 19 x 13 x 23");
  }
  Volume wide(vol.dims(), ScalarType::u16);
  const VolumeView wv = wide.view();
  o.mask = &wv;
  EXPECT_THROW((void)extract_array_order(vol.view(), 60.5, o), Error);
}

// The scan for NaN and infinite samples runs on the call's threads, in parts of z-layers, for
// volumes of 1 Mi samples and more: the error names the first such sample in index order however
// many threads found one.
TEST(ArrayOrder, TheFirstNonFiniteSampleIsNamedOnEveryThreadCount) {
  constexpr std::int64_t nx = 64, ny = 64, nz = 257;
  for (const ScalarType type : {ScalarType::f32, ScalarType::f64}) {
    Volume vol(Index3{nx, ny, nz}, type);
    const auto put = [&](std::int64_t i, std::int64_t j, std::int64_t k, double x) {
      const std::size_t at = static_cast<std::size_t>(i + nx * (j + ny * k));
      if (type == ScalarType::f32)
        vol.data<float>()[at] = static_cast<float>(x);
      else
        vol.data<double>()[at] = x;
    };
    for (std::int64_t k = 0; k < nz; ++k)
      for (std::int64_t j = 0; j < ny; ++j)
        for (std::int64_t i = 0; i < nx; ++i) put(i, j, k, double((i + j + k) % 7));
    put(3, 2, 233, std::nan(""));
    put(2, 1, 20, HUGE_VAL);
    put(63, 63, 250, -HUGE_VAL);
    for (const int threads : {1, 2, 3}) {
      ArrayOrderOptions o;
      o.threads = threads;
      try {
        (void)extract_array_order(vol.view(), 2.5, o);
        FAIL() << "no error on " << threads << " threads";
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::bad_input);
        EXPECT_NE(std::string(e.what()).find("sample 81986 at index (i=2, j=1, k=20) is infinite"), std::string::npos)
            << e.what();
      }
    }
  }
}

TEST(ArrayOrder, AStopRequestThrowsCancelled) {
  const Volume vol = testing::gyroid(40);
  ArrayOrderOptions o;
  o.progress = [](double) { return false; };
  try {
    (void)extract_array_order(vol.view(), 0.1, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::cancelled);
  }
}

}  // namespace
}  // namespace saddle

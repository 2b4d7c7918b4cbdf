// Meshes in world coordinates: for NRRD, MetaImage and NIfTI (qform and sform) files with a
// flip, a permutation and an oblique rotation, written here byte by byte from hand-chosen
// header values, the extracted mesh must equal origin + D · (spacing ∘ index) of the same
// volume's index-frame mesh, with D taken from this file's literals (never from the reader),
// normals turned by D, winding reversed exactly when det D < 0, and verify must accept the
// world-frame mesh with default options.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace fs = std::filesystem;
using namespace saddle;

namespace {

using Mat3 = std::array<double, 9>;  // row-major; columns are the index axes in world space

constexpr Index3 kDims{14, 12, 10};
constexpr Vec3d kSpacing{0.8, 1.1, 1.3};
constexpr Vec3d kOrigin{10.0, -20.0, 30.0};
constexpr Vec3d kCentre{6.3, 5.2, 4.6};  // index coordinates of the sphere's centre
constexpr double kRadius = 3.5;          // index units: the sphere is closed inside the grid

// The three orientations. kFlip mirrors (det -1); the others are proper rotations.
constexpr Mat3 kFlip{-1, 0, 0, 0, 1, 0, 0, 0, 1};
// x index axis -> world y, y -> world z, z -> world x (a cyclic permutation, det +1).
constexpr Mat3 kPermutation{0, 0, 1, 1, 0, 0, 0, 1, 0};
// The rotation of the unit quaternion (0.9, 0.3, -0.2, 0.25) / |.|.
constexpr Mat3 kOblique{0.7955112219451372,  -0.5685785536159601, -0.2094763092269327,
                        0.3291770573566085,  0.6957605985037407,  -0.6384039900249376,
                        0.5087281795511222,  0.4389027431421446,  0.7406483790523692};
constexpr double kObliqueQuaternion[3] = {0.2996257016633534, -0.19975046777556893, 0.24968808471946116};

double det(const Mat3& m) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}

Vec3d world_of(const Mat3& d, const Vec3d& index) {
  const Vec3d s{index[0] * kSpacing[0], index[1] * kSpacing[1], index[2] * kSpacing[2]};
  return {kOrigin[0] + d[0] * s[0] + d[1] * s[1] + d[2] * s[2], kOrigin[1] + d[3] * s[0] + d[4] * s[1] + d[5] * s[2],
          kOrigin[2] + d[6] * s[0] + d[7] * s[1] + d[8] * s[2]};
}

// F = r^2 - |index - centre|^2: black (>= 0) inside, so normals point outward.
std::vector<float> sphere_samples() {
  std::vector<float> f;
  for (std::int64_t k = 0; k < kDims[2]; ++k)
    for (std::int64_t j = 0; j < kDims[1]; ++j)
      for (std::int64_t i = 0; i < kDims[0]; ++i) {
        const double dx = static_cast<double>(i) - kCentre[0], dy = static_cast<double>(j) - kCentre[1],
                     dz = static_cast<double>(k) - kCentre[2];
        f.push_back(static_cast<float>(kRadius * kRadius - dx * dx - dy * dy - dz * dz));
      }
  return f;
}

Volume index_volume() {
  Volume v(kDims, ScalarType::f32);
  const std::vector<float> f = sphere_samples();
  std::memcpy(v.bytes(), f.data(), f.size() * sizeof(float));
  return v;
}

std::string sample_bytes() {
  const std::vector<float> f = sphere_samples();
  return std::string(reinterpret_cast<const char*>(f.data()), f.size() * sizeof(float));
}

std::string num(double x) { return fmt::format("{:.17g}", x); }

// Axis a's world step: column a of D times the spacing.
Vec3d axis_step(const Mat3& d, std::size_t a) {
  return {d[a] * kSpacing[a], d[3 + a] * kSpacing[a], d[6 + a] * kSpacing[a]};
}

std::string nrrd_file(const Mat3& d) {
  std::string h = "NRRD0004\ntype: float\ndimension: 3\nspace: left-posterior-superior\n";
  h += fmt::format("sizes: {} {} {}\nspace directions:", kDims[0], kDims[1], kDims[2]);
  for (std::size_t a = 0; a < 3; ++a) {
    const Vec3d v = axis_step(d, a);
    h += fmt::format(" ({},{},{})", num(v[0]), num(v[1]), num(v[2]));
  }
  h += fmt::format("\nspace origin: ({},{},{})\nendian: little\nencoding: raw\n\n", num(kOrigin[0]), num(kOrigin[1]),
                   num(kOrigin[2]));
  return h + sample_bytes();
}

std::string metaimage_file(const Mat3& d) {
  std::string h = "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n";
  h += fmt::format("DimSize = {} {} {}\nElementSpacing = {} {} {}\nOffset = {} {} {}\nTransformMatrix =", kDims[0],
                   kDims[1], kDims[2], num(kSpacing[0]), num(kSpacing[1]), num(kSpacing[2]), num(kOrigin[0]),
                   num(kOrigin[1]), num(kOrigin[2]));
  // Each consecutive triple is one index axis's direction (ITK's MetaImageIO).
  for (std::size_t a = 0; a < 3; ++a) h += fmt::format(" {} {} {}", num(d[a]), num(d[3 + a]), num(d[6 + a]));
  h += "\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n";
  return h + sample_bytes();
}

// VTK XML ImageData, ascii; Direction row-major as VTK writes it, each column scaled by
// `column_scale` and the spacing divided by it (the same world map).
std::string vti_file(const Mat3& d, double column_scale = 1.0) {
  std::string x = "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">\n";
  const std::string extent = fmt::format("0 {} 0 {} 0 {}", kDims[0] - 1, kDims[1] - 1, kDims[2] - 1);
  std::string direction;
  for (double v : d) {
    if (!direction.empty()) direction += ' ';
    direction += num(v * column_scale);
  }
  x += fmt::format("<ImageData WholeExtent=\"{}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\" Direction=\"{}\">\n", extent,
                   num(kOrigin[0]), num(kOrigin[1]), num(kOrigin[2]), num(kSpacing[0] / column_scale),
                   num(kSpacing[1] / column_scale), num(kSpacing[2] / column_scale), direction);
  x += fmt::format("<Piece Extent=\"{}\"><PointData Scalars=\"f\"><DataArray type=\"Float32\" Name=\"f\" "
                   "format=\"ascii\">\n", extent);
  for (float f : sphere_samples()) x += fmt::format("{:.9g} ", f);
  return x + "\n</DataArray></PointData></Piece></ImageData></VTKFile>\n";
}

// NIfTI-1 fields at their nifti1.h byte offsets, little-endian.
struct NiftiGeometry {
  short qform_code = 0, sform_code = 0;
  float qfac = 1.0f;
  std::array<float, 3> quaternion{0, 0, 0};  // b, c, d
  std::array<float, 12> srow{};              // srow_x, srow_y, srow_z
};

std::string nifti_file(const NiftiGeometry& g) {
  std::string b(352, '\0');
  auto put = [&](std::size_t at, auto v) { std::memcpy(&b[at], &v, sizeof v); };
  put(0, std::int32_t{348});
  const short dim[8] = {3, static_cast<short>(kDims[0]), static_cast<short>(kDims[1]), static_cast<short>(kDims[2]),
                        1, 1, 1, 1};
  for (std::size_t i = 0; i < 8; ++i) put(40 + 2 * i, dim[i]);
  put(70, short{16});  // DT_FLOAT32
  put(72, short{32});
  const float pixdim[8] = {g.qfac, static_cast<float>(kSpacing[0]), static_cast<float>(kSpacing[1]),
                           static_cast<float>(kSpacing[2]), 1, 1, 1, 1};
  for (std::size_t i = 0; i < 8; ++i) put(76 + 4 * i, pixdim[i]);
  put(108, 352.0f);
  put(252, g.qform_code);
  put(254, g.sform_code);
  for (std::size_t i = 0; i < 3; ++i) put(256 + 4 * i, g.quaternion[i]);
  for (std::size_t i = 0; i < 3; ++i) put(268 + 4 * i, static_cast<float>(kOrigin[i]));
  for (std::size_t i = 0; i < 12; ++i) put(280 + 4 * i, g.srow[i]);
  std::memcpy(&b[344], "n+1", 4);
  return b + sample_bytes();
}

NiftiGeometry sform(const Mat3& d) {
  NiftiGeometry g;
  g.sform_code = 2;
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t a = 0; a < 3; ++a) g.srow[4 * r + a] = static_cast<float>(d[3 * r + a] * kSpacing[a]);
    g.srow[4 * r + 3] = static_cast<float>(kOrigin[r]);
  }
  return g;
}

NiftiGeometry qform(std::array<float, 3> quaternion, float qfac) {
  NiftiGeometry g;
  g.qform_code = 1;
  g.quaternion = quaternion;
  g.qfac = qfac;
  return g;
}

double signed_volume(const Mesh& mesh) {
  double sum = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const auto& a = mesh.positions[t[0]];
    const auto& b = mesh.positions[t[1]];
    const auto& c = mesh.positions[t[2]];
    sum += (double{a[0]} * (double{b[1]} * c[2] - double{b[2]} * c[1]) -
            double{a[1]} * (double{b[0]} * c[2] - double{b[2]} * c[0]) +
            double{a[2]} * (double{b[0]} * c[1] - double{b[1]} * c[0])) /
           6.0;
  }
  return sum;
}

class WorldFrame : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("saddle_world_{}_{}", ::testing::UnitTest::GetInstance()->current_test_info()->name(),
                       static_cast<long>(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& bytes) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return p;
  }

  // Reads `file`, extracts it in the world frame with normals, and checks every vertex,
  // normal and triangle against the index-frame mesh of the same samples mapped by `d`.
  void expect_world_mesh(const fs::path& file, const Mat3& d, double tolerance) const {
    SCOPED_TRACE(file.filename().string());
    const Volume volume = read_volume(file);
    ExtractOptions options;
    options.normals = true;
    const Mesh mesh = extract(volume, 0.0, options);

    ExtractOptions index_options = options;
    index_options.frame = Frame::index;
    const Mesh reference = extract(index_volume(), 0.0, index_options);
    ASSERT_GT(reference.triangle_count(), 100u);
    ASSERT_EQ(mesh.vertex_count(), reference.vertex_count());
    ASSERT_EQ(mesh.triangle_count(), reference.triangle_count());

    for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
      const auto& r = reference.positions[v];
      const Vec3d expected = world_of(d, {r[0], r[1], r[2]});
      for (std::size_t a = 0; a < 3; ++a)
        ASSERT_NEAR(mesh.positions[v][a], expected[a], tolerance * (1.0 + std::abs(expected[a])))
            << "vertex " << v << " axis " << a;
      // A rotation or flip D turns the world gradient g/s into D (g/s).
      const auto& n = reference.normals[v];
      Vec3d w{n[0] / kSpacing[0], n[1] / kSpacing[1], n[2] / kSpacing[2]};
      w = {d[0] * w[0] + d[1] * w[1] + d[2] * w[2], d[3] * w[0] + d[4] * w[1] + d[5] * w[2],
           d[6] * w[0] + d[7] * w[1] + d[8] * w[2]};
      const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
      for (std::size_t a = 0; a < 3; ++a)
        ASSERT_NEAR(mesh.normals[v][a], w[a] / len, 1e-4) << "normal of vertex " << v << " axis " << a;
    }
    const bool mirrored = det(d) < 0;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
      const Triangle& r = reference.triangles[t];
      const Triangle expected = mirrored ? Triangle{r[0], r[2], r[1]} : r;
      ASSERT_EQ(mesh.triangles[t], expected) << "triangle " << t;
    }

    // The closed surface encloses the ellipsoid of semi-axes r * spacing, facing outward: its
    // signed volume (right-hand rule) is positive whatever the orientation of the grid, and
    // |det (D S)| = s0 s1 s2 times that of the index-frame mesh (a polyhedron inscribed in the
    // sphere, a few percent smaller than it).
    const double ellipsoid = 4.0 / 3.0 * M_PI * std::pow(kRadius, 3) * kSpacing[0] * kSpacing[1] * kSpacing[2];
    const double world_volume = signed_volume(mesh);
    EXPECT_NEAR(world_volume, signed_volume(reference) * kSpacing[0] * kSpacing[1] * kSpacing[2], 1e-4 * ellipsoid);
    EXPECT_GT(world_volume, 0.9 * ellipsoid);
    EXPECT_LT(world_volume, ellipsoid);

    // The bounding box is centred on the world image of the sphere's centre.
    const Vec3d centre = world_of(d, kCentre);
    for (std::size_t a = 0; a < 3; ++a) {
      float lo = mesh.positions[0][a], hi = lo;
      for (const auto& p : mesh.positions) lo = std::min(lo, p[a]), hi = std::max(hi, p[a]);
      EXPECT_NEAR(0.5 * (lo + hi), centre[a], 0.2) << "axis " << a;
    }

    const VerifyReport report = verify_mesh(volume, 0.0, mesh);
    EXPECT_TRUE(report.passed()) << report.text();
  }

  fs::path dir_;
};

TEST_F(WorldFrame, NrrdFlipPermutationAndObliqueRotation) {
  expect_world_mesh(write("flip.nrrd", nrrd_file(kFlip)), kFlip, 1e-6);
  expect_world_mesh(write("perm.nrrd", nrrd_file(kPermutation)), kPermutation, 1e-6);
  expect_world_mesh(write("oblique.nrrd", nrrd_file(kOblique)), kOblique, 1e-6);
}

TEST_F(WorldFrame, MetaImageFlipPermutationAndObliqueRotation) {
  expect_world_mesh(write("flip.mha", metaimage_file(kFlip)), kFlip, 1e-6);
  expect_world_mesh(write("perm.mha", metaimage_file(kPermutation)), kPermutation, 1e-6);
  expect_world_mesh(write("oblique.mha", metaimage_file(kOblique)), kOblique, 1e-6);
}

TEST_F(WorldFrame, VtiFlipPermutationAndObliqueRotation) {
  expect_world_mesh(write("flip.vti", vti_file(kFlip)), kFlip, 1e-6);
  expect_world_mesh(write("perm.vti", vti_file(kPermutation)), kPermutation, 1e-6);
  expect_world_mesh(write("oblique.vti", vti_file(kOblique)), kOblique, 1e-6);
  // Direction columns of length 2 with half the spacing: the same world map, stored as unit
  // columns and the full spacing.
  const Volume scaled = read_volume(write("scaled.vti", vti_file(kPermutation, 2.0)));
  EXPECT_EQ(scaled.direction(), kPermutation);
  for (std::size_t a = 0; a < 3; ++a) EXPECT_NEAR(scaled.spacing()[a], kSpacing[a], 1e-12);
}

TEST_F(WorldFrame, NiftiSformFlipPermutationAndObliqueRotation) {
  // The sform is stored in float32: compare at that precision.
  expect_world_mesh(write("flip.nii", nifti_file(sform(kFlip))), kFlip, 1e-5);
  expect_world_mesh(write("perm.nii", nifti_file(sform(kPermutation))), kPermutation, 1e-5);
  expect_world_mesh(write("oblique.nii", nifti_file(sform(kOblique))), kOblique, 1e-5);
}

TEST_F(WorldFrame, NiftiQformFlipPermutationAndObliqueRotation) {
  // x mirrored: a 180° turn about y (quaternion b, c, d = 0, 1, 0) times qfac = -1 (z flipped).
  expect_world_mesh(write("flip.nii", nifti_file(qform({0, 1, 0}, -1.0f))), kFlip, 1e-5);
  // 120° about (1, 1, 1): b = c = d = 1/2.
  expect_world_mesh(write("perm.nii", nifti_file(qform({0.5f, 0.5f, 0.5f}, 1.0f))), kPermutation, 1e-5);
  const std::array<float, 3> q{static_cast<float>(kObliqueQuaternion[0]), static_cast<float>(kObliqueQuaternion[1]),
                               static_cast<float>(kObliqueQuaternion[2])};
  expect_world_mesh(write("oblique.nii", nifti_file(qform(q, 1.0f))), kOblique, 1e-5);
}

TEST_F(WorldFrame, ShearedNrrdNormalsUseTheInverseTranspose) {
  // Axis y leans toward x (unit columns (1,0,0), (0.6,0.8,0), (0,0,1)): not orthogonal, so the
  // gradient turns by D^-T = [[1,0,0],[-0.75,1.25,0],[0,0,1]], not by D.
  constexpr Mat3 shear{1, 0.6, 0, 0, 0.8, 0, 0, 0, 1};
  constexpr Mat3 inverse_transpose{1, 0, 0, -0.75, 1.25, 0, 0, 0, 1};
  const Volume volume = read_volume(write("shear.nrrd", nrrd_file(shear)));
  ExtractOptions options;
  options.normals = true;
  const Mesh mesh = extract(volume, 0.0, options);
  options.frame = Frame::index;
  const Mesh reference = extract(index_volume(), 0.0, options);
  ASSERT_EQ(mesh.vertex_count(), reference.vertex_count());
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const auto& r = reference.positions[v];
    const Vec3d expected = world_of(shear, {r[0], r[1], r[2]});
    const auto& n = reference.normals[v];
    const Vec3d g{n[0] / kSpacing[0], n[1] / kSpacing[1], n[2] / kSpacing[2]};
    const Mat3& m = inverse_transpose;
    const Vec3d w{m[0] * g[0] + m[1] * g[1] + m[2] * g[2], m[3] * g[0] + m[4] * g[1] + m[5] * g[2],
                  m[6] * g[0] + m[7] * g[1] + m[8] * g[2]};
    const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    for (std::size_t a = 0; a < 3; ++a) {
      ASSERT_NEAR(mesh.positions[v][a], expected[a], 1e-5 * (1.0 + std::abs(expected[a])));
      ASSERT_NEAR(mesh.normals[v][a], w[a] / len, 1e-4);
    }
  }
  EXPECT_EQ(mesh.triangles, reference.triangles) << "det D > 0: winding kept";
  EXPECT_GT(signed_volume(mesh), 0.0);
  const VerifyReport report = verify_mesh(volume, 0.0, mesh);
  EXPECT_TRUE(report.passed()) << report.text();
}

TEST_F(WorldFrame, NiftiQfacMinusOneFlipsOnlyTheZAxis) {
  const Volume v = read_volume(write("qfac.nii", nifti_file(qform({0, 0, 0}, -1.0f))));
  EXPECT_EQ(v.direction(), (Mat3{1, 0, 0, 0, 1, 0, 0, 0, -1}));
}

TEST_F(WorldFrame, NiftiSformWinsOverQformAndGivesTheSpacing) {
  // Both set (the common case in scanner output): the sform is used, scale included, and
  // pixdim is only reported when it disagrees.
  NiftiGeometry g = sform(kFlip);
  for (float& x : g.srow) x *= 2.0f;
  g.srow[3] = static_cast<float>(kOrigin[0]);
  g.srow[7] = static_cast<float>(kOrigin[1]);
  g.srow[11] = static_cast<float>(kOrigin[2]);
  g.qform_code = 1;
  g.quaternion = {0.5f, 0.5f, 0.5f};
  VolumeInfo info;
  const Volume v = read_volume(write("both.nii", nifti_file(g)), {}, &info);
  EXPECT_EQ(v.direction(), kFlip);
  for (std::size_t a = 0; a < 3; ++a) EXPECT_NEAR(v.spacing()[a], 2.0 * kSpacing[a], 1e-6);
  EXPECT_NE(info.notes.find("the spacing is taken from the sform"), std::string::npos) << info.notes;
  EXPECT_EQ(info.space, "RAS (NIfTI sform, code 2: aligned)");
}

TEST_F(WorldFrame, IdentityDirectionGivesTheSameMeshInWorldAndAxisAlignedFrames) {
  Volume volume = index_volume();
  volume.set_spacing(kSpacing);
  volume.set_origin(kOrigin);
  ExtractOptions options;
  options.normals = true;
  const Mesh world = extract(volume, 0.0, options);
  options.frame = Frame::axis_aligned;
  const Mesh axis = extract(volume, 0.0, options);
  EXPECT_EQ(world.positions, axis.positions);
  EXPECT_EQ(world.normals, axis.normals);
  EXPECT_EQ(world.triangles, axis.triangles);
}

TEST_F(WorldFrame, ReadersNameTheirWorldSpace) {
  VolumeInfo info;
  read_volume(write("flip.nrrd", nrrd_file(kFlip)), {}, &info);
  EXPECT_EQ(info.space, "LPS (NRRD space left-posterior-superior)");
  read_volume(write("flip.mha", metaimage_file(kFlip)), {}, &info);
  EXPECT_EQ(info.space, "not named by the file (ITK writes MetaImage in LPS)");
  read_volume(write("q.nii", nifti_file(qform({0.5f, 0.5f, 0.5f}, 1.0f))), {}, &info);
  EXPECT_EQ(info.space, "RAS (NIfTI qform, code 1: scanner)");
  read_volume(write("none.nii", nifti_file(NiftiGeometry{})), {}, &info);
  EXPECT_EQ(info.space, "none (NIfTI qform_code and sform_code are 0: index coordinates times pixdim)");
}

TEST_F(WorldFrame, AxisAlignedAndIndexFramesIgnoreTheDirection) {
  const Volume volume = read_volume(write("oblique.nrrd", nrrd_file(kOblique)));
  ExtractOptions options;
  options.frame = Frame::axis_aligned;
  const Mesh axis = extract(volume, 0.0, options);
  options.frame = Frame::index;
  const Mesh index = extract(volume, 0.0, options);
  ASSERT_EQ(axis.vertex_count(), index.vertex_count());
  for (std::size_t v = 0; v < axis.vertex_count(); ++v)
    for (std::size_t a = 0; a < 3; ++a)
      ASSERT_FLOAT_EQ(axis.positions[v][a], static_cast<float>(kOrigin[a] + index.positions[v][a] * kSpacing[a]));
  EXPECT_EQ(axis.triangles, index.triangles);

  VerifyOptions verify;
  verify.frame = Frame::axis_aligned;
  EXPECT_TRUE(verify_mesh(volume, 0.0, axis, verify).passed());
  verify.frame = Frame::index;
  EXPECT_TRUE(verify_mesh(volume, 0.0, index, verify).passed());
  // The wrong frame is caught: an axis-aligned mesh read as world lies elsewhere.
  EXPECT_FALSE(verify_mesh(volume, 0.0, axis).passed());
}

TEST_F(WorldFrame, VerifyInTheAxisAlignedFrameRejectsAMirroredWorldMesh) {
  const Volume volume = read_volume(write("flip.nrrd", nrrd_file(kFlip)));
  const Mesh mesh = extract(volume, 0.0);
  EXPECT_TRUE(verify_mesh(volume, 0.0, mesh).passed());
  VerifyOptions axis;
  axis.frame = Frame::axis_aligned;
  EXPECT_FALSE(verify_mesh(volume, 0.0, mesh, axis).passed());
}

TEST_F(WorldFrame, WorldMeshIsTheSameForAnyThreadCount) {
  const Volume volume = read_volume(write("oblique.mha", metaimage_file(kOblique)));
  ExtractOptions options;
  options.normals = true;
  options.threads = 1;
  const Mesh one = extract(volume, 0.0, options);
  options.threads = 3;
  const Mesh three = extract(volume, 0.0, options);
  EXPECT_EQ(one.positions, three.positions);
  EXPECT_EQ(one.normals, three.normals);
  EXPECT_EQ(one.triangles, three.triangles);
}

// ---- singular direction matrices: refused, naming the file ---------------------------------

void expect_singular(const fs::path& file) {
  SCOPED_TRACE(file.filename().string());
  try {
    read_volume(file);
    ADD_FAILURE() << "accepted a singular direction matrix";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), file.string());
    EXPECT_NE(e.problem().find("the direction matrix is singular"), std::string::npos) << e.problem();
  }
}

TEST_F(WorldFrame, ColinearNrrdSpaceDirectionsAreRefused) {
  std::string f = nrrd_file(kFlip);
  const std::string from = f.substr(f.find("space directions:"), f.find('\n', f.find("space directions:")) -
                                                                      f.find("space directions:"));
  f.replace(f.find(from), from.size(), "space directions: (1,0,0) (2,0,0) (0,0,1)");
  expect_singular(write("colinear.nrrd", f));
}

TEST_F(WorldFrame, ColinearMetaImageTransformMatrixIsRefused) {
  expect_singular(write("colinear.mha", metaimage_file({1, 1, 0, 0, 0, 0, 0, 0, 1})));
}

TEST_F(WorldFrame, ColinearNiftiSformIsRefused) {
  // Every axis along world x: all three columns colinear.
  expect_singular(write("colinear.nii", nifti_file(sform({1, 1, 1, 0, 0, 0, 0, 0, 0}))));
  // Coplanar: z = x + y.
  expect_singular(write("coplanar.mha", metaimage_file({1, 0, std::sqrt(0.5), 0, 1, std::sqrt(0.5), 0, 0, 0})));
}

TEST(VolumeDirection, SetDirectionRefusesSingularAndNonFiniteMatrices) {
  Volume v;
  EXPECT_THROW(v.set_direction({1, 2, 0, 0, 0, 0, 0, 0, 1}), Error);
  EXPECT_THROW(v.set_direction({NAN, 0, 0, 0, 1, 0, 0, 0, 1}), Error);
  v.set_direction({0, 1, 0, 1, 0, 0, 0, 0, -1});
  EXPECT_EQ(v.direction(), (Mat3{0, 1, 0, 1, 0, 0, 0, 0, -1}));
}

TEST(VolumeDirection, FrameTransformRoundTripsAndMirrorsExactlyWhenDetIsNegative) {
  Volume v({3, 3, 3}, ScalarType::u8);
  v.set_spacing(kSpacing);
  v.set_origin(kOrigin);
  v.set_direction(kOblique);
  const FrameTransform world = frame_transform(v, Frame::world);
  EXPECT_FALSE(world.mirrored);
  const Vec3d p = world.to_frame({1.5, -2.0, 7.25});
  const Vec3d expected = world_of(kOblique, {1.5, -2.0, 7.25});
  const Vec3d back = world.to_index(p);
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(p[a], expected[a], 1e-12);
    EXPECT_NEAR(back[a], (Vec3d{1.5, -2.0, 7.25})[a], 1e-12);
  }
  v.set_direction(kFlip);
  EXPECT_TRUE(frame_transform(v, Frame::world).mirrored);
  EXPECT_FALSE(frame_transform(v, Frame::axis_aligned).mirrored);
  EXPECT_EQ(parse_frame("axis-aligned"), Frame::axis_aligned);
  EXPECT_EQ(frame_name(Frame::index), "index");
  EXPECT_EQ(parse_frame("lps"), std::nullopt);
}

}  // namespace

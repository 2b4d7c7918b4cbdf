// The DICOM reader: real files shipped by pydicom (values cross-checked with pydicom, see
// tests/data/dicom/expected_values.py), series written here with GDCM from a real volume
// (geometry and rescale checked exactly, the mesh in patient space), and one fixture per error.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageReader.h>
#include <gdcmImageWriter.h>
#include <gdcmSequenceOfItems.h>

#include "io/bytes_source.hpp"
#include "io/dicom_writer.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace fs = std::filesystem;
using namespace saddle;
using saddle::test::dicom_data;

namespace {

class DicomTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("saddle-dicom-{}-{}", ::testing::UnitTest::GetInstance()->current_test_info()->name(), ::getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

Volume head_volume() { return read_volume(std::string(SADDLE_TEST_DATA) + "/real/HeadMRVolume/HeadMRVolume.mhd"); }

// The problem of the Error that reading `path` throws (fails the test if none).
std::string read_error(const fs::path& path, const VolumeLayout& layout = {}, ErrorCode code = ErrorCode::bad_input) {
  try {
    read_volume(path, layout);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code);
    EXPECT_EQ(e.context(), path.string());
    return e.problem();
  }
  ADD_FAILURE() << "no error reading " << path;
  return {};
}

// An oblique orientation: rows along (cos a, sin a, 0), columns tipped by b out of the plane.
std::array<double, 6> oblique(double a, double b) {
  return {std::cos(a), std::sin(a), 0, -std::sin(a) * std::cos(b), std::cos(a) * std::cos(b), std::sin(b)};
}

// Copies a real file twice into `dir`, at z and z + 2 mm, so that a single image becomes a
// two-slice series; the pixel data (in whatever transfer syntax) is untouched.
void two_slices(const fs::path& src, const fs::path& dir, const std::array<double, 3>& p = {-83.9063, -91.2, 6.6406}) {
  fs::create_directories(dir);
  for (int k = 0; k < 2; ++k) {
    test::rewrite_dicom(src, dir / fmt::format("slice{}.dcm", k),
                        {{test::kTagPosition, gdcm::VR::DS, test::ds_list({p[0], p[1], p[2] + 2.0 * k})},
                         {test::kTagOrientation, gdcm::VR::DS, "1\\0\\0\\0\\1\\0"},
                         {test::kTagSopUid, gdcm::VR::UI, fmt::format("1.2.3.4.{}", k + 1)}});
  }
}

struct Expected {
  const char* file;
  double sum, min, max;
  std::array<double, 4> at;  // (frame, row, column) (0,0,0), (0,5,7), (last,9,9), (last,3,2)
};
// pydicom's stored values (tests/data/dicom/expected_values.py).
const Expected kMrSmall{"MR_small.dcm", 2125338, 127, 2145, {905, 847, 745, 538}};

void expect_slice(const Volume& v, std::int64_t k, const Expected& e, double intercept = 0) {
  double sum = 0, lo = 1e300, hi = -1e300;
  for (std::int64_t j = 0; j < v.dims()[1]; ++j) {
    for (std::int64_t i = 0; i < v.dims()[0]; ++i) {
      const double x = v.value(i, j, k) - intercept;
      sum += x;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  }
  EXPECT_EQ(sum, e.sum) << e.file;
  EXPECT_EQ(lo, e.min) << e.file;
  EXPECT_EQ(hi, e.max) << e.file;
  EXPECT_EQ(v.value(0, 0, k) - intercept, e.at[0]) << e.file;
  EXPECT_EQ(v.value(7, 5, k) - intercept, e.at[1]) << e.file;
  EXPECT_EQ(v.value(9, 9, k) - intercept, e.at[2]) << e.file;
  EXPECT_EQ(v.value(2, 3, k) - intercept, e.at[3]) << e.file;
}

}  // namespace

// ---- real files --------------------------------------------------------------------------------

TEST(DicomReal, RtDoseGridIsOneMultiFrameFileScaledToGray) {
  VolumeInfo info;
  const Volume v = read_volume(dicom_data("rtdose.dcm"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::dicom);
  EXPECT_EQ(v.dims(), (Index3{10, 10, 15}));
  EXPECT_EQ(v.type(), ScalarType::f32);  // DoseGridScaling 1e-6
  EXPECT_EQ(v.spacing(), (Vec3d{10, 10, 5}));  // PixelSpacing 10\10, GridFrameOffsetVector 0, 5, ... 70
  EXPECT_EQ(v.origin(), (Vec3d{189.43125, 199.43125, -761.87}));
  EXPECT_EQ(v.direction(), (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
  ASSERT_TRUE(info.dicom);
  EXPECT_TRUE(info.dicom->rescaled);
  EXPECT_EQ(info.dicom->slope_min, 1e-6);
  EXPECT_EQ(info.dicom->stored_type, "uint32");
  ASSERT_EQ(info.dicom->series.size(), 1u);
  EXPECT_EQ(info.dicom->series[0].uid, "1.2.777.777.77.7.7777.7777");
  EXPECT_EQ(info.dicom->series[0].modality, "RTDOSE");
  EXPECT_EQ(info.dicom->series[0].images, 15u);
  // pydicom: stored (frame 0, row 0, col 0) 1249000, (0, 5, 7) 986000, (14, 9, 9) 799000, (14, 3, 2) 1084000.
  EXPECT_EQ(v.value(0, 0, 0), static_cast<float>(1249000 * 1e-6));
  EXPECT_EQ(v.value(7, 5, 0), static_cast<float>(986000 * 1e-6));
  EXPECT_EQ(v.value(9, 9, 14), static_cast<float>(799000 * 1e-6));
  EXPECT_EQ(v.value(2, 3, 14), static_cast<float>(1084000 * 1e-6));
  double sum = 0;
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) sum += std::round(v.value(i) * 1e6);
  EXPECT_EQ(sum, 1519910000);
}

TEST(DicomReal, RtDoseInRleAndBigEndianEqualsImplicitLittleEndian) {
  const Volume implicit = read_volume(dicom_data("rtdose.dcm"));
  for (const char* name : {"rtdose_rle.dcm", "rtdose_expb.dcm"}) {
    VolumeInfo info;
    const Volume v = read_volume(dicom_data(name), {}, &info);
    ASSERT_EQ(v.byte_count(), implicit.byte_count()) << name;
    EXPECT_EQ(std::memcmp(v.bytes(), implicit.bytes(), v.byte_count()), 0) << name;
  }
  VolumeInfo info;
  read_volume(dicom_data("rtdose_rle.dcm"), {}, &info);
  EXPECT_EQ(info.encoding, "RLE Lossless");
}

TEST_F(DicomTest, EveryTransferSyntaxOfMrSmallDecodesToPydicomsValues) {
  struct Case {
    const char* file;
    const char* encoding;
  };
  // JPEG-LS: pydicom has no decoder here; the file is MR_small losslessly compressed, so its
  // values are MR_small's.
  for (const Case c : {Case{"MR_small.dcm", "Explicit VR Little Endian"},
                       Case{"MR_small_implicit.dcm", "Implicit VR Little Endian"},
                       Case{"MR_small_bigendian.dcm", "Explicit VR Big Endian"},
                       Case{"MR_small_RLE.dcm", "RLE Lossless"},
                       Case{"MR_small_jp2klossless.dcm", "JPEG 2000 Image Compression (Lossless Only)"},
                       Case{"MR_small_jpeg_ls_lossless.dcm", "JPEG-LS Lossless Image Compression"},
                       // 128 bytes of padding after the samples: allowed (DICOM pads elements).
                       Case{"MR_small_padded.dcm", "Explicit VR Little Endian"}}) {
    const fs::path dir = dir_ / c.file;
    two_slices(dicom_data(c.file), dir);
    VolumeInfo info;
    const Volume v = read_volume(dir, {}, &info);
    EXPECT_EQ(info.encoding, c.encoding);
    ASSERT_EQ(v.dims(), (Index3{64, 64, 2})) << c.file;
    EXPECT_EQ(v.type(), ScalarType::i16) << c.file;
    EXPECT_EQ(v.spacing()[0], 0.3125) << c.file;
    EXPECT_EQ(v.spacing()[1], 0.3125) << c.file;
    EXPECT_NEAR(v.spacing()[2], 2, 1e-12) << c.file;
    EXPECT_EQ(v.origin(), (Vec3d{-83.9063, -91.2, 6.6406})) << c.file;
    Expected e = kMrSmall;
    e.file = c.file;
    expect_slice(v, 0, e);
    expect_slice(v, 1, e);
  }
}

TEST_F(DicomTest, CtSmallIsRescaledToHounsfieldUnitsInInt16) {
  two_slices(dicom_data("CT_small.dcm"), dir_, {-158.135803, -179.035797, -75.699997});
  VolumeInfo info;
  const Volume v = read_volume(dir_, {}, &info);
  EXPECT_EQ(v.type(), ScalarType::i16);  // slope 1, intercept -1024, range fits
  ASSERT_TRUE(info.dicom);
  EXPECT_TRUE(info.dicom->rescaled);
  EXPECT_EQ(info.dicom->intercept_min, -1024);
  EXPECT_EQ(v.spacing()[0], 0.661468);
  expect_slice(v, 1, {"CT_small.dcm", 14826310, 128, 2191, {175, 186, 283, 158}}, -1024);
}

TEST_F(DicomTest, JpegTwoThousandLossyCtDecodesToPydicomsValues) {
  two_slices(dicom_data("693_J2KI.dcm"), dir_, {-122.5, -112.4, 47});
  const Volume v = read_volume(dir_);
  EXPECT_EQ(v.dims(), (Index3{512, 512, 2}));
  expect_slice(v, 0, {"693_J2KI.dcm", -2181784, -2971, 2836, {-2016, -2016, -2016, -2016}}, -1024);
}

TEST_F(DicomTest, SyntaxesGdcmEncodesHereDecodeLosslessly) {
  struct Case {
    gdcm::TransferSyntax::TSType ts;
    const char* encoding;
  };
  for (const Case c : {Case{gdcm::TransferSyntax::JPEGLosslessProcess14_1, "JPEG Lossless, Non-Hierarchical, First-Order Prediction (Process 14 [Selection Value 1])"},
                       Case{gdcm::TransferSyntax::JPEGLSLossless, "JPEG-LS Lossless Image Compression"},
                       Case{gdcm::TransferSyntax::JPEG2000Lossless, "JPEG 2000 Image Compression (Lossless Only)"},
                       Case{gdcm::TransferSyntax::RLELossless, "RLE Lossless"}}) {
    gdcm::ImageReader reader;
    reader.SetFileName(dicom_data("MR_small.dcm").c_str());
    ASSERT_TRUE(reader.Read());
    gdcm::ImageChangeTransferSyntax change;
    change.SetTransferSyntax(c.ts);
    change.SetInput(reader.GetImage());
    ASSERT_TRUE(change.Change()) << c.encoding;
    const fs::path encoded = dir_ / fmt::format("encoded{}.dcm", static_cast<int>(c.ts));
    gdcm::ImageWriter writer;
    writer.SetFile(reader.GetFile());
    writer.SetImage(change.GetOutput());
    writer.SetFileName(encoded.c_str());
    ASSERT_TRUE(writer.Write());
    const fs::path dir = dir_ / fmt::format("series{}", static_cast<int>(c.ts));
    two_slices(encoded, dir);
    VolumeInfo info;
    const Volume v = read_volume(dir, {}, &info);
    EXPECT_EQ(info.encoding, c.encoding);
    Expected e = kMrSmall;
    e.file = c.encoding;
    expect_slice(v, 0, e);
  }
}

// ---- series written from a real volume ------------------------------------------------------------

TEST_F(DicomTest, ShuffledSeriesIsOrderedByPositionAndLandsInPatientSpace) {
  const Volume head = head_volume();  // 48 x 62 x 42 uint8
  test::SeriesSpec spec;
  spec.orientation = oblique(0.5, 0.3);
  spec.pixel_spacing = {0.8, 0.6};  // between rows (y), between columns (x)
  spec.origin = {-100.5, 20.25, 33};
  spec.slice_spacing = 1.25;
  spec.intercept = "-1024";
  test::write_series(head, dir_, spec);
  VolumeInfo info;
  const Volume v = read_volume(dir_, {}, &info);
  ASSERT_EQ(v.dims(), head.dims());
  EXPECT_EQ(v.type(), ScalarType::i16);
  EXPECT_EQ(v.spacing()[0], 0.6);
  EXPECT_EQ(v.spacing()[1], 0.8);
  EXPECT_NEAR(v.spacing()[2], 1.25, 1e-12);  // from the positions; SliceThickness says 7
  for (int a = 0; a < 3; ++a) EXPECT_EQ(v.origin()[a], spec.origin[a]);
  const auto n = test::spec_normal(spec);
  const std::array<double, 9> expected{spec.orientation[0], spec.orientation[3], n[0], spec.orientation[1],
                                       spec.orientation[4], n[1], spec.orientation[2], spec.orientation[5], n[2]};
  for (std::size_t a = 0; a < 9; ++a) EXPECT_NEAR(v.direction()[a], expected[a], 1e-15) << a;
  for (std::uint64_t i = 0; i < v.sample_count(); ++i) {
    ASSERT_EQ(v.value(i), head.value(i) - 1024) << i;
  }
  EXPECT_EQ(info.files.size(), 42u);
  EXPECT_EQ(info.space, "LPS (DICOM patient coordinates)");

  // World-frame mesh = the expected affine applied to the index-frame mesh.
  ExtractOptions index_frame;
  index_frame.frame = Frame::index;
  const Mesh in_index = extract(v, 60 - 1024, index_frame);
  const Mesh in_world = extract(v, 60 - 1024);
  ASSERT_GT(in_index.positions.size(), 1000u);
  ASSERT_EQ(in_world.positions.size(), in_index.positions.size());
  const Vec3d s{0.6, 0.8, 1.25};
  double worst = 0;
  for (std::size_t p = 0; p < in_index.positions.size(); ++p) {
    const auto& q = in_index.positions[p];
    for (int r = 0; r < 3; ++r) {
      double w = spec.origin[static_cast<std::size_t>(r)];
      for (int c = 0; c < 3; ++c) {
        w += expected[static_cast<std::size_t>(3 * r + c)] * s[static_cast<std::size_t>(c)] * q[static_cast<std::size_t>(c)];
      }
      worst = std::max(worst, std::abs(w - in_world.positions[p][static_cast<std::size_t>(r)]));
    }
  }
  EXPECT_LT(worst, 1e-4);  // float positions, coordinates up to ~100 mm
}

TEST_F(DicomTest, AMissingSliceNamesTheFilesAroundTheGap) {
  test::SeriesSpec spec;
  spec.slice_spacing = 2;
  spec.skip = {20};
  spec.name = [](int k) { return fmt::format("slice{:02d}.dcm", k); };
  test::write_series(head_volume(), dir_, spec);
  EXPECT_EQ(read_error(dir_),
            "a slice is missing: slice19.dcm and slice21.dcm are 4 mm apart along the slice normal, 2 times the 2 "
            "mm between the other slices");
}

TEST_F(DicomTest, NonUniformSpacingNamesTheFiles) {
  test::SeriesSpec spec;
  spec.position = [](int k) { return std::array<double, 3>{0, 0, k < 10 ? k * 1.0 : k + 0.5}; };
  spec.name = [](int k) { return fmt::format("s{:02d}.dcm", k); };
  test::write_series(head_volume(), dir_, spec);
  EXPECT_EQ(read_error(dir_),
            "non-uniform slice spacing: s09.dcm and s10.dcm are 1.5 mm apart along the slice normal, the other "
            "slices 1 mm (tolerance 1% + 0.0001 mm)");
}

TEST_F(DicomTest, TwoSeriesInOneDirectoryReadTheLargestOrTheOneAsked) {
  const Volume head = head_volume();
  test::SeriesSpec a;
  a.uid = "1.2.3.100";
  a.description = "full";
  a.name = [](int k) { return fmt::format("a{:02d}.dcm", k); };
  test::write_series(head, dir_, a);
  test::SeriesSpec b = a;
  b.uid = "1.2.3.200";
  b.description = "part";
  b.name = [](int k) { return fmt::format("b{:02d}.dcm", k); };
  for (int k = 10; k < 42; ++k) b.skip.push_back(k);
  test::write_series(head, dir_, b);

  VolumeInfo info;
  const Volume largest = read_volume(dir_, {}, &info);
  EXPECT_EQ(largest.dims()[2], 42);
  ASSERT_TRUE(info.dicom);
  EXPECT_EQ(info.dicom->chosen_uid, "1.2.3.100");
  ASSERT_EQ(info.dicom->series.size(), 2u);
  EXPECT_EQ(info.dicom->series[1].uid, "1.2.3.200");
  EXPECT_EQ(info.dicom->series[1].images, 10u);
  EXPECT_EQ(info.dicom->series[1].description, "part");
  EXPECT_EQ(info.dicom->series[1].dims, (Index3{48, 62, 10}));
  EXPECT_NE(info.notes.find("2 series here; read the largest, 1.2.3.100 (CT, 42 images, 'full'); pick another "
                            "with --series UID"),
            std::string::npos)
      << info.notes;

  VolumeLayout layout;
  layout.dicom_series = "1.2.3.200";
  const Volume part = read_volume(dir_, layout, &info);
  EXPECT_EQ(part.dims()[2], 10);
  EXPECT_EQ(info.dicom->chosen_uid, "1.2.3.200");

  layout.dicom_series = "9.9";
  EXPECT_EQ(read_error(dir_, layout), "no series '9.9' here; the series are: 1.2.3.100, 1.2.3.200");
}

TEST_F(DicomTest, GantryTiltIsRefusedOrBuiltShearedOnRequest) {
  // Slices 1 mm apart along the normal (z), stepping 0.25 mm along y each: about 14 degrees.
  test::SeriesSpec spec;
  spec.position = [](int k) { return std::array<double, 3>{5, 0.25 * k, 1.0 * k}; };
  spec.name = [](int k) { return fmt::format("t{:02d}.dcm", k); };
  const Volume head = head_volume();
  test::write_series(head, dir_, spec);
  EXPECT_EQ(read_error(dir_),
            "gantry tilt: the slices from t00.dcm to t41.dcm step 0.25 mm sideways per 1 mm along the slice "
            "normal (14.0362 degrees)");
  VolumeLayout layout;
  layout.dicom_accept_tilt = true;
  VolumeInfo info;
  const Volume v = read_volume(dir_, layout, &info);
  ASSERT_TRUE(info.dicom);
  EXPECT_TRUE(info.dicom->tilted);
  const double len = std::sqrt(1 + 0.0625);
  EXPECT_NEAR(v.spacing()[2], len, 1e-12);
  EXPECT_NEAR(v.direction()[5], 0.25 / len, 1e-12);  // column k = step / |step|
  EXPECT_NEAR(v.direction()[8], 1 / len, 1e-12);
  // Every sample lies where its file says: world(i, j, k) = IPP_k + i * 1 * x + j * 1 * y.
  const FrameTransform world = frame_transform(v, Frame::world);
  for (int k : {0, 17, 41}) {
    const Vec3d p = world.to_frame({3, 4, static_cast<double>(k)});
    EXPECT_NEAR(p[0], 5 + 3, 1e-9);
    EXPECT_NEAR(p[1], 0.25 * k + 4, 1e-9);
    EXPECT_NEAR(p[2], k, 1e-9);
  }
}

TEST_F(DicomTest, MixedSizesOrientationsAndRepeatedPositionsAreRefusedNamingTheFiles) {
  const Volume head = head_volume();
  test::SeriesSpec spec;
  spec.name = [](int k) { return fmt::format("m{:02d}.dcm", k); };
  test::write_series(head, dir_ / "sizes", spec);
  test::rewrite_dicom(dicom_data("CT_small.dcm"), dir_ / "sizes" / "m05.dcm",
                      {{test::kTagSeriesUid, gdcm::VR::UI, spec.uid},
                       {test::kTagPosition, gdcm::VR::DS, "0\\0\\5"},
                       {test::kTagOrientation, gdcm::VR::DS, "1\\0\\0\\0\\1\\0"}});
  EXPECT_EQ(read_error(dir_ / "sizes"),
            "mixed image sizes in the series: m00.dcm is 48 x 62, m05.dcm is 128 x 128 (columns x rows)");

  test::write_series(head, dir_ / "orient", spec);
  test::rewrite_dicom(dir_ / "orient" / "m07.dcm", dir_ / "orient" / "m07.dcm",
                      {{test::kTagOrientation, gdcm::VR::DS, "0\\1\\0\\0\\0\\-1"}});
  EXPECT_EQ(read_error(dir_ / "orient"),
            "mixed orientations in the series: m00.dcm has ImageOrientationPatient 1\\0\\0\\0\\1\\0, m07.dcm has "
            "0\\1\\0\\0\\0\\-1");

  test::write_series(head, dir_ / "same", spec);
  test::rewrite_dicom(dir_ / "same" / "m08.dcm", dir_ / "same" / "m08.dcm",
                      {{test::kTagPosition, gdcm::VR::DS, "0\\0\\9"}});
  EXPECT_EQ(read_error(dir_ / "same"), "m08.dcm and m09.dcm lie at the same position along the slice normal (9 mm)");
}

TEST_F(DicomTest, RescaleTypeRule) {
  const Volume head = head_volume();
  const auto read_with = [&](const std::string& name, const std::string& slope, const std::string& intercept,
                             std::function<std::int16_t(double)> stored = {}) {
    test::SeriesSpec spec;
    spec.slope = slope;
    spec.intercept = intercept;
    if (stored) spec.stored = stored;
    test::write_series(head, dir_ / name, spec);
    return read_volume(dir_ / name);
  };
  const Volume identity = read_with("identity", "1", "0");
  EXPECT_EQ(identity.type(), ScalarType::i16);  // the stored type
  const Volume scaled = read_with("scaled", "0.5", "-3");
  EXPECT_EQ(scaled.type(), ScalarType::f32);
  EXPECT_EQ(scaled.value(1000), head.value(1000) * 0.5 - 3);
  const Volume fraction = read_with("fraction", "1", "0.5");
  EXPECT_EQ(fraction.type(), ScalarType::f32);
  // 32000 + 1000 leaves int16's range: float32, exact.
  const Volume wide = read_with("wide", "1", "1000", [](double v) { return static_cast<std::int16_t>(v * 100 + 7000); });
  EXPECT_EQ(wide.type(), ScalarType::f32);
  EXPECT_EQ(wide.value(1000), head.value(1000) * 100 + 8000);
}

TEST_F(DicomTest, EnhancedMultiFrameUsesPerFramePositions) {
  // rtdose.dcm with its GridFrameOffsetVector replaced by per-frame functional groups whose
  // positions run backwards: frame f lies at z0 + 5 * (14 - f).
  const double z0 = -761.87;
  test::rewrite_dicom(dicom_data("rtdose.dcm"), dir_ / "enhanced.dcm", {}, {gdcm::Tag(0x3004, 0x000c)},
                      [&](gdcm::DataSet& ds) {
                        gdcm::SmartPointer<gdcm::SequenceOfItems> frames = new gdcm::SequenceOfItems;
                        for (int f = 0; f < 15; ++f) {
                          gdcm::SmartPointer<gdcm::SequenceOfItems> plane = new gdcm::SequenceOfItems;
                          gdcm::Item position_item;
                          position_item.SetVLToUndefined();
                          test::set_field(position_item.GetNestedDataSet(),
                                          {test::kTagPosition, gdcm::VR::DS,
                                           test::ds_list({189.43125, 199.43125, z0 + 5.0 * (14 - f)})});
                          plane->AddItem(position_item);
                          gdcm::DataElement plane_de(gdcm::Tag(0x0020, 0x9113));
                          plane_de.SetVR(gdcm::VR::SQ);
                          plane_de.SetValue(*plane);
                          plane_de.SetVLToUndefined();
                          gdcm::Item frame_item;
                          frame_item.SetVLToUndefined();
                          frame_item.GetNestedDataSet().Insert(plane_de);
                          frames->AddItem(frame_item);
                        }
                        gdcm::DataElement de(gdcm::Tag(0x5200, 0x9230));
                        de.SetVR(gdcm::VR::SQ);
                        de.SetValue(*frames);
                        de.SetVLToUndefined();
                        ds.Insert(de);
                      });
  const Volume dose = read_volume(dicom_data("rtdose.dcm"));
  const Volume v = read_volume(dir_ / "enhanced.dcm");
  ASSERT_EQ(v.dims(), dose.dims());
  EXPECT_EQ(v.origin(), (Vec3d{189.43125, 199.43125, z0}));
  EXPECT_NEAR(v.spacing()[2], 5, 1e-12);
  for (std::int64_t k = 0; k < 15; ++k) EXPECT_EQ(v.value(3, 4, k), dose.value(3, 4, 14 - k)) << k;
}

// ---- errors ------------------------------------------------------------------------------------------

TEST(DicomErrors, OneImageIsNotAVolume) {
  EXPECT_EQ(read_error(dicom_data("CT_small.dcm")), "one image (CT_small.dcm): a volume needs at least 2 slices");
}

TEST(DicomErrors, AFileWithoutPixelDataHasNoImages) {
  EXPECT_EQ(read_error(dicom_data("rtplan.dcm")), "no images: the 1 DICOM file holds no pixel data (e.g. rtplan.dcm)");
}

TEST(DicomErrors, AFileThatMakesGdcmAssertIsAnErrorNotACrash) {
  // pydicom's DICOMDIR-nooffset makes GDCM 3.0.21 fail an assertion (abort) while reading it.
  EXPECT_EQ(read_error(dicom_data("DICOMDIR-nooffset")),
            "DICOMDIR-nooffset: GDCM crashed reading it (an assertion failed): the file is corrupt");
}

TEST(DicomErrors, MultiFrameWithoutPositionsIsRefused) {
  const fs::path out = fs::temp_directory_path() / fmt::format("saddle-dicom-noffsets-{}.dcm", ::getpid());
  test::rewrite_dicom(dicom_data("rtdose.dcm"), out, {}, {gdcm::Tag(0x3004, 0x000c)});
  EXPECT_EQ(read_error(out),
            fmt::format("{}: 15 frames and no per-frame positions (neither per-frame functional groups nor "
                        "GridFrameOffsetVector)",
                        out.filename().string()));
  fs::remove(out);
}

TEST_F(DicomTest, TruncatedPixelDataIsRefused) {
  // The truncated file as shipped (a rewrite would pad it), beside a good slice 2 mm above.
  fs::copy_file(dicom_data("MR_truncated.dcm"), dir_ / "slice0.dcm");
  test::rewrite_dicom(dicom_data("MR_small.dcm"), dir_ / "slice1.dcm",
                      {{test::kTagPosition, gdcm::VR::DS, "-83.9063\\-91.2\\8.6406"},
                       {test::kTagSopUid, gdcm::VR::UI, "1.2.3.4.2"}});
  EXPECT_EQ(read_error(dir_), "slice0.dcm: the pixel data is cut short: its element says 8192 bytes, the file holds 8130");
}

TEST_F(DicomTest, ColourImagesAreRefused) {
  two_slices(dicom_data("SC_rgb_small_odd.dcm"), dir_);
  EXPECT_EQ(read_error(dir_), "slice0.dcm: RGB with 3 samples per pixel is not a grey-scale image");
}

TEST_F(DicomTest, ADcmFileThatIsNotDicomIsNamed) {
  two_slices(dicom_data("MR_small.dcm"), dir_);
  std::ofstream(dir_ / "notes.dcm") << "not a DICOM file\n";
  EXPECT_EQ(read_error(dir_), "notes.dcm: not a DICOM file GDCM can read");
}

TEST_F(DicomTest, ADirectoryOfOtherFilesIsNotDicom) {
  std::ofstream(dir_ / "readme.txt") << "hello\n";
  try {
    read_volume(dir_);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
  }
}

TEST_F(DicomTest, APositionOffTheLineIsRefused) {
  test::SeriesSpec spec;
  spec.position = [](int k) { return std::array<double, 3>{k == 20 ? 0.5 : 0.0, 0, 1.0 * k}; };
  spec.name = [](int k) { return fmt::format("p{:02d}.dcm", k); };
  test::write_series(head_volume(), dir_, spec);
  EXPECT_EQ(read_error(dir_),
            "the slice positions do not lie on one line: p20.dcm is 0.5 mm off the line from p00.dcm to p41.dcm");
}

TEST_F(DicomTest, NoPixelSpacingMeansOneWithANoteAndRawFlagsAreIgnoredWithANote) {
  test::SeriesSpec spec;
  spec.name = [](int k) { return fmt::format("n{:02d}.dcm", k); };
  test::write_series(head_volume(), dir_, spec);
  for (int k = 0; k < 42; ++k) {
    const fs::path f = dir_ / fmt::format("n{:02d}.dcm", k);
    test::rewrite_dicom(f, f, {}, {test::kTagPixelSpacing});
  }
  VolumeLayout layout;
  layout.dims = Index3{2, 2, 2};
  VolumeInfo info;
  const Volume v = read_volume(dir_, layout, &info);
  EXPECT_EQ(v.dims(), (Index3{48, 62, 42}));
  EXPECT_EQ(v.spacing(), (Vec3d{1, 1, 1}));
  EXPECT_NE(info.notes.find("The images carry no PixelSpacing: the in-plane spacing is 1"), std::string::npos)
      << info.notes;
  EXPECT_NE(info.notes.find("--dims, --type, --endian and --header-skip do not apply to DICOM and were ignored."),
            std::string::npos)
      << info.notes;
}

TEST_F(DicomTest, MixedPixelFormatsAreRefused) {
  two_slices(dicom_data("MR_small.dcm"), dir_);
  // slice1 as 16-bit stored in 12 bits.
  test::rewrite_dicom(dir_ / "slice1.dcm", dir_ / "slice1.dcm", {{gdcm::Tag(0x0028, 0x0101), gdcm::VR::US, "12"},
                                                                {gdcm::Tag(0x0028, 0x0102), gdcm::VR::US, "11"}});
  EXPECT_EQ(read_error(dir_),
            "mixed pixel formats in the series: slice0.dcm holds int16 (16 bits stored), slice1.dcm holds int16 (12 "
            "bits stored)");
}

TEST(DicomErrors, DamagedCopiesOfRealFilesAreErrorsNeverCrashes) {
  // What the fuzz target (fuzz/fuzz_volume_dicom.cpp) checks, on a fixed sample: bytes
  // overwritten or the file cut short anywhere, read from memory as the fuzzer reads them.
  // Kept small: GDCM spends seconds on some damaged length fields.
  std::mt19937 random(12);
  int volumes = 0, errors = 0;
  for (const char* name : {"MR_small.dcm", "rtdose.dcm", "MR_small_RLE.dcm", "MR_small_jpeg_ls_lossless.dcm"}) {
    std::ifstream in(dicom_data(name), std::ios::binary);
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string original = buffer.str();
    for (int trial = 0; trial < 6; ++trial) {
      std::string bytes = original;
      if (trial % 4 == 0) {
        bytes.resize(std::uniform_int_distribution<std::size_t>(0, bytes.size())(random));
      } else {
        for (int hit = 0; hit < 1 + trial % 7; ++hit) {
          bytes[std::uniform_int_distribution<std::size_t>(0, bytes.size() - 1)(random)] =
              static_cast<char>(std::uniform_int_distribution<int>(0, 255)(random));
        }
      }
      const auto source = io_detail::ByteSource::from_memory(bytes, "damaged.dcm");
      try {
        VolumeInfo info;
        const Volume v = io_detail::read_volume_source(source, {}, &info);
        EXPECT_EQ(v.byte_count(), v.sample_count() * scalar_size(v.type()));
        ++volumes;
      } catch (const Error& e) {
        EXPECT_TRUE(e.code() == ErrorCode::bad_input || e.code() == ErrorCode::too_large) << e.what();
        EXPECT_EQ(e.context(), "damaged.dcm");
        ++errors;
      }
    }
  }
  EXPECT_EQ(volumes + errors, 24);
  EXPECT_GT(errors, 0);
}

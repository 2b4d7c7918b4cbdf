// Every reader on the real volume it is distributed with (tests/data/real). The expected sums and
// FNV-1a hashes come from tests/data/volumes/real_checksums.py, which decodes the files with
// Python's standard library independently of the C++ readers.
#include <gtest/gtest.h>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

struct Expected {
  Index3 dims;
  ScalarType type;
  Vec3d spacing;
  Vec3d origin;
  double sum;
  std::uint64_t hash;
};

void expect_volume(const Volume& v, const Expected& e) {
  EXPECT_EQ(v.dims(), e.dims);
  EXPECT_EQ(v.type(), e.type) << scalar_name(v.type());
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(v.spacing()[a], e.spacing[a], 1e-9) << "spacing " << a;
    EXPECT_NEAR(v.origin()[a], e.origin[a], 1e-9) << "origin " << a;
  }
  EXPECT_NEAR(sample_sum(v), e.sum, 1e-9 * std::abs(e.sum));
  EXPECT_EQ(fnv1a(v), e.hash);
}

TEST(RawReader, ReadsBuckyWithCallerLayout) {
  VolumeLayout layout;
  layout.dims = Index3{32, 32, 32};
  layout.type = ScalarType::u8;
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("bucky/Bucky.raw"), layout, &info);
  EXPECT_EQ(info.format, VolumeFormat::raw);
  expect_volume(v, {{32, 32, 32}, ScalarType::u8, {1, 1, 1}, {0, 0, 0}, 1174726.0, 0x55073a879f08e1b5ull});
}

TEST(NrrdReader, ReadsDetachedNucleonVersion1) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("nucleon/nucleon.nrrd"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::nrrd);
  EXPECT_EQ(info.encoding, "raw");
  expect_volume(v, {{41, 41, 41}, ScalarType::u8, {1, 1, 1}, {0, 0, 0}, 2715326.0, 0x48c0fbc54cbce7abull});
}

TEST(NrrdReader, ReadsDetachedMultiFileHeadsq) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("headsq/quarter.nhdr"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::nrrd);
  EXPECT_NE(info.notes.find("93 files"), std::string::npos) << info.notes;
  expect_volume(v, {{64, 64, 93}, ScalarType::i16, {3.2, 3.2, 1.5}, {0, 0, 0}, 193392317.0, 0x9b5cb9adefcd9f33ull});
}

TEST(MetaImageReader, ReadsDetachedHeadMRVolume) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("HeadMRVolume/HeadMRVolume.mhd"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::metaimage);
  EXPECT_EQ(info.encoding, "raw");
  expect_volume(v, {{48, 62, 42}, ScalarType::u8, {4, 4, 4}, {0, 0, 0}, 3058332.0, 0xaff3b7eda5462c2dull});
}

TEST(MetaImageReader, ReadsZlibFrogtissueDespiteStaleCompressedDataSize) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("frogtissue/frogtissue.mhd"), {}, &info);
  EXPECT_EQ(info.encoding, "zlib");
  // The header's CompressedDataSize (260020) is smaller than the .zraw file (262087).
  EXPECT_NE(info.notes.find("CompressedDataSize says 260020"), std::string::npos) << info.notes;
  EXPECT_TRUE(v.axis_aligned());
  expect_volume(v, {{500, 470, 136}, ScalarType::u8, {1, 1, 1.5}, {0, 0, 0}, 12279472.0, 0xf0097dcfae08eb91ull});
}

TEST(VtkLegacyReader, ReadsBinaryIronProtVersion1WithAspectRatio) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("ironProt/ironProt.vtk"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::vtk_legacy);
  EXPECT_EQ(info.encoding, "binary");
  expect_volume(v, {{68, 68, 68}, ScalarType::u8, {1, 1, 1}, {0, 0, 0}, 4131089.0, 0x246a9b3b9787c4b2ull});
}

TEST(VtkLegacyReader, ReadsBigEndianFloatCarotidAndIgnoresItsVectors) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("carotid/carotid.vtk"), {}, &info);
  expect_volume(v, {{76, 49, 45}, ScalarType::f32, {1, 1, 1}, {100, 80, 1}, 16598647.0, 0x9717234f24c18925ull});
}

TEST(VtiReader, ReadsZlibBase64Hydrogen) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("hydrogen/hydrogen.vti"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::vtk_xml);
  EXPECT_EQ(info.encoding, "base64 zlib");
  expect_volume(v, {{64, 64, 64}, ScalarType::f32, {1, 1, 1}, {0, 0, 0}, 4856.008970333924, 0x6de15cad8658dd05ull});
}

TEST(NiftiReader, ReadsBigEndianGzipAvg152T1WithSformOrigin) {
  VolumeInfo info;
  const Volume v = read_volume(shared_volume("avg152T1/avg152T1_RL_nifti.nii.gz"), {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::nifti);
  EXPECT_EQ(info.encoding, "gzip");
  EXPECT_EQ(v.direction(), (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
  expect_volume(v, {{91, 109, 91}, ScalarType::u8, {2, 2, 2}, {-90, -126, -72}, 74825382.0, 0xed8130bc7779409bull});
}

}  // namespace
}  // namespace saddle::test

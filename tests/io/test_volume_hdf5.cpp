// HDF5: datasets converted from Bucky and HeadMRVolume by h5py (contiguous, chunked, gzip,
// shuffle, big-endian), every sample type written here with the HDF5 C API, the geometry
// attributes, the dataset listing, a real h5py test file, and one error per malformed input.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "io/bytes_source.hpp"
#include "io/test_volume_formats_support.hpp"
#include "io/volume_readers.hpp"

namespace saddle::test {
namespace {

std::string h5(std::string_view name) { return format_fixture(std::string("hdf5/") + std::string(name)); }

TEST(Hdf5Reader, ReadsEachBuckyDatasetWithTheAxesReversed) {
  const Volume b = bucky();
  VolumeInfo info;
  const Volume v = read_volume(h5("bucky.h5") + ":/volume", {}, &info);
  EXPECT_EQ(info.format, VolumeFormat::hdf5);
  EXPECT_TRUE(samples_are(v, ScalarType::u8, b, [](double x) { return x; }));  // (Z, Y, X) -> dims X Y Z
  ASSERT_EQ(info.files.size(), 1u);
  EXPECT_EQ(info.files[0], h5("bucky.h5"));
  EXPECT_TRUE(samples_are(read_volume(h5("bucky.h5") + ":/int32_be"), ScalarType::i32, b,
                          [](double x) { return x - 1000; }));
}

TEST(Hdf5Reader, ReadsChunkedGzipShuffledBigEndianWithSpacingAndOriginAttributes) {
  VolumeInfo info;
  const Volume v = read_volume(h5("bucky.h5") + ":/group/chunked_gzip", {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::u16, bucky(), [](double x) { return x * 257; }));
  EXPECT_EQ(v.spacing(), (Vec3d{0.5, 0.75, 1.25}));
  EXPECT_EQ(v.origin(), (Vec3d{1, 2, 3}));
  EXPECT_NE(info.notes.find("\"spacing\" attribute (x, y, z)"), std::string::npos) << info.notes;
  VolumeLayout layout;
  layout.spacing = Vec3d{2, 2, 2};
  EXPECT_EQ(read_volume(h5("bucky.h5") + ":/group/chunked_gzip", layout).spacing(), (Vec3d{2, 2, 2}));
}

TEST(Hdf5Reader, ReadsElementSizeUmInZyxOrder) {
  const Volume v = read_volume(h5("bucky.h5") + ":/em/float32");
  EXPECT_TRUE(samples_are(v, ScalarType::f32, bucky(), [](double x) { return (x - 64) / 2; }));
  EXPECT_EQ(v.spacing(), (Vec3d{1, 2, 3}));  // element_size_um = [3, 2, 1] (z, y, x)
}

TEST(Hdf5Reader, ReadsTheOnlyThreeDimensionalDatasetWhenNoneIsNamed) {
  VolumeInfo info;
  const Volume v = read_volume(h5("single.h5"), {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::f64, head_mr(), [](double x) { return x * 0.5; }));
  EXPECT_NE(info.notes.find("only 3D dataset, /only"), std::string::npos) << info.notes;
}

TEST(Hdf5Reader, ReadsFromAMemoryImageAsTheFuzzerDoes) {
  std::ifstream in(h5("single.h5"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto source = io_detail::ByteSource::from_memory(bytes, "memory.h5");
  VolumeInfo info;
  const Volume v = io_detail::read_volume_source(source, {}, &info);
  EXPECT_TRUE(samples_are(v, ScalarType::f64, head_mr(), [](double x) { return x * 0.5; }));
}

TEST(Hdf5Reader, ListsEveryDatasetAndMarksTheReadableOnes) {
  const auto list = list_volume_datasets(h5("bucky.h5"));
  std::vector<std::string> readable, all;
  for (const auto& d : list) {
    all.push_back(d.path);
    if (d.readable) readable.push_back(d.path);
  }
  EXPECT_EQ(all, (std::vector<std::string>{"/bad_spacing", "/cplx", "/em/float32", "/flat2d", "/group/chunked_gzip",
                                           "/int32_be", "/int64", "/negative_spacing", "/volume"}));
  EXPECT_EQ(readable, (std::vector<std::string>{"/bad_spacing", "/em/float32", "/group/chunked_gzip", "/int32_be",
                                                "/negative_spacing", "/volume"}));
  for (const auto& d : list) {
    if (d.path == "/group/chunked_gzip") {
      EXPECT_EQ(d.shape, (std::vector<std::uint64_t>{32, 32, 32}));
      EXPECT_EQ(d.type, "uint16");
    }
    if (d.path == "/flat2d") {
      EXPECT_EQ(d.shape, (std::vector<std::uint64_t>{32, 32}));
    }
  }
  // A real file written by h5py on s390x: 1-D datasets only, big- and little-endian.
  const auto real = list_volume_datasets(shared_volume("h5py/vlen_string_s390x.h5"));
  ASSERT_EQ(real.size(), 5u);
  EXPECT_EQ(real[0].path, "/DSBEfloat");
  EXPECT_EQ(real[0].type, "float64");
  EXPECT_EQ(real[0].shape, (std::vector<std::uint64_t>{5}));
  for (const auto& d : real) EXPECT_FALSE(d.readable) << d.path;
  EXPECT_TRUE(is_hdf5_input(h5("bucky.h5") + ":/volume"));
  EXPECT_FALSE(is_hdf5_input(format_fixture("tiff/bucky_i8.tif")));
}

// Writes `v` as dataset /v of a new file: chunked 8 x 16 x 16, gzip level 6 with shuffle, in
// the byte order `order` of the file type.
void write_h5(const std::filesystem::path& path, const Volume& v, H5T_order_t order) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hsize_t dims[3] = {static_cast<hsize_t>(v.dims()[2]), static_cast<hsize_t>(v.dims()[1]),
                           static_cast<hsize_t>(v.dims()[0])};
  const hid_t space = H5Screate_simple(3, dims, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  const hsize_t chunk[3] = {8, 16, 16};
  H5Pset_chunk(dcpl, 3, chunk);
  H5Pset_shuffle(dcpl);
  H5Pset_deflate(dcpl, 6);
  hid_t mem = H5T_NATIVE_DOUBLE;
  switch (v.type()) {
    case ScalarType::u8: mem = H5T_NATIVE_UINT8; break;
    case ScalarType::i8: mem = H5T_NATIVE_INT8; break;
    case ScalarType::u16: mem = H5T_NATIVE_UINT16; break;
    case ScalarType::i16: mem = H5T_NATIVE_INT16; break;
    case ScalarType::u32: mem = H5T_NATIVE_UINT32; break;
    case ScalarType::i32: mem = H5T_NATIVE_INT32; break;
    case ScalarType::f32: mem = H5T_NATIVE_FLOAT; break;
    case ScalarType::f64: mem = H5T_NATIVE_DOUBLE; break;
  }
  const hid_t ftype = H5Tcopy(mem);
  H5Tset_order(ftype, order);
  const hid_t ds = H5Dcreate2(file, "v", ftype, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  ASSERT_GE(ds, 0);
  ASSERT_GE(H5Dwrite(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.bytes()), 0);
  H5Dclose(ds);
  H5Tclose(ftype);
  H5Pclose(dcpl);
  H5Sclose(space);
  H5Fclose(file);
}

TEST(Hdf5Reader, ReadsEverySampleTypeInBothByteOrders) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("saddle_hdf5_matrix_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const Volume src = head_mr();
  for (ScalarType type : {ScalarType::u8, ScalarType::i8, ScalarType::u16, ScalarType::i16, ScalarType::u32,
                          ScalarType::i32, ScalarType::f32, ScalarType::f64}) {
    Volume v(src.dims(), type);
    for (std::uint64_t i = 0; i < src.sample_count(); ++i) {
      const double x = src.value(i);
      v.set_value(i, type == ScalarType::i8 ? x - 128 : is_floating(type) ? x / 8 - 3 : x * (scalar_size(type) > 1 ? 129 : 1));
    }
    for (H5T_order_t order : {H5T_ORDER_LE, H5T_ORDER_BE}) {
      SCOPED_TRACE(std::string(scalar_name(type)) + (order == H5T_ORDER_LE ? " little" : " big"));
      const auto path = dir / (std::string(scalar_name(type)) + (order == H5T_ORDER_LE ? "_le.h5" : "_be.h5"));
      write_h5(path, v, order);
      EXPECT_TRUE(samples_are(read_volume(path.string() + ":/v"), type, v, [](double x) { return x; }));
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Hdf5Reader, RejectsEachBadDatasetOrFileInOneLine) {
  const std::string file = h5("bucky.h5");
  struct Case {
    std::string input;
    std::string context;
    ErrorCode code;
    std::vector<std::string_view> phrases;
  };
  const Case cases[] = {
      {file + ":/nope", file, ErrorCode::bad_input, {"there is no dataset /nope; 3D datasets: /bad_spacing"}},
      {file + ":/em/nope/deeper", file, ErrorCode::bad_input, {"there is no dataset /em/nope/deeper"}},
      {file + ":/group", file, ErrorCode::bad_input, {"dataset /group cannot be opened"}},
      {file + ":/flat2d", file, ErrorCode::bad_input, {"dataset /flat2d has 2 dimensions (32, 32)"}},
      {file + ":/cplx", file, ErrorCode::bad_input, {"dataset /cplx holds compound values"}},
      {file + ":/int64", file, ErrorCode::bad_input, {"dataset /int64 holds int64 values"}},
      {file + ":/bad_spacing", file, ErrorCode::bad_input, {"attribute \"spacing\" must be 3 numbers; it holds 2"}},
      {file + ":/negative_spacing", file, ErrorCode::bad_input, {"gives -2 along y"}},
      {file, file, ErrorCode::bad_input, {"the file has 6 3D datasets", "name one"}},
      {h5("truncated.h5"), h5("truncated.h5"), ErrorCode::bad_input, {"HDF5 cannot open the file", "truncated"}},
      {h5("truncated.h5") + ":/volume", h5("truncated.h5"), ErrorCode::bad_input, {"HDF5 cannot open the file"}},
      {h5("lzf.h5") + ":/v", h5("lzf.h5"), ErrorCode::bad_input, {"dataset /v cannot be read", "filter"}},
      {shared_volume("h5py/vlen_string_s390x.h5"), shared_volume("h5py/vlen_string_s390x.h5"), ErrorCode::bad_input,
       {"the file has no 3D dataset of a sample type saddle reads (5 datasets in all)"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.input);
    EXPECT_TRUE(read_fails_naming(c.input, c.context, c.code, c.phrases));
  }
  VolumeLayout layout;
  layout.type = ScalarType::u8;
  EXPECT_TRUE(read_fails_naming(file + ":/volume", file, ErrorCode::usage, {"states its own layout"}, layout));
  try {
    list_volume_datasets(format_fixture("tiff/bucky_i8.tif"));
    ADD_FAILURE() << "listed a TIFF";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.problem()).find("not an HDF5 file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace saddle::test

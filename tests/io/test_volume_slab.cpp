// Reading a volume a slab of z-layers at a time (open_slab_source): every streamable fixture,
// read in slabs of several sizes and in any order, gives read_volume's samples, geometry and
// VolumeInfo byte for byte; the other formats and encodings refuse with one message; short
// data fails on the read that reaches it; the working memory stays small.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nifti1.h>
#include <zlib.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "io/test_volume_support.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

// ---- comparing a slab source with read_volume ------------------------------------------------

std::string info_text(const VolumeInfo& i) {
  std::string s = fmt::format("format {} | encoding {} | space {} | notes {} | files", volume_format_name(i.format),
                              i.encoding, i.space, i.notes);
  for (const auto& f : i.files) {
    s += ' ';
    s += f.string();
  }
  if (i.rescale) {
    s += fmt::format(" | rescale {} {} {} {}", i.rescale->slope, i.rescale->intercept,
                     scalar_name(i.rescale->stored_type), i.rescale->source);
  }
  return s;
}

// Reads layers [k0, k1) and checks them against the whole volume's bytes.
::testing::AssertionResult slab_matches(SlabSource& source, const Volume& volume, std::int64_t k0, std::int64_t k1) {
  const std::uint64_t layer = static_cast<std::uint64_t>(volume.dims()[0] * volume.dims()[1]) *
                              scalar_size(volume.type());
  std::vector<std::byte> buffer(static_cast<std::size_t>(layer * static_cast<std::uint64_t>(k1 - k0)) + 1);
  buffer.back() = std::byte{0x5a};  // a guard byte: read() must write exactly its slab
  source.read(k0, k1, buffer.data());
  if (buffer.back() != std::byte{0x5a}) return ::testing::AssertionFailure() << "wrote past the slab";
  if (std::memcmp(buffer.data(), volume.bytes() + static_cast<std::uint64_t>(k0) * layer, buffer.size() - 1) != 0) {
    return ::testing::AssertionFailure() << "layers [" << k0 << ", " << k1 << ") differ from read_volume";
  }
  return ::testing::AssertionSuccess();
}

// Every layer through slabs of 1, 3, uneven and all layers, then backwards and in a shuffled
// order, each compared with read_volume; geometry and info as well.
void expect_same_as_read_volume(const fs::path& path, const VolumeLayout& layout = {}) {
  SCOPED_TRACE(path.string());
  VolumeInfo info;
  const Volume volume = read_volume(path, layout, &info);
  const auto source = open_slab_source(path, layout);
  const VolumeView& g = source->geometry();
  EXPECT_EQ(g.data, nullptr);
  EXPECT_EQ(g.type, volume.type());
  EXPECT_EQ(g.dims, volume.dims());
  EXPECT_EQ(g.strides, (std::array<std::int64_t, 3>{1, volume.dims()[0], volume.dims()[0] * volume.dims()[1]}));
  EXPECT_EQ(g.spacing, volume.spacing());
  EXPECT_EQ(g.origin, volume.origin());
  EXPECT_EQ(g.direction, volume.direction());
  EXPECT_EQ(info_text(source->info()), info_text(info));
  const std::int64_t nz = volume.dims()[2];
  for (std::int64_t step : {std::int64_t{1}, std::int64_t{3}, nz}) {
    for (std::int64_t k = 0; k < nz; k += step) ASSERT_TRUE(slab_matches(*source, volume, k, std::min(nz, k + step)));
  }
  // Uneven: 2, 1, 4, 2, 1, 4, ...
  const std::int64_t uneven[] = {2, 1, 4};
  for (std::int64_t k = 0, i = 0; k < nz; k += uneven[i++ % 3]) {
    ASSERT_TRUE(slab_matches(*source, volume, k, std::min(nz, k + uneven[i % 3])));
  }
  for (std::int64_t k = nz - 1; k >= 0; --k) ASSERT_TRUE(slab_matches(*source, volume, k, k + 1));
  std::vector<std::int64_t> starts(static_cast<std::size_t>((nz + 1) / 2));
  std::iota(starts.begin(), starts.end(), 0);
  std::shuffle(starts.begin(), starts.end(), std::mt19937(7));
  for (std::int64_t s : starts) ASSERT_TRUE(slab_matches(*source, volume, 2 * s, std::min(nz, 2 * s + 2)));
}

// The message of the Error that `action` throws; empty when it throws none.
template <class Action>
std::string error_message(Action&& action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

bool is_refusal(const Error& e) {
  return e.code() == ErrorCode::bad_input && e.problem().find("cannot be read a slab at a time") != std::string::npos;
}

// The formats and encodings a slab source refuses (docs/formats.md).
bool streams(const VolumeInfo& info) {
  switch (info.format) {
    case VolumeFormat::tiff: case VolumeFormat::hdf5: case VolumeFormat::dicom: return false;
    default: break;
  }
  return info.encoding == "raw" || info.encoding == "gzip" || info.encoding == "zlib" || info.encoding == "binary" ||
         info.encoding == "appended raw" || info.encoding == "appended raw zlib";
}

// What read_volume does with a file decides what a slab source must do: the same samples, a
// refusal for the formats that do not stream, or the same error (at open or at a read).
struct Counts {
  int streamed = 0, refused = 0, failed_at_open = 0, failed_at_read = 0;
};
void expect_consistent(const fs::path& path, const VolumeLayout& layout, Counts& counts) {
  SCOPED_TRACE(path.string());
  VolumeInfo info;
  std::optional<Error> whole;
  try {
    read_volume(path, layout, &info);
  } catch (const Error& e) {
    whole = e;
  }
  if (!whole) {
    if (streams(info)) {
      expect_same_as_read_volume(path, layout);
      ++counts.streamed;
      return;
    }
    ++counts.refused;
    try {
      open_slab_source(path, layout);
      ADD_FAILURE() << "opened a " << volume_format_name(info.format) << " " << info.encoding << " file";
    } catch (const Error& e) {
      EXPECT_TRUE(is_refusal(e)) << e.what();
    }
    return;
  }
  bool opened = false;
  try {
    const auto source = open_slab_source(path, layout);
    opened = true;
    const VolumeView& g = source->geometry();
    const std::uint64_t layer = static_cast<std::uint64_t>(g.dims[0] * g.dims[1]) * scalar_size(g.type);
    std::vector<std::byte> buffer(static_cast<std::size_t>(layer));
    for (std::int64_t k = 0; k < g.dims[2]; ++k) source->read(k, k + 1, buffer.data());
    ADD_FAILURE() << "slab reading succeeded where read_volume fails: " << whole->what();
  } catch (const Error& e) {
    if (is_refusal(e)) return;
    ++(opened ? counts.failed_at_read : counts.failed_at_open);
    EXPECT_EQ(static_cast<int>(e.code()), static_cast<int>(whole->code())) << e.what() << " vs " << whole->what();
    EXPECT_EQ(e.context(), whole->context());
    EXPECT_EQ(e.problem(), whole->problem());
  }
}

// Layouts for the headerless fixtures.
VolumeLayout layout_for(const fs::path& path) {
  VolumeLayout l;
  const std::string name = path.filename().string();
  if (name == "Bucky.raw") {
    l.dims = Index3{32, 32, 32};
    l.type = ScalarType::u8;
  } else if (name == "nucleon.raw") {
    l.dims = Index3{41, 41, 41};
    l.type = ScalarType::u8;
  } else if (path.parent_path().filename() == "raw" && name.rfind("ramp_", 0) == 0) {
    l.dims = Index3{3, 2, 2};
    const std::string type = name.substr(5, name.find('_', 5) - 5);
    l.type = parse_scalar_type(type);
    if (name.find("_be") != std::string::npos) l.endian = Endian::big;
    if (name.find("skip16") != std::string::npos) l.header_skip = 16;
  } else if (name == "short.raw") {
    l.dims = Index3{3, 2, 2};
    l.type = ScalarType::u8;
  }
  return l;
}

TEST(SlabSource, EveryFixtureReadsAsReadVolumeDoes) {
  std::vector<fs::path> files;
  for (const char* dir : {"real", "volumes"}) {
    for (const auto& e : fs::recursive_directory_iterator(fs::path(SADDLE_TEST_DATA) / dir)) {
      if (e.is_regular_file() && e.path().extension() != ".py") files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 300u);
  Counts counts;
  for (const fs::path& f : files) expect_consistent(f, layout_for(f), counts);
  // Enough of each kind that the comparison means something (the counts of this tree).
  EXPECT_GE(counts.streamed, 60);
  EXPECT_GE(counts.refused, 20);
  EXPECT_GE(counts.failed_at_open, 200);
  EXPECT_GE(counts.failed_at_read, 5);
}

TEST(SlabSource, RealVolumesInStreamingFormatsOpen) {
  // Compared layer by layer above; here: none of them is refused (raw, multi-file NRRD,
  // MetaImage raw and zlib, NIfTI gzip, VTK legacy binary). hydrogen.vti is base64 zlib.
  for (const char* f : {"bucky/Bucky.raw", "headsq/quarter.nhdr", "frogtissue/frogtissue.mhd",
                        "HeadMRVolume/HeadMRVolume.mhd", "avg152T1/avg152T1_RL_nifti.nii.gz", "carotid/carotid.vtk",
                        "ironProt/ironProt.vtk", "nucleon/nucleon.nrrd"}) {
    EXPECT_NO_THROW(open_slab_source(shared_volume(f), layout_for(f))) << f;
  }
  const std::string hydrogen = shared_volume("hydrogen/hydrogen.vti");
  EXPECT_THROW(open_slab_source(hydrogen), Error);
}

// ---- written fixtures: every encoding, both byte orders, detached and multi-file data ---------

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / fmt::format("saddle_slab_{}_{}", ::getpid(), counter_++);
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::string compress(const std::string& data, bool gzip) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, gzip ? 15 + 16 : 15, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

constexpr Index3 kDims{7, 5, 12};
constexpr std::size_t kSamples = 7 * 5 * 12;

// Samples of `type` in the given byte order: a pattern that differs in every byte.
std::string samples(ScalarType type, Endian endian, std::uint32_t modulus = 0) {
  std::string out;
  const std::size_t size = scalar_size(type);
  for (std::size_t i = 0; i < kSamples; ++i) {
    std::uint64_t v = (i * 2654435761u) >> 3;
    if (modulus) v %= modulus;
    unsigned char b[8];
    if (type == ScalarType::f32) {
      const float f = static_cast<float>(v % 100000) * 0.25f - 1000.0f;
      std::memcpy(b, &f, 4);
    } else if (type == ScalarType::f64) {
      const double d = static_cast<double>(v % 100000) * 0.125 - 3000.0;
      std::memcpy(b, &d, 8);
    } else {
      for (std::size_t k = 0; k < 8; ++k) b[k] = static_cast<unsigned char>(v >> (8 * k));
    }
    if (endian == Endian::big) std::reverse(b, b + size);
    out.append(reinterpret_cast<const char*>(b), size);
  }
  return out;
}

std::string slices(const std::string& data, std::size_t first, std::size_t count) {
  const std::size_t layer = data.size() / 12;
  return data.substr(first * layer, count * layer);
}

std::string nrrd_header(std::string_view type, std::string_view encoding, std::string_view endian,
                        std::string_view extra) {
  return fmt::format("NRRD0004\ntype: {}\ndimension: 3\nsizes: 7 5 12\nencoding: {}\nendian: {}\n{}", type, encoding,
                     endian, extra);
}

struct Written {
  fs::path path;
  VolumeLayout layout;
};

std::vector<Written> write_fixtures(const TempDir& dir) {
  std::vector<Written> out;
  const auto add = [&](const std::string& name, const std::string& bytes, VolumeLayout layout = {}) {
    write_file(dir / name, bytes);
    out.push_back({dir / name, layout});
  };
  // raw, both byte orders, a header skip
  {
    VolumeLayout l;
    l.dims = kDims;
    l.type = ScalarType::u16;
    add("le.raw", samples(ScalarType::u16, Endian::little), l);
    l.type = ScalarType::i16;
    l.endian = Endian::big;
    l.header_skip = 10;
    l.spacing = Vec3d{0.5, 0.25, 2};
    add("be_skip.raw", std::string(10, 'h') + samples(ScalarType::i16, Endian::big), l);
  }
  // NRRD attached: raw both orders (flipped axes), gzip
  add("flip.nrrd", nrrd_header("float", "raw", "little",
                               "space: left-posterior-superior\nspace directions: (-1.5,0,0) (0,2,0) (0,0,-0.5)\n"
                               "space origin: (10,20,30)\n\n") +
                       samples(ScalarType::f32, Endian::little));
  add("big.nrrd", nrrd_header("ushort", "raw", "big", "spacings: 1 -2 3\n\n") + samples(ScalarType::u16, Endian::big));
  add("gzip_big.nrrd",
      nrrd_header("short", "gzip", "big", "\n") + compress(samples(ScalarType::i16, Endian::big), true));
  add("gzip_double.nrrd",
      nrrd_header("double", "gzip", "little", "\n") + compress(samples(ScalarType::f64, Endian::little), false));
  // NRRD detached: line and byte skip; gzip with a byte skip counted after decompression
  write_file(dir / "skip.dat", "a line\n1234567" + samples(ScalarType::i32, Endian::little));
  add("skip.nhdr", nrrd_header("int", "raw", "little", "line skip: 1\nbyte skip: 7\ndata file: skip.dat\n"));
  write_file(dir / "skipgz.dat.gz", compress("12345" + samples(ScalarType::u16, Endian::big), true));
  add("skipgz.nhdr", nrrd_header("ushort", "gzip", "big", "byte skip: 5\ndata file: skipgz.dat.gz\n"));
  // NRRD multi-file: one slice per file (raw and gzip), a LIST of 3 slabs of 4 slices
  {
    const std::string u16 = samples(ScalarType::u16, Endian::little);
    for (std::size_t k = 0; k < 12; ++k) {
      write_file(dir / fmt::format("sl{:02d}.raw", k), slices(u16, k, 1));
      write_file(dir / fmt::format("sl{:02d}.raw.gz", k), compress(slices(u16, k, 1), true));
    }
    add("pattern.nhdr", nrrd_header("ushort", "raw", "little", "data file: sl%02d.raw 0 11 1 2\n"));
    add("pattern_gz.nhdr", nrrd_header("ushort", "gzip", "little", "data file: sl%02d.raw.gz 0 11 1\n"));
    const std::string f32 = samples(ScalarType::f32, Endian::big);
    for (std::size_t p = 0; p < 3; ++p) write_file(dir / fmt::format("part{}.gz", p), compress(slices(f32, 4 * p, 4), true));
    add("list.nhdr", nrrd_header("float", "gzip", "big", "data file: LIST 3\npart0.gz\npart1.gz\npart2.gz\n"));
  }
  // MetaImage: local raw big-endian, local zlib, LIST of raw slices, a zlib pattern
  const std::string mha = "ObjectType = Image\nNDims = 3\nDimSize = 7 5 12\nElementSpacing = 0.5 -1 2\n"
                          "Offset = 1 2 3\n";
  add("msb.mha", mha + "ElementType = MET_SHORT\nBinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n" +
                     samples(ScalarType::i16, Endian::big));
  add("zlib.mha", mha + "ElementType = MET_FLOAT\nCompressedData = True\nElementDataFile = LOCAL\n" +
                      compress(samples(ScalarType::f32, Endian::little), false));
  {
    const std::string u8 = samples(ScalarType::u8, Endian::little);
    std::string list;
    for (std::size_t k = 0; k < 12; ++k) {
      write_file(dir / fmt::format("m{}.raw", k), slices(u8, k, 1));
      list += fmt::format("m{}.raw\n", k);
    }
    add("list.mhd", mha + "ElementType = MET_UCHAR\nElementDataFile = LIST 2D\n" + list);
    const std::string u32 = samples(ScalarType::u32, Endian::little);
    for (std::size_t k = 0; k < 12; k += 2) {
      write_file(dir / fmt::format("z_{}.zraw", k / 2 + 1), compress(slices(u32, k, 2), false));
    }
    add("pattern.mhd", mha + "ElementType = MET_UINT\nCompressedData = True\nElementDataFile = z_%d.zraw 1 6 1\n");
  }
  // NIfTI: rescaled integers whose type depends on the stored range, a float rescale in gzip,
  // a big-endian .hdr/.img pair, extension bytes before the samples of a .nii.gz
  const auto nifti = [&](short datatype, short bitpix, float slope, float inter, bool pair, int vox_offset,
                         bool big) {
    nifti_1_header h{};
    h.sizeof_hdr = 348;
    h.dim[0] = 3;
    h.dim[1] = 7;
    h.dim[2] = 5;
    h.dim[3] = 12;
    h.datatype = datatype;
    h.bitpix = bitpix;
    h.pixdim[0] = -1;
    h.pixdim[1] = 0.75f;
    h.pixdim[2] = 1.25f;
    h.pixdim[3] = 2;
    h.vox_offset = static_cast<float>(vox_offset);
    h.scl_slope = slope;
    h.scl_inter = inter;
    h.qform_code = 1;
    h.quatern_b = 0;
    h.quatern_c = 1;  // a 180° turn about y: x and z flipped
    h.quatern_d = 0;
    h.qoffset_x = 5;
    std::memcpy(h.magic, pair ? "ni1" : "n+1", 4);
    std::string bytes(reinterpret_cast<const char*>(&h), sizeof h);
    if (big) {
      // Swap every multi-byte field by hand: only the ones set above matter.
      const auto swap = [&](std::size_t off, std::size_t n) { std::reverse(bytes.begin() + off, bytes.begin() + off + n); };
      swap(offsetof(nifti_1_header, sizeof_hdr), 4);
      for (int d = 0; d < 8; ++d) swap(offsetof(nifti_1_header, dim) + 2 * d, 2);
      swap(offsetof(nifti_1_header, datatype), 2);
      swap(offsetof(nifti_1_header, bitpix), 2);
      for (int d = 0; d < 8; ++d) swap(offsetof(nifti_1_header, pixdim) + 4 * d, 4);
      for (std::size_t off : {offsetof(nifti_1_header, vox_offset), offsetof(nifti_1_header, scl_slope),
                              offsetof(nifti_1_header, scl_inter), offsetof(nifti_1_header, quatern_b),
                              offsetof(nifti_1_header, quatern_c), offsetof(nifti_1_header, quatern_d),
                              offsetof(nifti_1_header, qoffset_x)}) {
        swap(off, 4);
      }
      swap(offsetof(nifti_1_header, qform_code), 2);
    }
    return bytes;
  };
  {
    // uint16 stored in [0, 29999], value = stored - 1024: int16 (the type's whole range would
    // need int32), so the stored range is read at open.
    add("hu.nii", nifti(DT_UINT16, 16, 1, -1024, false, 352, false) + std::string(4, '\0') +
                      samples(ScalarType::u16, Endian::little, 30000));
    add("scaled.nii.gz", compress(nifti(DT_UINT8, 8, 0.5f, 3, false, 352, false) + std::string(4, '\0') +
                                      samples(ScalarType::u8, Endian::little),
                                  true));
    write_file(dir / "pair.hdr", nifti(DT_INT16, 16, 0, 0, true, 0, true));
    add("pair.img", samples(ScalarType::i16, Endian::big));
    write_file(dir / "pairgz.hdr", nifti(DT_UINT16, 16, 0, 0, true, 0, false));
    add("pairgz.img", compress(samples(ScalarType::u16, Endian::little), true));
    add("ext.nii.gz", compress(nifti(DT_FLOAT32, 32, 0, 0, false, 400, false) + std::string(52, 'e') +
                                   samples(ScalarType::f32, Endian::little),
                               true));
    out.push_back({dir / "pair.hdr", {}});
  }
  // VTK legacy binary (big-endian samples) with a negative spacing
  add("legacy.vtk", std::string("# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\n"
                                "DIMENSIONS 7 5 12\nSPACING 1 -0.5 2\nORIGIN 1 2 3\nPOINT_DATA 420\n"
                                "SCALARS density float 1\nLOOKUP_TABLE default\n") +
                        samples(ScalarType::f32, Endian::big) + "\n");
  // VTI appended raw: plain (UInt64 header, big-endian) and zlib in 100-byte blocks
  {
    const std::string data = samples(ScalarType::u16, Endian::big);
    std::string header(8, '\0');
    for (int b = 0; b < 8; ++b) header[static_cast<std::size_t>(7 - b)] = static_cast<char>(data.size() >> (8 * b));
    add("appended.vti",
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" byte_order=\"BigEndian\" header_type=\"UInt64\">\n"
        "<ImageData WholeExtent=\"1 7 0 4 2 13\" Origin=\"0 0 0\" Spacing=\"1 1 -1\">\n<Piece Extent=\"1 7 0 4 2 13\">\n"
        "<PointData Scalars=\"v\"><DataArray type=\"UInt16\" Name=\"v\" format=\"appended\" offset=\"0\"/>"
        "</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding=\"raw\">\n_" +
            header + data + "\n</AppendedData>\n</VTKFile>\n");
    const std::string f64 = samples(ScalarType::f64, Endian::little);
    const std::size_t block = 100;
    const std::size_t blocks = (f64.size() + block - 1) / block;
    std::vector<std::string> packed;
    for (std::size_t b = 0; b < blocks; ++b) packed.push_back(compress(f64.substr(b * block, block), false));
    std::string table;
    const auto u32 = [&](std::size_t v) {
      for (int b = 0; b < 4; ++b) table += static_cast<char>(v >> (8 * b));
    };
    u32(blocks);
    u32(block);
    u32(f64.size() % block);
    for (const auto& p : packed) u32(p.size());
    std::string body = table;
    for (const auto& p : packed) body += p;
    add("blocks.vti",
        "<VTKFile type=\"ImageData\" byte_order=\"LittleEndian\" compressor=\"vtkZLibDataCompressor\">\n"
        "<ImageData WholeExtent=\"0 6 0 4 0 11\" Spacing=\"2 2 2\">\n<Piece Extent=\"0 6 0 4 0 11\">\n"
        "<PointData><DataArray type=\"Float64\" Name=\"d\" format=\"appended\" offset=\"0\"/></PointData>\n"
        "</Piece>\n</ImageData>\n<AppendedData encoding=\"raw\">_" +
            body + "</AppendedData>\n</VTKFile>\n");
  }
  return out;
}

TEST(SlabSource, WrittenFixturesInEveryEncodingReadAsReadVolumeDoes) {
  const TempDir dir;
  const std::vector<Written> fixtures = write_fixtures(dir);
  ASSERT_EQ(fixtures.size(), 24u);
  for (const Written& w : fixtures) expect_same_as_read_volume(w.path, w.layout);
}

TEST(SlabSource, VtkByteOrderIsTheFilesWhateverTheLayoutSays) {
  // read_volume notes a caller's --endian for VTK files but swaps by the file's byte order.
  const TempDir dir;
  write_fixtures(dir);
  VolumeLayout little;
  little.endian = Endian::little;
  expect_same_as_read_volume(dir / "legacy.vtk", little);
  expect_same_as_read_volume(dir / "appended.vti", little);
}

TEST(SlabSource, RescaledIntegersTakeTheTypeOfTheirStoredRange) {
  const TempDir dir;
  write_fixtures(dir);
  const auto hu = open_slab_source(dir / "hu.nii");
  EXPECT_EQ(hu->geometry().type, ScalarType::i16);
  ASSERT_TRUE(hu->info().rescale);
  EXPECT_EQ(hu->info().rescale->stored_type, ScalarType::u16);
  const auto scaled = open_slab_source(dir / "scaled.nii.gz");
  EXPECT_EQ(scaled->geometry().type, ScalarType::f32);
}

TEST(SlabSource, MultiFileInfoListsEveryFileOnceInOrder) {
  const TempDir dir;
  write_fixtures(dir);
  const auto source = open_slab_source(dir / "pattern_gz.nhdr");
  ASSERT_EQ(source->info().files.size(), 13u);
  EXPECT_EQ(source->info().files[0], dir / "pattern_gz.nhdr");
  EXPECT_EQ(source->info().files[12], dir / "sl11.raw.gz");
  EXPECT_EQ(source->info().encoding, "gzip");
}

// ---- refusals ---------------------------------------------------------------------------------

::testing::AssertionResult refuses(const fs::path& path, const std::string& context, const std::string& problem) {
  try {
    open_slab_source(path);
  } catch (const Error& e) {
    if (e.code() != ErrorCode::bad_input || e.context() != context || e.problem() != problem ||
        e.hint() != "read the volume whole, without a memory limit, or convert it to raw or gzip NRRD") {
      return ::testing::AssertionFailure() << e.what();
    }
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "opened";
}

TEST(SlabSource, FormatsThatDoNotStreamRefuseNamingTheFile) {
  const std::string tif = shared_volume("skimage/multipage.tif");
  EXPECT_TRUE(refuses(tif, tif, "a TIFF file cannot be read a slab at a time"));
  const std::string h5 = volume_fixture("hdf5/single.h5");
  EXPECT_TRUE(refuses(h5, h5, "an HDF5 file cannot be read a slab at a time"));
  EXPECT_TRUE(refuses(h5 + ":/data", h5 + ":/data", "an HDF5 dataset cannot be read a slab at a time"));
  const std::string dcm = std::string(SADDLE_TEST_DATA) + "/dicom/CT_small.dcm";
  EXPECT_TRUE(refuses(dcm, dcm, "a DICOM file cannot be read a slab at a time"));
  const std::string dicom_dir = std::string(SADDLE_TEST_DATA) + "/dicom";
  EXPECT_TRUE(refuses(dicom_dir, dicom_dir, "a DICOM directory cannot be read a slab at a time"));
  EXPECT_TRUE(refuses("-", "standard input", "standard input cannot be read a slab at a time"));
}

TEST(SlabSource, TextAndBase64EncodingsRefuseNamingTheEncoding) {
  const std::string ascii = volume_fixture("nrrd/ramp_ascii.nrrd");
  EXPECT_TRUE(refuses(ascii, ascii, "NRRD ascii encoding cannot be read a slab at a time"));
  const std::string hex = volume_fixture("nrrd/ramp_hex.nrrd");
  EXPECT_TRUE(refuses(hex, hex, "NRRD hex encoding cannot be read a slab at a time"));
  const std::string mha = volume_fixture("metaimage/ramp_ascii.mha");
  EXPECT_TRUE(refuses(mha, mha, "MetaImage ASCII data (BinaryData = False) cannot be read a slab at a time"));
  const std::string vtk = volume_fixture("vtk/ramp_ascii.vtk");
  EXPECT_TRUE(refuses(vtk, vtk, "VTK legacy ASCII data cannot be read a slab at a time"));
  const std::string vti = volume_fixture("vti/ramp_ascii.vti");
  EXPECT_TRUE(refuses(vti, vti, "VTI ascii DataArray data cannot be read a slab at a time"));
  const std::string inline64 = volume_fixture("vti/ramp_binary.vti");
  EXPECT_TRUE(refuses(inline64, inline64, "VTI base64 data cannot be read a slab at a time"));
  const std::string b64 = volume_fixture("vti/ramp_appended_base64.vti");
  EXPECT_TRUE(refuses(b64, b64, "VTI appended base64 data cannot be read a slab at a time"));
}

TEST(SlabSource, HeaderProblemsGiveReadVolumesMessage) {
  const std::string path = volume_fixture("nrrd/no_endian.nrrd");
  const std::string whole = error_message([&] { read_volume(path); });
  const std::string slab = error_message([&] { open_slab_source(path); });
  EXPECT_FALSE(whole.empty());
  EXPECT_EQ(slab, whole);
}

// ---- short data --------------------------------------------------------------------------------

TEST(SlabSource, TruncatedGzipFailsAtTheReadThatRunsShort) {
  const TempDir dir;
  const std::string data = samples(ScalarType::u16, Endian::little);
  std::string packed = compress(data, true);
  packed.resize(packed.size() / 2);
  write_file(dir / "cut.nrrd", nrrd_header("ushort", "gzip", "little", "\n") + packed);
  const auto source = open_slab_source(dir / "cut.nrrd");
  std::vector<std::byte> buffer(7 * 5 * 12 * 2);
  source->read(0, 1, buffer.data());
  EXPECT_EQ(std::memcmp(buffer.data(), data.data(), 70), 0);
  try {
    source->read(0, 12, buffer.data());
    FAIL() << "read past the end of the stream";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), (dir / "cut.nrrd").string());
    EXPECT_EQ(e.problem().rfind("truncated: the compressed stream", 0), 0u) << e.what();
  }
}

TEST(SlabSource, RawFileCutAfterOpeningFailsNamingIt) {
  const TempDir dir;
  write_file(dir / "cut.nrrd", nrrd_header("ushort", "raw", "little", "\n") + samples(ScalarType::u16, Endian::little));
  const auto source = open_slab_source(dir / "cut.nrrd");
  const auto header = fs::file_size(dir / "cut.nrrd") - kSamples * 2;
  fs::resize_file(dir / "cut.nrrd", header + 70 * 6);  // six layers left
  std::vector<std::byte> buffer(7 * 5 * 2 * 12);
  source->read(0, 6, buffer.data());
  try {
    source->read(5, 7, buffer.data());
    FAIL() << "read past the end of the file";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::bad_input);
    EXPECT_EQ(e.context(), (dir / "cut.nrrd").string());
    EXPECT_EQ(e.problem(), fmt::format("truncated: the sample data needs 140 bytes from byte {}, but the file has {} bytes",
                                       header + 350, header + 420));
  }
}

TEST(SlabSource, CorruptStreamFailsWithReadVolumesMessage) {
  const std::string path = volume_fixture("nrrd/corrupt_gzip.nrrd");
  const std::string whole = error_message([&] { read_volume(path); });
  const std::string slab = error_message([&] {
    const auto source = open_slab_source(path);
    std::vector<std::byte> buffer(static_cast<std::size_t>(source->geometry().sample_count() *
                                                           scalar_size(source->geometry().type)));
    source->read(0, source->geometry().dims[2], buffer.data());
  });
  EXPECT_FALSE(whole.empty());
  EXPECT_EQ(slab, whole);
}

// ---- memory --------------------------------------------------------------------------------------

TEST(SlabSource, WorkingMemoryIsSmallAndIndependentOfTheVolume) {
  const TempDir dir;
  // 256 x 256 x 64 uint16 (8 MiB) in gzip: the source holds zlib state and buffers only.
  std::string data(std::size_t{256} * 256 * 64 * 2, '\0');
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>((i * 7919) >> 9);
  write_file(dir / "big.nrrd", "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 256 256 64\nencoding: gzip\n"
                               "endian: little\n\n" + compress(data, true));
  write_file(dir / "big_raw.nrrd", "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 256 256 64\nencoding: raw\n"
                                   "endian: little\n\n" + data);
  const auto gz = open_slab_source(dir / "big.nrrd");
  const auto raw = open_slab_source(dir / "big_raw.nrrd");
  std::vector<std::byte> slab(std::size_t{256} * 256 * 2 * 4);
  for (std::int64_t k = 0; k < 64; k += 4) {
    gz->read(k, k + 4, slab.data());
    raw->read(k, k + 4, slab.data());
    EXPECT_EQ(std::memcmp(slab.data(), data.data() + static_cast<std::size_t>(k) * 256 * 256 * 2, slab.size()), 0);
  }
  EXPECT_LT(gz->working_bytes(), 1u << 20);
  EXPECT_GT(gz->working_bytes(), 100u * 1024);  // zlib's window and buffers are counted
  EXPECT_LT(raw->working_bytes(), 64u * 1024);
}

}  // namespace
}  // namespace saddle::test

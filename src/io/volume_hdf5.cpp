// HDF5 reader through libhdf5's C API: one 3D dataset, named as FILE.h5:/path/to/dataset (or
// the file's only 3D dataset when the name is left out).
//
// HDF5 stores a dataset row-major with the slowest axis first, so a dataset of shape
// (Z, Y, X) is saddle's x-fastest volume of dims (X, Y, Z) without any reordering. Integer
// datasets of 8, 16 and 32 bits and float datasets of 32 and 64 bits are read in the stored
// type, converted to host byte order by HDF5 (H5Dread with the native type); contiguous,
// chunked and compressed layouts are HDF5's business (gzip/deflate and shuffle are built into
// Debian's library; a dataset whose filter is missing fails with HDF5's reason).
//
// Geometry from attributes of the dataset (docs/formats.md), in this order:
//   spacing, origin      3 numbers each, in x, y, z order (saddle's own names);
//   element_size_um      3 numbers in z, y, x order (ImageJ/ilastik/BigDataViewer), used for
//                        the spacing when there is no "spacing";
// then --spacing / --origin replace them.
//
// HDF5's automatic error printing is switched off (H5Eset_auto2) and the innermost message of
// its error stack becomes part of the one saddle::Error.
#include <fmt/format.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>

#include "io/read_progress.hpp"
#include "io/reader_module.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

void silence_hdf5() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
  H5Eclear2(H5E_DEFAULT);
}

// The most telling description on HDF5's error stack: one about a filter when there is one (a
// missing compression plugin is reported under a failed plugin-directory search), else the
// deepest, most specific one; `fallback` when the stack is empty.
std::string hdf5_reason(std::string_view fallback) {
  std::vector<std::string> descriptions;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        if (e && e->desc) static_cast<std::vector<std::string>*>(data)->push_back(e->desc);
        return 0;
      },
      &descriptions);
  H5Eclear2(H5E_DEFAULT);
  std::string reason = descriptions.empty() ? std::string(fallback) : descriptions.front();
  for (const std::string& d : descriptions) {
    if (d.find("filter") != std::string::npos) {
      reason = d;
      break;
    }
  }
  return printable(reason, 200);
}

// An HDF5 identifier closed with its own close function.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const noexcept { return id_; }
  bool valid() const noexcept { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};


// The sample type of an HDF5 datatype, or nullopt, with a name for listings and messages.
std::optional<ScalarType> sample_type(hid_t type, std::string& name) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER) {
    const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
    name = fmt::format("{}int{}", is_signed ? "" : "u", size * 8);
    switch (size) {
      case 1: return is_signed ? ScalarType::i8 : ScalarType::u8;
      case 2: return is_signed ? ScalarType::i16 : ScalarType::u16;
      case 4: return is_signed ? ScalarType::i32 : ScalarType::u32;
      default: return std::nullopt;
    }
  }
  if (cls == H5T_FLOAT) {
    name = fmt::format("float{}", size * 8);
    if (size == 4) return ScalarType::f32;
    if (size == 8) return ScalarType::f64;
    return std::nullopt;
  }
  const char* names[] = {"integer", "float", "time", "string", "bitfield", "opaque", "compound", "reference",
                         "enum", "variable-length", "array"};
  name = cls >= 0 && cls <= 10 ? names[cls] : "unknown";
  return std::nullopt;
}

hid_t native_type(ScalarType t) {
  switch (t) {
    case ScalarType::u8: return H5T_NATIVE_UINT8;
    case ScalarType::i8: return H5T_NATIVE_INT8;
    case ScalarType::u16: return H5T_NATIVE_UINT16;
    case ScalarType::i16: return H5T_NATIVE_INT16;
    case ScalarType::u32: return H5T_NATIVE_UINT32;
    case ScalarType::i32: return H5T_NATIVE_INT32;
    case ScalarType::f32: return H5T_NATIVE_FLOAT;
    case ScalarType::f64: break;
  }
  return H5T_NATIVE_DOUBLE;
}

std::vector<VolumeDataset> list_datasets(hid_t file) {
  std::vector<VolumeDataset> out;
  H5Ovisit(
      file, H5_INDEX_NAME, H5_ITER_INC,
      [](hid_t root, const char* name, const H5O_info_t* oinfo, void* data) -> herr_t {
        if (oinfo->type != H5O_TYPE_DATASET) return 0;
        auto& list = *static_cast<std::vector<VolumeDataset>*>(data);
        if (list.size() >= 10000) return 1;  // a listing, not an inventory: stop there
        Handle ds(H5Dopen2(root, name, H5P_DEFAULT), H5Dclose);
        if (!ds.valid()) return 0;
        Handle space(H5Dget_space(ds.get()), H5Sclose);
        Handle type(H5Dget_type(ds.get()), H5Tclose);
        VolumeDataset entry;
        entry.path = std::string("/") + name;
        const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
        if (rank > 0 && rank <= 32) {
          hsize_t dims[32];
          H5Sget_simple_extent_dims(space.get(), dims, nullptr);
          entry.shape.assign(dims, dims + rank);
        }
        const auto t = type.valid() ? sample_type(type.get(), entry.type) : std::nullopt;
        entry.readable = rank == 3 && t.has_value();
        list.push_back(std::move(entry));
        return 0;
      },
      &out);
  H5Eclear2(H5E_DEFAULT);
  return out;
}

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", shape[i]);
  return s + ")";
}

std::string readable_names(const std::vector<VolumeDataset>& list) {
  std::string names;
  std::size_t n = 0;
  for (const auto& d : list) {
    if (!d.readable) continue;
    if (++n > 8) {
      names += ", ...";
      break;
    }
    names += (names.empty() ? "" : ", ") + printable(d.path, 80);
  }
  return names;
}

// A numeric attribute of 3 values, as doubles; nullopt when absent.
std::optional<Vec3d> vec3_attribute(hid_t ds, const char* name, const std::string& context) {
  if (H5Aexists(ds, name) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return std::nullopt;
  }
  Handle attr(H5Aopen(ds, name, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) fail(context, fmt::format("attribute \"{}\" cannot be opened: {}", name, hdf5_reason("")));
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  const H5T_class_t cls = type.valid() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
  const hssize_t count = space.valid() ? H5Sget_simple_extent_npoints(space.get()) : -1;
  if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || count != 3) {
    fail(context, fmt::format("attribute \"{}\" must be 3 numbers; it holds {} value{}{}", name, count,
                              count == 1 ? "" : "s", cls != H5T_INTEGER && cls != H5T_FLOAT ? " that are not numbers"
                                                                                              : ""));
  }
  Vec3d v{};
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, v.data()) < 0) {
    fail(context, fmt::format("attribute \"{}\" cannot be read: {}", name, hdf5_reason("")));
  }
  return v;
}

bool dataset_path_exists(hid_t file, const std::string& path) {
  // Every link on the way must exist before H5Lexists may be asked about the next one.
  if (path.empty() || path[0] != '/') return false;
  std::size_t pos = 1;
  while (pos <= path.size()) {
    std::size_t next = path.find('/', pos);
    if (next == std::string::npos) next = path.size();
    const std::string prefix = path.substr(0, next);
    if (next > pos) {
      const htri_t e = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
      if (e <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return false;
      }
    }
    pos = next + 1;
  }
  return true;
}

Volume read_dataset(hid_t file, std::string dataset, const std::string& context, const VolumeLayout& layout,
                    VolumeInfo& info) {
  info.format = VolumeFormat::hdf5;
  if (layout.dims || layout.type || layout.endian || layout.header_skip) {
    throw Error(ErrorCode::usage, context,
                "--dims, --type, --endian and --header-skip describe raw files; an HDF5 dataset states its own layout",
                "leave them out (--spacing and --origin apply)");
  }
  if (dataset.empty()) {
    const auto list = list_datasets(file);
    const auto n = std::count_if(list.begin(), list.end(), [](const VolumeDataset& d) { return d.readable; });
    if (n != 1) {
      fail(context,
           n == 0 ? fmt::format("the file has no 3D dataset of a sample type saddle reads ({} dataset{} in all)",
                                list.size(), list.size() == 1 ? "" : "s")
                  : fmt::format("the file has {} 3D datasets ({}); name one", n, readable_names(list)),
           "name the dataset as FILE.h5:/path/to/dataset ('saddle info FILE.h5' lists them)");
    }
    dataset = std::find_if(list.begin(), list.end(), [](const VolumeDataset& d) { return d.readable; })->path;
    add_note(info, fmt::format("Read the file's only 3D dataset, {}.", printable(dataset, 200)));
  }
  const std::string where = fmt::format("dataset {}", printable(dataset, 200));
  if (!dataset_path_exists(file, dataset)) {
    const auto list = list_datasets(file);
    const std::string names = readable_names(list);
    fail(context, fmt::format("there is no {}{}", where,
                              names.empty() ? " (and no 3D dataset at all)" : fmt::format("; 3D datasets: {}", names)));
  }
  Handle ds(H5Dopen2(file, dataset.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) fail(context, fmt::format("{} cannot be opened: {}", where, hdf5_reason("not a dataset")));
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  if (!space.valid() || !type.valid()) fail(context, fmt::format("{}: {}", where, hdf5_reason("no dataspace")));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  hsize_t shape[32]{};
  if (rank > 0 && rank <= 32) H5Sget_simple_extent_dims(space.get(), shape, nullptr);
  if (rank != 3) {
    std::vector<std::uint64_t> s(shape, shape + std::max(rank, 0));
    fail(context, fmt::format("{} has {} dimension{} {}; saddle reads 3D datasets", where, rank, rank == 1 ? "" : "s",
                              shape_text(s)));
  }
  std::string type_name;
  const std::optional<ScalarType> t = sample_type(type.get(), type_name);
  if (!t) {
    fail(context, fmt::format("{} holds {} values; saddle reads 8-, 16- and 32-bit integers, float32 and float64",
                              where, type_name));
  }
  GridHeader grid;
  grid.type = *t;
  for (std::size_t a = 0; a < 3; ++a) {
    if (shape[2 - a] > static_cast<hsize_t>(INT64_MAX)) fail(context, fmt::format("{} is too large", where));
    grid.dims[a] = static_cast<std::int64_t>(shape[2 - a]);
  }
  require_dims(grid.dims, context, "the dataset's shape");
  if (const auto s = vec3_attribute(ds.get(), "spacing", context)) {
    grid.spacing = *s;
    add_note(info, "Spacing from the dataset's \"spacing\" attribute (x, y, z).");
  } else if (const auto e = vec3_attribute(ds.get(), "element_size_um", context)) {
    grid.spacing = {(*e)[2], (*e)[1], (*e)[0]};
    add_note(info, "Spacing from the dataset's \"element_size_um\" attribute (z, y, x order, micrometres).");
  }
  if (const auto o = vec3_attribute(ds.get(), "origin", context)) {
    grid.origin = *o;
    add_note(info, "Origin from the dataset's \"origin\" attribute (x, y, z).");
  }
  for (std::size_t a = 0; a < 3; ++a) {
    if (!std::isfinite(grid.spacing[a]) || grid.spacing[a] <= 0) {
      fail(context, fmt::format("{}: the spacing attribute gives {} along {}; spacings must be positive", where,
                                grid.spacing[a], "xyz"[a]));
    }
  }
  VolumeLayout geometry;
  geometry.spacing = layout.spacing;
  geometry.origin = layout.origin;
  apply_layout(grid, geometry, info);
  const std::uint64_t bytes = checked_byte_count(grid.dims, grid.type, context);
  // A header whose storage cannot back the samples is refused before allocating them: chunks
  // may be compressed and some never written (read as the fill value), so the bound is loose,
  // 65536 bytes of samples per stored byte; a dataset with no storage at all is all fill value
  // and is left to HDF5.
  const hsize_t stored = H5Dget_storage_size(ds.get());
  if (stored > 0 && stored < UINT64_MAX / 65536) {
    require_data(context, bytes, stored * 65536,
                 fmt::format("{} stores {} bytes, which cannot hold more than {}", where, stored, stored * 65536));
  }
  Volume volume = make_volume(grid, context);
  info.encoding = fmt::format("hdf5 {}", printable(dataset, 200));
  if (H5Dread(ds.get(), native_type(grid.type), H5S_ALL, H5S_ALL, H5P_DEFAULT, volume.bytes()) < 0) {
    fail(context, fmt::format("{} cannot be read: {}", where, hdf5_reason("HDF5 gave no reason")));
  }
  read_progress_add(bytes);
  return volume;
}

}  // namespace

Volume module::read_hdf5(const ByteSource& source, const std::string& dataset, const VolumeLayout& layout,
                         VolumeInfo& info) {
  const std::string& context = source.context();
  silence_hdf5();
  if (!has_hdf5_signature(source)) fail(context, "not an HDF5 file: no HDF5 signature at byte 0, 512, 1024, ...");
  std::optional<Handle> file;
  std::string image;
  if (source.in_memory()) {
    // The fuzzers' buffers: a file image on the core driver, never written back.
    image = source.read_prefix(0, static_cast<std::size_t>(source.size()));
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_fapl_core(fapl.get(), 64 * 1024, 0);
    H5Pset_file_image(fapl.get(), image.data(), image.size());
    file.emplace(H5Fopen(context.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
  } else {
    file.emplace(H5Fopen(source.path().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  }
  if (!file->valid()) fail(context, fmt::format("HDF5 cannot open the file: {}", hdf5_reason("unknown reason")));
  return read_dataset(file->get(), dataset, context, layout, info);
}

std::vector<VolumeDataset> module::list_hdf5_datasets(const ByteSource& source) {
  silence_hdf5();
  if (!has_hdf5_signature(source)) {
    throw Error(ErrorCode::bad_input, source.context(), "not an HDF5 file: no HDF5 signature at byte 0, 512, 1024, ...");
  }
  Handle file(H5Fopen(source.path().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) {
    throw Error(ErrorCode::bad_input, source.context(),
                fmt::format("HDF5 cannot open the file: {}", hdf5_reason("unknown reason")));
  }
  return list_datasets(file.get());
}

}  // namespace saddle::io_detail

// The HDF5 reader module's entry point (reader_module.hpp).
extern "C" const saddle::io_detail::ReaderModule* saddle_reader_module_v1(
    const saddle::io_detail::ReaderModuleHost* host) {
  using namespace saddle::io_detail;
  module::host = host;
  static const ReaderModule table = [] {
    ReaderModule t;
    t.read_hdf5 = [](const ByteSource& source, const std::string& dataset, const saddle::VolumeLayout& layout,
                     saddle::VolumeInfo& info, saddle::Volume& out) noexcept {
      return module::catching([&] { out = module::read_hdf5(source, dataset, layout, info); });
    };
    t.list_hdf5_datasets = [](const ByteSource& source, std::vector<saddle::VolumeDataset>& out) noexcept {
      return module::catching([&] { out = module::list_hdf5_datasets(source); });
    };
    return t;
  }();
  return &table;
}

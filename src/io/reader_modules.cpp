// Loads the reader modules (reader_module.hpp) on first use and forwards the TIFF, HDF5 and
// DICOM entry points to them.
//
// Where a module is looked for, in order (docs/architecture.md, "Reader modules"):
//   1. $SADDLE_MODULE_DIR, when set: there only (tests point it at a folder without modules);
//   2. the folder of the binary that holds this code (the program, a program linking the
//      static library, or the Python extension, whose package ships the modules beside it),
//      and that folder's SADDLE_MODULE_RELATIVE_DIR (bin/ -> lib/saddle/, the build tree's
//      tools/ -> lib/saddle/, the layout `cmake --install` makes);
//   3. SADDLE_MODULE_BUILD_DIR and SADDLE_MODULE_INSTALL_DIR, the absolute folders this build
//      writes them to and installs them in (test programs, installed programs elsewhere).
// A module found but not loadable (not a shared object, missing libraries, another build) ends
// the search: the error says why rather than trying older copies further on.
//
// A loaded module stays loaded until the process ends: dlclose would run GDCM's and HDF5's
// static destructors while their atexit handlers are still registered, and sanitizers report
// the code of an unloaded library as unknown.
#include <dlfcn.h>
#include <link.h>

#include <fmt/format.h>

#include <cstdlib>
#include <mutex>

#include "io/read_progress.hpp"
#include "io/reader_module.hpp"
#include "io/volume_dicom.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace saddle::io_detail {
namespace {

namespace fs = std::filesystem;

enum class Format { tiff, hdf5, dicom };

const char* module_name(Format f) {
  switch (f) {
    case Format::tiff: return "saddle_io_tiff.so";
    case Format::hdf5: return "saddle_io_hdf5.so";
    case Format::dicom: return "saddle_io_dicom.so";
  }
  return "";
}

const char* format_name(Format f) {
  switch (f) {
    case Format::tiff: return "TIFF";
    case Format::hdf5: return "HDF5";
    case Format::dicom: return "DICOM";
  }
  return "";
}

std::exception_ptr host_progress_add(std::uint64_t bytes) noexcept {
  return module::catching([&] { read_progress_add(bytes); });
}

const ReaderModuleHost kHost{&read_progress_total, &host_progress_add};

// Whether `address` lies in the program itself rather than in a shared object (the Python
// extension): the first object dl_iterate_phdr reports is the program.
bool in_main_program(std::uintptr_t address) {
  struct Query {
    std::uintptr_t address;
    bool inside = false;
  } query{address};
  ::dl_iterate_phdr(
      [](dl_phdr_info* info, std::size_t, void* data) {
        auto* q = static_cast<Query*>(data);
        for (int i = 0; i < info->dlpi_phnum; ++i) {
          const auto& segment = info->dlpi_phdr[i];
          const std::uintptr_t start = info->dlpi_addr + segment.p_vaddr;
          if (segment.p_type == PT_LOAD && q->address >= start && q->address - start < segment.p_memsz) q->inside = true;
        }
        return 1;
      },
      &query);
  return query.inside;
}

// The folders of step 2 and 3, without duplicates.
std::vector<fs::path> search_dirs() {
  std::vector<fs::path> dirs;
  auto add = [&](const fs::path& p) {
    if (p.empty()) return;
    const fs::path normal = p.lexically_normal();
    for (const fs::path& d : dirs) {
      if (d == normal) return;
    }
    dirs.push_back(normal);
  };
  std::error_code ec;
  fs::path binary;
  if (in_main_program(reinterpret_cast<std::uintptr_t>(&search_dirs))) {
    // dladdr names the program by its argv[0], which may be a bare name found on PATH.
    binary = fs::canonical("/proc/self/exe", ec);
  } else if (Dl_info self{}; ::dladdr(reinterpret_cast<const void*>(&search_dirs), &self) != 0 && self.dli_fname) {
    binary = fs::canonical(fs::path(self.dli_fname), ec);  // a shared object: the path it was loaded by
  }
  if (!ec && !binary.empty()) {
    add(binary.parent_path());
    add(binary.parent_path() / SADDLE_MODULE_RELATIVE_DIR);
  }
  add(SADDLE_MODULE_BUILD_DIR);
  add(SADDLE_MODULE_INSTALL_DIR);
  return dirs;
}

// The module's table, or the reason there is none (one clause, for an error line).
struct Loaded {
  const ReaderModule* table = nullptr;
  std::string problem;
};

Loaded open_module(const fs::path& file) {
  // RTLD_LOCAL: the module's copies of the library's symbols stay its own.
  void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = ::dlerror();
    // dlerror's text starts with the file's name.
    return {nullptr, why ? printable(why, 300) : fmt::format("{}: cannot be loaded", file.string())};
  }
  auto entry = reinterpret_cast<ReaderModuleEntry>(::dlsym(handle, kReaderModuleEntry));
  if (!entry) return {nullptr, fmt::format("{} is not a saddle reader module (no {})", file.string(), kReaderModuleEntry)};
  const ReaderModule* table = entry(&kHost);
  const ReaderModule expected;
  if (!table || table->abi != expected.abi || std::string_view(table->version) != expected.version ||
      !(table->layout == expected.layout)) {
    return {nullptr, fmt::format("{} belongs to another build of saddle (version {}, this is {})", file.string(),
                                 table ? table->version : "unknown", expected.version)};
  }
  return {table, {}};
}

Loaded find_module(Format f) {
  const char* name = module_name(f);
  if (const char* dir = std::getenv("SADDLE_MODULE_DIR"); dir && *dir) {
    const fs::path file = fs::path(dir) / name;
    std::error_code ec;
    if (!fs::exists(file, ec)) return {nullptr, fmt::format("{} is not in {} (SADDLE_MODULE_DIR)", name, dir)};
    return open_module(file);
  }
  const std::vector<fs::path> dirs = search_dirs();
  for (const fs::path& dir : dirs) {
    std::error_code ec;
    if (fs::exists(dir / name, ec)) return open_module(dir / name);
  }
  std::string where;
  for (const fs::path& dir : dirs) where += (where.empty() ? "" : ", ") + dir.string();
  return {nullptr, fmt::format("{} is not in {}", name, where)};
}

// The table of format f's module, loaded on the first call; Error(bad_input) naming `context`
// (the file being read) when it cannot be loaded. A failure is not remembered: a later call
// looks again.
const ReaderModule& reader_module(Format f, const std::string& context) {
  static std::mutex mutex;
  static const ReaderModule* tables[3] = {};
  const std::lock_guard<std::mutex> lock(mutex);
  const ReaderModule*& table = tables[static_cast<int>(f)];
  if (!table) {
    Loaded loaded = find_module(f);
    if (!loaded.table) {
      throw Error(ErrorCode::bad_input, context,
                  fmt::format("cannot read {} files: the {} reader module cannot be loaded: {}", format_name(f),
                              format_name(f), loaded.problem),
                  "reinstall saddle, or set SADDLE_MODULE_DIR to the folder holding its reader modules");
    }
    table = loaded.table;
  }
  return *table;
}

void rethrow_if(const std::exception_ptr& e) {
  if (e) std::rethrow_exception(e);
}

}  // namespace

Volume read_tiff(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info) {
  Volume out;
  rethrow_if(reader_module(Format::tiff, source.context()).read_tiff(source, layout, info, out));
  return out;
}

Volume read_tiff_stack(const std::filesystem::path& path, const VolumeLayout& layout, VolumeInfo& info) {
  Volume out;
  rethrow_if(reader_module(Format::tiff, path.string()).read_tiff_stack(path, layout, info, out));
  return out;
}

Volume read_hdf5(const ByteSource& source, const std::string& dataset, const VolumeLayout& layout, VolumeInfo& info) {
  Volume out;
  rethrow_if(reader_module(Format::hdf5, source.context()).read_hdf5(source, dataset, layout, info, out));
  return out;
}

Volume read_dicom(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info) {
  Volume out;
  rethrow_if(reader_module(Format::dicom, source.context()).read_dicom(source, layout, info, out));
  return out;
}

Volume read_dicom_directory(const std::filesystem::path& directory, const VolumeLayout& layout, VolumeInfo& info) {
  Volume out;
  rethrow_if(reader_module(Format::dicom, printable(directory.string()))
                 .read_dicom_directory(directory, layout, info, out));
  return out;
}

}  // namespace saddle::io_detail

namespace saddle {

std::vector<VolumeDataset> list_volume_datasets(const std::filesystem::path& path) {
  const io_detail::ByteSource source = io_detail::ByteSource::open_file(path, "HDF5 file");
  // Not HDF5 at all is said without the module.
  if (!io_detail::has_hdf5_signature(source)) {
    throw Error(ErrorCode::bad_input, source.context(), "not an HDF5 file: no HDF5 signature at byte 0, 512, 1024, ...");
  }
  std::vector<VolumeDataset> out;
  io_detail::rethrow_if(
      io_detail::reader_module(io_detail::Format::hdf5, source.context()).list_hdf5_datasets(source, out));
  return out;
}

}  // namespace saddle

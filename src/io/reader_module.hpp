// The volume readers that need large libraries (TIFF: libtiff; HDF5: libhdf5; DICOM: GDCM) are
// shared modules loaded on first use (reader_modules.cpp), so that a process that reads none
// of these formats pays neither for the dynamic loader relocating those libraries and theirs
// nor for GDCM's static initialisers (which load the DICOM dictionaries): docs/architecture.md,
// bench/README.md "Process start".
//
// A module is built from the same sources as the library that loads it and links the library
// statically, so its reader code is the one in-process readers would run; it exports one C
// function, kReaderModuleEntry, which takes the loading library's services (the read progress
// sink, which is per thread and must be the caller's, not the module's own copy) and returns
// its table. The table's functions take the library's own C++ types, so a module is refused
// unless its ABI number, version and the sizes of those types are the loader's; no exception
// crosses the C boundary: each function returns an exception_ptr, which the loader rethrows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "io/bytes_source.hpp"
#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::io_detail {

// Raised whenever the table or the types it passes change.
inline constexpr std::uint32_t kReaderModuleAbi = 1;
inline constexpr const char* kReaderModuleEntry = "saddle_reader_module_v1";

// What the loading library lends a module.
struct ReaderModuleHost {
  void (*progress_total)(std::uint64_t bytes) noexcept;
  std::exception_ptr (*progress_add)(std::uint64_t bytes) noexcept;  // a callback may throw (stop)
};

// The sizes that must agree between the loader and a module (same build, same flags).
struct ReaderModuleLayout {
  std::size_t volume = sizeof(Volume);
  std::size_t volume_info = sizeof(VolumeInfo);
  std::size_t volume_layout = sizeof(VolumeLayout);
  std::size_t byte_source = sizeof(ByteSource);
  bool operator==(const ReaderModuleLayout&) const = default;
};

// One module's functions; a format leaves the others null. Each returns null on success and
// the exception the reader threw otherwise.
struct ReaderModule {
  std::uint32_t abi = kReaderModuleAbi;
  const char* version = SADDLE_VERSION_STRING;
  ReaderModuleLayout layout;
  // TIFF
  std::exception_ptr (*read_tiff)(const ByteSource&, const VolumeLayout&, VolumeInfo&, Volume&) noexcept = nullptr;
  std::exception_ptr (*read_tiff_stack)(const std::filesystem::path&, const VolumeLayout&, VolumeInfo&,
                                        Volume&) noexcept = nullptr;
  // HDF5
  std::exception_ptr (*read_hdf5)(const ByteSource&, const std::string& dataset, const VolumeLayout&, VolumeInfo&,
                                  Volume&) noexcept = nullptr;
  std::exception_ptr (*list_hdf5_datasets)(const ByteSource&, std::vector<VolumeDataset>&) noexcept = nullptr;
  // DICOM
  std::exception_ptr (*read_dicom)(const ByteSource&, const VolumeLayout&, VolumeInfo&, Volume&) noexcept = nullptr;
  std::exception_ptr (*read_dicom_directory)(const std::filesystem::path&, const VolumeLayout&, VolumeInfo&,
                                             Volume&) noexcept = nullptr;
};

using ReaderModuleEntry = const ReaderModule* (*)(const ReaderModuleHost*);

// The readers' own entry points, defined in the modules' sources (volume_tiff.cpp,
// volume_hdf5.cpp, volume_dicom.cpp) and called only through a module's table.
namespace module {
Volume read_tiff(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info);
Volume read_tiff_stack(const std::filesystem::path& path, const VolumeLayout& layout, VolumeInfo& info);
Volume read_hdf5(const ByteSource& source, const std::string& dataset, const VolumeLayout& layout, VolumeInfo& info);
std::vector<VolumeDataset> list_hdf5_datasets(const ByteSource& source);
Volume read_dicom(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info);
Volume read_dicom_directory(const std::filesystem::path& directory, const VolumeLayout& layout, VolumeInfo& info);

// The host's services, for read_progress_bridge.cpp (set by each module's entry point).
extern const ReaderModuleHost* host;

// Runs `body`, returning what it throws.
template <class F>
std::exception_ptr catching(F&& body) noexcept {
  try {
    body();
    return nullptr;
  } catch (...) {
    return std::current_exception();
  }
}
}  // namespace module

}  // namespace saddle::io_detail

// Each module defines it (visibility default: the only symbol a module exports).
extern "C" __attribute__((visibility("default"))) const saddle::io_detail::ReaderModule* saddle_reader_module_v1(
    const saddle::io_detail::ReaderModuleHost* host);

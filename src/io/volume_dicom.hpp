// The DICOM reader (GDCM, in the reader module saddle_io_dicom: reader_module.hpp): one file
// (single- or multi-frame) or a directory of series. Detection (volume_detect.cpp) needs no GDCM.
#pragma once

#include <filesystem>
#include <string_view>
#include <vector>

#include "io/bytes_source.hpp"
#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::io_detail {

// "DICM" at byte 128, after the preamble (PS3.10 7.1).
bool has_dicom_magic(std::string_view head) noexcept;
// A directory that holds at least one file with the DICOM magic or a .dcm name (searched
// recursively).
bool is_dicom_directory(const std::filesystem::path& path);

// The files below `directory` that read_dicom_directory reads (a DICM magic or a .dcm name),
// sorted by path.
std::vector<std::filesystem::path> dicom_candidate_files(const std::filesystem::path& directory);

// One DICOM file, from a file or from memory (the fuzzer).
Volume read_dicom(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info);
// Every DICOM file below `directory`; builds one series (layout.dicom_series, or the largest).
Volume read_dicom_directory(const std::filesystem::path& directory, const VolumeLayout& layout, VolumeInfo& info);

}  // namespace saddle::io_detail

// Telling a TIFF stack, an HDF5 file or dataset and a DICOM file or directory from other
// inputs: no format library is needed for it, so these stay in the library, and the reader
// modules (reader_module.hpp) are loaded only once an input is known to be theirs.
#include <algorithm>
#include <cstring>
#include <fstream>

#include "io/volume_dicom.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {

namespace fs = std::filesystem;

namespace {

constexpr unsigned char hdf5_signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};

bool has_dcm_extension(const fs::path& path) { return lowercase(path.extension().string()) == ".dcm"; }

bool file_has_magic(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  char head[132];
  if (!file.read(head, sizeof head)) return false;
  return has_dicom_magic(std::string_view(head, sizeof head));
}

}  // namespace

std::vector<fs::path> dicom_candidate_files(const fs::path& directory) {
  std::vector<fs::path> out;
  std::error_code ec;
  fs::recursive_directory_iterator it(directory, fs::directory_options::skip_permission_denied, ec);
  for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code status_ec;
    if (!it->is_regular_file(status_ec)) continue;
    if (has_dcm_extension(it->path()) || file_has_magic(it->path())) out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool has_dicom_magic(std::string_view head) noexcept {
  return head.size() >= 132 && head.substr(128, 4) == "DICM";
}

bool is_dicom_directory(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return false;
  fs::recursive_directory_iterator it(path, fs::directory_options::skip_permission_denied, ec);
  for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code status_ec;
    if (it->is_regular_file(status_ec) && (has_dcm_extension(it->path()) || file_has_magic(it->path()))) return true;
  }
  return false;
}

bool is_tiff_name(const std::filesystem::path& p) {
  const std::string ext = lowercase(p.extension().string());
  return ext == ".tif" || ext == ".tiff";
}

bool is_tiff_stack_input(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
      if (is_tiff_name(entry.path()) && entry.is_regular_file(ec)) return true;
    }
    return false;
  }
  return path.filename().string().find('%') != std::string::npos && is_tiff_name(path) &&
         !std::filesystem::exists(path, ec);
}

bool has_hdf5_signature(const ByteSource& source) {
  // The superblock is at 0, 512, 1024, 2048, ... (after a user block).
  for (std::uint64_t at = 0; at + 8 <= source.size() && at <= (std::uint64_t{1} << 20); at = at ? at * 2 : 512) {
    unsigned char b[8];
    if (source.read_some(at, b, 8) == 8 && std::memcmp(b, hdf5_signature, 8) == 0) return true;
  }
  return false;
}

std::optional<std::pair<std::filesystem::path, std::string>> split_hdf5_input(const std::filesystem::path& path) {
  const std::string s = path.string();
  std::error_code ec;
  for (std::size_t colon = s.find(':'); colon != std::string::npos; colon = s.find(':', colon + 1)) {
    const std::filesystem::path file = s.substr(0, colon);
    if (colon + 1 < s.size() && s[colon + 1] == '/' && std::filesystem::is_regular_file(file, ec)) {
      return std::pair{file, s.substr(colon + 1)};
    }
  }
  return std::nullopt;
}

}  // namespace saddle::io_detail

namespace saddle {

bool is_hdf5_input(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::path file = path;
  if (!std::filesystem::is_regular_file(path, ec)) {
    const auto split = io_detail::split_hdf5_input(path);
    if (!split) return false;
    file = split->first;
  }
  try {
    return io_detail::has_hdf5_signature(io_detail::ByteSource::open_file(file));
  } catch (const Error&) {
    return false;
  }
}

}  // namespace saddle

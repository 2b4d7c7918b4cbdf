// read_volume: picks the reader by file extension (case-insensitive, ".nii.gz" included), then
// by magic bytes (NRRD000N, MetaImage keys, "# vtk DataFile", "<?xml"/"<VTKFile", NIfTI-1's
// sizeof_hdr 348, or a gzip stream holding one), and falls back to raw when the caller gave
// dims and type for a file with no recognised header.
#include <fmt/format.h>

#include <cstring>
#include <new>
#include <unordered_set>

#include "io/read_progress.hpp"
#include "io/volume_dicom.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle {

std::string_view volume_format_name(VolumeFormat f) {
  switch (f) {
    case VolumeFormat::raw: return "raw";
    case VolumeFormat::nrrd: return "nrrd";
    case VolumeFormat::metaimage: return "metaimage";
    case VolumeFormat::vtk_legacy: return "vtk_legacy";
    case VolumeFormat::vtk_xml: return "vtk_xml";
    case VolumeFormat::nifti: return "nifti";
    case VolumeFormat::tiff: return "tiff";
    case VolumeFormat::hdf5: return "hdf5";
    case VolumeFormat::dicom: return "dicom";
  }
  return "unknown";
}

namespace io_detail {
namespace {

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

bool is_nifti_header(const unsigned char* b) {
  const bool le = b[0] == 0x5c && b[1] == 0x01 && b[2] == 0 && b[3] == 0;
  const bool be = b[0] == 0 && b[1] == 0 && b[2] == 0x01 && b[3] == 0x5c;
  return le || be;
}

// A MetaImage header starts with "Key = Value" lines using MetaIO's keys.
bool looks_like_metaimage(std::string_view head) {
  static constexpr std::string_view keys[] = {"ObjectType", "NDims", "ObjectSubType", "Comment", "TransformType",
                                              "DimSize"};
  const std::string_view first = trim(head.substr(0, head.find('\n')));
  const std::size_t eq = first.find('=');
  if (eq == std::string_view::npos) return false;
  const std::string_view key = trim(first.substr(0, eq));
  for (std::string_view k : keys) {
    if (iequals(key, k)) return true;
  }
  return false;
}

}  // namespace

std::optional<VolumeFormat> volume_format_from_extension(const std::filesystem::path& path) {
  const std::string name = lowercase(path.filename().string());
  if (ends_with(name, ".nii.gz") || ends_with(name, ".nii")) return VolumeFormat::nifti;
  if (ends_with(name, ".nrrd") || ends_with(name, ".nhdr")) return VolumeFormat::nrrd;
  if (ends_with(name, ".mha") || ends_with(name, ".mhd")) return VolumeFormat::metaimage;
  if (ends_with(name, ".vtk")) return VolumeFormat::vtk_legacy;
  if (ends_with(name, ".vti")) return VolumeFormat::vtk_xml;
  if (ends_with(name, ".raw") || ends_with(name, ".bin")) return VolumeFormat::raw;
  if (ends_with(name, ".hdr") || ends_with(name, ".img")) return VolumeFormat::nifti;  // a .hdr/.img pair
  if (ends_with(name, ".tif") || ends_with(name, ".tiff")) return VolumeFormat::tiff;
  if (ends_with(name, ".h5") || ends_with(name, ".hdf5") || ends_with(name, ".he5")) return VolumeFormat::hdf5;
  if (ends_with(name, ".dcm")) return VolumeFormat::dicom;
  return std::nullopt;
}

std::optional<VolumeFormat> sniff_volume_format(const ByteSource& source) {
  const std::string head = source.read_prefix(0, 1024);
  const std::string_view h = head;
  if (h.substr(0, 7) == "NRRD000") return VolumeFormat::nrrd;
  if (istarts_with(trim(h), "# vtk DataFile")) return VolumeFormat::vtk_legacy;
  std::string_view text = h;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 byte order mark
  text = trim(text);
  if ((text.substr(0, 5) == "<?xml" || text.substr(0, 8) == "<VTKFile") && h.find("<VTKFile") != std::string::npos) {
    return VolumeFormat::vtk_xml;
  }
  if (looks_like_metaimage(text)) return VolumeFormat::metaimage;
  if (has_dicom_magic(h)) return VolumeFormat::dicom;
  if (head.size() >= 348 && is_nifti_header(reinterpret_cast<const unsigned char*>(head.data())) &&
      std::memcmp(head.data() + 344, "n+1", 4) == 0) {
    return VolumeFormat::nifti;
  }
  if (head.size() >= 540 && std::memcmp(head.data() + 4, "n+2\0\r\n\032\n", 8) == 0) return VolumeFormat::nifti;
  if (h.substr(0, 4) == std::string_view("II*\0", 4) || h.substr(0, 4) == std::string_view("MM\0*", 4) ||
      h.substr(0, 4) == std::string_view("II+\0", 4) || h.substr(0, 4) == std::string_view("MM\0+", 4)) {
    return VolumeFormat::tiff;
  }
  if (has_hdf5_signature(source)) return VolumeFormat::hdf5;
  if (head.size() >= 2 && static_cast<unsigned char>(head[0]) == 0x1f && static_cast<unsigned char>(head[1]) == 0x8b) {
    // A gzip stream: a .nii.gz under another name if its first bytes are a NIfTI-1 header.
    try {
      Inflater inflater(source, 0, source.size());
      unsigned char b[4];
      inflater.read_exact(b, 4, "the first bytes");
      if (is_nifti_header(b)) return VolumeFormat::nifti;
      const bool nifti2 = (b[0] == 0x1c && b[1] == 0x02 && b[2] == 0 && b[3] == 0) ||
                          (b[0] == 0 && b[1] == 0 && b[2] == 0x02 && b[3] == 0x1c);
      if (nifti2) return VolumeFormat::nifti;
    } catch (const Error&) {
      return std::nullopt;  // not a readable gzip stream: not a format we know
    }
  }
  return std::nullopt;
}

VolumeFormat volume_format_of(const ByteSource& source, const VolumeLayout& layout) {
  std::optional<VolumeFormat> format = volume_format_from_extension(source.path());
  if (!format) format = sniff_volume_format(source);
  if (!format) {
    if (!layout.dims || !layout.type) {
      throw Error(ErrorCode::bad_input, source.context(),
                  "unknown volume format: the extension is not one saddle knows and the file starts with no "
                  "recognised header",
                  "give --dims and --type to read it as raw");
    }
    format = VolumeFormat::raw;
  }
  return *format;
}

Volume read_volume_source(const ByteSource& source, const VolumeLayout& layout, VolumeInfo* info) {
  VolumeInfo local;
  VolumeInfo& out = info ? *info : local;
  out = VolumeInfo{};
  switch (volume_format_of(source, layout)) {
    case VolumeFormat::raw: return read_raw(source, layout, out);
    case VolumeFormat::nrrd: return read_nrrd(source, layout, out);
    case VolumeFormat::metaimage: return read_metaimage(source, layout, out);
    case VolumeFormat::vtk_legacy: return read_vtk_legacy(source, layout, out);
    case VolumeFormat::vtk_xml: return read_vti(source, layout, out);
    case VolumeFormat::nifti: return read_nifti(source, layout, out);
    case VolumeFormat::tiff: return read_tiff(source, layout, out);
    case VolumeFormat::hdf5: return read_hdf5(source, {}, layout, out);
    case VolumeFormat::dicom: return read_dicom(source, layout, out);
  }
  throw Error(ErrorCode::internal, source.context(), "unhandled volume format");
}

}  // namespace io_detail

Volume read_volume(const std::filesystem::path& path, const VolumeLayout& layout, VolumeInfo* info,
                   const std::function<void(double)>& progress) {
  io_detail::ReadProgressScope scope(progress);
  // Inputs that are not one file read from its start: standard input, an HDF5 dataset, a TIFF
  // stack, a DICOM directory. Each reader fills info->files itself. (A directory without DICOM
  // files is left to the TIFF stack reader.)
  const bool dicom_directory = path != "-" && io_detail::is_dicom_directory(path);
  if (path == "-" || dicom_directory || io_detail::split_hdf5_input(path) || io_detail::is_tiff_stack_input(path)) {
    VolumeInfo local;
    VolumeInfo& out = info ? *info : local;
    out = VolumeInfo{};
    try {
      Volume volume = [&] {
        if (path == "-") return io_detail::read_volume_stream(0, "standard input", layout, out);
        if (dicom_directory) return io_detail::read_dicom_directory(path, layout, out);
        if (const auto split = io_detail::split_hdf5_input(path)) {
          const auto source = io_detail::ByteSource::open_file(split->first, "HDF5 file");
          out.files.push_back(split->first);
          return io_detail::read_hdf5(source, split->second, layout, out);
        }
        return io_detail::read_tiff_stack(path, layout, out);
      }();
      scope.finish();
      return volume;
    } catch (const std::bad_alloc&) {
      throw Error(ErrorCode::too_large, path.string(), "out of memory while reading the volume",
                  "use a machine with more memory");
    }
  }
  const io_detail::ByteSource source = io_detail::ByteSource::open_file(path, "volume file");
  try {
    Volume volume = io_detail::read_volume_source(source, layout, info);
    if (info) {
      // Readers open a detached file twice (checked first, read later): list each once.
      std::unordered_set<std::string> seen;
      for (const std::filesystem::path& file : source.opened_files()) {
        if (seen.insert(file.string()).second) info->files.push_back(file);
      }
    }
    scope.finish();
    return volume;
  } catch (const std::bad_alloc&) {
    // The samples' own allocation says how many bytes it wanted (make_volume); this is any
    // other: a header's strings, a decode buffer, a file list.
    throw Error(ErrorCode::too_large, source.context(),
                fmt::format("out of memory while reading the volume ({} bytes of file)", source.size()),
                "use a machine with more memory");
  }
}

}  // namespace saddle

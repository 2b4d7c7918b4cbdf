// saddle — open_slab_source for raw files only: a stand-in until the slab readers of every
// streamable format (NRRD, MetaImage, NIfTI, VTK legacy, VTI) replace this file. A raw volume
// is described by the caller's layout alone, so its layers are read with pread at their
// offsets; every other format is refused as one that cannot stream.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace {

class RawSlabSource final : public SlabSource {
 public:
  RawSlabSource(const std::filesystem::path& path, const VolumeLayout& layout) : name_(path.string()) {
    const io_detail::GridHeader header = io_detail::raw_header(layout, name_, info_);
    info_.files.push_back(path);
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      const int e = errno;
      throw Error(ErrorCode::bad_input, name_, fmt::format("cannot open: {}", std::strerror(e)));
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw Error(ErrorCode::bad_input, name_, "not a regular file: a raw volume is streamed from a file");
    }
    const std::uint64_t bytes = io_detail::checked_byte_count(header.dims, header.type, name_);
    skip_ = layout.header_skip.value_or(0);
    const auto size = static_cast<std::uint64_t>(st.st_size);
    if (skip_ > size) {
      ::close(fd_);
      throw Error(ErrorCode::bad_input, name_,
                  fmt::format("header skip of {} bytes is past the end of the file ({} bytes)", skip_, size));
    }
    try {
      io_detail::require_exact_data(name_, bytes, size - skip_,
                                    skip_ ? fmt::format("file has {} after skipping {}", size - skip_, skip_)
                                          : fmt::format("file has {}", size - skip_),
                                    fmt::format("dims {} x {} x {} of {} say", header.dims[0], header.dims[1],
                                                header.dims[2], scalar_name(header.type)),
                                    "check --dims, --type and --header-skip");
    } catch (...) {
      ::close(fd_);
      throw;
    }
    swap_ = header.endian != Endian::little;
    geometry_.type = header.type;
    geometry_.dims = header.dims;
    geometry_.strides = {1, header.dims[0], header.dims[0] * header.dims[1]};
    geometry_.spacing = header.spacing;
    geometry_.origin = header.origin;
    require_valid_direction(geometry_.direction, name_);
  }
  ~RawSlabSource() override { ::close(fd_); }

  const VolumeView& geometry() const noexcept override { return geometry_; }
  const VolumeInfo& info() const noexcept override { return info_; }
  std::uint64_t working_bytes() const noexcept override { return 0; }

  void read(std::int64_t k0, std::int64_t k1, std::byte* out) override {
    const std::uint64_t layer =
        static_cast<std::uint64_t>(geometry_.dims[0] * geometry_.dims[1]) * scalar_size(geometry_.type);
    std::uint64_t offset = skip_ + static_cast<std::uint64_t>(k0) * layer;
    std::uint64_t left = static_cast<std::uint64_t>(k1 - k0) * layer;
    std::byte* p = out;
    while (left > 0) {
      const ssize_t n = ::pread(fd_, p, std::min<std::uint64_t>(left, std::uint64_t{1} << 30), static_cast<off_t>(offset));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int e = n < 0 ? errno : 0;
        throw Error(ErrorCode::bad_input, name_,
                    e ? fmt::format("cannot read layers {} to {}: {}", k0, k1 - 1, std::strerror(e))
                      : fmt::format("the file ended while reading layers {} to {}", k0, k1 - 1));
      }
      p += n;
      offset += static_cast<std::uint64_t>(n);
      left -= static_cast<std::uint64_t>(n);
    }
    if (swap_) {
      const std::size_t size = scalar_size(geometry_.type);
      for (std::byte* q = out; q < p; q += size) std::reverse(q, q + size);
    }
  }

 private:
  std::string name_;
  VolumeInfo info_;
  VolumeView geometry_;
  int fd_ = -1;
  std::uint64_t skip_ = 0;
  bool swap_ = false;
};

bool headerless(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* known : {".nrrd", ".nhdr", ".mha", ".mhd", ".vtk", ".vti", ".nii", ".gz", ".hdr", ".img", ".tif",
                            ".tiff", ".h5", ".hdf5", ".dcm"})
    if (ext == known) return false;
  return true;
}

}  // namespace

std::unique_ptr<SlabSource> open_slab_source(const std::filesystem::path& path, const VolumeLayout& layout) {
  if (layout.dims && layout.type && headerless(path)) return std::make_unique<RawSlabSource>(path, layout);
  throw Error(ErrorCode::bad_input, path.string(), "cannot stream: this build reads only raw volumes a slab at a time",
              "read it whole (drop --memory-limit), or convert it to raw");
}

}  // namespace saddle

// Volumes from a stream that cannot seek (standard input, a pipe): the input path "-".
//
// Two forms are read: raw samples described by the caller's layout (--dims, --type, --endian,
// --header-skip, --spacing, --origin), read straight into the volume; and NRRD with attached
// data (raw, gzip, ascii, ... whatever the NRRD reader takes), detected by its "NRRD000" magic
// and buffered whole before parsing, since its header's length is known only once read (peak
// memory: the stream plus the volume). Every other format needs to seek (a TIFF's directories,
// HDF5's B-trees) or names other files, and is refused with one line saying so.
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

#include "io/read_progress.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

// Reads up to `n` bytes, retrying short reads and EINTR; returns how many arrived (< n: the end).
std::size_t read_full(int fd, void* dst, std::size_t n, const std::string& context) {
  std::size_t got = 0;
  auto* p = static_cast<unsigned char*>(dst);
  while (got < n) {
    const ssize_t r = ::read(fd, p + got, n - got);
    if (r == 0) break;
    if (r < 0) {
      if (errno == EINTR) continue;
      fail(context, fmt::format("reading failed: {}", std::strerror(errno)));
    }
    got += static_cast<std::size_t>(r);
  }
  return got;
}

// The format a stream's first bytes show, for the refusal message.
std::string_view recognised(std::string_view head) {
  if (head.size() >= 4 && (head.substr(0, 4) == std::string_view("II*\0", 4) ||
                           head.substr(0, 4) == std::string_view("MM\0*", 4))) return "TIFF";
  if (head.size() >= 8 && head.substr(0, 8) == std::string_view("\x89HDF\r\n\x1a\n", 8)) return "HDF5";
  if (head.size() >= 2 && head[0] == '\x1f' && head[1] == '\x8b') return "gzip (.nii.gz?)";
  if (head.size() >= 4 && (head.substr(0, 4) == std::string_view("\x5c\x01\0\0", 4) ||
                           head.substr(0, 4) == std::string_view("\0\0\x01\x5c", 4) ||
                           head.substr(0, 4) == std::string_view("\x1c\x02\0\0", 4)))
    return "NIfTI";
  if (head.substr(0, 5) == "<?xml" || head.substr(0, 5) == "<VTKF") return "VTK XML";
  if (head.substr(0, 5) == "# vtk") return "VTK legacy";
  return {};
}

}  // namespace

Volume read_volume_stream(int fd, const std::string& context, const VolumeLayout& layout, VolumeInfo& info) {
  char head[8];
  const std::size_t have = read_full(fd, head, sizeof head, context);
  const std::string_view prefix(head, have);
  if (prefix.substr(0, 7) == "NRRD000") {
    std::string buffer(prefix);
    for (;;) {
      const std::size_t old = buffer.size();
      buffer.resize(old + (std::size_t{1} << 20));
      const std::size_t got = read_full(fd, buffer.data() + old, std::size_t{1} << 20, context);
      buffer.resize(old + got);
      if (got == 0) break;
    }
    const ByteSource source = ByteSource::from_memory(buffer, context);
    info.format = VolumeFormat::nrrd;
    return read_nrrd(source, layout, info);
  }
  if (!layout.dims || !layout.type) {
    const std::string_view format = recognised(prefix);
    if (!format.empty()) {
      fail(context, fmt::format("the stream is {}; from standard input saddle reads only raw samples and NRRD with "
                                "attached data (other formats need to seek or name other files)", format),
           "save the stream to a file and give its name");
    }
    fail(context, "the stream starts with no NRRD header; raw samples on standard input need --dims and --type",
         "give --dims NX NY NZ and --type T, or send an NRRD stream");
  }
  const GridHeader header = raw_header(layout, context, info);
  const std::uint64_t bytes = checked_byte_count(header.dims, header.type, context);
  const std::uint64_t skip = layout.header_skip.value_or(0);

  // The prefix already read counts against the skip first, then against the samples.
  std::uint64_t prefix_used = std::min<std::uint64_t>(skip, have);
  std::uint64_t skipped = prefix_used;
  char discard[65536];
  while (skipped < skip) {
    const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(sizeof discard, skip - skipped));
    const std::size_t got = read_full(fd, discard, want, context);
    if (got == 0) fail(context, fmt::format("the stream ended after {} bytes, inside the {}-byte header skip", skipped, skip));
    skipped += got;
  }
  Volume volume = make_volume(header, context);
  std::uint64_t filled = std::min<std::uint64_t>(have - prefix_used, bytes);
  std::memcpy(volume.bytes(), head + prefix_used, static_cast<std::size_t>(filled));
  read_progress_add(filled);
  const bool prefix_excess = have - prefix_used > bytes;
  while (filled < bytes) {
    const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(bytes - filled, std::uint64_t{1} << 24));
    const std::size_t got = read_full(fd, volume.bytes() + filled, want, context);
    filled += got;
    read_progress_add(got);
    if (got < want) break;
  }
  const std::string claim = fmt::format("dims {} x {} x {} of {} say", header.dims[0], header.dims[1],
                                        header.dims[2], scalar_name(header.type));
  if (filled < bytes) {
    fail(context, fmt::format("{} {} bytes of data, the stream has {}", claim, bytes, filled),
         "check --dims, --type and --header-skip");
  }
  char extra = 0;
  if (prefix_excess || read_full(fd, &extra, 1, context) == 1) {
    fail(context, fmt::format("{} {} bytes of data, the stream has more: data beyond the samples", claim, bytes),
         "check --dims, --type and --header-skip");
  }
  to_host_order(volume, header.endian);
  return volume;
}

}  // namespace saddle::io_detail

// open_slab_source: a volume file read a range of z-layers at a time, for out-of-core extraction
// and verification. The format readers parse and check the header exactly as read_volume does,
// but instead of reading they describe where the samples lie (SamplePlan: one piece per data
// file or compressed block); this file reads those pieces on demand:
//  - stored samples with pread at their offsets (nothing beyond the requested layers is read);
//  - zlib/gzip pieces with one streaming inflater, which moves forward by decoding and starts
//    again from the piece's beginning when a read goes backwards. When a piece's last sample
//    has been read, the stream's end is checked (CRC, data beyond the samples) as read_volume
//    does, so a damaged stream fails on the read that reaches it.
// Samples come out in host byte order and, for NIfTI scl_slope/scl_inter, rescaled with
// read_volume's type rule. That rule looks at the stored range when the map keeps integers, so
// such files are decoded once at open to find it.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>
#include <system_error>
#include <unordered_set>

#include "core/dispatch.hpp"
#include "io/volume_dicom.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace io_detail {
namespace {

// Memory an open inflater holds: its 64 KiB input buffer, zlib's 32 KiB window and ~7 KiB
// state, the file stream's buffer, and the 16 KiB scratch that skipping decodes into.
constexpr std::uint64_t inflate_working_bytes = (64 + 32 + 8 + 8 + 16) * 1024;
// The buffer in which open() scans the stored samples for their range (rescaled integers only).
constexpr std::uint64_t range_scan_bytes = 1 << 20;

[[noreturn]] void refuse(const std::string& context, std::string_view what) {
  throw Error(ErrorCode::bad_input, context, fmt::format("{} cannot be read a slab at a time", what),
              "read the volume whole, without a memory limit, or convert it to raw or gzip NRRD");
}

class PlanSlabSource final : public SlabSource {
 public:
  PlanSlabSource(SamplePlan plan, VolumeInfo info, std::string context)
      : plan_(std::move(plan)), info_(std::move(info)), context_(std::move(context)) {
    const GridHeader& g = plan_.grid;
    // The checks make_volume makes on the geometry, with its messages.
    require_dims(g.dims, context_, "the header");
    require_valid_direction(g.direction, context_);
    stored_bytes_ = checked_byte_count(g.dims, g.type, context_);
    {
      Volume probe(Index3{2, 2, 2}, ScalarType::u8, context_);
      probe.set_spacing(g.spacing, context_);
      probe.set_origin(g.origin, context_);
      probe.set_direction(g.direction, context_);
    }
    std::uint64_t sum = 0;
    for (const SamplePiece& p : plan_.pieces) {
      piece_begin_.push_back(sum);
      sum += p.bytes;
    }
    if (sum != stored_bytes_) {
      throw Error(ErrorCode::internal, context_,
                  fmt::format("the data pieces hold {} bytes, the volume {}", sum, stored_bytes_));
    }
    layer_samples_ = static_cast<std::uint64_t>(g.dims[0]) * static_cast<std::uint64_t>(g.dims[1]);
    view_.type = g.type;
    view_.dims = g.dims;
    view_.strides = {1, g.dims[0], g.dims[0] * g.dims[1]};
    view_.spacing = g.spacing;
    view_.origin = g.origin;
    view_.direction = g.direction;
    if (plan_.rescale) choose_rescaled_type();
  }

  ~PlanSlabSource() override { close_file(); }
  PlanSlabSource(const PlanSlabSource&) = delete;
  PlanSlabSource& operator=(const PlanSlabSource&) = delete;

  const VolumeView& geometry() const noexcept override { return view_; }
  const VolumeInfo& info() const noexcept override { return info_; }

  void read(std::int64_t k0, std::int64_t k1, std::byte* out) override {
    if (k0 < 0 || k1 <= k0 || k1 > view_.dims[2] || out == nullptr) {
      throw Error(ErrorCode::internal, context_,
                  fmt::format("slab read of layers [{}, {}) outside the volume's {} layers", k0, k1, view_.dims[2]));
    }
    const ScalarType stored = plan_.grid.type;
    const std::uint64_t count = static_cast<std::uint64_t>(k1 - k0) * layer_samples_;
    const std::uint64_t so = scalar_size(view_.type), ss = scalar_size(stored);
    // A wider result type: the stored samples go to the end of `out` and are widened forward
    // in place (sample i is read before any write reaches its bytes).
    std::byte* stored_at = out + count * (so - ss);
    const std::uint64_t first = static_cast<std::uint64_t>(k0) * layer_samples_ * ss;
    read_stored(first, first + count * ss, stored_at);
    to_host_order(stored_at, stored, count, plan_.grid.endian);
    if (plan_.rescale) rescale(stored_at, out, count);
  }

  void prefetch(std::int64_t k0, std::int64_t k1) noexcept override {
    if (plan_.compressed || fd_ < 0 || k0 < 0 || k1 <= k0 || k1 > view_.dims[2]) return;
    const std::uint64_t ss = scalar_size(plan_.grid.type);
    std::uint64_t b0 = static_cast<std::uint64_t>(k0) * layer_samples_ * ss;
    const std::uint64_t b1 = static_cast<std::uint64_t>(k1) * layer_samples_ * ss;
    auto idx = static_cast<std::size_t>(std::upper_bound(piece_begin_.begin(), piece_begin_.end(), b0) -
                                        piece_begin_.begin() - 1);
    // Only pieces of the file already open: a series of files is read ahead one file at a time
    // by the kernel's own readahead.
    for (; b0 < b1 && idx < plan_.pieces.size(); ++idx) {
      const SamplePiece& piece = plan_.pieces[idx];
      const std::uint64_t begin = piece_begin_[idx];
      const std::uint64_t n = std::min(b1, begin + piece.bytes) - b0;
      if (piece.file == fd_path_)
        ::posix_fadvise(fd_, static_cast<off_t>(piece.start + (b0 - begin)), static_cast<off_t>(n), POSIX_FADV_WILLNEED);
      b0 += n;
    }
  }

  std::uint64_t working_bytes() const noexcept override {
    std::uint64_t bytes = sizeof(*this) + piece_begin_.capacity() * sizeof(std::uint64_t);
    for (const SamplePiece& p : plan_.pieces) bytes += sizeof(SamplePiece) + p.file.native().capacity();
    for (const auto& f : info_.files) bytes += sizeof(f) + f.native().capacity();
    bytes += info_.notes.capacity();
    if (plan_.compressed) bytes += inflate_working_bytes;
    return bytes;
  }

 private:
  // Bytes [b0, b1) of the stored sample stream (the pieces' samples concatenated) into dst.
  void read_stored(std::uint64_t b0, std::uint64_t b1, std::byte* dst) {
    auto idx = static_cast<std::size_t>(std::upper_bound(piece_begin_.begin(), piece_begin_.end(), b0) -
                                        piece_begin_.begin() - 1);
    while (b0 < b1) {
      const SamplePiece& piece = plan_.pieces[idx];
      const std::uint64_t begin = piece_begin_[idx];
      const std::uint64_t n = std::min(b1, begin + piece.bytes) - b0;
      if (n > 0) {
        if (plan_.compressed) {
          inflate_range(idx, b0 - begin, dst, n);
        } else {
          pread_range(piece, piece.start + (b0 - begin), dst, n);
        }
      }
      dst += n;
      b0 += n;
      ++idx;
    }
  }

  void open_file(const std::filesystem::path& file) {
    if (fd_ >= 0 && fd_path_ == file) return;
    close_file();
    fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      throw Error(ErrorCode::bad_input, file.string(),
                  fmt::format("cannot open the data file again: {}", std::generic_category().message(errno)));
    }
    fd_path_ = file;
    ::posix_fadvise(fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
  }
  void close_file() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  void pread_range(const SamplePiece& piece, std::uint64_t offset, std::byte* dst, std::uint64_t n) {
    open_file(piece.file);
    const std::uint64_t want = n, from = offset;
    while (n > 0) {
      const auto step = static_cast<std::size_t>(std::min<std::uint64_t>(n, std::uint64_t{1} << 30));
      const ssize_t got = ::pread(fd_, dst, step, static_cast<off_t>(offset));
      if (got < 0) {
        if (errno == EINTR) continue;
        throw Error(ErrorCode::bad_input, piece.file.string(),
                    fmt::format("read error at byte {}: {}", offset, std::generic_category().message(errno)));
      }
      if (got == 0) {
        // The file was cut after it was opened (its size was checked then).
        struct stat st {};
        const std::uint64_t size = ::fstat(fd_, &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : offset;
        throw Error(ErrorCode::bad_input, piece.file.string(),
                    fmt::format("truncated: the sample data needs {} bytes from byte {}, but the file has {} bytes",
                                want, from, size));
      }
      dst += got;
      offset += static_cast<std::uint64_t>(got);
      n -= static_cast<std::uint64_t>(got);
    }
  }

  std::string what_of(std::size_t idx) const {
    return plan_.what == "compressed block" ? fmt::format("compressed block {}", idx) : plan_.what;
  }

  // Decoded sample bytes [offset, offset + n) of compressed piece `idx`.
  void inflate_range(std::size_t idx, std::uint64_t offset, std::byte* dst, std::uint64_t n) {
    try {
      inflate_range_once(idx, offset, dst, n);
    } catch (...) {
      // Where a failed decode stopped is unknown: the next read starts the stream again.
      inflater_.reset();
      throw;
    }
  }
  void inflate_range_once(std::size_t idx, std::uint64_t offset, std::byte* dst, std::uint64_t n) {
    const SamplePiece& piece = plan_.pieces[idx];
    const std::string what = what_of(idx);
    if (!inflater_ || z_piece_ != idx || z_pos_ > offset) {
      inflater_.reset();
      // VTI's blocks share one file: it stays open from block to block.
      if (!z_source_ || z_source_->path() != piece.file) {
        z_source_ = std::make_unique<ByteSource>(ByteSource::open_file(piece.file, "data file"));
      }
      inflater_ = std::make_unique<Inflater>(*z_source_, piece.start, piece.length);
      z_piece_ = idx;
      z_pos_ = 0;
      if (piece.skip > 0) inflater_->skip(piece.skip, plan_.skip_what);
    }
    if (z_pos_ < offset) inflater_->skip(offset - z_pos_, what);
    inflater_->read_exact(dst, n, what);
    z_pos_ = offset + n;
    if (z_pos_ == piece.bytes) {
      inflater_->finish(what);
      inflater_.reset();
    }
  }

  // read_volume's rescaled type; the stored range decides it only for integer maps.
  void choose_rescaled_type() {
    const SamplePlan::Rescale& r = *plan_.rescale;
    const ScalarType stored = plan_.grid.type;
    const auto [tlo, thi] = dispatch_scalar(stored, [](auto tag) {
      using T = typename decltype(tag)::type;
      return std::pair<double, double>{static_cast<double>(std::numeric_limits<T>::lowest()),
                                       static_cast<double>(std::numeric_limits<T>::max())};
    });
    double lo = tlo, hi = thi;
    // With the type's whole range the stored type already fits: so does any narrower range.
    const bool range_decides = !is_floating(stored) && r.slope == 1.0 && std::floor(r.intercept) == r.intercept &&
                               rescaled_type(stored, r.slope, r.intercept, tlo, thi) != stored;
    if (range_decides) {
      lo = std::numeric_limits<double>::infinity();
      hi = -lo;
      const std::uint64_t ss = scalar_size(stored);
      std::vector<std::byte> buffer(static_cast<std::size_t>(range_scan_bytes / ss * ss));
      for (std::uint64_t b = 0; b < stored_bytes_; b += buffer.size()) {
        const std::uint64_t n = std::min<std::uint64_t>(buffer.size(), stored_bytes_ - b);
        read_stored(b, b + n, buffer.data());
        to_host_order(buffer.data(), stored, n / ss, plan_.grid.endian);
        dispatch_scalar(stored, [&](auto tag) {
          using T = typename decltype(tag)::type;
          for (std::uint64_t i = 0; i < n / ss; ++i) {
            T v;
            std::memcpy(&v, buffer.data() + i * ss, sizeof(T));
            lo = std::min(lo, static_cast<double>(v));
            hi = std::max(hi, static_cast<double>(v));
          }
        });
      }
    }
    view_.type = rescaled_type(stored, r.slope, r.intercept, lo, hi);
    record_rescale(r.slope, r.intercept, r.fields, stored, view_.type, info_);
  }

  void rescale(const std::byte* src, std::byte* dst, std::uint64_t count) const {
    const SamplePlan::Rescale& r = *plan_.rescale;
    dispatch_scalar(plan_.grid.type, [&](auto in_tag) {
      using In = typename decltype(in_tag)::type;
      dispatch_scalar(view_.type, [&](auto out_tag) {
        using Out = typename decltype(out_tag)::type;
        for (std::uint64_t i = 0; i < count; ++i) {
          In v;
          std::memcpy(&v, src + i * sizeof(In), sizeof(In));
          // apply_rescale's expression, so that the values are read_volume's to the bit.
          const Out o = static_cast<Out>(r.slope * static_cast<double>(v) + r.intercept);
          std::memcpy(dst + i * sizeof(Out), &o, sizeof(Out));
        }
      });
    });
  }

  SamplePlan plan_;
  VolumeInfo info_;
  std::string context_;
  VolumeView view_;
  std::uint64_t stored_bytes_ = 0, layer_samples_ = 0;
  std::vector<std::uint64_t> piece_begin_;  // first stored byte of each piece
  int fd_ = -1;
  std::filesystem::path fd_path_;
  std::unique_ptr<ByteSource> z_source_;
  std::unique_ptr<Inflater> inflater_;
  std::size_t z_piece_ = 0;
  std::uint64_t z_pos_ = 0;  // decoded sample bytes of piece z_piece_ consumed
};

std::unique_ptr<SlabSource> open_file_source(const std::filesystem::path& path, const VolumeLayout& layout) {
  const ByteSource source = ByteSource::open_file(path, "volume file");
  const std::string& context = source.context();
  SamplePlan plan;
  VolumeInfo info;
  switch (volume_format_of(source, layout)) {
    case VolumeFormat::raw: read_raw(source, layout, info, &plan); break;
    case VolumeFormat::nrrd: read_nrrd(source, layout, info, &plan); break;
    case VolumeFormat::metaimage: read_metaimage(source, layout, info, &plan); break;
    case VolumeFormat::vtk_legacy: read_vtk_legacy(source, layout, info, &plan); break;
    case VolumeFormat::vtk_xml: read_vti(source, layout, info, &plan); break;
    case VolumeFormat::nifti: read_nifti(source, layout, info, &plan); break;
    case VolumeFormat::tiff: refuse(context, "a TIFF file");
    case VolumeFormat::hdf5: refuse(context, "an HDF5 file");
    case VolumeFormat::dicom: refuse(context, "a DICOM file");
  }
  if (!plan.refusal.empty()) refuse(context, plan.refusal);
  // As read_volume lists them: each file once, in the order first opened.
  std::unordered_set<std::string> seen;
  for (const std::filesystem::path& file : source.opened_files()) {
    if (seen.insert(file.string()).second) info.files.push_back(file);
  }
  return std::make_unique<PlanSlabSource>(std::move(plan), std::move(info), context);
}

}  // namespace
}  // namespace io_detail

std::unique_ptr<SlabSource> open_slab_source(const std::filesystem::path& path, const VolumeLayout& layout) {
  using namespace io_detail;
  // The inputs read_volume reads from their start as a whole (standard input, an HDF5 dataset,
  // a TIFF stack, a DICOM directory) are refused before anything is opened.
  if (path == "-") refuse("standard input", "standard input");
  if (split_hdf5_input(path)) refuse(path.string(), "an HDF5 dataset");
  if (is_dicom_directory(path)) refuse(path.string(), "a DICOM directory");
  if (is_tiff_stack_input(path)) refuse(path.string(), "a TIFF stack");
  try {
    return open_file_source(path, layout);
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::too_large, path.string(), "out of memory while opening the volume",
                "use a machine with more memory");
  }
}

}  // namespace saddle

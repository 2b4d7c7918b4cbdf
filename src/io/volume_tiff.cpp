// TIFF reader through libtiff: a multi-page file (one page per z slice), or a stack of 2D
// files (a directory of .tif/.tiff files in natural name order, or a printf-style pattern such
// as slice_%04d.tif numbered from 0 or 1 up to the first missing number).
//
// Every page must hold one sample per pixel (no RGB, no extra channels) of 8-, 16- or 32-bit
// integers (SampleFormat 1 unsigned, 2 signed; 4 "void" read as unsigned) or 32/64-bit IEEE
// floats, and every page must have the first page's size and type. libtiff decodes strips and
// tiles, every compression it was built with (Debian: none, LZW, Deflate, PackBits, JPEG, LZMA,
// ZSTD, WebP, JBIG, CCITT, ...) and the predictors, and returns samples in host byte order.
// The file is read through TIFFClientOpenExt over a ByteSource, so that the fuzzers' memory
// buffers take the same path, with libtiff's messages captured (never printed) and the first
// error turned into the one saddle::Error.
//
// Spacing: 1 1 1, or ImageJ's when the first page's ImageDescription starts with "ImageJ=":
// x and y are 1 / XResolution and 1 / YResolution, z its "spacing=" (1 when absent), the unit
// its "unit=". --spacing and --origin replace them; --dims and --type are refused (a TIFF says
// its own layout).
#include <fmt/format.h>
#include <tiffio.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstring>
#include <memory>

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

// libtiff's view of a ByteSource: a read position and the first message libtiff reports.
struct ClientData {
  const ByteSource* source = nullptr;
  std::uint64_t pos = 0;
  std::string error;
};

tmsize_t client_read(thandle_t h, void* buf, tmsize_t size) {
  auto* c = static_cast<ClientData*>(h);
  if (size < 0) return -1;
  try {
    const std::size_t n = c->source->read_some(c->pos, buf, static_cast<std::size_t>(size));
    c->pos += n;
    return static_cast<tmsize_t>(n);
  } catch (...) {
    return -1;  // an I/O error: libtiff reports a read failure, which becomes our error
  }
}
tmsize_t client_write(thandle_t, void*, tmsize_t) { return -1; }
toff_t client_seek(thandle_t h, toff_t off, int whence) {
  auto* c = static_cast<ClientData*>(h);
  std::uint64_t base = 0;
  if (whence == SEEK_CUR) base = c->pos;
  if (whence == SEEK_END) base = c->source->size();
  c->pos = base + off;
  return c->pos;
}
int client_close(thandle_t) { return 0; }
toff_t client_size(thandle_t h) { return static_cast<ClientData*>(h)->source->size(); }
int client_map(thandle_t, void**, toff_t*) { return 0; }
void client_unmap(thandle_t, void*, toff_t) {}

int on_error(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  auto* c = static_cast<ClientData*>(user);
  if (c->error.empty()) {
    char text[512];
    std::vsnprintf(text, sizeof text, fmt, ap);
    // libtiff names the file as the module of most messages: the context already does.
    const bool named = module && *module && std::string_view(module) != c->source->context();
    c->error = named ? fmt::format("{}: {}", module, text) : std::string(text);
  }
  return 1;  // handled: nothing reaches stderr
}
int on_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

// One open TIFF file.
class TiffFile {
 public:
  explicit TiffFile(const ByteSource& source) {
    client_.source = &source;
    std::unique_ptr<TIFFOpenOptions, void (*)(TIFFOpenOptions*)> opts(TIFFOpenOptionsAlloc(), TIFFOpenOptionsFree);
    TIFFOpenOptionsSetErrorHandlerExtR(opts.get(), on_error, &client_);
    TIFFOpenOptionsSetWarningHandlerExtR(opts.get(), on_warning, &client_);
    // No single allocation of libtiff's may exceed the file's size several times over (a
    // header may claim a 4 GB strip in a 100-byte file), and never 2 GiB.
    const std::uint64_t cap = std::min<std::uint64_t>(std::uint64_t{1} << 31, source.size() * 64 + (1 << 20));
    TIFFOpenOptionsSetMaxSingleMemAlloc(opts.get(), static_cast<tmsize_t>(cap));
    // "m": no memory mapping (the source may be a buffer); "h": headers only until asked.
    tif_ = TIFFClientOpenExt(source.context().c_str(), "rm", &client_, client_read, client_write, client_seek,
                             client_close, client_size, client_map, client_unmap, opts.get());
    if (!tif_) fail(source.context(), fmt::format("not a readable TIFF file: {}", message("libtiff could not open it")));
  }
  ~TiffFile() {
    if (tif_) TIFFClose(tif_);
  }
  TiffFile(const TiffFile&) = delete;
  TiffFile& operator=(const TiffFile&) = delete;
  TIFF* get() const noexcept { return tif_; }
  // Forgets earlier messages, so that the next failure reports its own.
  void clear_error() const noexcept { client_.error.clear(); }
  // libtiff's first error message, or `fallback` when it reported none.
  std::string message(std::string_view fallback) const {
    return printable(client_.error.empty() ? std::string(fallback) : client_.error, 200);
  }

 private:
  mutable ClientData client_;
  TIFF* tif_ = nullptr;
};

struct PageLayout {
  std::uint32_t width = 0, height = 0;
  ScalarType type = ScalarType::u8;
};

std::string where(std::uint32_t page, std::uint32_t pages) {
  return pages > 1 ? fmt::format("page {} of {}", page + 1, pages) : std::string("the image");
}

PageLayout describe_page(const TiffFile& file, const std::string& context, std::uint32_t page, std::uint32_t pages) {
  TIFF* tif = file.get();
  PageLayout p;
  std::uint16_t spp = 1, bits = 1, format = SAMPLEFORMAT_UINT;
  if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &p.width) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &p.height)) {
    fail(context, fmt::format("{} has no ImageWidth/ImageLength", where(page, pages)));
  }
  TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
  if (spp != 1) {
    fail(context, fmt::format("{} has {} samples per pixel (RGB or several channels); saddle reads one scalar per "
                              "pixel", where(page, pages), spp),
         "split the channels into separate files first (e.g. ImageJ: Image > Color > Split Channels)");
  }
  std::uint16_t photometric = PHOTOMETRIC_MINISBLACK;
  if (TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric) && photometric == PHOTOMETRIC_PALETTE) {
    fail(context, fmt::format("{} is a palette (indexed colour) image; saddle reads grey values", where(page, pages)));
  }
  std::optional<ScalarType> type;
  if (format == SAMPLEFORMAT_UINT || format == SAMPLEFORMAT_VOID) {
    type = bits == 8 ? ScalarType::u8 : bits == 16 ? ScalarType::u16 : bits == 32 ? ScalarType::u32 : type;
  } else if (format == SAMPLEFORMAT_INT) {
    type = bits == 8 ? ScalarType::i8 : bits == 16 ? ScalarType::i16 : bits == 32 ? ScalarType::i32 : type;
  } else if (format == SAMPLEFORMAT_IEEEFP) {
    type = bits == 32 ? ScalarType::f32 : bits == 64 ? ScalarType::f64 : type;
  }
  if (!type) {
    const char* names[] = {"", "unsigned integer", "signed integer", "floating point", "void", "complex integer",
                           "complex floating point"};
    const std::string kind = format >= 1 && format <= 6 ? names[format] : fmt::format("SampleFormat {}", format);
    fail(context, fmt::format("{} has {}-bit {} samples; saddle reads 8-, 16- and 32-bit integers and 32- and "
                              "64-bit floats", where(page, pages), bits, kind));
  }
  p.type = *type;
  return p;
}

// Reads the current page's samples into `dst` (width * height samples, x fastest).
void read_page(const TiffFile& file, const PageLayout& p, std::byte* dst, const std::string& context,
               std::uint32_t page, std::uint32_t pages) {
  TIFF* tif = file.get();
  const std::size_t bps = scalar_size(p.type);
  const std::size_t row_bytes = std::size_t{p.width} * bps;
  if (TIFFIsTiled(tif)) {
    std::uint32_t tw = 0, th = 0;
    if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw) || !TIFFGetField(tif, TIFFTAG_TILELENGTH, &th) || tw == 0 ||
        th == 0) {
      fail(context, fmt::format("{} is tiled without a valid TileWidth/TileLength", where(page, pages)));
    }
    const tmsize_t tile_bytes = TIFFTileSize(tif);
    if (tile_bytes <= 0 || static_cast<std::uint64_t>(tile_bytes) != std::uint64_t{tw} * th * bps) {
      fail(context, fmt::format("{}: {}", where(page, pages), file.message("bad tile size")));
    }
    std::vector<std::byte> tile(static_cast<std::size_t>(tile_bytes));
    for (std::uint32_t y0 = 0; y0 < p.height; y0 += th) {
      for (std::uint32_t x0 = 0; x0 < p.width; x0 += tw) {
        const ttile_t index = TIFFComputeTile(tif, x0, y0, 0, 0);
        file.clear_error();
        if (TIFFReadEncodedTile(tif, index, tile.data(), tile_bytes) < 0) {
          fail(context, fmt::format("{}: tile {} cannot be decoded: {}", where(page, pages), index,
                                    file.message("libtiff reported no reason")));
        }
        const std::uint32_t w = std::min(tw, p.width - x0), h = std::min(th, p.height - y0);
        for (std::uint32_t y = 0; y < h; ++y) {
          std::memcpy(dst + (std::size_t{y0} + y) * row_bytes + std::size_t{x0} * bps,
                      tile.data() + std::size_t{y} * tw * bps, std::size_t{w} * bps);
        }
        read_progress_add(std::uint64_t{w} * h * bps);
      }
    }
    return;
  }
  std::uint32_t rows_per_strip = p.height;
  TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rows_per_strip);
  if (rows_per_strip == 0 || rows_per_strip > p.height) rows_per_strip = p.height;
  const std::uint32_t strips = TIFFNumberOfStrips(tif);
  const std::uint32_t needed = (p.height + rows_per_strip - 1) / rows_per_strip;
  if (strips < needed) {
    fail(context, fmt::format("{} has {} strips of {} rows for {} rows", where(page, pages), strips, rows_per_strip,
                              p.height));
  }
  for (std::uint32_t s = 0; s < needed; ++s) {
    const std::uint32_t rows = std::min(rows_per_strip, p.height - s * rows_per_strip);
    const auto want = static_cast<tmsize_t>(std::size_t{rows} * row_bytes);
    file.clear_error();
    const tmsize_t got = TIFFReadEncodedStrip(tif, s, dst + std::size_t{s} * rows_per_strip * row_bytes, want);
    if (got != want) {
      fail(context, fmt::format("{}: strip {} cannot be decoded{}: {}", where(page, pages), s,
                                got >= 0 ? fmt::format(" ({} of {} bytes)", got, want) : std::string(),
                                file.message("the strip is truncated")));
    }
    read_progress_add(static_cast<std::uint64_t>(want));
  }
}

// ImageJ's description ("ImageJ=1.53c\nimages=30\nslices=30\nspacing=2.5\nunit=micron\n...").
struct ImageJ {
  bool present = false;
  std::optional<double> spacing;
  std::string unit;
  std::int64_t images = 0, channels = 1, frames = 1;
};

ImageJ read_imagej(TIFF* tif) {
  ImageJ ij;
  const char* text = nullptr;
  if (!TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &text) || !text) return ij;
  const std::string_view d(text);
  if (d.substr(0, 7) != "ImageJ=") return ij;
  ij.present = true;
  std::size_t start = 0;
  while (start < d.size()) {
    std::size_t end = d.find('\n', start);
    if (end == std::string_view::npos) end = d.size();
    const std::string_view line = d.substr(start, end - start);
    start = end + 1;
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) continue;
    const std::string_view key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    if (key == "spacing") ij.spacing = parse_double(value);
    if (key == "unit") ij.unit = printable(value, 40);
    if (key == "images") ij.images = parse_int(value).value_or(0);
    if (key == "channels") ij.channels = parse_int(value).value_or(1);
    if (key == "frames") ij.frames = parse_int(value).value_or(1);
  }
  return ij;
}

// Spacing from the first page: ImageJ's, or none.
std::optional<Vec3d> imagej_spacing(TIFF* tif, const ImageJ& ij, const std::string& context, VolumeInfo& info) {
  if (!ij.present) return std::nullopt;
  Vec3d s{1, 1, 1};
  float xres = 0, yres = 0;
  if (TIFFGetField(tif, TIFFTAG_XRESOLUTION, &xres) && std::isfinite(xres) && xres > 0) s[0] = 1.0 / xres;
  if (TIFFGetField(tif, TIFFTAG_YRESOLUTION, &yres) && std::isfinite(yres) && yres > 0) s[1] = 1.0 / yres;
  if (ij.spacing) s[2] = std::abs(*ij.spacing);
  for (double v : s) {
    if (!std::isfinite(v) || v <= 0) fail(context, "ImageJ's spacing is not a positive number");
  }
  add_note(info, fmt::format("Spacing {:.9g} {:.9g} {:.9g} from ImageJ metadata (1/XResolution, 1/YResolution, "
                             "spacing=){}.", s[0], s[1], s[2],
                             ij.unit.empty() ? std::string() : fmt::format(", unit {}", quote_value(ij.unit))));
  return s;
}

// Refuses, before the volume is allocated, sizes the file cannot back: an uncompressed first
// page must be in the file, and no samples come from fewer than 1/65536 of their bytes
// (deflate's limit is about 1/1032; LZW, LZMA and ZSTD runs of zeros reach a few thousand:
// the bound leaves room for them and still stops a 100-byte file claiming gigabytes). Pages
// after the first are checked as they are read (their size must be the first's).
void require_plausible_size(TIFF* tif, std::uint64_t page_bytes, std::uint64_t bytes, std::uint64_t file_size,
                            const std::string& context) {
  std::uint16_t compression = COMPRESSION_NONE;
  TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
  if (compression == COMPRESSION_NONE) {
    require_data(context, page_bytes, file_size, fmt::format("the uncompressed file has {}", file_size));
  }
  const std::uint64_t bound = file_size > UINT64_MAX / 65536 ? UINT64_MAX : file_size * 65536;
  require_data(context, bytes, bound, fmt::format("a {}-byte TIFF decodes to at most {}", file_size, bound));
}

void refuse_layout_overrides(const VolumeLayout& layout, const std::string& context) {
  if (layout.dims || layout.type || layout.endian || layout.header_skip) {
    throw Error(ErrorCode::usage, context,
                "--dims, --type, --endian and --header-skip describe raw files; a TIFF states its own layout",
                "leave them out (--spacing and --origin apply)");
  }
}

GridHeader grid_for(const PageLayout& p, std::uint32_t pages, const std::optional<Vec3d>& spacing,
                    const VolumeLayout& layout, VolumeInfo& info) {
  GridHeader grid;
  grid.dims = {p.width, p.height, pages};
  grid.type = p.type;
  if (spacing) grid.spacing = *spacing;
  VolumeLayout geometry;
  geometry.spacing = layout.spacing;
  geometry.origin = layout.origin;
  apply_layout(grid, geometry, info);
  return grid;
}

std::string size_text(const PageLayout& p) {
  return fmt::format("{} x {} {}", p.width, p.height, scalar_name(p.type));
}

// Natural order: runs of digits compare as numbers, so slice_2 comes before slice_10.
bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      std::string_view na(a.data() + i, ei - i), nb(b.data() + j, ej - j);
      while (na.size() > 1 && na.front() == '0') na.remove_prefix(1);
      while (nb.size() > 1 && nb.front() == '0') nb.remove_prefix(1);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j || (a.size() - i == b.size() - j && a < b);
}

}  // namespace

Volume module::read_tiff(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info) {
  const std::string& context = source.context();
  info.format = VolumeFormat::tiff;
  refuse_layout_overrides(layout, context);
  TiffFile file(source);
  TIFF* tif = file.get();
  const tdir_t counted = TIFFNumberOfDirectories(tif);
  const std::uint32_t pages = counted;
  const ImageJ ij = read_imagej(tif);
  if (ij.present && (ij.channels > 1 || ij.frames > 1)) {
    fail(context, fmt::format("ImageJ hyperstack with {} channels and {} frames; saddle reads one channel of one "
                              "time point", ij.channels, ij.frames),
         "save one channel and one frame as its own stack (ImageJ: Image > Duplicate)");
  }
  if (ij.present && ij.images > static_cast<std::int64_t>(pages)) {
    fail(context, fmt::format("ImageJ says {} images but the file has {} pages (ImageJ stores the images of files "
                              "over 4 GB contiguously, outside TIFF's pages)", ij.images, pages),
         "save the stack as an image sequence or in another format");
  }
  const PageLayout first = describe_page(file, context, 0, pages);
  if (pages < 2) {
    fail(context, "the TIFF has one page: a 2D image, and saddle needs at least two slices",
         "give a multi-page TIFF, a directory of slices, or a pattern such as slice_%04d.tif");
  }
  info.encoding = "tiff";
  const std::optional<Vec3d> spacing = imagej_spacing(tif, ij, context, info);
  const GridHeader grid = grid_for(first, pages, spacing, layout, info);
  checked_byte_count(grid.dims, grid.type, context);
  const std::uint64_t page_bytes = std::uint64_t{first.width} * first.height * scalar_size(first.type);
  require_plausible_size(tif, page_bytes, checked_mul(page_bytes, pages, context, "the sample bytes"), source.size(),
                         context);
  Volume volume = make_volume(grid, context);
  for (std::uint32_t page = 0; page < pages; ++page) {
    if (page > 0) {
      file.clear_error();
      if (!TIFFReadDirectory(tif)) {
        fail(context, fmt::format("page {} of {} cannot be read: {}", page + 1, pages,
                                  file.message("its directory is damaged")));
      }
      const PageLayout p = describe_page(file, context, page, pages);
      if (p.width != first.width || p.height != first.height || p.type != first.type) {
        fail(context, fmt::format("page {} of {} is {}, but page 1 is {}; every page must have the same size and type",
                                  page + 1, pages, size_text(p), size_text(first)));
      }
    }
    read_page(file, first, volume.bytes() + page * page_bytes, context, page, pages);
  }
  return volume;
}

Volume module::read_tiff_stack(const std::filesystem::path& path, const VolumeLayout& layout, VolumeInfo& info) {
  const std::string context = path.string();
  info.format = VolumeFormat::tiff;
  refuse_layout_overrides(layout, context);
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(path, ec)) {
      if (is_tiff_name(entry.path()) && entry.is_regular_file(ec)) names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end(), natural_less);
    for (const std::string& n : names) files.push_back(path / n);
    add_note(info, fmt::format("{} TIFF files of the directory, in natural name order.", files.size()));
  } else {
    // The pattern: numbers from 0 (or 1 when there is no 0) up to the first one missing.
    const std::string pattern = path.filename().string();
    const std::filesystem::path dir = path.parent_path();
    auto name = [&](std::int64_t i) { return dir / format_numbered_name(pattern, i, context, "the file pattern"); };
    std::int64_t first = std::filesystem::exists(name(0), ec) ? 0 : 1;
    for (std::int64_t i = first; std::filesystem::exists(name(i), ec); ++i) files.push_back(name(i));
    if (files.empty()) {
      fail(context, fmt::format("no file matches the pattern: neither {} nor {} exists",
                                quote_value(name(0).filename().string()), quote_value(name(1).filename().string())));
    }
    add_note(info, fmt::format("{} TIFF files numbered {} to {}.", files.size(), first,
                               first + static_cast<std::int64_t>(files.size()) - 1));
  }
  if (files.size() < 2) {
    fail(context, fmt::format("the stack has {} TIFF file; saddle needs at least two slices", files.size()));
  }
  info.encoding = "tiff";
  const auto slices = static_cast<std::uint32_t>(std::min<std::size_t>(files.size(), UINT32_MAX));
  std::optional<Volume> volume;
  PageLayout first;
  std::uint64_t page_bytes = 0;
  for (std::uint32_t z = 0; z < slices; ++z) {
    const ByteSource source = ByteSource::open_file(files[z], "TIFF file");
    info.files.push_back(files[z]);
    TiffFile file(source);
    const tdir_t pages = TIFFNumberOfDirectories(file.get());
    if (pages != 1) {
      fail(source.context(), fmt::format("the file has {} pages; each file of a stack holds one 2D slice", pages),
           "read a multi-page TIFF by its own name");
    }
    const PageLayout p = describe_page(file, source.context(), 0, 1);
    if (z == 0) {
      first = p;
      const std::uint64_t bytes = std::uint64_t{p.width} * p.height * scalar_size(p.type);
      require_plausible_size(file.get(), bytes, bytes, source.size(), source.context());
      const std::optional<Vec3d> spacing = imagej_spacing(file.get(), read_imagej(file.get()), source.context(), info);
      const GridHeader grid = grid_for(first, slices, spacing, layout, info);
      checked_byte_count(grid.dims, grid.type, context);
      page_bytes = std::uint64_t{first.width} * first.height * scalar_size(first.type);
      volume.emplace(make_volume(grid, context));
    } else if (p.width != first.width || p.height != first.height || p.type != first.type) {
      fail(source.context(), fmt::format("the slice is {}, but the first ({}) is {}; every slice must have the same "
                                         "size and type", size_text(p), files[0].filename().string(), size_text(first)));
    }
    read_page(file, first, volume->bytes() + z * page_bytes, source.context(), 0, 1);
  }
  return std::move(*volume);
}

}  // namespace saddle::io_detail

// The TIFF reader module's entry point (reader_module.hpp).
extern "C" const saddle::io_detail::ReaderModule* saddle_reader_module_v1(
    const saddle::io_detail::ReaderModuleHost* host) {
  using namespace saddle::io_detail;
  module::host = host;
  static const ReaderModule table = [] {
    ReaderModule t;
    t.read_tiff = [](const ByteSource& source, const saddle::VolumeLayout& layout, saddle::VolumeInfo& info,
                     saddle::Volume& out) noexcept {
      return module::catching([&] { out = module::read_tiff(source, layout, info); });
    };
    t.read_tiff_stack = [](const std::filesystem::path& path, const saddle::VolumeLayout& layout,
                           saddle::VolumeInfo& info, saddle::Volume& out) noexcept {
      return module::catching([&] { out = module::read_tiff_stack(path, layout, info); });
    };
    return t;
  }();
  return &table;
}

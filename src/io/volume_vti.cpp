// VTK XML ImageData reader (.vti), following "VTK File Formats" (VTK User's Guide, XML
// formats; VTKFile versions 0.1-2.2): <VTKFile type="ImageData" byte_order header_type
// compressor>, <ImageData WholeExtent Origin Spacing [Direction]>, one <Piece Extent>, and the
// <PointData> array named by its Scalars attribute, else its first one-component DataArray.
// DataArray formats: ascii, binary (base64, inline) and appended (raw or base64 <AppendedData>,
// located by the array's offset). Binary data starts with a header of header_type integers:
// the byte count, or with vtkZLibDataCompressor the block table (number of blocks, block size,
// size of the last block — 0 meaning full — and each block's compressed size), followed by the
// independently zlib-compressed blocks. Raw appended bytes are not XML, so only the text before
// the "_" that starts them goes to pugixml.
#include <fmt/format.h>
#include <pugixml.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

// First occurrence of `needle` at or after `from`, searched chunk by chunk.
std::optional<std::uint64_t> find_bytes(const ByteSource& source, std::string_view needle, std::uint64_t from) {
  constexpr std::size_t chunk = 1 << 20;
  while (from < source.size()) {
    const std::string block = source.read_prefix(from, chunk + needle.size());
    const std::size_t at = block.find(needle);
    if (at != std::string::npos) return from + at;
    if (block.size() < chunk + needle.size()) return std::nullopt;
    from += chunk;
  }
  return std::nullopt;
}

// Where one array's encoded bytes come from: a raw region of the file or base64 text.
class ArrayBytes {
 public:
  virtual ~ArrayBytes() = default;
  virtual void read(void* dst, std::uint64_t n, std::string_view what) = 0;
  virtual std::uint64_t max_remaining() const = 0;
};

class RawBytes final : public ArrayBytes {
 public:
  RawBytes(const ByteSource& source, std::uint64_t offset) : source_(source), offset_(offset) {}
  void read(void* dst, std::uint64_t n, std::string_view what) override {
    source_.read_exact(offset_, dst, n, what);
    offset_ += n;
  }
  std::uint64_t max_remaining() const override { return offset_ < source_.size() ? source_.size() - offset_ : 0; }
  std::uint64_t offset() const noexcept { return offset_; }

 private:
  const ByteSource& source_;
  std::uint64_t offset_;
};

class Base64Bytes final : public ArrayBytes {
 public:
  Base64Bytes(std::string_view text, const std::string& context, std::uint64_t offset)
      : reader_(text, context, offset) {}
  void read(void* dst, std::uint64_t n, std::string_view what) override { reader_.read_exact(dst, n, what); }
  std::uint64_t max_remaining() const override { return reader_.max_remaining(); }

 private:
  Base64Reader reader_;
};

std::optional<ScalarType> vti_type(std::string_view name, const std::string& context) {
  struct Entry { std::string_view name; ScalarType type; };
  static constexpr Entry table[] = {
      {"Int8", ScalarType::i8},   {"UInt8", ScalarType::u8},   {"Int16", ScalarType::i16},
      {"UInt16", ScalarType::u16}, {"Int32", ScalarType::i32},  {"UInt32", ScalarType::u32},
      {"Float32", ScalarType::f32}, {"Float64", ScalarType::f64},
  };
  for (const auto& e : table) {
    if (e.name == name) return e.type;
  }
  if (name == "Int64" || name == "UInt64") {
    fail(context, fmt::format("DataArray type {} (64-bit integers) is not supported", name),
         "convert the array to Int32, Float32 or Float64");
  }
  return std::nullopt;
}

template <std::size_t N>
std::array<double, N> attr_numbers(const pugi::xml_node& node, const char* name, const std::string& context,
                                   const std::array<double, N>& fallback) {
  const pugi::xml_attribute a = node.attribute(name);
  if (!a) return fallback;
  const auto words = split_words(a.value());
  if (words.size() != N) {
    fail(context, fmt::format("<{} {}> has {} values, expected {}", node.name(), name, words.size(), N));
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    const auto v = parse_double(words[i]);
    if (!v || !std::isfinite(*v)) {
      fail(context, fmt::format("<{} {}>: {} is not a finite number", node.name(), name, quote_value(words[i])));
    }
    out[i] = *v;
  }
  return out;
}

std::array<std::int64_t, 6> extent_of(const pugi::xml_node& node, const char* name, const std::string& context) {
  const pugi::xml_attribute a = node.attribute(name);
  if (!a) fail(context, fmt::format("<{}> has no {} attribute", node.name(), name));
  const auto words = split_words(a.value());
  if (words.size() != 6)
    fail(context, fmt::format("<{} {}> has {} values, expected 6", node.name(), name, words.size()));
  std::array<std::int64_t, 6> e{};
  for (std::size_t i = 0; i < 6; ++i) {
    const auto v = parse_int(words[i]);
    // Bounded so that max - min + 1 cannot overflow.
    if (!v || *v < -(std::int64_t{1} << 60) || *v > (std::int64_t{1} << 60)) {
      fail(context, fmt::format("<{} {}>: {} is not a usable integer", node.name(), name, quote_value(words[i])));
    }
    e[i] = *v;
  }
  return e;
}

}  // namespace

Volume read_vti(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  const std::string& context = source.context();
  info.format = VolumeFormat::vtk_xml;

  // ---- the XML text, without raw appended bytes
  std::string xml;
  std::optional<std::uint64_t> appended_base;  // file offset just after the '_' marker
  if (const auto tag = find_bytes(source, "<AppendedData", 0)) {
    const std::string head = source.read_prefix(*tag, 65536);
    const std::size_t close = head.find('>');
    if (close == std::string::npos) fail(context, fmt::format("the <AppendedData> tag at byte {} is not closed", *tag));
    std::size_t marker = close + 1;
    while (marker < head.size() && (head[marker] == ' ' || head[marker] == '\n' || head[marker] == '\r' ||
                                    head[marker] == '\t'))
      ++marker;
    if (marker >= head.size() || head[marker] != '_') {
      fail(context, fmt::format("<AppendedData> at byte {} does not start with '_'", *tag));
    }
    appended_base = *tag + marker + 1;
    if (*tag + close + 1 > (std::uint64_t{1} << 32)) {
      throw Error(ErrorCode::too_large, context, "the XML part of the file is larger than 4 GiB");
    }
    xml = source.read_prefix(0, static_cast<std::size_t>(*tag + close + 1));
    xml += "</AppendedData></VTKFile>";
  } else {
    if (source.size() > (std::uint64_t{1} << 40)) {
      throw Error(ErrorCode::too_large, context, "the XML file is larger than 1 TiB");
    }
    xml = source.read_prefix(0, static_cast<std::size_t>(source.size()));
  }

  pugi::xml_document doc;
  const pugi::xml_parse_result parsed =
      doc.load_buffer(xml.data(), xml.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!parsed) {
    fail(context, fmt::format("XML error near byte {}: {}", parsed.offset, parsed.description()));
  }
  const pugi::xml_node root = doc.child("VTKFile");
  if (!root) fail(context, "not a VTK XML file: there is no <VTKFile> element");
  if (std::string_view(root.attribute("type").value()) != "ImageData") {
    fail(context, fmt::format("<VTKFile type={}> is not ImageData; saddle reads .vti image data",
                              quote_value(root.attribute("type").value())));
  }
  const std::string_view byte_order = root.attribute("byte_order").value();
  Endian endian = Endian::little;
  if (byte_order == "BigEndian") {
    endian = Endian::big;
  } else if (!byte_order.empty() && byte_order != "LittleEndian") {
    fail(context, fmt::format("<VTKFile byte_order={}> must be LittleEndian or BigEndian", quote_value(byte_order)));
  }
  const std::string_view header_type = root.attribute("header_type").value();
  std::size_t header_size = 4;
  if (header_type == "UInt64") {
    header_size = 8;
  } else if (!header_type.empty() && header_type != "UInt32") {
    fail(context, fmt::format("<VTKFile header_type={}> must be UInt32 or UInt64", quote_value(header_type)));
  }
  const std::string_view compressor = root.attribute("compressor").value();
  const bool zlib = compressor == "vtkZLibDataCompressor";
  if (!compressor.empty() && !zlib) {
    fail(context, fmt::format("compressor {} is not supported", quote_value(compressor)),
         "rewrite the file with vtkZLibDataCompressor or without compression");
  }

  const pugi::xml_node image = root.child("ImageData");
  if (!image) fail(context, "the file has no <ImageData> element");
  const auto whole = extent_of(image, "WholeExtent", context);
  std::size_t pieces = 0;
  for (pugi::xml_node p = image.child("Piece"); p; p = p.next_sibling("Piece")) ++pieces;
  if (pieces != 1) {
    fail(context, fmt::format("the ImageData has {} pieces; saddle reads single-piece .vti files", pieces),
         pieces > 1 ? "merge the pieces (e.g. save from ParaView as one piece)" : "");
  }
  const pugi::xml_node piece = image.child("Piece");
  if (piece.attribute("Extent") && extent_of(piece, "Extent", context) != whole) {
    fail(context, "the piece's Extent differs from the WholeExtent; saddle reads single-piece .vti files");
  }

  GridHeader grid;
  grid.endian = endian;
  for (std::size_t a = 0; a < 3; ++a) grid.dims[a] = whole[2 * a + 1] - whole[2 * a] + 1;
  require_dims(grid.dims, context, "WholeExtent");
  const Vec3d spacing = attr_numbers<3>(image, "Spacing", context, {1, 1, 1});
  const Vec3d origin = attr_numbers<3>(image, "Origin", context, {0, 0, 0});
  grid.direction = attr_numbers<9>(image, "Direction", context, identity_direction);
  for (std::size_t a = 0; a < 3; ++a) {
    if (spacing[a] == 0.0) fail(context, fmt::format("<ImageData Spacing> is 0 along {}", "xyz"[a]));
    grid.spacing[a] = std::abs(spacing[a]);
    if (spacing[a] < 0) {
      for (std::size_t r = 0; r < 3; ++r) grid.direction[3 * r + a] = -grid.direction[3 * r + a];
    }
  }
  // Origin is the world position of index (0,0,0); the first sample sits at the extent's start.
  for (std::size_t r = 0; r < 3; ++r) {
    double p = origin[r];
    for (std::size_t a = 0; a < 3; ++a) {
      p += grid.direction[3 * r + a] * grid.spacing[a] * static_cast<double>(whole[2 * a]);
    }
    grid.origin[r] = p;
  }
  // VTK applies Direction as given; keep that world map but store it, as every reader does,
  // as unit columns with their lengths moved into the spacing.
  if (grid.direction != identity_direction) {
    std::array<Vec3d, 3> axes{};
    for (std::size_t a = 0; a < 3; ++a)
      for (std::size_t r = 0; r < 3; ++r) axes[a][r] = grid.direction[3 * r + a] * grid.spacing[a];
    set_axes_from_vectors(grid, axes, context, "<ImageData Direction>");
  }

  // ---- the array
  const pugi::xml_node point_data = piece.child("PointData");
  pugi::xml_node array;
  const std::string_view active = point_data.attribute("Scalars").value();
  if (!active.empty()) {
    array = point_data.find_child_by_attribute("DataArray", "Name", std::string(active).c_str());
  }
  if (!array) {
    for (pugi::xml_node a = point_data.child("DataArray"); a; a = a.next_sibling("DataArray")) {
      if (a.attribute("NumberOfComponents").as_llong(1) == 1) {
        array = a;
        break;
      }
    }
  }
  if (!array) {
    const bool cells = piece.child("CellData").child("DataArray");
    fail(context, cells ? "the file has cell data but no one-component point DataArray"
                        : "the file has no one-component point DataArray");
  }
  const std::string array_name = array.attribute("Name").value();
  if (const auto nc = array.attribute("NumberOfComponents"); nc && nc.as_llong(0) != 1) {
    fail(context, fmt::format("DataArray {} has {} components; saddle reads one-component scalars",
                              quote_value(array_name), quote_value(nc.value())));
  }
  const auto type = vti_type(array.attribute("type").value(), context);
  if (!type) {
    fail(context, fmt::format("DataArray {} has unknown type {}", quote_value(array_name),
                              quote_value(array.attribute("type").value())));
  }
  grid.type = *type;
  if (layout.header_skip) add_note(info, "The header skip given by the caller is ignored for VTK files.");
  apply_layout(grid, layout, info);
  require_dims(grid.dims, context, "the dims");
  const std::uint64_t bytes = checked_byte_count(grid.dims, grid.type, context);
  const std::uint64_t samples = bytes / scalar_size(grid.type);
  if (!array_name.empty() && array_name != active) {
    add_note(info, fmt::format("Read the point DataArray {}.", quote_value(array_name)));
  }

  const std::string_view format = array.attribute("format").value();
  if (format == "ascii") {
    info.encoding = "ascii";
    const std::string_view text = array.child_value();
    require_ascii_capacity(context, samples, text.size());
    if (plan) {
      plan->grid = grid;
      plan->refusal = "VTI ascii DataArray data";
      note_orientation(grid.direction, info);
      return {};
    }
    const ByteSource text_source = ByteSource::from_memory(text, source.path());
    ByteCursor cursor(text_source);
    Volume volume = make_volume(grid, context);
    read_ascii_samples(cursor, volume.bytes(), grid.type, samples, context);
    note_orientation(grid.direction, info);
    return volume;
  }

  std::unique_ptr<ArrayBytes> stream;
  std::string appended_text;  // base64 appended data, up to the closing tag
  if (format == "binary") {
    info.encoding = "base64";
    const pugi::xml_node text = array.first_child();
    stream = std::make_unique<Base64Bytes>(array.child_value(), context, text ? text.offset_debug() : 0);
  } else if (format == "appended") {
    if (!appended_base)
      fail(context, fmt::format("DataArray {} is appended, but there is no <AppendedData>", quote_value(array_name)));
    const pugi::xml_node appended = root.child("AppendedData");
    const std::string_view encoding = appended.attribute("encoding").value();
    const pugi::xml_attribute offset_attr = array.attribute("offset");
    const auto offset = parse_int(offset_attr.value());
    if (!offset || *offset < 0) {
      fail(context, fmt::format("DataArray {} has offset {}, not a byte offset", quote_value(array_name),
                                quote_value(offset_attr.value())));
    }
    const auto off = static_cast<std::uint64_t>(*offset);
    if (encoding == "raw") {
      info.encoding = "appended raw";
      if (off > source.size() - *appended_base) {
        fail(context,
             fmt::format("DataArray {}: offset {} is past the end of the appended data", quote_value(array_name), off));
      }
      stream = std::make_unique<RawBytes>(source, *appended_base + off);
    } else if (encoding == "base64") {
      info.encoding = "appended base64";
      if (source.size() - *appended_base > (std::uint64_t{1} << 40)) {
        throw Error(ErrorCode::too_large, context, "the appended base64 data is larger than 1 TiB");
      }
      appended_text = source.read_prefix(*appended_base, static_cast<std::size_t>(source.size() - *appended_base));
      appended_text.resize(std::min(appended_text.size(), appended_text.find('<')));
      if (off > appended_text.size()) {
        fail(context,
             fmt::format("DataArray {}: offset {} is past the end of the appended data", quote_value(array_name), off));
      }
      stream = std::make_unique<Base64Bytes>(std::string_view(appended_text).substr(static_cast<std::size_t>(off)),
                                             context, *appended_base + off);
    } else {
      fail(context, fmt::format("<AppendedData encoding={}> must be raw or base64", quote_value(encoding)));
    }
  } else {
    fail(context, fmt::format("DataArray {} has format {}; expected ascii, binary or appended", quote_value(array_name),
                              quote_value(format)));
  }
  if (zlib) info.encoding += " zlib";
  // Slab reading takes raw appended bytes from the file; base64 text (inline or appended) is
  // decoded whole.
  auto* const raw_bytes = dynamic_cast<RawBytes*>(stream.get());
  if (plan) {
    plan->grid = grid;
    plan->grid.endian = endian;  // as the reads below: the file's byte order, whatever the layout says
    plan->compressed = zlib;
    if (!raw_bytes) {
      plan->refusal = fmt::format("VTI {} data", info.encoding);
      note_orientation(grid.direction, info);
      return {};
    }
  }

  const auto read_header = [&](std::uint64_t count, std::vector<std::uint64_t>& out, std::string_view what) {
    if (count > stream->max_remaining() / header_size) {
      fail(context, fmt::format("DataArray {}: {} need {} values of {} bytes, more than the array's data holds",
                                quote_value(array_name), what, count, header_size));
    }
    std::vector<unsigned char> raw(static_cast<std::size_t>(count) * header_size);
    stream->read(raw.data(), raw.size(), what);
    for (std::size_t i = 0; i < count; ++i) {
      std::uint64_t v = 0;
      for (std::size_t b = 0; b < header_size; ++b) {
        const std::size_t byte = endian == Endian::little ? header_size - 1 - b : b;
        v = (v << 8) | raw[i * header_size + byte];
      }
      out.push_back(v);
    }
  };

  std::vector<std::uint64_t> header;
  if (!zlib) {
    read_header(1, header, "the array's byte count");
    if (header[0] != bytes) {
      fail(context,
           fmt::format("DataArray {} holds {} bytes, but {} x {} x {} {} samples need {}", quote_value(array_name),
                       header[0], grid.dims[0], grid.dims[1], grid.dims[2], scalar_name(grid.type), bytes));
    }
    require_data(context, bytes, stream->max_remaining(),
                 fmt::format("the array has at most {}", stream->max_remaining()));
    if (plan) {
      plan->pieces.push_back(SamplePiece{source.path(), raw_bytes->offset(), bytes, 0, bytes});
      note_orientation(grid.direction, info);
      return {};
    }
    Volume volume = make_volume(grid, context);
    stream->read(volume.bytes(), bytes, "the sample data");
    to_host_order(volume, endian);
    note_orientation(grid.direction, info);
    return volume;
  }

  read_header(3, header, "the compression header");
  const std::uint64_t blocks = header[0], block_size = header[1], last_size = header[2];
  if (blocks > 0 && (block_size == 0 || last_size > block_size)) {
    fail(context, fmt::format("DataArray {}: compression header has block size {} and last block size {}",
                              quote_value(array_name), block_size, last_size));
  }
  const std::uint64_t inflated =
      blocks == 0 ? 0
                  : checked_mul(blocks - 1, block_size, context, "the compressed array size") +
                        (last_size == 0 ? block_size : last_size);
  if (inflated != bytes) {
    fail(context, fmt::format("DataArray {} inflates to {} bytes, but {} x {} x {} {} samples need {}",
                              quote_value(array_name), inflated, grid.dims[0], grid.dims[1], grid.dims[2],
                              scalar_name(grid.type), bytes));
  }
  read_header(blocks, header, "the compressed block sizes");
  std::uint64_t compressed = 0;
  for (std::uint64_t i = 0; i < blocks; ++i) {
    const std::uint64_t c = header[3 + i];
    if (c > stream->max_remaining() || compressed > stream->max_remaining() - c) {
      fail(context, fmt::format("DataArray {}: the compressed blocks need more bytes than the data holds (block {})",
                                quote_value(array_name), i));
    }
    compressed += c;
  }
  const std::uint64_t bound = compressed > UINT64_MAX / max_inflate_ratio ? UINT64_MAX : compressed * max_inflate_ratio;
  require_data(context, bytes, bound,
               fmt::format("its {} compressed bytes inflate to at most {}", compressed, bound));
  if (plan) {
    // Each block is its own zlib stream, read where it lies in the file.
    std::uint64_t at = raw_bytes->offset();
    for (std::uint64_t i = 0; i < blocks; ++i) {
      const std::uint64_t c = header[3 + i];
      const std::uint64_t n = i + 1 == blocks && last_size != 0 ? last_size : block_size;
      plan->pieces.push_back(SamplePiece{source.path(), at, c, 0, n});
      at += c;
    }
    plan->what = "compressed block";
    note_orientation(grid.direction, info);
    return {};
  }
  std::vector<unsigned char> packed(static_cast<std::size_t>(compressed));
  stream->read(packed.data(), compressed, "the compressed blocks");
  Volume volume = make_volume(grid, context);
  const ByteSource packed_source = ByteSource::from_memory(
      std::string_view(reinterpret_cast<const char*>(packed.data()), packed.size()), source.path());
  std::uint64_t in = 0, out = 0;
  for (std::uint64_t i = 0; i < blocks; ++i) {
    const std::uint64_t c = header[3 + i];
    const std::uint64_t n = i + 1 == blocks && last_size != 0 ? last_size : block_size;
    Inflater inflater(packed_source, in, c, "decoded compressed blocks");
    const std::string what = fmt::format("compressed block {}", i);
    inflater.read_exact(volume.bytes() + out, n, what);
    inflater.finish(what);
    in += c;
    out += n;
  }
  to_host_order(volume, endian);
  note_orientation(grid.direction, info);
  return volume;
}

}  // namespace saddle::io_detail

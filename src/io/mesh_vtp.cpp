// saddle — VTK XML PolyData (.vtp), the format ParaView and VTK open natively ("VTK File
// Formats", VTK User's Guide, section 19.3; the XML formats, file version 1.0).
//
// What we write: one <Piece> with Points (Float32 x 3), Polys as the two arrays
// `connectivity` (UInt32, three indices per triangle) and `offsets` (Int64, the end of each
// cell: 3, 6, 9, ...), and as point data the normals (array "Normals", the active normals)
// and the values (array "value", the active scalars) when the mesh has them. Every array is
// stored in one <AppendedData encoding="raw"> section after the XML, compressed in the
// vtkZLibDataCompressor block layout with header_type="UInt64":
//
//   [number of blocks][uncompressed block size][uncompressed size of the last block, 0 when it
//   is full][compressed size of each block] (all UInt64), then the zlib streams one after the
//   other; each DataArray's `offset` is where its header starts, counted from the byte after
//   the '_' that opens the appended data.
//
// Deliberate choices:
// - Raw appended binary, not base64: a quarter smaller and no encoding pass; VTK reads both.
// - Blocks of 32 KiB (VTK's own default) are compressed in parallel and concatenated in
//   order, so the bytes are the same for every thread count and every run (for one zlib
//   version). The XML must give every array's offset before the data, so all arrays are
//   compressed before the first byte is written: the writer holds about one compressed copy
//   of the mesh in memory.
// - Samples are written in the machine's byte order and byte_order says which, as VTK does.
//
// The reader (for `saddle verify`) takes one-piece PolyData of polygons: Points of any numeric
// type, Polys (connectivity and end offsets of any integer type; polygons are fanned), the
// active Normals (three components) and active Scalars (one component, as values). DataArray
// formats ascii, binary (base64) and appended (raw or base64), each with or without
// vtkZLibDataCompressor, header_type UInt32 or UInt64, either byte order. Verts, Lines and
// Strips are refused: they are not a surface saddle can check. Every count and offset from
// the file is checked against the bytes that are there before anything is allocated.
#include <atomic>
#include <bit>
#include <cstring>
#include <functional>
#include <optional>

#include <pugixml.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <zlib.h>

#include "io/bytes_source.hpp"
#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

constexpr std::size_t kBlockSize = std::size_t{1} << 15;
// zlib's level 1: floats of a surface compress little better at higher levels (measured on
// saddle's meshes: a few percent) for two to four times the time.
constexpr int kLevel = 1;

// One array, compressed: the header words and the blocks' bytes, back to back.
struct CompressedArray {
  std::vector<std::uint64_t> header;
  std::vector<unsigned char> data;
};

// Compresses the `size` bytes that `fill(offset, n, out)` produces (any range, in any order,
// from any thread) in independent zlib blocks.
CompressedArray compress(std::uint64_t size,
                         const std::function<void(std::uint64_t, std::size_t, unsigned char*)>& fill,
                         const std::string& target) {
  const std::uint64_t blocks = (size + kBlockSize - 1) / kBlockSize;
  const std::size_t bound = compressBound(static_cast<uLong>(kBlockSize));
  std::vector<unsigned char> scratch(static_cast<std::size_t>(blocks) * bound);
  std::vector<std::uint64_t> sizes(static_cast<std::size_t>(blocks), 0);
  std::atomic<bool> failed{false};
  // One deflate state per run of blocks, reset between blocks: setting a state up clears
  // about 256 KiB, which costs more than compressing a 32 KiB block (compress2 per block ran
  // three times slower).
  constexpr std::size_t kBlocksPerTask = 16;
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, static_cast<std::size_t>(blocks), kBlocksPerTask),
      [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<unsigned char> plain(kBlockSize);
        z_stream stream{};
        if (deflateInit(&stream, kLevel) != Z_OK) {
          failed = true;
          return;
        }
        for (std::size_t b = range.begin(); b != range.end(); ++b) {
          const std::uint64_t offset = std::uint64_t{b} * kBlockSize;
          const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(kBlockSize, size - offset));
          fill(offset, n, plain.data());
          deflateReset(&stream);
          stream.next_in = plain.data();
          stream.avail_in = static_cast<uInt>(n);
          stream.next_out = scratch.data() + b * bound;
          stream.avail_out = static_cast<uInt>(bound);
          if (deflate(&stream, Z_FINISH) != Z_STREAM_END) {
            failed = true;
            break;
          }
          sizes[b] = bound - stream.avail_out;
        }
        deflateEnd(&stream);
      });
  if (failed) {
    throw Error(ErrorCode::too_large, target, "zlib could not compress a block of the VTP file",
                "zlib ran out of memory; write PLY instead");
  }
  CompressedArray out;
  out.header = {blocks, kBlockSize, size % kBlockSize};
  std::uint64_t total = 0;
  for (std::uint64_t s : sizes) {
    out.header.push_back(s);
    total += s;
  }
  out.data.resize(static_cast<std::size_t>(total));
  std::size_t at = 0;
  for (std::size_t b = 0; b < sizes.size(); ++b) {
    std::memcpy(out.data.data() + at, scratch.data() + b * bound, static_cast<std::size_t>(sizes[b]));
    at += static_cast<std::size_t>(sizes[b]);
  }
  return out;
}

// The bytes of a contiguous array.
CompressedArray compress_bytes(const void* data, std::uint64_t size, const std::string& target) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  return compress(
      size,
      [bytes](std::uint64_t offset, std::size_t n, unsigned char* out) {
        std::memcpy(out, bytes + offset, n);
      },
      target);
}

std::uint64_t stored_bytes(const CompressedArray& a) {
  return a.header.size() * sizeof(std::uint64_t) + a.data.size();
}

}  // namespace

void write_vtp(const Mesh& mesh, AtomicFile& file) {
  const std::string target = file.target().string();
  const std::uint64_t vertices = mesh.vertex_count(), triangles = mesh.triangle_count();
  static_assert(sizeof(Vec3f) == 12 && sizeof(Triangle) == 12, "packed arrays are written as they are");

  struct Named {
    std::string xml;  // the <DataArray> element up to (not including) its offset
    CompressedArray array;
  };
  std::vector<Named> point_data;
  if (mesh.has_normals()) {
    point_data.push_back({R"(<DataArray type="Float32" Name="Normals" NumberOfComponents="3" format="appended")",
                          compress_bytes(mesh.normals.data(), vertices * 12, target)});
  }
  if (mesh.has_values()) {
    point_data.push_back({R"(<DataArray type="Float32" Name="value" format="appended")",
                          compress_bytes(mesh.values.data(), vertices * 4, target)});
  }
  Named points{R"(<DataArray type="Float32" Name="Points" NumberOfComponents="3" format="appended")",
               compress_bytes(mesh.positions.data(), vertices * 12, target)};
  Named connectivity{R"(<DataArray type="UInt32" Name="connectivity" format="appended")",
                     compress_bytes(mesh.triangles.data(), triangles * 12, target)};
  // The end of cell c is 3 (c + 1); generated block by block, never held whole.
  Named offsets{R"(<DataArray type="Int64" Name="offsets" format="appended")",
                compress(
                    triangles * 8,
                    [](std::uint64_t offset, std::size_t n, unsigned char* out) {
                      for (std::size_t i = 0; i < n; i += 8) {
                        const auto end = static_cast<std::int64_t>(3 * ((offset + i) / 8 + 1));
                        std::memcpy(out + i, &end, 8);
                      }
                    },
                    target)};

  std::uint64_t next_offset = 0;
  auto element = [&next_offset](const Named& a) {
    const std::string text = fmt::format("{} offset=\"{}\"/>\n", a.xml, next_offset);
    next_offset += stored_bytes(a.array);
    return text;
  };

  OutputBuffer out(file);
  auto& text = out.text();
  fmt::format_to(fmt::appender(text),
                 "<?xml version=\"1.0\"?>\n"
                 "<!-- {} -->\n"
                 "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"{}\" "
                 "header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n"
                 "  <PolyData>\n"
                 "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
                 "NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
                 writer_banner(),
                 std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian",
                 vertices, triangles);
  // The appended section holds the arrays in the order the XML names them.
  std::vector<const Named*> order;
  if (!point_data.empty()) {
    out.append("      <PointData");
    if (mesh.has_normals()) out.append(" Normals=\"Normals\"");
    if (mesh.has_values()) out.append(" Scalars=\"value\"");
    out.append(">\n");
    for (const Named& a : point_data) {
      out.append("        ");
      out.append(element(a));
      order.push_back(&a);
    }
    out.append("      </PointData>\n");
  }
  out.append("      <Points>\n        ");
  out.append(element(points));
  order.push_back(&points);
  out.append("      </Points>\n      <Polys>\n        ");
  out.append(element(connectivity));
  out.append("        ");
  out.append(element(offsets));
  order.push_back(&connectivity);
  order.push_back(&offsets);
  out.append("      </Polys>\n    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _");
  out.flush();
  for (const Named* a : order) {
    file.write(a->array.header.data(), a->array.header.size() * sizeof(std::uint64_t));
    file.write(a->array.data.data(), a->array.data.size());
  }
  out.append("\n  </AppendedData>\n</VTKFile>\n");
  out.flush();
}

namespace {

// What a DataArray's type attribute names: the size of one value and how to widen it.
struct NumberType {
  std::string_view name;
  std::size_t size;
  bool is_float, is_signed;
};
constexpr NumberType kNumberTypes[] = {
    {"Int8", 1, false, true},   {"UInt8", 1, false, false},  {"Int16", 2, false, true},
    {"UInt16", 2, false, false}, {"Int32", 4, false, true},  {"UInt32", 4, false, false},
    {"Int64", 8, false, true},  {"UInt64", 8, false, false}, {"Float32", 4, true, true},
    {"Float64", 8, true, true},
};

class VtpReader {
 public:
  VtpReader(const InputFile& file, const pugi::xml_node& root, std::optional<std::uint64_t> appended_base)
      : file_(file), appended_base_(appended_base) {
    const std::string_view order = root.attribute("byte_order").value();
    if (order == "BigEndian") {
      big_ = true;
    } else if (!order.empty() && order != "LittleEndian") {
      fail(fmt::format("<VTKFile byte_order={}> must be LittleEndian or BigEndian", quote(order)));
    }
    const std::string_view header = root.attribute("header_type").value();
    if (header == "UInt64") {
      header_size_ = 8;
    } else if (!header.empty() && header != "UInt32") {
      fail(fmt::format("<VTKFile header_type={}> must be UInt32 or UInt64", quote(header)));
    }
    const std::string_view compressor = root.attribute("compressor").value();
    zlib_ = compressor == "vtkZLibDataCompressor";
    if (!compressor.empty() && !zlib_) {
      fail(fmt::format("compressor {} is not supported", quote(compressor)),
           "rewrite the file with vtkZLibDataCompressor or without compression");
    }
    appended_ = root.child("AppendedData");
  }

  // Calls `sink(i, value)` for each of the `count` values of `array` (components flattened).
  template <class Sink>
  void values(const pugi::xml_node& array, std::uint64_t count, Sink&& sink) const {
    const std::string name = quote(array.attribute("Name").value());
    const NumberType* type = nullptr;
    for (const NumberType& t : kNumberTypes) {
      if (t.name == array.attribute("type").value()) type = &t;
    }
    if (type == nullptr) fail(fmt::format("DataArray {} has unknown type {}", name, quote(array.attribute("type").value())));
    if (count > (std::uint64_t{1} << 40)) fail(fmt::format("DataArray {} would hold {} values", name, count));
    const std::string_view format = array.attribute("format").value();
    if (format == "ascii") {
      TokenStream tokens(array.child_value());
      std::string_view token;
      for (std::uint64_t i = 0; i < count; ++i) {
        double v = 0;
        if (!tokens.next(token) || !parse_number(token, v)) {
          fail(fmt::format("DataArray {}: value {} of {} is missing or not a number", name, i, count));
        }
        sink(i, v);
      }
      return;
    }
    const std::vector<unsigned char> bytes = decode(array, format, count * type->size, name);
    for (std::uint64_t i = 0; i < count; ++i) {
      const char* p = reinterpret_cast<const char*>(bytes.data()) + i * type->size;
      sink(i, widen(*type, p));
    }
  }

  [[noreturn]] void fail(std::string problem, std::string hint = {}) const {
    bad_input(file_, std::move(problem), std::move(hint));
  }

 private:
  double widen(const NumberType& t, const char* p) const {
    switch (t.size) {
      case 1: return t.is_signed ? double(static_cast<signed char>(*p)) : double(static_cast<unsigned char>(*p));
      case 2: return t.is_signed ? double(load<std::int16_t>(p, big_)) : double(load<std::uint16_t>(p, big_));
      case 4:
        if (t.is_float) return double(load<float>(p, big_));
        return t.is_signed ? double(load<std::int32_t>(p, big_)) : double(load<std::uint32_t>(p, big_));
      default:
        if (t.is_float) return load<double>(p, big_);
        return t.is_signed ? double(load<std::int64_t>(p, big_)) : double(load<std::uint64_t>(p, big_));
    }
  }

  // Where an array's encoded bytes are: a raw region of the file, or base64 text.
  struct Source {
    std::string_view raw;  // raw bytes from here to the end of the file, or empty
    std::optional<io_detail::Base64Reader> text;
    std::size_t used = 0;
    std::uint64_t remaining() const { return text ? text->max_remaining() : raw.size() - used; }
    bool read(unsigned char* dst, std::uint64_t n) {
      if (text) {
        text->read_exact(dst, n, "the array");
        return true;
      }
      if (n > raw.size() - used) return false;
      std::memcpy(dst, raw.data() + used, static_cast<std::size_t>(n));
      used += static_cast<std::size_t>(n);
      return true;
    }
  };

  std::vector<unsigned char> decode(const pugi::xml_node& array, std::string_view format, std::uint64_t expected,
                                    const std::string& name) const {
    Source source;
    std::string appended_text;
    if (format == "binary") {
      source.text.emplace(array.child_value(), file_.name(), 0);
    } else if (format == "appended") {
      std::uint64_t offset = 0;
      if (!appended_base_ || !parse_number(array.attribute("offset").value(), offset)) {
        fail(fmt::format("DataArray {} is appended, but {}", name,
                         appended_base_ ? "its offset is not a byte offset" : "there is no <AppendedData>"));
      }
      const std::string_view rest = file_.bytes().substr(static_cast<std::size_t>(*appended_base_));
      if (offset > rest.size()) fail(fmt::format("DataArray {}: offset {} is past the end of the appended data", name, offset));
      const std::string_view encoding = appended_.attribute("encoding").value();
      if (encoding == "raw") {
        source.raw = rest.substr(static_cast<std::size_t>(offset));
      } else if (encoding == "base64") {
        const std::string_view text = rest.substr(0, rest.find('<'));
        if (offset > text.size()) fail(fmt::format("DataArray {}: offset {} is past the end of the appended data", name, offset));
        source.text.emplace(text.substr(static_cast<std::size_t>(offset)), file_.name(), *appended_base_ + offset);
      } else {
        fail(fmt::format("<AppendedData encoding={}> must be raw or base64", quote(encoding)));
      }
    } else {
      fail(fmt::format("DataArray {} has format {}; expected ascii, binary or appended", name, quote(format)));
    }

    auto words = [&](std::uint64_t n, std::string_view what) {
      if (n > source.remaining() / header_size_) fail(fmt::format("DataArray {}: {} run past the end of its data", name, what));
      std::vector<unsigned char> raw(static_cast<std::size_t>(n * header_size_));
      if (!source.read(raw.data(), raw.size())) fail(fmt::format("DataArray {}: {} run past the end of its data", name, what));
      std::vector<std::uint64_t> out(static_cast<std::size_t>(n));
      for (std::size_t i = 0; i < out.size(); ++i) {
        const char* p = reinterpret_cast<const char*>(raw.data()) + i * header_size_;
        out[i] = header_size_ == 8 ? load<std::uint64_t>(p, big_) : load<std::uint32_t>(p, big_);
      }
      return out;
    };

    std::vector<unsigned char> out;
    if (!zlib_) {
      const std::uint64_t size = words(1, "the byte count")[0];
      if (size != expected) fail(fmt::format("DataArray {} holds {} bytes, {} were expected", name, size, expected));
      if (size > source.remaining()) fail(fmt::format("DataArray {}: its {} bytes run past the end of the file", name, size));
      out.resize(static_cast<std::size_t>(size));
      if (!source.read(out.data(), size)) fail(fmt::format("DataArray {}: its {} bytes run past the end of the file", name, size));
      return out;
    }
    const std::vector<std::uint64_t> head = words(3, "the compression header");
    const std::uint64_t blocks = head[0], block = head[1], last = head[2];
    if (blocks > 0 && (block == 0 || last > block || blocks > (std::uint64_t{1} << 40) / block)) {
      fail(fmt::format("DataArray {}: compression header has {} blocks of {} bytes, the last of {}", name, blocks, block, last));
    }
    const std::uint64_t inflated = blocks == 0 ? 0 : (blocks - 1) * block + (last == 0 ? block : last);
    if (inflated != expected) fail(fmt::format("DataArray {} inflates to {} bytes, {} were expected", name, inflated, expected));
    const std::vector<std::uint64_t> sizes = words(blocks, "the compressed block sizes");
    std::uint64_t compressed = 0;
    for (std::uint64_t s : sizes) {
      if (s > source.remaining() - compressed) fail(fmt::format("DataArray {}: the compressed blocks run past the end of the file", name));
      compressed += s;
    }
    if (expected / io_detail::max_inflate_ratio > compressed + 1) {
      fail(fmt::format("DataArray {}: {} compressed bytes cannot inflate to {}", name, compressed, expected));
    }
    std::vector<unsigned char> packed(static_cast<std::size_t>(compressed));
    if (!source.read(packed.data(), compressed)) fail(fmt::format("DataArray {}: the compressed blocks run past the end of the file", name));
    out.resize(static_cast<std::size_t>(expected));
    std::uint64_t in = 0, at = 0;
    for (std::size_t b = 0; b < sizes.size(); ++b) {
      const std::uint64_t want = b + 1 == sizes.size() && last != 0 ? last : block;
      uLongf produced = static_cast<uLongf>(want);
      const int rc = uncompress(out.data() + at, &produced, packed.data() + in, static_cast<uLong>(sizes[b]));
      if (rc != Z_OK || produced != want) {
        fail(fmt::format("DataArray {}: compressed block {} is corrupt or does not inflate to {} bytes", name, b, want));
      }
      in += sizes[b];
      at += want;
    }
    return out;
  }

  const InputFile& file_;
  std::optional<std::uint64_t> appended_base_;
  pugi::xml_node appended_;
  bool big_ = false;
  std::size_t header_size_ = 4;
  bool zlib_ = false;
};

std::uint64_t count_attribute(const VtpReader& r, const pugi::xml_node& node, const char* name) {
  std::uint64_t n = 0;
  const char* text = node.attribute(name).value();
  if (*text == '\0') return 0;
  if (!parse_number(text, n)) r.fail(fmt::format("<{} {}={}> is not a count", node.name(), name, quote(text)));
  return n;
}

pugi::xml_node named_array(const VtpReader& r, const pugi::xml_node& parent, std::string_view name, std::string_view where) {
  for (pugi::xml_node a = parent.child("DataArray"); a; a = a.next_sibling("DataArray")) {
    if (name == a.attribute("Name").value()) return a;
  }
  r.fail(fmt::format("{} has no DataArray {}", where, quote(name)));
}

void require_components(const VtpReader& r, const pugi::xml_node& array, std::int64_t components) {
  if (array.attribute("NumberOfComponents").as_llong(1) != components) {
    r.fail(fmt::format("DataArray {} has {} components, expected {}", quote(array.attribute("Name").value()),
                       quote(array.attribute("NumberOfComponents").value()), components));
  }
}

}  // namespace

Mesh read_vtp(const InputFile& file) {
  const std::string_view bytes = file.bytes();
  // Raw appended bytes are not XML: only the text before the '_' that opens them is parsed.
  std::string xml;
  std::optional<std::uint64_t> appended_base;
  const std::size_t tag = bytes.find("<AppendedData");
  if (tag != std::string_view::npos) {
    const std::size_t close = bytes.find('>', tag);
    const std::size_t marker = close == std::string_view::npos ? close : bytes.find_first_not_of(" \t\r\n", close + 1);
    if (marker == std::string_view::npos || bytes[marker] != '_') {
      bad_input(file, fmt::format("<AppendedData> at byte {} does not start with '_'", tag));
    }
    appended_base = marker + 1;
    xml.assign(bytes.substr(0, close + 1));
    xml += "</AppendedData></VTKFile>";
  } else {
    xml.assign(bytes);
  }
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(xml.data(), xml.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!parsed) bad_input(file, fmt::format("XML error near byte {}: {}", parsed.offset, parsed.description()));
  const pugi::xml_node root = doc.child("VTKFile");
  if (!root) bad_input(file, "not a VTK XML file: there is no <VTKFile> element");
  if (std::string_view(root.attribute("type").value()) != "PolyData") {
    bad_input(file, fmt::format("<VTKFile type={}> is not PolyData; saddle reads .vtp surfaces",
                                quote(root.attribute("type").value())));
  }
  const VtpReader r(file, root, appended_base);
  const pugi::xml_node poly = root.child("PolyData");
  std::size_t pieces = 0;
  for (pugi::xml_node p = poly.child("Piece"); p; p = p.next_sibling("Piece")) ++pieces;
  if (pieces != 1) {
    r.fail(fmt::format("the PolyData has {} pieces; saddle reads single-piece .vtp files", pieces),
           pieces > 1 ? "merge the pieces (e.g. with ParaView's Merge Blocks, saved as one piece)" : "");
  }
  const pugi::xml_node piece = poly.child("Piece");
  for (const char* other : {"NumberOfVerts", "NumberOfLines", "NumberOfStrips"}) {
    if (const std::uint64_t n = count_attribute(r, piece, other); n > 0) {
      r.fail(fmt::format("the piece has {} {}; saddle reads surfaces of polygons only", n,
                         std::string_view(other).substr(8)),
             "keep only the polygons (ParaView: Extract Surface, then Triangulate)");
    }
  }
  const std::uint64_t points = count_attribute(r, piece, "NumberOfPoints");
  const std::uint64_t polys = count_attribute(r, piece, "NumberOfPolys");
  check_vertex_count(file, points);

  Mesh mesh;
  if (points > 0) {
    const pugi::xml_node array = piece.child("Points").child("DataArray");
    if (!array) r.fail("the piece has points but no <Points> DataArray");
    require_components(r, array, 3);
    mesh.positions.resize(static_cast<std::size_t>(points));
    r.values(array, points * 3, [&](std::uint64_t i, double v) { mesh.positions[i / 3][i % 3] = to_float(v); });
  }
  if (polys > 0) {
    const pugi::xml_node cells = piece.child("Polys");
    std::vector<std::uint64_t> ends(static_cast<std::size_t>(std::min<std::uint64_t>(polys, bytes.size())));
    if (polys > bytes.size()) r.fail(fmt::format("the piece declares {} polygons in a file of {} bytes", polys, bytes.size()));
    r.values(named_array(r, cells, "offsets", "<Polys>"), polys, [&](std::uint64_t i, double v) {
      if (!(v >= 0 && v <= 9.0e15) || (i > 0 && v < double(ends[i - 1]))) {
        r.fail(fmt::format("Polys offsets[{}] = {} does not follow the cell before", i, v));
      }
      ends[i] = static_cast<std::uint64_t>(v);
    });
    std::vector<std::uint32_t> corners(static_cast<std::size_t>(std::min<std::uint64_t>(ends.back(), bytes.size())));
    if (ends.back() > bytes.size()) r.fail(fmt::format("the polygons have {} corners in a file of {} bytes", ends.back(), bytes.size()));
    r.values(named_array(r, cells, "connectivity", "<Polys>"), ends.back(), [&](std::uint64_t i, double v) {
      if (!(v >= 0 && v < double(points))) {
        r.fail(fmt::format("Polys connectivity[{}] = {} is not one of the {} points", i, v, points));
      }
      corners[i] = static_cast<std::uint32_t>(v);
    });
    std::uint64_t begin = 0;
    for (const std::uint64_t end : ends) {
      append_fan(mesh.triangles, corners.data() + begin, static_cast<std::size_t>(end - begin));
      begin = end;
    }
  }
  const pugi::xml_node point_data = piece.child("PointData");
  if (const std::string_view normals = point_data.attribute("Normals").value(); !normals.empty() && points > 0) {
    const pugi::xml_node array = named_array(r, point_data, normals, "<PointData>");
    require_components(r, array, 3);
    mesh.normals.resize(static_cast<std::size_t>(points));
    r.values(array, points * 3, [&](std::uint64_t i, double v) { mesh.normals[i / 3][i % 3] = to_float(v); });
  }
  if (const std::string_view scalars = point_data.attribute("Scalars").value(); !scalars.empty() && points > 0) {
    const pugi::xml_node array = named_array(r, point_data, scalars, "<PointData>");
    if (array.attribute("NumberOfComponents").as_llong(1) == 1) {
      mesh.values.resize(static_cast<std::size_t>(points));
      r.values(array, points, [&](std::uint64_t i, double v) { mesh.values[i] = to_float(v); });
    }
  }
  return mesh;
}

}  // namespace saddle::io

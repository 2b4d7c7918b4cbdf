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
// the file is checked against the bytes that are there before anything is allocated. Each
// array is decoded a piece at a time (VtpReader::ArrayBytes: base64 text or raw bytes, zlib
// blocks inflated incrementally), which the pass reader (VtpPasses) uses to read a mesh larger
// than memory without holding its arrays.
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
    const NumberType* type = number_type(array, name, count);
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

  // Where an array's encoded bytes are: a raw region of the file, or base64 text; read as the
  // logical reads of the whole array (its header words, its bytes), each in pieces, with the
  // mapped pages behind given back (InputFile::release).
  struct Source {
    const InputFile* file = nullptr;
    std::string_view raw;  // raw bytes from here to the end of the file, or empty
    std::optional<io_detail::Base64Reader> text;
    std::string_view text_bytes;  // the base64 text, for giving its pages back
    std::size_t used = 0, released = 0;
    std::uint64_t remaining() const { return text ? text->max_remaining() : raw.size() - used; }
    // Bytes [done, done + n) of a logical read of `total` bytes: false where raw bytes run out;
    // base64 text that ends is read_exact's error for the whole read.
    bool read(unsigned char* dst, std::uint64_t n, std::uint64_t done, std::uint64_t total) {
      if (text) {
        const std::uint64_t got = text->read_some(dst, n);
        if (got < n) {
          bad_input(*file, fmt::format("truncated: the base64 text ends after {} of the {} bytes of the array",
                                       done + got, total));
        }
        give_back(text_bytes, text->position());
        return true;
      }
      if (n > raw.size() - used) return false;
      std::memcpy(dst, raw.data() + used, static_cast<std::size_t>(n));
      used += static_cast<std::size_t>(n);
      give_back(raw, used);
      return true;
    }
    bool read(unsigned char* dst, std::uint64_t n) { return read(dst, n, 0, n); }
    // Gives back the mapped pages of `bytes` before `at`, a MiB at a time.
    void give_back(std::string_view bytes, std::size_t at) {
      constexpr std::size_t kStep = std::size_t{1} << 20;
      if (at - released < kStep) return;
      file->release(bytes.data() + released, at - released);
      released = at;
    }
  };

 public:
  // One array's bytes (format binary or appended), decoded a piece at a time: the header
  // words are read and checked by the constructor, read() hands out the `expected` bytes in
  // order, inflating a vtkZLibDataCompressor block at a time (a block of any size inflated
  // incrementally), with decode()'s errors for the whole array.
  class ArrayBytes {
   public:
    ArrayBytes(const VtpReader& r, const pugi::xml_node& array, std::string_view format, std::uint64_t expected,
               std::string name)
        : r_(r), name_(std::move(name)), expected_(expected) {
      source_.file = &r.file_;
      if (format == "binary") {
        source_.text_bytes = array.child_value();
        source_.text.emplace(source_.text_bytes, r.file_.name(), 0);
      } else if (format == "appended") {
        std::uint64_t offset = 0;
        if (!r.appended_base_ || !parse_number(array.attribute("offset").value(), offset)) {
          r.fail(fmt::format("DataArray {} is appended, but {}", name_,
                             r.appended_base_ ? "its offset is not a byte offset" : "there is no <AppendedData>"));
        }
        const std::string_view rest = r.file_.bytes().substr(static_cast<std::size_t>(*r.appended_base_));
        if (offset > rest.size()) fail(fmt::format("offset {} is past the end of the appended data", offset));
        const std::string_view encoding = r.appended_.attribute("encoding").value();
        if (encoding == "raw") {
          source_.raw = rest.substr(static_cast<std::size_t>(offset));
        } else if (encoding == "base64") {
          const std::string_view text = rest.substr(0, rest.find('<'));
          r.file_.release(text.data(), text.size());  // the search touched it all
          if (offset > text.size()) fail(fmt::format("offset {} is past the end of the appended data", offset));
          source_.text_bytes = text.substr(static_cast<std::size_t>(offset));
          source_.text.emplace(source_.text_bytes, r.file_.name(), *r.appended_base_ + offset);
        } else {
          r.fail(fmt::format("<AppendedData encoding={}> must be raw or base64", quote(encoding)));
        }
      } else {
        r.fail(fmt::format("DataArray {} has format {}; expected ascii, binary or appended", name_, quote(format)));
      }

      if (!r.zlib_) {
        const std::uint64_t size = words(1, "the byte count")[0];
        if (size != expected) fail_whole(fmt::format("holds {} bytes, {} were expected", size, expected));
        if (size > source_.remaining()) fail(fmt::format("its {} bytes run past the end of the file", size));
        return;
      }
      const std::vector<std::uint64_t> head = words(3, "the compression header");
      const std::uint64_t blocks = head[0], block = head[1];
      last_ = head[2];
      block_size_ = block;
      if (blocks > 0 && (block == 0 || last_ > block || blocks > (std::uint64_t{1} << 40) / block)) {
        fail(fmt::format("compression header has {} blocks of {} bytes, the last of {}", blocks, block, last_));
      }
      const std::uint64_t inflated = blocks == 0 ? 0 : (blocks - 1) * block + (last_ == 0 ? block : last_);
      if (inflated != expected) fail_whole(fmt::format("inflates to {} bytes, {} were expected", inflated, expected));
      sizes_ = words(blocks, "the compressed block sizes");
      for (std::uint64_t size : sizes_) {
        if (size > source_.remaining() - compressed_) fail("the compressed blocks run past the end of the file");
        compressed_ += size;
      }
      if (expected / io_detail::max_inflate_ratio > compressed_ + 1) {
        fail(fmt::format("{} compressed bytes cannot inflate to {}", compressed_, expected));
      }
    }
    ~ArrayBytes() {
      if (in_block_) inflateEnd(&stream_);
    }
    ArrayBytes(const ArrayBytes&) = delete;
    ArrayBytes& operator=(const ArrayBytes&) = delete;

    // Reads the compressed bytes through without inflating them: base64 text that ends before
    // them is an error before any block's (as decode() reads them all first). Once, before read().
    void check_packed() {
      if (!r_.zlib_ || !source_.text) return;
      std::vector<unsigned char> piece(kPiece);
      for (std::uint64_t done = 0; done < compressed_;) {
        const std::uint64_t n = std::min<std::uint64_t>(kPiece, compressed_ - done);
        source_.read(piece.data(), n, done, compressed_);
        done += n;
      }
    }

    // The next min(n, bytes left) bytes into `out`; returns how many.
    std::size_t read(unsigned char* out, std::size_t n) {
      n = static_cast<std::size_t>(std::min<std::uint64_t>(n, expected_ - handed_));
      if (!r_.zlib_) {
        if (!source_.read(out, n, handed_, expected_)) fail(fmt::format("its {} bytes run past the end of the file", expected_));
      } else {
        inflate_into(out, n);
      }
      handed_ += n;
      return n;
    }

   private:
    static constexpr std::size_t kPiece = std::size_t{1} << 18;

    [[noreturn]] void fail(const std::string& problem) const { r_.fail(fmt::format("DataArray {}: {}", name_, problem)); }
    [[noreturn]] void fail_whole(const std::string& problem) const { r_.fail(fmt::format("DataArray {} {}", name_, problem)); }

    std::vector<std::uint64_t> words(std::uint64_t n, std::string_view what) {
      const std::size_t size = r_.header_size_;
      if (n > source_.remaining() / size) fail(fmt::format("{} run past the end of its data", what));
      std::vector<unsigned char> raw(static_cast<std::size_t>(n * size));
      if (!source_.read(raw.data(), raw.size())) fail(fmt::format("{} run past the end of its data", what));
      std::vector<std::uint64_t> out(static_cast<std::size_t>(n));
      for (std::size_t i = 0; i < out.size(); ++i) {
        const char* p = reinterpret_cast<const char*>(raw.data()) + i * size;
        out[i] = size == 8 ? load<std::uint64_t>(p, r_.big_) : load<std::uint32_t>(p, r_.big_);
      }
      return out;
    }

    [[noreturn]] void corrupt() const {
      fail(fmt::format("compressed block {} is corrupt or does not inflate to {} bytes", block_, want_));
    }

    // Inflates exactly n bytes into out, across blocks; a block inflates to its size exactly
    // (a byte more, or its stream ending short of it or of its compressed bytes, is corrupt).
    void inflate_into(unsigned char* out, std::size_t n) {
      std::size_t produced = 0;
      while (produced < n || (in_block_ && out_left_ == 0)) {
        if (!in_block_) {
          if (block_ >= sizes_.size()) break;
          stream_ = z_stream{};
          if (inflateInit(&stream_) != Z_OK) corrupt();
          in_block_ = true;
          in_left_ = sizes_[block_];
          want_ = block_ + 1 == sizes_.size() && last_ != 0 ? last_ : block_size_;
          out_left_ = want_;
        }
        if (stream_.avail_in == 0 && in_left_ > 0) {
          const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(kPiece, in_left_));
          input_.resize(k);
          source_.read(input_.data(), k, packed_done_, compressed_);
          packed_done_ += k;
          in_left_ -= k;
          stream_.next_in = input_.data();
          stream_.avail_in = static_cast<uInt>(k);
        }
        unsigned char spare = 0;
        const std::size_t room = static_cast<std::size_t>(std::min<std::uint64_t>(out_left_, n - produced));
        const std::size_t give = std::min<std::size_t>(room, std::size_t{1} << 30);
        stream_.next_out = give > 0 ? out + produced : &spare;
        stream_.avail_out = static_cast<uInt>(give > 0 ? give : 1);
        const uInt before = stream_.avail_out;
        const int rc = ::inflate(&stream_, Z_NO_FLUSH);
        const std::size_t made = before - stream_.avail_out;
        if (give == 0 && made > 0) corrupt();  // more than the block's size
        produced += made;
        out_left_ -= made;
        if (rc == Z_STREAM_END) {
          if (out_left_ != 0) corrupt();
          inflateEnd(&stream_);
          in_block_ = false;
          // Bytes of the block past its stream are ignored, as uncompress() ignores them.
          skip(in_left_);
          in_left_ = 0;
          ++block_;
          continue;
        }
        if (rc == Z_BUF_ERROR && stream_.avail_in == 0 && in_left_ == 0) corrupt();  // the input ended
        if (rc != Z_OK && rc != Z_BUF_ERROR) corrupt();
      }
      if (produced < n) corrupt();
    }

    void skip(std::uint64_t n) {
      while (n > 0) {
        const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(kPiece, n));
        input_.resize(k);
        source_.read(input_.data(), k, packed_done_, compressed_);
        packed_done_ += k;
        n -= k;
      }
    }

    const VtpReader& r_;
    std::string name_;
    std::uint64_t expected_;
    Source source_;
    std::vector<std::uint64_t> sizes_;
    std::uint64_t compressed_ = 0, block_size_ = 0, last_ = 0;
    std::uint64_t handed_ = 0, packed_done_ = 0;
    // The block being inflated.
    z_stream stream_{};
    bool in_block_ = false;
    std::size_t block_ = 0;
    std::uint64_t in_left_ = 0, out_left_ = 0, want_ = 0;
    std::vector<unsigned char> input_;
  };

  // An array's values one at a time, decoded a piece at a time: values()'s values and errors.
  class Values {
   public:
    Values(const VtpReader& r, const pugi::xml_node& array, std::uint64_t count)
        : r_(r), name_(quote(array.attribute("Name").value())), count_(count) {
      type_ = r.number_type(array, name_, count);
      const std::string_view format = array.attribute("format").value();
      if (format == "ascii") {
        tokens_.emplace(array.child_value());
      } else {
        bytes_.emplace(r, array, format, count * type_->size, name_);
        buffer_.resize(kBuffer);
      }
    }
    double next() {
      const std::uint64_t i = index_++;
      if (tokens_) {
        std::string_view token;
        double v = 0;
        if (!tokens_->next(token) || !parse_number(token, v)) {
          r_.fail(fmt::format("DataArray {}: value {} of {} is missing or not a number", name_, i, count_));
        }
        return v;
      }
      if (at_ == have_) {
        have_ = bytes_->read(buffer_.data(), buffer_.size());
        at_ = 0;
      }
      const double v = r_.widen(*type_, reinterpret_cast<const char*>(buffer_.data()) + at_);
      at_ += type_->size;
      return v;
    }

   private:
    static constexpr std::size_t kBuffer = std::size_t{1} << 16;  // a multiple of every type's size
    const VtpReader& r_;
    std::string name_;
    std::uint64_t count_, index_ = 0;
    const NumberType* type_ = nullptr;
    std::optional<TokenStream> tokens_;
    std::optional<ArrayBytes> bytes_;
    std::vector<unsigned char> buffer_;
    std::size_t at_ = 0, have_ = 0;
  };

  // Decodes an array whole, as read_vtp's values() does, discarding its bytes: its errors, no
  // values looked at (ascii: nothing to decode).
  void check_bytes(const pugi::xml_node& array, std::uint64_t count) const {
    const std::string name = quote(array.attribute("Name").value());
    const NumberType* type = number_type(array, name, count);
    const std::string_view format = array.attribute("format").value();
    if (format == "ascii") return;
    {
      ArrayBytes packed(*this, array, format, count * type->size, name);
      packed.check_packed();
    }
    ArrayBytes bytes(*this, array, format, count * type->size, name);
    std::vector<unsigned char> piece(std::size_t{1} << 16);
    while (bytes.read(piece.data(), piece.size()) > 0) {
    }
  }

  const NumberType* number_type(const pugi::xml_node& array, const std::string& name, std::uint64_t count) const {
    const NumberType* type = nullptr;
    for (const NumberType& t : kNumberTypes) {
      if (t.name == array.attribute("type").value()) type = &t;
    }
    if (type == nullptr) fail(fmt::format("DataArray {} has unknown type {}", name, quote(array.attribute("type").value())));
    if (count > (std::uint64_t{1} << 40)) fail(fmt::format("DataArray {} would hold {} values", name, count));
    return type;
  }

 private:
  std::vector<unsigned char> decode(const pugi::xml_node& array, std::string_view format, std::uint64_t expected,
                                    const std::string& name) const {
    {
      ArrayBytes packed(*this, array, format, expected, name);
      packed.check_packed();
    }
    ArrayBytes bytes(*this, array, format, expected, name);
    std::vector<unsigned char> out(static_cast<std::size_t>(expected));
    bytes.read(out.data(), out.size());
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

namespace {

// A .vtp file's XML parsed, its single piece found and checked: what read_vtp and the pass
// reader (VtpPasses) start from, with the same errors. Raw appended bytes are not XML: only the
// text before the '_' that opens them is parsed (and held, with its DOM).
struct VtpDocument {
  explicit VtpDocument(const InputFile& file) {
    const std::string_view bytes = file.bytes();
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
      file.release(bytes.data(), marker);
    } else {
      xml.assign(bytes);
      file.release(bytes.data(), bytes.size());
    }
    const pugi::xml_parse_result parsed = doc.load_buffer(xml.data(), xml.size(), pugi::parse_default, pugi::encoding_utf8);
    if (!parsed) bad_input(file, fmt::format("XML error near byte {}: {}", parsed.offset, parsed.description()));
    root = doc.child("VTKFile");
    if (!root) bad_input(file, "not a VTK XML file: there is no <VTKFile> element");
    if (std::string_view(root.attribute("type").value()) != "PolyData") {
      bad_input(file, fmt::format("<VTKFile type={}> is not PolyData; saddle reads .vtp surfaces",
                                  quote(root.attribute("type").value())));
    }
    reader.emplace(file, root, appended_base);
    const VtpReader& r = *reader;
    const pugi::xml_node poly = root.child("PolyData");
    std::size_t pieces = 0;
    for (pugi::xml_node p = poly.child("Piece"); p; p = p.next_sibling("Piece")) ++pieces;
    if (pieces != 1) {
      r.fail(fmt::format("the PolyData has {} pieces; saddle reads single-piece .vtp files", pieces),
             pieces > 1 ? "merge the pieces (e.g. with ParaView's Merge Blocks, saved as one piece)" : "");
    }
    piece = poly.child("Piece");
    for (const char* other : {"NumberOfVerts", "NumberOfLines", "NumberOfStrips"}) {
      if (const std::uint64_t n = count_attribute(r, piece, other); n > 0) {
        r.fail(fmt::format("the piece has {} {}; saddle reads surfaces of polygons only", n,
                           std::string_view(other).substr(8)),
               "keep only the polygons (ParaView: Extract Surface, then Triangulate)");
      }
    }
    points = count_attribute(r, piece, "NumberOfPoints");
    polys = count_attribute(r, piece, "NumberOfPolys");
    check_vertex_count(file, points);
  }
  VtpDocument(const VtpDocument&) = delete;
  VtpDocument& operator=(const VtpDocument&) = delete;

  std::string xml;
  pugi::xml_document doc;
  std::optional<std::uint64_t> appended_base;
  pugi::xml_node root, piece;
  std::optional<VtpReader> reader;
  std::uint64_t points = 0, polys = 0;
};

}  // namespace

Mesh read_vtp(const InputFile& file) {
  const std::string_view bytes = file.bytes();
  const VtpDocument document(file);
  const VtpReader& r = *document.reader;
  const pugi::xml_node piece = document.piece;
  const std::uint64_t points = document.points, polys = document.polys;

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

namespace {

// The pass reader: the arrays decoded a piece at a time (VtpReader::Values) instead of whole.
// The constructor checks the file as read_vtp reads it, in its order: each array decoded through
// (its bytes' errors) before its values are looked at (the offsets' order, the connectivity's
// range), so that every error is read_vtp's; a pass then reads the points, and the offsets and
// the connectivity side by side, handing out chunks.
class VtpPasses final : public MeshPasses {
 public:
  explicit VtpPasses(const InputFile& file) : document_(file) {
    const VtpReader& r = *document_.reader;
    const pugi::xml_node piece = document_.piece;
    const std::uint64_t points = document_.points, polys = document_.polys, size = file.size();
    if (points > 0) {
      points_ = piece.child("Points").child("DataArray");
      if (!points_) r.fail("the piece has points but no <Points> DataArray");
      require_components(r, points_, 3);
      r.check_bytes(points_, points * 3);
      VtpReader::Values values(r, points_, points * 3);
      for (std::uint64_t i = 0; i < points * 3; ++i) values.next();
    }
    if (polys > 0) {
      const pugi::xml_node cells = piece.child("Polys");
      if (polys > size) r.fail(fmt::format("the piece declares {} polygons in a file of {} bytes", polys, size));
      offsets_ = named_array(r, cells, "offsets", "<Polys>");
      r.check_bytes(offsets_, polys);
      VtpReader::Values offsets(r, offsets_, polys);
      std::uint64_t last = 0;
      for (std::uint64_t i = 0; i < polys; ++i) {
        const double v = offsets.next();
        if (!(v >= 0 && v <= 9.0e15) || (i > 0 && v < double(last))) {
          r.fail(fmt::format("Polys offsets[{}] = {} does not follow the cell before", i, v));
        }
        last = static_cast<std::uint64_t>(v);
      }
      corners_ = last;
      if (corners_ > size) r.fail(fmt::format("the polygons have {} corners in a file of {} bytes", corners_, size));
      connectivity_ = named_array(r, cells, "connectivity", "<Polys>");
      r.check_bytes(connectivity_, corners_);
      VtpReader::Values connectivity(r, connectivity_, corners_);
      for (std::uint64_t i = 0; i < corners_; ++i) {
        const double v = connectivity.next();
        if (!(v >= 0 && v < double(points))) {
          r.fail(fmt::format("Polys connectivity[{}] = {} is not one of the {} points", i, v, points));
        }
      }
    }
    const pugi::xml_node point_data = piece.child("PointData");
    if (const std::string_view normals = point_data.attribute("Normals").value(); !normals.empty() && points > 0) {
      const pugi::xml_node array = named_array(r, point_data, normals, "<PointData>");
      require_components(r, array, 3);
      r.check_bytes(array, points * 3);
      VtpReader::Values values(r, array, points * 3);
      for (std::uint64_t i = 0; i < points * 3; ++i) values.next();
      vertex_bytes_ += 12;
    }
    if (const std::string_view scalars = point_data.attribute("Scalars").value(); !scalars.empty() && points > 0) {
      const pugi::xml_node array = named_array(r, point_data, scalars, "<PointData>");
      if (array.attribute("NumberOfComponents").as_llong(1) == 1) {
        r.check_bytes(array, points);
        VtpReader::Values values(r, array, points);
        for (std::uint64_t i = 0; i < points; ++i) values.next();
        vertex_bytes_ += 4;
      }
    }
  }

  std::uint64_t vertex_count() const override { return document_.points; }
  std::uint64_t face_count() const override { return document_.polys; }
  std::uint64_t mesh_vertex_bytes() const override { return vertex_bytes_; }
  std::uint64_t held_bytes() const override { return 3 * document_.xml.size(); }
  void read(const PlyPassReader::Chunks& chunks) const override {
    const VtpReader& r = *document_.reader;
    PassChunks out(chunks);
    if (document_.points > 0) {
      VtpReader::Values values(r, points_, document_.points * 3);
      for (std::uint64_t v = 0; v < document_.points; ++v) {
        Vec3f p;
        for (float& c : p) c = to_float(values.next());
        out.vertex(p);
      }
    }
    if (document_.polys > 0) {
      VtpReader::Values offsets(r, offsets_, document_.polys);
      VtpReader::Values connectivity(r, connectivity_, corners_);
      std::vector<std::uint32_t> polygon;
      std::uint64_t begin = 0;
      for (std::uint64_t i = 0; i < document_.polys; ++i) {
        const auto end = static_cast<std::uint64_t>(offsets.next());
        polygon.clear();
        for (; begin < end; ++begin) polygon.push_back(static_cast<std::uint32_t>(connectivity.next()));
        out.polygon(polygon.data(), polygon.size());
      }
    }
    out.finish();
  }

 private:
  VtpDocument document_;
  pugi::xml_node points_, offsets_, connectivity_;
  std::uint64_t corners_ = 0, vertex_bytes_ = 12;
};

}  // namespace

std::unique_ptr<MeshPasses> vtp_passes(const InputFile& file) { return std::make_unique<VtpPasses>(file); }

}  // namespace saddle::io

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
#include <atomic>
#include <bit>
#include <cstring>
#include <functional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <zlib.h>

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

}  // namespace saddle::io

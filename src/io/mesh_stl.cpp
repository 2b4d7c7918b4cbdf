// saddle — STL, the stereolithography format (3D Systems, "StereoLithography Interface
// Specification", 1989), binary and ASCII.
//
// Binary STL: an 80-byte header, a uint32 triangle count, then per triangle 50 bytes: a
// float32 normal, three float32 vertices and a uint16 attribute, all little-endian. ASCII
// STL: `solid name`, then `facet normal nx ny nz` / `outer loop` / three `vertex x y z` /
// `endloop` / `endfacet`, then `endsolid name`.
//
// STL stores every triangle's corners separately. A Mesh is indexed, so the reader welds
// corners whose positions are bitwise identical (the exact copies a writer makes of a shared
// vertex); nearly-equal positions stay apart, since merging them would change the geometry.
// Telling the two encodings apart: a binary file's size is exactly 84 + 50 * count; an ASCII
// file starts with "solid" and holds no NUL byte (some binary writers also begin their header
// with "solid", so the word alone decides nothing).
//
// We write binary STL, with each facet normal computed from its triangle (right-hand rule):
// the Mesh's per-vertex normals have no place in STL.
#include <cmath>

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

constexpr std::size_t kHeaderSize = 80;
constexpr std::size_t kFacetSize = 50;

// Turns corner positions into indexed vertices, keeping the first occurrence's order: an
// open-addressing hash table of vertex indices keyed by the position's bits.
class Welder {
 public:
  // `expected_vertices` sizes the first table; it grows (keeping at most half of it full)
  // when the guess was low.
  Welder(const InputFile& file, std::size_t expected_vertices) : file_(file) {
    std::size_t capacity = 16;
    while (capacity < expected_vertices * 2) capacity *= 2;
    slots_.assign(capacity, kEmpty);
    mesh_.positions.reserve(expected_vertices);
  }

  std::uint32_t add(const Vec3f& p) {
    if ((mesh_.positions.size() + 1) * 2 > slots_.size()) grow();
    const auto key = bits(p);
    std::size_t slot = hash(key) & (slots_.size() - 1);
    for (;;) {
      const std::uint32_t existing = slots_[slot];
      if (existing == kEmpty) break;
      if (bits(mesh_.positions[existing]) == key) return existing;
      slot = (slot + 1) & (slots_.size() - 1);
    }
    // kEmpty marks free slots, so the last 32-bit index is never handed out.
    if (mesh_.positions.size() >= kEmpty) check_vertex_count(file_, mesh_.positions.size() + 1);
    const auto index = static_cast<std::uint32_t>(mesh_.positions.size());
    slots_[slot] = index;
    mesh_.positions.push_back(p);
    return index;
  }

  Mesh& mesh() noexcept { return mesh_; }

 private:
  static constexpr std::uint32_t kEmpty = 0xffffffffu;

  static std::array<std::uint32_t, 3> bits(const Vec3f& p) noexcept {
    return {std::bit_cast<std::uint32_t>(p[0]), std::bit_cast<std::uint32_t>(p[1]),
            std::bit_cast<std::uint32_t>(p[2])};
  }
  static std::size_t hash(const std::array<std::uint32_t, 3>& k) noexcept {
    // Multiply-xorshift mixing (as in splitmix64): neighbouring coordinates, which differ in
    // the low mantissa bits only, land far apart.
    std::uint64_t h = (std::uint64_t{k[0]} << 32 | k[1]) * 0x9e3779b97f4a7c15ull;
    h ^= (h >> 29) ^ (std::uint64_t{k[2]} * 0xbf58476d1ce4e5b9ull);
    h ^= h >> 32;
    return static_cast<std::size_t>(h);
  }
  void grow() {
    std::vector<std::uint32_t> bigger(slots_.size() * 2, kEmpty);
    for (std::uint32_t index = 0; index < mesh_.positions.size(); ++index) {
      std::size_t slot = hash(bits(mesh_.positions[index])) & (bigger.size() - 1);
      while (bigger[slot] != kEmpty) slot = (slot + 1) & (bigger.size() - 1);
      bigger[slot] = index;
    }
    slots_ = std::move(bigger);
  }

  const InputFile& file_;
  std::vector<std::uint32_t> slots_;
  Mesh mesh_;
};

Mesh read_binary(const InputFile& file) {
  const std::uint64_t size = file.size();
  if (size < kHeaderSize + 4) {
    bad_input(file, fmt::format("truncated: a binary STL needs at least 84 bytes, the file has {}",
                                size));
  }
  ChunkReader in(file, kHeaderSize);
  const std::string_view count_bytes = in.peek(4);
  if (count_bytes.size() < 4) {
    bad_input(file, fmt::format("truncated: a binary STL needs at least 84 bytes, the file has {}",
                                kHeaderSize + count_bytes.size()));
  }
  const std::uint64_t count = load<std::uint32_t>(count_bytes.data(), false);
  in.advance(4);
  const std::uint64_t needed = kHeaderSize + 4 + count * kFacetSize;
  // Extra bytes after the last facet are tolerated (some exporters pad the file); missing
  // ones are not.
  if (size < needed) {
    bad_input(file, fmt::format("truncated: the header declares {} triangles ({} bytes), but "
                                "the file has {} bytes; it ends inside triangle {}",
                                count, needed, size,
                                (size - kHeaderSize - 4) / kFacetSize));
  }
  // A closed triangle mesh has about half as many vertices as triangles.
  Welder welder(file, static_cast<std::size_t>(count / 2) + 16);
  Mesh& mesh = welder.mesh();
  mesh.triangles.reserve(static_cast<std::size_t>(count));
  constexpr std::uint64_t kBatch = (std::uint64_t{1} << 20) / kFacetSize;
  for (std::uint64_t t = 0; t < count;) {
    const auto n = static_cast<std::size_t>(std::min(kBatch, count - t));
    const std::string_view chunk = in.peek(n * kFacetSize);
    if (chunk.size() < n * kFacetSize) {
      // The file shrank since it was opened.
      bad_input(file, fmt::format("truncated: the header declares {} triangles ({} bytes), but "
                                  "the file has {} bytes; it ends inside triangle {}",
                                  count, needed, in.offset() + chunk.size(), t + chunk.size() / kFacetSize));
    }
    const char* p = chunk.data();
    for (std::size_t i = 0; i < n; ++i, ++t, p += kFacetSize) {
      Triangle triangle{};
      for (std::size_t corner = 0; corner < 3; ++corner) {
        const char* at = p + 12 + corner * 12;  // past the stored facet normal
        const Vec3f position{load<float>(at, false), load<float>(at + 4, false),
                             load<float>(at + 8, false)};
        triangle[corner] = welder.add(position);
      }
      mesh.triangles.push_back(triangle);
    }
    in.advance(n * kFacetSize);
  }
  return std::move(mesh);
}

Mesh read_ascii(const InputFile& file) {
  // A facet takes ~250 bytes of text, and a closed mesh has half a vertex per facet.
  Welder welder(file, static_cast<std::size_t>(file.size() / 500) + 16);
  Mesh& mesh = welder.mesh();
  std::vector<std::uint32_t> polygon;
  enum class State { outside, in_solid, in_facet } state = State::outside;
  std::size_t facet_line = 0;

  ChunkReader reader(file);
  ChunkedLines lines(reader);
  std::string_view line;
  while (lines.next(line)) {
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.next(keyword)) continue;
    const std::size_t n = lines.line();
    auto expect = [&](bool ok, std::string_view what) {
      if (!ok) {
        bad_input(file, fmt::format("line {}: expected {}, got {}", n, what, quote(line)));
      }
    };

    if (iequals(keyword, "solid")) {
      expect(state == State::outside, "'endsolid' before the next 'solid'");
      state = State::in_solid;
    } else if (iequals(keyword, "endsolid")) {
      expect(state == State::in_solid, "'endfacet' before 'endsolid'");
      state = State::outside;
    } else if (iequals(keyword, "facet")) {
      expect(state == State::in_solid, "'endfacet' before the next 'facet'");
      state = State::in_facet;
      facet_line = n;
      polygon.clear();
    } else if (iequals(keyword, "outer") || iequals(keyword, "endloop")) {
      expect(state == State::in_facet, "'facet' first");
    } else if (iequals(keyword, "vertex")) {
      expect(state == State::in_facet, "'facet' before 'vertex'");
      Vec3f position{};
      std::string_view token;
      for (float& c : position) {
        if (!tokens.next(token) || !parse_number(token, c)) {
          bad_input(file, fmt::format("line {}: a vertex needs three numbers: {}", n,
                                      quote(line)));
        }
      }
      polygon.push_back(welder.add(position));
    } else if (iequals(keyword, "endfacet")) {
      expect(state == State::in_facet, "'facet' before 'endfacet'");
      if (polygon.size() < 3) {
        bad_input(file, fmt::format("line {}: the facet has {} vertices; a triangle needs 3",
                                    facet_line, polygon.size()));
      }
      append_fan(mesh.triangles, polygon.data(), polygon.size());
      state = State::in_solid;
    } else {
      bad_input(file, fmt::format("line {}: unknown ASCII STL keyword {}", n, quote(keyword)));
    }
  }
  if (state == State::in_facet) {
    bad_input(file, fmt::format("truncated: the file ends inside the facet that starts at line {}",
                                facet_line));
  }
  // A missing final `endsolid` is common enough (hand edits, truncating tools) that we accept
  // it when every facet is complete.
  return std::move(mesh);
}

// The first word, after any blank space, is "solid", and the first 1024 bytes hold no NUL.
bool looks_ascii(const InputFile& file) {
  ChunkReader in(file);
  for (;;) {
    const std::string_view chunk = in.peek(4096);
    std::size_t i = 0;
    while (i < chunk.size() && (is_space(chunk[i]) || chunk[i] == '\n')) ++i;
    in.advance(i);
    if (i < chunk.size() || chunk.empty()) break;
  }
  const std::string_view word = in.peek(5);
  if (word.size() < 5 || !iequals(word, "solid")) return false;
  return file.head(1024).find('\0') == std::string::npos;
}

}  // namespace

Mesh read_stl(const InputFile& file) {
  if (file.size() >= kHeaderSize + 4) {
    const std::string head = file.head(kHeaderSize + 4);
    const std::uint64_t count = head.size() == kHeaderSize + 4 ? load<std::uint32_t>(head.data() + kHeaderSize, false) : 0;
    if (head.size() == kHeaderSize + 4 && file.size() == kHeaderSize + 4 + count * kFacetSize) return read_binary(file);
  }
  return looks_ascii(file) ? read_ascii(file) : read_binary(file);
}

void write_stl_header(OutputBuffer& out, std::uint64_t triangle_count, const AtomicFile& file) {
  if (triangle_count > std::numeric_limits<std::uint32_t>::max()) {
    throw Error(ErrorCode::too_large, file.target().string(),
                fmt::format("binary STL holds at most {} triangles, the mesh has {}",
                            std::numeric_limits<std::uint32_t>::max(), triangle_count),
                "write PLY instead");
  }
  encode::stl_header(out.claim(encode::kStlHeaderSize), writer_banner(), static_cast<std::uint32_t>(triangle_count));
}

void write_stl_facets(OutputBuffer& out, const Vec3f* positions, std::uint64_t first_vertex,
                      const Triangle* tris, std::size_t triangles) {
  for (std::size_t first = 0; first < triangles; first += kRecordsPerBatch) {
    const std::size_t last = std::min(triangles, first + kRecordsPerBatch);
    encode::stl_binary_facets(positions, first_vertex, tris, first, last, out.claim((last - first) * kFacetSize));
    out.flush_if_full();
  }
}

void write_stl(const Mesh& mesh, AtomicFile& file) {
  OutputBuffer out(file);
  write_stl_header(out, mesh.triangle_count(), file);
  write_stl_facets(out, mesh.positions.data(), 0, mesh.triangles.data(), mesh.triangle_count());
  out.flush();
}

}  // namespace saddle::io

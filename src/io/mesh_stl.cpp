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
// The pass reader (StlPasses) welds the same way on disk, by external sorts, for a mesh larger
// than memory.
// Telling the two encodings apart: a binary file's size is exactly 84 + 50 * count; an ASCII
// file starts with "solid" and holds no NUL byte (some binary writers also begin their header
// with "solid", so the word alone decides nothing).
//
// We write binary STL, with each facet normal computed from its triangle (right-hand rule):
// the Mesh's per-vertex normals have no place in STL.
#include <cmath>
#include <cstdlib>
#include <optional>

#include "io/external_sort.hpp"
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

template <class Sink>
void parse_binary(const InputFile& file, Sink& sink) {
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
  sink.begin(count, true);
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
      for (std::size_t corner = 0; corner < 3; ++corner) {
        const char* at = p + 12 + corner * 12;  // past the stored facet normal
        sink.corner(Vec3f{load<float>(at, false), load<float>(at + 4, false), load<float>(at + 8, false)});
      }
      sink.facet(3);
    }
    in.advance(n * kFacetSize);
  }
}

template <class Sink>
void parse_ascii(const InputFile& file, Sink& sink) {
  // A facet takes ~250 bytes of text.
  sink.begin(file.size() / 250, false);
  std::size_t corners = 0;  // of the facet being read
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
      corners = 0;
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
      sink.corner(position);
      ++corners;
    } else if (iequals(keyword, "endfacet")) {
      expect(state == State::in_facet, "'facet' before 'endfacet'");
      if (corners < 3) {
        bad_input(file, fmt::format("line {}: the facet has {} vertices; a triangle needs 3",
                                    facet_line, corners));
      }
      sink.facet(corners);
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

// The parse read_stl and the pass reader (StlPasses) share, so that both see the same corners
// and errors. The sink takes
//   void begin(facets, exact) before the facets (binary: the header's count; ASCII: a guess)
//   void corner(position)     each corner, in file order
//   void facet(corners)       after each facet's corners (at least 3; binary: 3)
template <class Sink>
void parse_stl(const InputFile& file, Sink& sink) {
  if (file.size() >= kHeaderSize + 4) {
    const std::string head = file.head(kHeaderSize + 4);
    const std::uint64_t count = head.size() == kHeaderSize + 4 ? load<std::uint32_t>(head.data() + kHeaderSize, false) : 0;
    if (head.size() == kHeaderSize + 4 && file.size() == kHeaderSize + 4 + count * kFacetSize) {
      parse_binary(file, sink);
      return;
    }
  }
  if (looks_ascii(file)) {
    parse_ascii(file, sink);
  } else {
    parse_binary(file, sink);
  }
}

// read_stl's sink: corners welded as they come (Welder), facets fanned.
struct StlMesh {
  explicit StlMesh(const InputFile& f) : file(f) {}
  void begin(std::uint64_t facets, bool exact) {
    // A closed triangle mesh has about half as many vertices as triangles.
    welder.emplace(file, static_cast<std::size_t>(facets / 2) + 16);
    if (exact) welder->mesh().triangles.reserve(static_cast<std::size_t>(facets));
  }
  void corner(const Vec3f& position) { polygon.push_back(welder->add(position)); }
  void facet(std::size_t corners) {
    if (corners == 3) {
      welder->mesh().triangles.push_back({polygon[0], polygon[1], polygon[2]});
    } else {
      append_fan(welder->mesh().triangles, polygon.data(), polygon.size());
    }
    polygon.clear();
  }
  const InputFile& file;
  std::optional<Welder> welder;
  std::vector<std::uint32_t> polygon;
};

}  // namespace

Mesh read_stl(const InputFile& file) {
  StlMesh sink(file);
  parse_stl(file, sink);
  return std::move(sink.welder->mesh());
}

namespace {

// ---- reading in passes ------------------------------------------------------------------
//
// StlPasses welds the corners in bounded memory, to exactly read_stl's vertices: Welder gives
// each distinct position (by its bits) the index of its first appearance in corner order, so
// the vertices are the distinct positions ordered by the first corner that holds each. Three
// external sorts (ExternalSorter) find that without holding the mesh:
//   1. the corners by (position, corner): each run of one position starts with its first
//      corner f; every corner is paired with its f, and each f with its position;
//   2. the (f, corner) pairs by f, and the (f, position) pairs by f: the k-th distinct f is
//      vertex k, and its position the k-th position; each corner gets its vertex;
//   3. the (corner, vertex) pairs by corner: the facets' corners again, in file order, fanned
//      as read_stl fans them.
// The welded positions and triangles go to a temporary file, which each pass reads back.

// A corner's number in file order, shifted left once, its lowest bit set on a facet's first
// corner (ASCII facets may have more than three).
struct KeyCorner {
  std::uint32_t key[3];
  std::uint32_t lo, hi;  // the corner number, low and high words
  std::uint64_t corner() const noexcept { return std::uint64_t{hi} << 32 | lo; }
};
struct KeyCornerLess {
  bool operator()(const KeyCorner& a, const KeyCorner& b) const noexcept {
    if (a.key[0] != b.key[0]) return a.key[0] < b.key[0];
    if (a.key[1] != b.key[1]) return a.key[1] < b.key[1];
    if (a.key[2] != b.key[2]) return a.key[2] < b.key[2];
    return a.corner() < b.corner();
  }
};
struct FirstCorner {
  std::uint64_t first, corner;
};
struct FirstCornerLess {
  bool operator()(const FirstCorner& a, const FirstCorner& b) const noexcept {
    return a.first != b.first ? a.first < b.first : a.corner < b.corner;
  }
};
struct FirstPosition {
  std::uint32_t lo, hi;  // the first corner
  Vec3f position;
  std::uint64_t first() const noexcept { return std::uint64_t{hi} << 32 | lo; }
};
struct FirstPositionLess {
  bool operator()(const FirstPosition& a, const FirstPosition& b) const noexcept { return a.first() < b.first(); }
};
struct CornerVertex {
  std::uint64_t corner;
  std::uint32_t vertex, unused;
};
struct CornerVertexLess {
  bool operator()(const CornerVertex& a, const CornerVertex& b) const noexcept { return a.corner < b.corner; }
};
static_assert(sizeof(KeyCorner) == 20 && sizeof(FirstCorner) == 16 && sizeof(FirstPosition) == 20 &&
              sizeof(CornerVertex) == 16);

std::string temp_directory(const MeshPassOptions& options) {
  if (!options.temp_directory.empty()) return options.temp_directory;
  if (const char* tmp = std::getenv("TMPDIR"); tmp != nullptr && *tmp != '\0') return tmp;
  return "/tmp";
}

class StlPasses final : public MeshPasses {
 public:
  StlPasses(const InputFile& file, const MeshPassOptions& options)
      : mesh_(temp_directory(options), "welding the STL mesh's corners") {
    const std::uint64_t budget = options.memory_budget != 0 ? options.memory_budget : std::uint64_t{64} << 20;
    const std::string directory = temp_directory(options);
    const std::string purpose = "welding the STL mesh's corners";

    // The corners, by position.
    ExternalSorter<KeyCorner, KeyCornerLess> by_position(budget / 2, directory, purpose);
    struct Corners {
      ExternalSorter<KeyCorner, KeyCornerLess>& out;
      std::uint64_t next = 0, facets = 0, triangles = 0;
      bool starts = true;
      void begin(std::uint64_t, bool) {}
      void corner(const Vec3f& p) {
        const std::uint64_t number = next++ << 1 | (starts ? 1 : 0);
        starts = false;
        out.add({{std::bit_cast<std::uint32_t>(p[0]), std::bit_cast<std::uint32_t>(p[1]),
                  std::bit_cast<std::uint32_t>(p[2])},
                 static_cast<std::uint32_t>(number),
                 static_cast<std::uint32_t>(number >> 32)});
      }
      void facet(std::size_t corners) {
        ++facets;
        triangles += corners - 2;
        starts = true;
      }
    } corners{by_position};
    parse_stl(file, corners);
    facets_ = corners.facets;
    triangles_ = corners.triangles;

    // Each corner with the first corner of its position, each first corner with its position.
    ExternalSorter<FirstCorner, FirstCornerLess> by_first(budget / 4, directory, purpose);
    ExternalSorter<FirstPosition, FirstPositionLess> positions(budget / 4, directory, purpose);
    {
      bool any = false;
      std::uint32_t key[3] = {};
      std::uint64_t first = 0;
      by_position.each([&](const KeyCorner& c) {
        if (!any || c.key[0] != key[0] || c.key[1] != key[1] || c.key[2] != key[2]) {
          any = true;
          std::copy(c.key, c.key + 3, key);
          first = c.corner() >> 1;
          positions.add({static_cast<std::uint32_t>(first), static_cast<std::uint32_t>(first >> 32),
                         Vec3f{std::bit_cast<float>(key[0]), std::bit_cast<float>(key[1]), std::bit_cast<float>(key[2])}});
        }
        by_first.add({first, c.corner()});
      });
    }
    vertices_ = positions.size();
    // Welder hands out indices below 0xffffffff only: read_stl's error past them.
    if (vertices_ > 0xffffffffu) check_vertex_count(file, std::uint64_t{1} << 32);

    // The vertices, in order of their first corners: read_stl's positions.
    {
      std::vector<Vec3f> chunk;
      chunk.reserve(PassChunks::kChunk);
      positions.each([&](const FirstPosition& v) {
        chunk.push_back(v.position);
        if (chunk.size() == PassChunks::kChunk) {
          mesh_.append(chunk.data(), chunk.size() * sizeof(Vec3f));
          chunk.clear();
        }
      });
      mesh_.append(chunk.data(), chunk.size() * sizeof(Vec3f));
    }

    // Each corner's vertex, then the corners in file order, fanned into triangles.
    ExternalSorter<CornerVertex, CornerVertexLess> by_corner(budget / 2, directory, purpose);
    {
      std::uint64_t vertex = 0, first = 0;
      bool any = false;
      by_first.each([&](const FirstCorner& c) {
        if (any && c.first != first) ++vertex;
        any = true;
        first = c.first;
        by_corner.add({c.corner, static_cast<std::uint32_t>(vertex), 0});
      });
    }
    {
      std::vector<Triangle> chunk;
      chunk.reserve(PassChunks::kChunk + 64);
      std::vector<std::uint32_t> polygon;
      auto fan = [&] {
        for (std::size_t i = 1; i + 1 < polygon.size(); ++i) chunk.push_back({polygon[0], polygon[i], polygon[i + 1]});
        polygon.clear();
        if (chunk.size() >= PassChunks::kChunk) {
          mesh_.append(chunk.data(), chunk.size() * sizeof(Triangle));
          chunk.clear();
        }
      };
      by_corner.each([&](const CornerVertex& c) {
        if ((c.corner & 1) != 0) fan();
        polygon.push_back(c.vertex);
      });
      fan();
      mesh_.append(chunk.data(), chunk.size() * sizeof(Triangle));
    }
  }

  std::uint64_t vertex_count() const override { return vertices_; }
  std::uint64_t face_count() const override { return facets_; }
  std::uint64_t mesh_vertex_bytes() const override { return sizeof(Vec3f); }
  void read(const PlyPassReader::Chunks& chunks) const override {
    std::vector<Vec3f> positions(static_cast<std::size_t>(std::min<std::uint64_t>(vertices_, PassChunks::kChunk)));
    for (std::uint64_t first = 0; first < vertices_; first += PassChunks::kChunk) {
      const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(PassChunks::kChunk, vertices_ - first));
      mesh_.read_at(first * sizeof(Vec3f), positions.data(), n * sizeof(Vec3f));
      chunks.vertices(first, positions.data(), n);
    }
    std::vector<Vec3f>().swap(positions);
    std::vector<Triangle> triangles(static_cast<std::size_t>(std::min<std::uint64_t>(triangles_, PassChunks::kChunk)));
    const std::uint64_t base = vertices_ * sizeof(Vec3f);
    for (std::uint64_t first = 0; first < triangles_; first += PassChunks::kChunk) {
      const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(PassChunks::kChunk, triangles_ - first));
      mesh_.read_at(base + first * sizeof(Triangle), triangles.data(), n * sizeof(Triangle));
      chunks.triangles(first, triangles.data(), n);
    }
  }

 private:
  TempFile mesh_;  // the welded positions, then the triangles
  std::uint64_t vertices_ = 0, facets_ = 0, triangles_ = 0;
};

}  // namespace

std::unique_ptr<MeshPasses> stl_passes(const InputFile& file, const MeshPassOptions& options) {
  return std::make_unique<StlPasses>(file, options);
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

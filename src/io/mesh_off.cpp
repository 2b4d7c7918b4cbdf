// saddle — OFF, the Object File Format of Geomview (Geomview manual, "OFF Files"; ASCII form).
//
// `[ST][C][N]OFF`, then `nv nf ne` (on the keyword's line or the next), then nv vertex lines
// `x y z [nx ny nz] [r g b [a]] [s t]` and nf face lines `n i0 ... i(n-1) [colour]`; '#'
// starts a comment. The optional columns follow the prefixes (N: normal, C: colour, ST:
// texture coordinates); we read normals for NOFF and ignore the rest of every line, so a COFF
// or STOFF file loads as plain geometry. Faces are fanned; faces of fewer than three corners
// (points, edges) are skipped. The 4D (`4OFF`), n-dimensional (`nOFF`) and binary
// (`OFF BINARY`) variants are rejected by name. As Geomview allows, the keyword may be left out.
//
// We write plain `OFF` with positions and triangles; OFF has no place for per-vertex values,
// and we leave normals out so that every OFF reader (many know no NOFF) accepts the file.
#include <fmt/compile.h>

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

// The next line that holds anything besides a comment, with the comment cut off.
bool next_content(ChunkedLines& lines, std::string_view& line) {
  while (lines.next(line)) {
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    if (!Tokens(line).rest().empty()) return true;
  }
  return false;
}

}  // namespace

// The parse that read_off and the pass reader (OffPasses, mesh_passes.cpp) share, so that both
// hand out the same vertices, triangles and errors. The sink takes
//   bool begin(vertex_count, face_count, has_normals)  after the header (false: stop there)
//   void vertex(v, position, normal)                   in file order (normal: NOFF only)
//   void polygon(corners, count)                       each face, before fanning
template <class Sink>
void parse_off(const InputFile& file, Sink& sink) {
  ChunkReader reader(file);
  ChunkedLines lines(reader);
  std::string_view line;
  if (!next_content(lines, line)) bad_input(file, "not an OFF file: it is empty");
  Tokens tokens(line);
  std::string_view keyword;
  tokens.next(keyword);
  // Geomview makes the keyword optional: a file may open with the counts themselves.
  std::uint64_t number = 0;
  const bool has_keyword = !parse_number(keyword, number);
  bool has_normals = false;
  if (has_keyword) {
    if (!keyword.ends_with("OFF")) {
      bad_input(file, fmt::format("not an OFF file: line {} starts with {}, not 'OFF'",
                                  lines.line(), quote(keyword)));
    }
    std::string_view prefix = keyword.substr(0, keyword.size() - 3);
    if (prefix.starts_with("ST")) prefix.remove_prefix(2);
    if (prefix.starts_with("C")) prefix.remove_prefix(1);
    has_normals = prefix.starts_with("N");
    if (has_normals) prefix.remove_prefix(1);
    if (!prefix.empty()) {
      bad_input(file, fmt::format("line {}: unsupported OFF variant {}", lines.line(),
                                  quote(keyword)),
                "saddle reads OFF, COFF, NOFF, CNOFF and STOFF (3D, ASCII)");
    }
  } else {
    tokens = Tokens(line);
  }

  // The counts may follow the keyword on its line ("OFF 8 6 12") or open the next line.
  std::string_view token;
  if (!tokens.next(token)) {
    if (!next_content(lines, line)) bad_input(file, "truncated: the file ends before the counts");
    tokens = Tokens(line);
    tokens.next(token);
  }
  if (token == "BINARY") {
    bad_input(file, fmt::format("line {}: binary OFF is not supported", lines.line()),
              "convert it to ASCII OFF or PLY");
  }
  std::uint64_t vertex_count = 0;
  std::uint64_t face_count = 0;
  std::string_view face_token;
  if (!parse_number(token, vertex_count) || !tokens.next(face_token) ||
      !parse_number(face_token, face_count)) {
    bad_input(file, fmt::format("line {}: expected the counts 'vertices faces edges', got {}",
                                lines.line(), quote(line)));
  }
  const std::size_t counts_line = lines.line();

  // A vertex line takes at least 6 bytes ("0 0 0\n"), a face line 2 ("0\n"); a file too
  // short for what the header claims is rejected before anything is allocated.
  const std::uint64_t remaining = lines.remaining();
  if (vertex_count > remaining / 6 + 1 || face_count > remaining / 2 + 1 ||
      vertex_count * 6 + face_count * 2 > remaining + 1) {
    bad_input(file, fmt::format("line {}: the header declares {} vertices and {} faces, but "
                                "only {} bytes follow",
                                counts_line, vertex_count, face_count, remaining));
  }
  check_vertex_count(file, vertex_count);
  if (!sink.begin(vertex_count, face_count, has_normals)) return;

  auto read_floats = [&](Tokens& fields, Vec3f& out, std::uint64_t vertex, const char* what) {
    for (float& c : out) {
      if (!fields.next(token) || !parse_number(token, c)) {
        bad_input(file, fmt::format("line {}: vertex {} needs three {} numbers: {}",
                                    lines.line(), vertex, what, quote(line)));
      }
    }
  };
  for (std::uint64_t v = 0; v < vertex_count; ++v) {
    if (!next_content(lines, line)) {
      bad_input(file, fmt::format("truncated: the file ends after {} of {} vertices", v,
                                  vertex_count));
    }
    Tokens fields(line);
    Vec3f position{}, normal{};
    read_floats(fields, position, v, "coordinate");
    if (has_normals) read_floats(fields, normal, v, "normal");
    sink.vertex(v, position, normal);
  }

  std::vector<std::uint32_t> corners;
  for (std::uint64_t f = 0; f < face_count; ++f) {
    if (!next_content(lines, line)) {
      bad_input(file, fmt::format("truncated: the file ends after {} of {} faces", f,
                                  face_count));
    }
    Tokens fields(line);
    std::uint64_t size = 0;
    if (!fields.next(token) || !parse_number(token, size)) {
      bad_input(file, fmt::format("line {}: face {} must start with its vertex count, got {}",
                                  lines.line(), f, quote(token)));
    }
    corners.clear();
    for (std::uint64_t i = 0; i < size; ++i) {
      std::int64_t index = 0;
      if (!fields.next(token)) {
        bad_input(file, fmt::format("line {}: face {} declares {} vertices but lists {}",
                                    lines.line(), f, size, i));
      }
      if (!parse_number(token, index)) {
        bad_input(file, fmt::format("line {}: face {}: vertex index {} is not an integer",
                                    lines.line(), f, quote(token)));
      }
      if (index < 0 || static_cast<std::uint64_t>(index) >= vertex_count) {
        bad_input(file, fmt::format("line {}: face {} refers to vertex {}, but the file has {} "
                                    "vertices",
                                    lines.line(), f, index, vertex_count));
      }
      corners.push_back(static_cast<std::uint32_t>(index));
    }
    sink.polygon(corners.data(), corners.size());
  }
}

namespace {

// read_off's sink: the whole mesh.
struct OffMesh {
  Mesh mesh;
  bool normals = false;
  bool begin(std::uint64_t vertices, std::uint64_t faces, bool has_normals) {
    normals = has_normals;
    mesh.positions.resize(static_cast<std::size_t>(vertices));
    if (has_normals) mesh.normals.resize(static_cast<std::size_t>(vertices));
    mesh.triangles.reserve(static_cast<std::size_t>(faces));
    return true;
  }
  void vertex(std::uint64_t v, const Vec3f& position, const Vec3f& normal) {
    mesh.positions[v] = position;
    if (normals) mesh.normals[v] = normal;
  }
  void polygon(const std::uint32_t* corners, std::size_t count) { append_fan(mesh.triangles, corners, count); }
};

}  // namespace

Mesh read_off(const InputFile& file) {
  OffMesh sink;
  parse_off(file, sink);
  return std::move(sink.mesh);
}

namespace {

// The header's counts, and nothing past them.
struct OffCounts {
  std::uint64_t vertices = 0, faces = 0;
  bool normals = false;
  bool begin(std::uint64_t v, std::uint64_t f, bool n) {
    vertices = v;
    faces = f;
    normals = n;
    return false;
  }
  void vertex(std::uint64_t, const Vec3f&, const Vec3f&) {}
  void polygon(const std::uint32_t*, std::size_t) {}
};

// A pass's sink: chunks of the positions and the fanned faces.
struct OffChunks {
  PassChunks& out;
  bool begin(std::uint64_t, std::uint64_t, bool) { return true; }
  void vertex(std::uint64_t, const Vec3f& position, const Vec3f&) { out.vertex(position); }
  void polygon(const std::uint32_t* corners, std::size_t count) { out.polygon(corners, count); }
};

class OffPasses final : public MeshPasses {
 public:
  explicit OffPasses(const InputFile& file) : file_(file) { parse_off(file_, counts_); }
  std::uint64_t vertex_count() const override { return counts_.vertices; }
  std::uint64_t face_count() const override { return counts_.faces; }
  std::uint64_t mesh_vertex_bytes() const override { return sizeof(Vec3f) * (counts_.normals ? 2 : 1); }
  void read(const PlyPassReader::Chunks& chunks) const override {
    PassChunks out(chunks);
    OffChunks sink{out};
    parse_off(file_, sink);
    out.finish();
  }

 private:
  const InputFile& file_;
  OffCounts counts_;
};

}  // namespace

std::unique_ptr<MeshPasses> off_passes(const InputFile& file) { return std::make_unique<OffPasses>(file); }

void write_off_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t triangles) {
  fmt::format_to(out.appender(), "OFF\n{} {} 0\n", vertices, triangles);
}

// Text records are formatted a batch at a time between checks of the buffer's size.
void write_off_positions(OutputBuffer& out, const Vec3f* positions, std::size_t count) {
  for (std::size_t first = 0; first < count; first += kTextRecordsPerBatch) {
    encode::off_vertices(out.text(), positions, first, std::min(count, first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_off_faces(OutputBuffer& out, const Triangle* triangles, std::size_t count) {
  for (std::size_t first = 0; first < count; first += kTextRecordsPerBatch) {
    encode::off_faces(out.text(), triangles, first, std::min(count, first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_off(const Mesh& mesh, AtomicFile& file) {
  OutputBuffer out(file);
  write_off_header(out, mesh.vertex_count(), mesh.triangle_count());
  write_off_positions(out, mesh.positions.data(), mesh.positions.size());
  write_off_faces(out, mesh.triangles.data(), mesh.triangles.size());
  out.flush();
}

}  // namespace saddle::io

// saddle — Wavefront OBJ (the "Object Files (.obj)" appendix of the Advanced Visualizer
// manual, Wavefront Technologies; polygonal subset).
//
// We read the statements that carry a triangle mesh: `v x y z [w | r g b]`, `vn x y z` and
// `f` with corners `v`, `v/vt`, `v//vn` or `v/vt/vn`, indices 1-based or negative (relative to
// the vertices defined so far); polygons are fanned. Every other statement (vt, g, o, s,
// usemtl, mtllib, l, p, curves) is ignored, as is anything after '#'. OBJ normals are
// indexed separately from positions; a Mesh holds one normal per vertex, so normals are kept
// only when the file pairs them one to one (every corner `i//i`, the way saddle, MeshLab and
// Blender write smooth meshes) and dropped otherwise.
//
// We write `v`, then `vn` when the mesh has normals, then `f a b c` (or `f a//a b//b c//c`).
// OBJ has no place for per-vertex values; they are not written.
#include <fmt/compile.h>

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

// Resolves an OBJ index (1-based, or negative relative to `defined`) to 0-based. Returns
// false for 0 and for relative indices that reach before the first element; positive
// indices are checked against the final count by the caller, since a few writers emit faces
// before the vertices they use.
bool resolve(std::int64_t index, std::size_t defined, std::int64_t& resolved) noexcept {
  if (index > 0) {
    resolved = index - 1;
    return true;
  }
  if (index < 0 && static_cast<std::uint64_t>(-index) <= defined) {
    resolved = static_cast<std::int64_t>(defined) + index;
    return true;
  }
  return false;
}

bool read_vec3(Tokens& tokens, Vec3f& out) {
  std::string_view token;
  for (float& c : out) {
    if (!tokens.next(token) || !parse_number(token, c)) return false;
  }
  return true;
}

}  // namespace

// The parse that read_obj and the pass reader (ObjPasses) share, so that both hand out the
// same vertices, triangles and errors. The sink takes vertex(position) and normal(normal) in
// file order, polygon(corners, count) for each face before fanning, and at the end
// keep_normals(), when the normals pair one to one with the positions.
template <class Sink>
void parse_obj(const InputFile& file, Sink& sink) {
  std::uint64_t positions = 0, normals = 0;
  std::vector<std::uint32_t> corners;
  // Normals are paired with positions while every corner so far said `i//i`.
  bool normals_paired = true;
  std::uint64_t faces = 0;
  // The largest positive vertex index seen and where, checked once all vertices are known.
  std::int64_t largest = -1;
  std::size_t largest_line = 0;
  std::uint64_t largest_face = 0;

  ChunkReader reader(file);
  ChunkedLines lines(reader);
  std::string_view line;
  while (lines.next(line)) {
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.next(keyword)) continue;

    if (keyword == "v") {
      Vec3f p{};
      if (!read_vec3(tokens, p)) {
        bad_input(file, fmt::format("line {}: a vertex needs three numbers: {}", lines.line(),
                                    quote(line)));
      }
      ++positions;
      sink.vertex(p);
    } else if (keyword == "vn") {
      Vec3f n{};
      ++normals;
      if (!read_vec3(tokens, n)) {
        bad_input(file, fmt::format("line {}: a normal needs three numbers: {}", lines.line(),
                                    quote(line)));
      }
      sink.normal(n);
    } else if (keyword == "f") {
      corners.clear();
      std::string_view corner;
      while (tokens.next(corner)) {
        // corner = v | v/vt | v//vn | v/vt/vn
        const std::size_t slash1 = corner.find('/');
        const std::string_view v_text = corner.substr(0, slash1);
        std::string_view vn_text;
        if (slash1 != std::string_view::npos) {
          const std::size_t slash2 = corner.find('/', slash1 + 1);
          if (slash2 != std::string_view::npos) vn_text = corner.substr(slash2 + 1);
        }
        std::int64_t index = 0;
        std::int64_t vertex = 0;
        if (!parse_number(v_text, index)) {
          bad_input(file, fmt::format("line {}: face {}: vertex index {} is not an integer",
                                      lines.line(), faces, quote(corner)));
        }
        if (!resolve(index, positions, vertex)) {
          bad_input(file, fmt::format("line {}: face {} refers to vertex {}, but {} vertices "
                                      "are defined before it",
                                      lines.line(), faces, index, positions),
                    "OBJ indices start at 1; negative ones count back from the last vertex");
        }
        if (vertex > largest) {
          largest = vertex;
          largest_line = lines.line();
          largest_face = faces;
        }
        if (normals_paired) {
          std::int64_t normal_index = 0;
          std::int64_t normal = 0;
          normals_paired = !vn_text.empty() && parse_number(vn_text, normal_index) &&
                           resolve(normal_index, normals, normal) && normal == vertex;
        }
        // An index past 32 bits is out of range for any mesh we accept (check_vertex_count
        // below), so `largest` makes the read fail before the narrowed value is used.
        corners.push_back(static_cast<std::uint32_t>(vertex));
      }
      sink.polygon(corners.data(), corners.size());
      ++faces;
    }
  }

  check_vertex_count(file, positions);
  if (largest >= 0 && static_cast<std::uint64_t>(largest) >= positions) {
    bad_input(file, fmt::format("line {}: face {} refers to vertex {}, but the file has {} "
                                "vertices",
                                largest_line, largest_face, largest + 1, positions));
  }
  if (normals_paired && normals == positions && normals != 0) sink.keep_normals();
}

namespace {

// read_obj's sink: the whole mesh.
struct ObjMesh {
  Mesh mesh;
  std::vector<Vec3f> normals;
  void vertex(const Vec3f& p) { mesh.positions.push_back(p); }
  void normal(const Vec3f& n) { normals.push_back(n); }
  void polygon(const std::uint32_t* corners, std::size_t count) { append_fan(mesh.triangles, corners, count); }
  void keep_normals() { mesh.normals.assign(normals.begin(), normals.end()); }
};

// The counts a pass reader needs before its first pass (and read_obj's errors, if any).
struct ObjCounts {
  std::uint64_t vertices = 0, faces = 0;
  bool normals = false;
  void vertex(const Vec3f&) { ++vertices; }
  void normal(const Vec3f&) {}
  void polygon(const std::uint32_t*, std::size_t) { ++faces; }
  void keep_normals() { normals = true; }
};

struct ObjChunks {
  PassChunks& out;
  void vertex(const Vec3f& p) { out.vertex(p); }
  void normal(const Vec3f&) {}
  void polygon(const std::uint32_t* corners, std::size_t count) { out.polygon(corners, count); }
  void keep_normals() {}
};

class ObjPasses final : public MeshPasses {
 public:
  explicit ObjPasses(const InputFile& file) : file_(file) { parse_obj(file_, counts_); }
  std::uint64_t vertex_count() const override { return counts_.vertices; }
  std::uint64_t face_count() const override { return counts_.faces; }
  std::uint64_t mesh_vertex_bytes() const override { return sizeof(Vec3f) * (counts_.normals ? 2 : 1); }
  void read(const PlyPassReader::Chunks& chunks) const override {
    PassChunks out(chunks);
    ObjChunks sink{out};
    parse_obj(file_, sink);
    out.finish();
  }

 private:
  const InputFile& file_;
  ObjCounts counts_;
};

}  // namespace

Mesh read_obj(const InputFile& file) {
  ObjMesh sink;
  parse_obj(file, sink);
  return std::move(sink.mesh);
}

std::unique_ptr<MeshPasses> obj_passes(const InputFile& file) { return std::make_unique<ObjPasses>(file); }

void write_obj_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t triangles) {
  fmt::format_to(out.appender(), "# {}\n# {} vertices, {} triangles\n", writer_banner(), vertices, triangles);
}

// Text records are formatted a batch at a time between checks of the buffer's size.
void write_obj_positions(OutputBuffer& out, const Vec3f* positions, std::size_t count) {
  for (std::size_t first = 0; first < count; first += kTextRecordsPerBatch) {
    encode::obj_vertices(out.text(), positions, false, first, std::min(count, first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_obj_normals(OutputBuffer& out, const Vec3f* normals, std::size_t count) {
  for (std::size_t first = 0; first < count; first += kTextRecordsPerBatch) {
    encode::obj_vertices(out.text(), normals, true, first, std::min(count, first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_obj_faces(OutputBuffer& out, const Triangle* triangles, std::size_t count, bool normals) {
  for (std::size_t first = 0; first < count; first += kTextRecordsPerBatch) {
    encode::obj_faces(out.text(), triangles, normals, first, std::min(count, first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_obj(const Mesh& mesh, AtomicFile& file) {
  OutputBuffer out(file);
  write_obj_header(out, mesh.vertex_count(), mesh.triangle_count());
  write_obj_positions(out, mesh.positions.data(), mesh.positions.size());
  write_obj_normals(out, mesh.normals.data(), mesh.normals.size());
  write_obj_faces(out, mesh.triangles.data(), mesh.triangles.size(), mesh.has_normals());
  out.flush();
}

}  // namespace saddle::io

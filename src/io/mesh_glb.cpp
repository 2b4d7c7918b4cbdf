// saddle — glTF 2.0 binary (.glb), the format of web viewers, Blender and game engines (Khronos
// "glTF 2.0 Specification", sections 3.6 buffers/accessors, 3.7 meshes and 4.4 GLB).
//
// Layout: a 12-byte header ("glTF", version 2, total length), a JSON chunk padded with spaces
// to a multiple of 4 bytes, then a BIN chunk padded with zeros, all little-endian. The JSON
// describes one scene with one node, one mesh and one triangle primitive (mode 4) whose
// attributes are POSITION (float VEC3, with the exact `min`/`max` the specification requires),
// NORMAL when the mesh has normals, and `_VALUE` (float SCALAR; application-specific semantics
// begin with an underscore) when it has values; `indices` are UNSIGNED_INT. The BIN chunk
// holds positions, normals, values and indices in that order, one buffer view each (targets
// ARRAY_BUFFER and ELEMENT_ARRAY_BUFFER), every offset a multiple of 4.
//
// Deliberate choices:
// - Positions are written as they are, in the mesh's frame and units: no conversion to glTF's
//   +Y-up metres (a CT in millimetres in LPS appears 1000 times too large, with superior
//   along +Z). Converting would make the file disagree with every other output of saddle.
// - saddle's triangles wind counter-clockwise seen from the side of values below the
//   threshold, which is what glTF takes as the front face: a viewer that culls back faces
//   shows the low side of the surface (the outside of a bright object), and the NORMAL
//   attribute points the same way.
// - glTF requires unit normals. A vertex where the gradient vanished has a zero normal in the
//   mesh; here it gets the normalised sum of its triangles' right-hand-rule normals instead
//   (the same side), or +Z when those cancel too.
// - A mesh without triangles becomes a valid file whose scene holds one node without a mesh
//   (an accessor must count at least one element, so there is no primitive to hold the
//   points), and a BIN chunk of one zero word in a buffer nothing refers to: the
//   specification makes the chunk optional, but VTK 9.1's reader refuses a GLB without one.
// - The GLB header stores the total length in 32 bits: larger meshes are Error(too_large).
#include <cmath>

#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

constexpr std::uint32_t kMagic = 0x46546C67;      // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

constexpr std::uint64_t pad4(std::uint64_t n) { return (n + 3) & ~std::uint64_t{3}; }

double squared_length(const Vec3f& v) {
  return double{v[0]} * v[0] + double{v[1]} * v[1] + double{v[2]} * v[2];
}

// The mesh's normals with every one that is not of unit length (zero, from a vanished
// gradient) replaced as described above; empty when no replacement is needed.
Buffer<Vec3f> unit_normals(const Mesh& mesh) {
  constexpr double kSlack = 1e-5;  // float rounding of a normalised vector
  auto is_unit = [](const Vec3f& n) { return std::abs(squared_length(n) - 1.0) <= kSlack; };
  bool all_unit = true;
  for (const Vec3f& n : mesh.normals) {
    if (!is_unit(n)) {
      all_unit = false;
      break;
    }
  }
  if (all_unit) return {};
  Buffer<Vec3f> normals(mesh.normals.begin(), mesh.normals.end());
  std::vector<std::array<double, 3>> sums(mesh.vertex_count(), {0.0, 0.0, 0.0});
  for (const Triangle& t : mesh.triangles) {
    if (is_unit(mesh.normals[t[0]]) && is_unit(mesh.normals[t[1]]) && is_unit(mesh.normals[t[2]])) {
      continue;
    }
    const Vec3f &a = mesh.positions[t[0]], &b = mesh.positions[t[1]], &c = mesh.positions[t[2]];
    const double ux = double{b[0]} - a[0], uy = double{b[1]} - a[1], uz = double{b[2]} - a[2];
    const double vx = double{c[0]} - a[0], vy = double{c[1]} - a[1], vz = double{c[2]} - a[2];
    const std::array<double, 3> n{uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};
    for (std::uint32_t v : t) {
      for (int i = 0; i < 3; ++i) sums[v][static_cast<std::size_t>(i)] += n[static_cast<std::size_t>(i)];
    }
  }
  for (std::size_t v = 0; v < normals.size(); ++v) {
    if (is_unit(normals[v])) continue;
    const auto& s = sums[v];
    const double length = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    if (length > 0 && std::isfinite(length)) {
      normals[v] = {static_cast<float>(s[0] / length), static_cast<float>(s[1] / length),
                    static_cast<float>(s[2] / length)};
    } else {
      normals[v] = {0.0f, 0.0f, 1.0f};
    }
  }
  return normals;
}

// Writes `count` records of `Record` little-endian 32-bit words through the buffer.
template <class Record>
void put_words(OutputBuffer& out, const Record* records, std::size_t count) {
  constexpr std::size_t kWords = sizeof(Record) / 4;
  for (std::size_t first = 0; first < count; first += kRecordsPerBatch) {
    const std::size_t last = std::min(count, first + kRecordsPerBatch);
    char* p = out.claim((last - first) * sizeof(Record));
    if constexpr (std::endian::native == std::endian::little) {
      std::memcpy(p, records + first, (last - first) * sizeof(Record));
    } else {
      const auto* words = reinterpret_cast<const std::uint32_t*>(records + first);
      for (std::size_t i = 0; i < (last - first) * kWords; ++i) store_le(p + 4 * i, words[i]);
    }
    out.flush_if_full();
  }
}

}  // namespace

void write_glb(const Mesh& mesh, AtomicFile& file) {
  const std::string target = file.target().string();
  const std::uint64_t vertices = mesh.vertex_count(), triangles = mesh.triangle_count();
  const bool geometry = triangles > 0;

  Buffer<Vec3f> replaced;
  if (geometry && mesh.has_normals()) replaced = unit_normals(mesh);
  const Vec3f* normals = replaced.empty() ? mesh.normals.data() : replaced.data();

  std::string json;
  std::uint64_t bin_bytes = 0;
  if (!geometry) {
    json = fmt::format(R"({{"asset":{{"version":"2.0","generator":"{}"}},"scene":0,"scenes":[{{"nodes":[0]}}],)"
                       R"("nodes":[{{}}],"buffers":[{{"byteLength":4}}]}})",
                       writer_banner());
    bin_bytes = 4;
  } else {
    Vec3f lo = mesh.positions[0], hi = mesh.positions[0];
    for (const Vec3f& p : mesh.positions) {
      for (std::size_t i = 0; i < 3; ++i) {
        lo[i] = std::min(lo[i], p[i]);
        hi[i] = std::max(hi[i], p[i]);
      }
    }
    for (std::size_t i = 0; i < 3; ++i) {
      if (!std::isfinite(lo[i]) || !std::isfinite(hi[i])) {
        throw Error(ErrorCode::usage, target, "the mesh has a position that is not a finite number",
                    "glTF (JSON) cannot state its bounds");
      }
    }
    std::string attributes, views, accessors;
    int index = 0;
    auto add_view = [&](std::uint64_t bytes, int target_kind) {
      if (!views.empty()) views += ',';
      views += fmt::format(R"({{"buffer":0,"byteOffset":{},"byteLength":{},"target":{}}})", bin_bytes,
                           bytes, target_kind);
      bin_bytes += pad4(bytes);
      return index++;
    };
    auto add_accessor = [&](int view, std::uint64_t count, int component, const char* type,
                            const std::string& extra) {
      if (!accessors.empty()) accessors += ',';
      accessors += fmt::format(R"({{"bufferView":{},"componentType":{},"count":{},"type":"{}"{}}})",
                               view, component, count, type, extra);
      return view;
    };
    // Shortest decimal that reads back as the same float: the bounds equal the data exactly.
    const std::string bounds = fmt::format(R"(,"min":[{},{},{}],"max":[{},{},{}])", lo[0], lo[1],
                                           lo[2], hi[0], hi[1], hi[2]);
    attributes += fmt::format(R"("POSITION":{})",
                              add_accessor(add_view(vertices * 12, kArrayBuffer), vertices, kFloat,
                                           "VEC3", bounds));
    if (mesh.has_normals()) {
      attributes += fmt::format(R"(,"NORMAL":{})",
                                add_accessor(add_view(vertices * 12, kArrayBuffer), vertices,
                                             kFloat, "VEC3", ""));
    }
    if (mesh.has_values()) {
      attributes += fmt::format(R"(,"_VALUE":{})",
                                add_accessor(add_view(vertices * 4, kArrayBuffer), vertices,
                                             kFloat, "SCALAR", ""));
    }
    const int indices = add_accessor(add_view(triangles * 12, kElementArrayBuffer),
                                     triangles * 3, kUnsignedInt, "SCALAR", "");
    json = fmt::format(
        R"({{"asset":{{"version":"2.0","generator":"{}"}},"scene":0,"scenes":[{{"nodes":[0]}}],)"
        R"("nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{{}}},"indices":{},"mode":4}}]}}],)"
        R"("buffers":[{{"byteLength":{}}}],"bufferViews":[{}],"accessors":[{}]}})",
        writer_banner(), attributes, indices, bin_bytes, views, accessors);
  }

  const std::uint64_t json_chunk = pad4(json.size());
  const std::uint64_t total = 12 + 8 + json_chunk + 8 + bin_bytes;
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    throw Error(ErrorCode::too_large, target,
                fmt::format("a GLB file holds at most {} bytes, this mesh needs {}",
                            std::numeric_limits<std::uint32_t>::max(), total),
                "write .ply or .vtp instead");
  }

  OutputBuffer out(file);
  char* header = out.claim(20);
  store_le(header, kMagic);
  store_le(header + 4, std::uint32_t{2});
  store_le(header + 8, static_cast<std::uint32_t>(total));
  store_le(header + 12, static_cast<std::uint32_t>(json_chunk));
  store_le(header + 16, kChunkJson);
  out.append(json);
  out.append(std::string_view("   ", static_cast<std::size_t>(json_chunk - json.size())));
  char* bin = out.claim(8);
  store_le(bin, static_cast<std::uint32_t>(bin_bytes));
  store_le(bin + 4, kChunkBin);
  if (!geometry) {
    std::memset(out.claim(4), 0, 4);
  } else {
    // Every array is a whole number of 4-byte words, so no padding falls between them.
    put_words(out, mesh.positions.data(), mesh.positions.size());
    if (mesh.has_normals()) put_words(out, normals, mesh.normals.size());
    if (mesh.has_values()) put_words(out, mesh.values.data(), mesh.values.size());
    put_words(out, mesh.triangles.data(), mesh.triangles.size());
  }
  out.flush();
}

}  // namespace saddle::io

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
//
// The reader (for `saddle verify`) takes any GLB whose buffer lives in its BIN chunk: every
// triangle primitive (mode 4) of every mesh, concatenated; POSITION as float VEC3, NORMAL and
// `_VALUE` when every primitive has them, indices of any unsigned type or none, any byte
// stride. Positions are taken as stored: a file whose nodes move, turn or scale their meshes
// is refused rather than read in a frame it does not mean, and so are other primitive modes,
// sparse or normalised accessors and external buffers. Every offset, stride and count is
// checked against the chunk before it is used.
#include <cmath>

#include <nlohmann/json.hpp>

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

namespace {

using Json = nlohmann::json;

// Reads GLB's JSON through checked accessors: a missing member, a wrong type or a number out
// of range is one bad_input naming the member, never an exception of the JSON library.
class GlbReader {
 public:
  GlbReader(const InputFile& file, const Json& doc, std::string_view bin) : file_(file), doc_(doc), bin_(bin) {}

  const Json& member(const Json& object, const char* key, std::string_view where) const {
    if (!object.is_object() || !object.contains(key)) fail(fmt::format("{} has no \"{}\"", where, key));
    return object[key];
  }
  std::uint64_t count(const Json& value, std::string_view what) const {
    if (!value.is_number_unsigned() && !(value.is_number_integer() && value.get<std::int64_t>() >= 0)) {
      fail(fmt::format("{} is not a non-negative integer", what));
    }
    return value.get<std::uint64_t>();
  }
  std::uint64_t count_or(const Json& object, const char* key, std::uint64_t fallback, std::string_view where) const {
    return object.contains(key) ? count(object[key], fmt::format("{} \"{}\"", where, key)) : fallback;
  }
  const Json& item(const char* array, std::uint64_t index) const {
    if (!doc_.contains(array) || !doc_[array].is_array() || index >= doc_[array].size()) {
      fail(fmt::format("\"{}\" has no element {}", array, index));
    }
    return doc_[array][static_cast<std::size_t>(index)];
  }

  // Element `i` of accessor `index` is at data() + offset + i * stride; checks type and range.
  struct View {
    const char* data;
    std::uint64_t count, stride;
    int component;
  };
  View accessor(std::uint64_t index, const char* type, std::initializer_list<int> components) const {
    const std::string where = fmt::format("accessor {}", index);
    const Json& a = item("accessors", index);
    if (a.contains("sparse")) fail(where + " is sparse", "saddle reads plain accessors");
    if (a.value("normalized", false)) fail(where + " is normalized", "saddle reads float and index accessors");
    const Json& type_value = member(a, "type", where);
    if (!type_value.is_string() || type_value.get<std::string>() != type) {
      fail(fmt::format("{} has type {}, expected {}", where, quote(type_value.dump()), type));
    }
    const std::uint64_t component = count(member(a, "componentType", where), where + " componentType");
    if (std::find(components.begin(), components.end(), static_cast<int>(component)) == components.end()) {
      fail(fmt::format("{} has componentType {}, which saddle does not read here", where, component));
    }
    const std::uint64_t size = (component == 5121 ? 1 : component == 5123 ? 2 : 4) * (std::string_view(type) == "VEC3" ? 3 : 1);
    const std::uint64_t n = count(member(a, "count", where), where + " count");
    const std::uint64_t view_index = count(member(a, "bufferView", where), where + " bufferView");
    const Json& view = item("bufferViews", view_index);
    const std::string view_where = fmt::format("bufferView {}", view_index);
    if (count_or(view, "buffer", 0, view_where) != 0) fail(view_where + " refers to a buffer other than the BIN chunk");
    const std::uint64_t view_offset = count_or(view, "byteOffset", 0, view_where);
    const std::uint64_t view_length = count(member(view, "byteLength", view_where), view_where + " byteLength");
    const std::uint64_t stride = count_or(view, "byteStride", size, view_where);
    const std::uint64_t offset = count_or(a, "byteOffset", 0, where);
    if (stride < size || stride > 252) fail(fmt::format("{} has byteStride {} for elements of {} bytes", view_where, stride, size));
    if (view_offset > bin_.size() || view_length > bin_.size() - view_offset) {
      fail(fmt::format("{} (bytes {} to {}) lies outside the {} bytes of the BIN chunk", view_where, view_offset,
                       view_offset + view_length, bin_.size()));
    }
    // n elements need (n - 1) * stride + size bytes; every term is below 2^40 here, so no overflow.
    if (n > 0 && (offset > view_length || n > (std::uint64_t{1} << 40) ||
                  (n - 1) * stride + size > view_length - offset)) {
      fail(fmt::format("{} ({} elements) runs past the end of {}", where, n, view_where));
    }
    return {bin_.data() + view_offset + offset, n, stride, static_cast<int>(component)};
  }

  [[noreturn]] void fail(std::string problem, std::string hint = {}) const {
    bad_input(file_, std::move(problem), std::move(hint));
  }

 private:
  const InputFile& file_;
  const Json& doc_;
  std::string_view bin_;
};

Vec3f load_vec3(const char* p) {
  return {load<float>(p, false), load<float>(p + 4, false), load<float>(p + 8, false)};
}

bool moves_its_mesh(const Json& node) {
  if (node.contains("matrix")) {
    const Json identity = Json::array({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1});
    if (node["matrix"] != identity) return true;
  }
  if (node.contains("translation") && node["translation"] != Json::array({0, 0, 0})) return true;
  if (node.contains("rotation") && node["rotation"] != Json::array({0, 0, 0, 1})) return true;
  if (node.contains("scale") && node["scale"] != Json::array({1, 1, 1})) return true;
  return false;
}

}  // namespace

// The parse that read_glb and the pass reader (GlbPasses) share, so that both hand out the same
// vertices, triangles and errors. The sink takes begin(normals, values) once the primitives are
// known, then per primitive vertex(position), normal(n), value(v) (when kept) and corner(index)
// in order, and end_primitive(). The mapped pages of the BIN chunk are released behind each
// accessor as it is read (InputFile::release), so that a pass over a large file holds a few
// MiB of it, not all of it.
template <class Sink>
void parse_glb(const InputFile& file, Sink& sink) {
  const std::string_view bytes = file.bytes();
  if (bytes.size() < 20 || load<std::uint32_t>(bytes.data(), false) != kMagic) {
    bad_input(file, "not a glTF binary file: it does not start with \"glTF\"");
  }
  if (const auto version = load<std::uint32_t>(bytes.data() + 4, false); version != 2) {
    bad_input(file, fmt::format("GLB version {}; saddle reads glTF 2.0", version));
  }
  const std::uint64_t length = load<std::uint32_t>(bytes.data() + 8, false);
  if (length > bytes.size()) {
    bad_input(file, fmt::format("truncated: the header says {} bytes, the file has {}", length, bytes.size()));
  }
  if (length < 20) bad_input(file, fmt::format("the header says {} bytes, fewer than a GLB's headers take", length));
  const std::string_view glb = bytes.substr(0, static_cast<std::size_t>(length));
  const std::uint64_t json_length = load<std::uint32_t>(glb.data() + 12, false);
  if (load<std::uint32_t>(glb.data() + 16, false) != kChunkJson || json_length > glb.size() - 20) {
    bad_input(file, "the first chunk is not a complete JSON chunk");
  }
  std::string_view bin;
  const std::uint64_t after = 20 + json_length;
  if (glb.size() - after >= 8 && load<std::uint32_t>(glb.data() + after + 4, false) == kChunkBin) {
    const std::uint64_t bin_length = load<std::uint32_t>(glb.data() + after, false);
    if (bin_length > glb.size() - after - 8) bad_input(file, "the BIN chunk runs past the end of the file");
    bin = glb.substr(static_cast<std::size_t>(after + 8), static_cast<std::size_t>(bin_length));
  }
  const Json doc = Json::parse(glb.substr(20, static_cast<std::size_t>(json_length)), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) bad_input(file, "the JSON chunk is not a JSON object");

  // Every kRelease elements of an accessor, the pages behind them are given back.
  constexpr std::uint64_t kRelease = std::uint64_t{1} << 16;
  auto released = [&file](const char* data, std::uint64_t stride, std::uint64_t from, std::uint64_t to) {
    file.release(data + from * stride, static_cast<std::size_t>((to - from) * stride));
  };
  std::uint64_t vertices = 0;
  try {
    const GlbReader r(file, doc, bin);
    if (doc.contains("nodes") && doc["nodes"].is_array()) {
      for (const Json& node : doc["nodes"]) {
        if (node.is_object() && moves_its_mesh(node)) {
          r.fail("a node transforms its mesh (matrix, translation, rotation or scale)",
                 "saddle verify reads positions as stored; apply the transforms first");
        }
      }
    }
    // References into `doc` (value() would hand out copies, and `primitives` keeps pointers).
    static const Json kNone = Json::array();
    const Json& buffers = doc.contains("buffers") ? doc["buffers"] : kNone;
    const Json& meshes = doc.contains("meshes") ? doc["meshes"] : kNone;
    for (const Json& buffer : buffers) {
      if (buffer.is_object() && buffer.contains("uri")) r.fail("a buffer refers to an external file", "pack it into the GLB");
    }
    std::vector<const Json*> primitives;
    for (const Json& m : meshes) {
      for (const Json& p : r.member(m, "primitives", "a mesh")) primitives.push_back(&p);
    }
    bool normals = !primitives.empty(), values = !primitives.empty();
    for (const Json* p : primitives) {
      if (r.count_or(*p, "mode", 4, "a primitive") != 4) {
        r.fail(fmt::format("a primitive has mode {}; saddle reads triangles (mode 4)", (*p)["mode"].dump()));
      }
      const Json& attributes = r.member(*p, "attributes", "a primitive");
      normals = normals && attributes.contains("NORMAL");
      values = values && attributes.contains("_VALUE");
    }
    sink.begin(normals, values);
    for (const Json* p : primitives) {
      const Json& attributes = (*p)["attributes"];
      const auto position = r.accessor(r.count(r.member(attributes, "POSITION", "a primitive's attributes"), "POSITION"),
                                       "VEC3", {5126});
      const std::uint64_t first = vertices;
      check_vertex_count(file, first + position.count);
      for (std::uint64_t i = 0; i < position.count; ++i) {
        sink.vertex(load_vec3(position.data + i * position.stride));
        if ((i + 1) % kRelease == 0) released(position.data, position.stride, i + 1 - kRelease, i + 1);
      }
      released(position.data, position.stride, position.count - position.count % kRelease, position.count);
      vertices += position.count;
      if (normals) {
        const auto n = r.accessor(r.count(attributes["NORMAL"], "NORMAL"), "VEC3", {5126});
        if (n.count != position.count) r.fail("a primitive has a NORMAL count unlike its POSITION count");
        for (std::uint64_t i = 0; i < n.count; ++i) {
          sink.normal(load_vec3(n.data + i * n.stride));
          if ((i + 1) % kRelease == 0) released(n.data, n.stride, i + 1 - kRelease, i + 1);
        }
        released(n.data, n.stride, n.count - n.count % kRelease, n.count);
      }
      if (values) {
        const auto v = r.accessor(r.count(attributes["_VALUE"], "_VALUE"), "SCALAR", {5126});
        if (v.count != position.count) r.fail("a primitive has a _VALUE count unlike its POSITION count");
        for (std::uint64_t i = 0; i < v.count; ++i) {
          sink.value(load<float>(v.data + i * v.stride, false));
          if ((i + 1) % kRelease == 0) released(v.data, v.stride, i + 1 - kRelease, i + 1);
        }
        released(v.data, v.stride, v.count - v.count % kRelease, v.count);
      }
      std::uint64_t corners = 0;
      if (p->contains("indices")) {
        const auto ix = r.accessor(r.count((*p)["indices"], "indices"), "SCALAR", {5121, 5123, 5125});
        for (std::uint64_t i = 0; i < ix.count; ++i) {
          const char* at = ix.data + i * ix.stride;
          const std::uint64_t v = ix.component == 5121 ? static_cast<unsigned char>(*at)
                                  : ix.component == 5123 ? load<std::uint16_t>(at, false)
                                                         : load<std::uint32_t>(at, false);
          if (v >= position.count) {
            r.fail(fmt::format("index {} of a primitive refers to vertex {}, but it has {}", i, v, position.count));
          }
          sink.corner(static_cast<std::uint32_t>(first + v));
          if ((i + 1) % kRelease == 0) released(ix.data, ix.stride, i + 1 - kRelease, i + 1);
        }
        released(ix.data, ix.stride, ix.count - ix.count % kRelease, ix.count);
        corners = ix.count;
      } else {
        for (std::uint64_t i = 0; i < position.count; ++i) sink.corner(static_cast<std::uint32_t>(first + i));
        corners = position.count;
      }
      if (corners % 3 != 0) r.fail(fmt::format("a triangle primitive has {} corners, not a multiple of 3", corners));
      sink.end_primitive();
    }
  } catch (const nlohmann::json::exception& e) {
    bad_input(file, fmt::format("the glTF JSON does not have the expected structure: {}", e.what()));
  }
}

namespace {

// read_glb's sink: the whole mesh (a primitive's corners are gathered, then made triangles).
struct GlbMesh {
  Mesh mesh;
  std::vector<std::uint32_t> corners;
  void begin(bool, bool) {}
  void vertex(const Vec3f& p) { mesh.positions.push_back(p); }
  void normal(const Vec3f& n) { mesh.normals.push_back(n); }
  void value(float v) { mesh.values.push_back(v); }
  void corner(std::uint32_t c) { corners.push_back(c); }
  void end_primitive() {
    for (std::size_t i = 0; i < corners.size(); i += 3) mesh.triangles.push_back({corners[i], corners[i + 1], corners[i + 2]});
    corners.clear();
  }
};

// The counts a pass reader needs before its first pass (and read_glb's errors, if any).
struct GlbCounts {
  std::uint64_t vertices = 0, corners = 0;
  bool normals = false, values = false;
  void begin(bool n, bool v) {
    normals = n;
    values = v;
  }
  void vertex(const Vec3f&) { ++vertices; }
  void normal(const Vec3f&) {}
  void value(float) {}
  void corner(std::uint32_t) { ++corners; }
  void end_primitive() {}
};

// A pass's sink: the corners in threes (every primitive's count is a multiple of 3, as the
// counting pass found).
struct GlbChunks {
  PassChunks& out;
  std::array<std::uint32_t, 3> triangle{};
  std::size_t filled = 0;
  void begin(bool, bool) {}
  void vertex(const Vec3f& p) { out.vertex(p); }
  void normal(const Vec3f&) {}
  void value(float) {}
  void corner(std::uint32_t c) {
    triangle[filled++] = c;
    if (filled == 3) {
      out.polygon(triangle.data(), 3);
      filled = 0;
    }
  }
  void end_primitive() {}
};

class GlbPasses final : public MeshPasses {
 public:
  explicit GlbPasses(const InputFile& file) : file_(file) { parse_glb(file_, counts_); }
  std::uint64_t vertex_count() const override { return counts_.vertices; }
  std::uint64_t face_count() const override { return counts_.corners / 3; }
  std::uint64_t mesh_vertex_bytes() const override {
    return sizeof(Vec3f) * (counts_.normals ? 2 : 1) + (counts_.values ? sizeof(float) : 0);
  }
  void read(const PlyPassReader::Chunks& chunks) const override {
    PassChunks out(chunks);
    GlbChunks sink{out};
    parse_glb(file_, sink);
    out.finish();
  }

 private:
  const InputFile& file_;
  GlbCounts counts_;
};

}  // namespace

Mesh read_glb(const InputFile& file) {
  GlbMesh sink;
  parse_glb(file, sink);
  return std::move(sink.mesh);
}

std::unique_ptr<MeshPasses> glb_passes(const InputFile& file) { return std::make_unique<GlbPasses>(file); }


}  // namespace saddle::io

#include "io/mesh_export_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <zlib.h>

namespace saddle::test {
namespace {

template <class T>
T load_le(const std::string& bytes, std::size_t at) {
  T value{};
  std::memcpy(&value, bytes.data() + at, sizeof(T));  // the tests run on little-endian hosts
  return value;
}

// ---- glTF ---------------------------------------------------------------------------------

constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

struct GlbChecker {
  const std::string& bytes;
  nlohmann::json doc;
  std::size_t bin_at = 0;      // offset of the BIN chunk's data in `bytes`
  std::uint64_t bin_size = 0;  // its length

  // The bytes of accessor `index`, after checking its view, range and alignment.
  std::optional<std::size_t> accessor(int index, int component, const char* type,
                                      std::size_t element, int target, std::size_t& count) {
    const nlohmann::json& accessors = doc.at("accessors");
    if (index < 0 || static_cast<std::size_t>(index) >= accessors.size()) {
      ADD_FAILURE() << "accessor " << index << " does not exist";
      return std::nullopt;
    }
    const nlohmann::json& a = accessors[static_cast<std::size_t>(index)];
    EXPECT_EQ(a.at("componentType").get<int>(), component) << "accessor " << index;
    EXPECT_EQ(a.at("type").get<std::string>(), type) << "accessor " << index;
    count = a.at("count").get<std::size_t>();
    EXPECT_GE(count, 1u) << "accessor.count has minimum 1";
    const std::size_t view_index = a.at("bufferView").get<std::size_t>();
    const nlohmann::json& view = doc.at("bufferViews").at(view_index);
    const std::uint64_t view_offset = view.value("byteOffset", std::uint64_t{0});
    const std::uint64_t view_length = view.at("byteLength").get<std::uint64_t>();
    const std::uint64_t accessor_offset = a.value("byteOffset", std::uint64_t{0});
    EXPECT_EQ(view.at("buffer").get<int>(), 0);
    EXPECT_EQ(view.value("target", 0), target) << "bufferView " << view_index;
    EXPECT_FALSE(view.contains("byteStride")) << "tightly packed";
    EXPECT_EQ((view_offset + accessor_offset) % 4, 0u) << "accessor data must be aligned to its component size";
    EXPECT_LE(view_offset + view_length, doc.at("buffers").at(0).at("byteLength").get<std::uint64_t>());
    EXPECT_LE(accessor_offset + count * element, view_length) << "accessor " << index << " overruns its view";
    if (view_offset + accessor_offset + count * element > bin_size) return std::nullopt;
    return bin_at + view_offset + accessor_offset;
  }
};

std::vector<std::array<float, 3>> vec3s(const std::string& bytes, std::size_t at, std::size_t count) {
  std::vector<std::array<float, 3>> out(count);
  std::memcpy(out.data(), bytes.data() + at, count * 12);
  return out;
}

// ---- VTP ----------------------------------------------------------------------------------

struct Range {
  std::uint64_t begin, end;
};

// Inflates the appended array at `offset` (relative to `base`), which must hold `expected`
// bytes; records the bytes it occupies.
std::string inflate_array(const std::string& bytes, std::size_t base, std::uint64_t offset,
                          std::uint64_t expected, std::vector<Range>& used, const std::string& name) {
  std::size_t at = base + static_cast<std::size_t>(offset);
  auto word = [&](std::uint64_t& out) {
    if (at + 8 > bytes.size()) return false;
    out = load_le<std::uint64_t>(bytes, at);
    at += 8;
    return true;
  };
  std::uint64_t blocks = 0, block_size = 0, last = 0;
  if (!word(blocks) || !word(block_size) || !word(last)) {
    ADD_FAILURE() << name << ": truncated compression header";
    return {};
  }
  EXPECT_GT(block_size, 0u);
  EXPECT_LT(last, block_size) << name << ": the last block's size is below the block size (0: full)";
  const std::uint64_t total = blocks == 0 ? 0 : (last != 0 ? (blocks - 1) * block_size + last : blocks * block_size);
  EXPECT_EQ(total, expected) << name << ": the header's uncompressed size";
  std::vector<std::uint64_t> sizes(static_cast<std::size_t>(blocks));
  for (std::uint64_t& s : sizes) {
    if (!word(s)) {
      ADD_FAILURE() << name << ": truncated block sizes";
      return {};
    }
  }
  std::string out;
  for (std::size_t b = 0; b < sizes.size(); ++b) {
    const std::uint64_t plain = (b + 1 == sizes.size() && last != 0) ? last : block_size;
    if (at + sizes[b] > bytes.size()) {
      ADD_FAILURE() << name << ": block " << b << " runs past the end of the file";
      return out;
    }
    std::string block(static_cast<std::size_t>(plain), '\0');
    uLongf produced = static_cast<uLongf>(plain);
    const int rc = uncompress(reinterpret_cast<Bytef*>(block.data()), &produced,
                              reinterpret_cast<const Bytef*>(bytes.data() + at), static_cast<uLong>(sizes[b]));
    EXPECT_EQ(rc, Z_OK) << name << ": block " << b << " does not inflate";
    EXPECT_EQ(produced, plain) << name << ": block " << b << " inflates to the wrong size";
    out += block;
    at += static_cast<std::size_t>(sizes[b]);
  }
  used.push_back({offset, at - base});
  return out;
}

}  // namespace

ExportedMesh parse_glb(const std::string& bytes) {
  ExportedMesh mesh;
  if (bytes.size() < 20) {
    ADD_FAILURE() << "a GLB file has at least a 12-byte header and one chunk header";
    return mesh;
  }
  EXPECT_EQ(bytes.substr(0, 4), "glTF") << "magic";
  EXPECT_EQ(load_le<std::uint32_t>(bytes, 4), 2u) << "GLB version";
  EXPECT_EQ(load_le<std::uint32_t>(bytes, 8), bytes.size()) << "header length is the file's length";
  const std::uint32_t json_length = load_le<std::uint32_t>(bytes, 12);
  EXPECT_EQ(bytes.substr(16, 4), "JSON") << "the first chunk is JSON";
  EXPECT_EQ(json_length % 4, 0u) << "chunks are padded to 4 bytes";
  if (20 + std::uint64_t{json_length} > bytes.size()) {
    ADD_FAILURE() << "JSON chunk runs past the end";
    return mesh;
  }
  const std::string json = bytes.substr(20, json_length);
  const std::size_t close = json.find_last_of('}');
  if (close == std::string::npos) {
    ADD_FAILURE() << "no JSON object";
    return mesh;
  }
  EXPECT_LT(json.size() - close - 1, 4u) << "at most 3 padding bytes";
  EXPECT_EQ(json.find_first_not_of(' ', close + 1), std::string::npos) << "JSON padding is spaces";
  GlbChecker check{bytes, nlohmann::json::parse(json), 0, 0};
  const nlohmann::json& doc = check.doc;
  EXPECT_EQ(doc.at("asset").at("version"), "2.0");

  const std::size_t after_json = 20 + json_length;
  if (after_json == bytes.size()) {
    EXPECT_FALSE(doc.contains("buffers")) << "buffers without a BIN chunk";
    EXPECT_FALSE(doc.contains("meshes"));
    return mesh;
  }
  EXPECT_GE(bytes.size(), after_json + 8);
  const std::uint32_t bin_length = load_le<std::uint32_t>(bytes, after_json);
  EXPECT_EQ(bytes.substr(after_json + 4, 4), std::string("BIN\0", 4)) << "the second chunk is BIN";
  EXPECT_EQ(bin_length % 4, 0u);
  EXPECT_EQ(after_json + 8 + std::uint64_t{bin_length}, bytes.size()) << "nothing after the BIN chunk";
  check.bin_at = after_json + 8;
  check.bin_size = std::min<std::uint64_t>(bin_length, bytes.size() - check.bin_at);
  const std::uint64_t buffer_length = doc.at("buffers").at(0).at("byteLength").get<std::uint64_t>();
  EXPECT_EQ(doc.at("buffers").size(), 1u);
  EXPECT_FALSE(doc.at("buffers").at(0).contains("uri")) << "the GLB-stored buffer has no uri";
  EXPECT_LE(buffer_length, bin_length);
  EXPECT_LT(bin_length - buffer_length, 4u) << "BIN is at most 3 bytes longer than the buffer";
  for (std::uint64_t i = buffer_length; i < check.bin_size; ++i) {
    EXPECT_EQ(bytes[check.bin_at + i], '\0') << "BIN padding is zeros";
  }

  if (!doc.contains("meshes")) {
    EXPECT_FALSE(doc.contains("accessors")) << "accessors without a mesh";
    return mesh;
  }
  EXPECT_EQ(doc.at("meshes").size(), 1u);
  EXPECT_EQ(doc.at("meshes").at(0).at("primitives").size(), 1u);
  EXPECT_EQ(doc.at("nodes").at(0).at("mesh"), 0);
  EXPECT_EQ(doc.at("scenes").at(doc.value("scene", 0)).at("nodes").at(0), 0);
  const nlohmann::json& primitive = doc.at("meshes").at(0).at("primitives").at(0);
  EXPECT_EQ(primitive.value("mode", 4), 4) << "triangles";
  const nlohmann::json& attributes = primitive.at("attributes");
  for (const auto& [semantic, _] : attributes.items()) {
    EXPECT_TRUE(semantic == "POSITION" || semantic == "NORMAL" || semantic[0] == '_')
        << "unexpected attribute " << semantic;
  }

  std::size_t vertices = 0;
  if (auto at = check.accessor(attributes.at("POSITION").get<int>(), kFloat, "VEC3", 12, kArrayBuffer, vertices)) {
    mesh.positions = vec3s(bytes, *at, vertices);
    const nlohmann::json& a = doc.at("accessors").at(attributes.at("POSITION").get<std::size_t>());
    for (std::size_t i = 0; i < 3; ++i) {
      float lo = mesh.positions[0][i], hi = lo;
      for (const auto& p : mesh.positions) {
        lo = std::min(lo, p[i]);
        hi = std::max(hi, p[i]);
      }
      EXPECT_EQ(static_cast<float>(a.at("min").at(i).get<double>()), lo) << "POSITION min, axis " << i;
      EXPECT_EQ(static_cast<float>(a.at("max").at(i).get<double>()), hi) << "POSITION max, axis " << i;
    }
  }
  if (attributes.contains("NORMAL")) {
    std::size_t count = 0;
    if (auto at = check.accessor(attributes.at("NORMAL").get<int>(), kFloat, "VEC3", 12, kArrayBuffer, count)) {
      EXPECT_EQ(count, vertices);
      mesh.normals = vec3s(bytes, *at, count);
      for (const auto& n : mesh.normals) {
        const double l2 = double{n[0]} * n[0] + double{n[1]} * n[1] + double{n[2]} * n[2];
        EXPECT_NEAR(l2, 1.0, 1e-5) << "NORMAL must be unit length";
        if (std::abs(l2 - 1.0) > 1e-5) break;
      }
    }
  }
  if (attributes.contains("_VALUE")) {
    std::size_t count = 0;
    if (auto at = check.accessor(attributes.at("_VALUE").get<int>(), kFloat, "SCALAR", 4, kArrayBuffer, count)) {
      EXPECT_EQ(count, vertices);
      mesh.values.resize(count);
      std::memcpy(mesh.values.data(), bytes.data() + *at, count * 4);
    }
  }
  std::size_t indices = 0;
  if (auto at = check.accessor(primitive.at("indices").get<int>(), kUnsignedInt, "SCALAR", 4, kElementArrayBuffer,
                               indices)) {
    EXPECT_EQ(indices % 3, 0u);
    mesh.triangles.resize(indices / 3);
    std::memcpy(mesh.triangles.data(), bytes.data() + *at, indices / 3 * 12);
    for (const auto& t : mesh.triangles) {
      for (std::uint32_t v : t) {
        if (v >= vertices) {
          ADD_FAILURE() << "index " << v << " outside the " << vertices << " vertices";
          return mesh;
        }
      }
    }
  }
  return mesh;
}

ExportedMesh parse_vtp(const std::string& bytes) {
  ExportedMesh mesh;
  const std::size_t section = bytes.find("<AppendedData encoding=\"raw\">");
  if (section == std::string::npos) {
    ADD_FAILURE() << "no raw AppendedData section";
    return mesh;
  }
  const std::size_t underscore = bytes.find('_', section);
  EXPECT_EQ(bytes.find_first_not_of(" \n", section + 29), underscore) << "only whitespace before '_'";
  const std::size_t base = underscore + 1;
  pugi::xml_document doc;
  const std::string xml = bytes.substr(0, underscore) + "</AppendedData></VTKFile>";
  const pugi::xml_parse_result parsed = doc.load_buffer(xml.data(), xml.size());
  if (!parsed) {
    ADD_FAILURE() << "the XML does not parse: " << parsed.description();
    return mesh;
  }
  const pugi::xml_node root = doc.child("VTKFile");
  EXPECT_STREQ(root.attribute("type").value(), "PolyData");
  EXPECT_STREQ(root.attribute("byte_order").value(), "LittleEndian");
  EXPECT_STREQ(root.attribute("header_type").value(), "UInt64");
  EXPECT_STREQ(root.attribute("compressor").value(), "vtkZLibDataCompressor");
  const pugi::xml_node piece = root.child("PolyData").child("Piece");
  const std::uint64_t points = piece.attribute("NumberOfPoints").as_ullong();
  const std::uint64_t polys = piece.attribute("NumberOfPolys").as_ullong();
  for (const char* none : {"NumberOfVerts", "NumberOfLines", "NumberOfStrips"}) {
    EXPECT_EQ(piece.attribute(none).as_ullong(1), 0u) << none;
  }

  std::vector<Range> used;
  auto array = [&](pugi::xml_node parent, const std::string& name, const char* type, int components,
                   std::uint64_t tuples, std::size_t size) -> std::string {
    for (pugi::xml_node a : parent.children("DataArray")) {
      if (name != a.attribute("Name").value()) continue;
      EXPECT_STREQ(a.attribute("type").value(), type) << name;
      EXPECT_EQ(a.attribute("NumberOfComponents").as_int(1), components) << name;
      EXPECT_STREQ(a.attribute("format").value(), "appended") << name;
      return inflate_array(bytes, base, a.attribute("offset").as_ullong(), tuples * size, used, name);
    }
    ADD_FAILURE() << "no DataArray " << name;
    return {};
  };
  auto copy = [](const std::string& data, auto& out, std::size_t count) {
    out.resize(count);
    // An empty vector's data() may be null, which memcpy must not see even for 0 bytes.
    if (count > 0 && data.size() == count * sizeof(out[0])) std::memcpy(out.data(), data.data(), data.size());
  };

  copy(array(piece.child("Points"), "Points", "Float32", 3, points, 12), mesh.positions, points);
  const std::string connectivity = array(piece.child("Polys"), "connectivity", "UInt32", 1, 3 * polys, 4);
  copy(connectivity, mesh.triangles, polys);
  const std::string offsets = array(piece.child("Polys"), "offsets", "Int64", 1, polys, 8);
  for (std::uint64_t c = 0; c < polys && offsets.size() == polys * 8; ++c) {
    if (load_le<std::int64_t>(offsets, c * 8) != static_cast<std::int64_t>(3 * (c + 1))) {
      ADD_FAILURE() << "offsets[" << c << "] is not " << 3 * (c + 1);
      break;
    }
  }
  for (const auto& t : mesh.triangles) {
    if (std::max({t[0], t[1], t[2]}) >= points) {
      ADD_FAILURE() << "connectivity refers past the " << points << " points";
      break;
    }
  }
  const pugi::xml_node point_data = piece.child("PointData");
  if (const char* normals = point_data.attribute("Normals").value(); *normals) {
    copy(array(point_data, normals, "Float32", 3, points, 12), mesh.normals, points);
  }
  if (const char* scalars = point_data.attribute("Scalars").value(); *scalars) {
    copy(array(point_data, scalars, "Float32", 1, points, 4), mesh.values, points);
  }
  EXPECT_EQ(std::distance(point_data.children("DataArray").begin(), point_data.children("DataArray").end()),
            (mesh.normals.empty() ? 0 : 1) + (mesh.values.empty() ? 0 : 1))
      << "every point-data array is an active attribute";

  // The arrays fill the appended data exactly, and only the closing tags follow.
  std::sort(used.begin(), used.end(), [](const Range& a, const Range& b) { return a.begin < b.begin; });
  std::uint64_t end = 0;
  for (const Range& r : used) {
    EXPECT_EQ(r.begin, end) << "arrays are packed back to back";
    end = r.end;
  }
  EXPECT_EQ(bytes.substr(base + static_cast<std::size_t>(std::min<std::uint64_t>(end, bytes.size() - base))),
            "\n  </AppendedData>\n</VTKFile>\n");
  return mesh;
}

}  // namespace saddle::test

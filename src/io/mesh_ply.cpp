// saddle — PLY, the Stanford polygon file format (Greg Turk, "The PLY Polygon File Format",
// 1994; the format as read by VTK's vtkPLYReader, MeshLab/VCG and trimesh).
//
// A PLY file is a text header declaring elements (each with a count and typed properties,
// scalar or list) followed by the element records in ASCII, binary little-endian or binary
// big-endian. We read any element layout: the vertex element's x, y, z (and nx, ny, nz and
// `value` when present) may sit anywhere among other properties, which are skipped, lists
// included; the face element's `vertex_indices` (or `vertex_index`, as some older writers
// name it) may use any integer count and index types; a `tristrips` element (triangle strips
// with -1 restarts, as in Cyberware scans) is unrolled into triangles; other elements (edge,
// material, ...) are skipped. Both the 1994 type names (uchar, int, float, ...) and the sized ones
// (uint8, int32, float32, ...) are accepted.
//
// We write binary little-endian by default (the byte order of every machine saddle runs on,
// so records are packed with memcpy), or ASCII on request, with `float x y z`, optional
// `float nx ny nz` and `float value`, and faces as `list uchar uint vertex_indices`.
#include <fmt/compile.h>

#include <array>
#include <memory>
#include <optional>

#include "saddle/io.hpp"

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"

namespace saddle::io {
namespace {

// ---- header -------------------------------------------------------------------------------

enum class PlyType : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

constexpr std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    case PlyType::f64: return 8;
  }
  return 0;
}
constexpr bool is_integer(PlyType t) { return t != PlyType::f32 && t != PlyType::f64; }

std::optional<PlyType> parse_type(std::string_view name) {
  struct Entry {
    std::string_view name;
    PlyType type;
  };
  static constexpr std::array<Entry, 16> kTypes{{
      {"char", PlyType::i8},     {"int8", PlyType::i8},      {"uchar", PlyType::u8},
      {"uint8", PlyType::u8},    {"short", PlyType::i16},    {"int16", PlyType::i16},
      {"ushort", PlyType::u16},  {"uint16", PlyType::u16},   {"int", PlyType::i32},
      {"int32", PlyType::i32},   {"uint", PlyType::u32},     {"uint32", PlyType::u32},
      {"float", PlyType::f32},   {"float32", PlyType::f32},  {"double", PlyType::f64},
      {"float64", PlyType::f64},
  }};
  for (const Entry& e : kTypes) {
    if (e.name == name) return e.type;
  }
  return std::nullopt;
}

// What a property means to us.
enum class Role : std::uint8_t { skip, x, y, z, nx, ny, nz, value, corners };

struct Property {
  std::string name;
  PlyType type = PlyType::f32;        // the item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::u8;   // lists only
  Role role = Role::skip;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  std::size_t line = 0;  // header line that declared it
};

enum class Encoding : std::uint8_t { ascii, binary_little, binary_big };

struct Header {
  Encoding encoding = Encoding::ascii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  // first byte after "end_header\n"
  std::size_t data_line = 0;    // line number of the first body line (ASCII)
};

const char* const kTypeNames =
    "char, uchar, short, ushort, int, uint, float, double (or int8 ... float64)";

Header parse_header(const InputFile& file) {
  ChunkReader reader(file);
  ChunkedLines lines(reader);
  std::string_view line;
  // The magic must be the very first bytes, alone on its line (trailing blanks tolerated).
  if (!lines.next(line) || !line.starts_with("ply") || !Tokens(line.substr(3)).rest().empty()) {
    bad_input(file, "not a PLY file: the first line is not 'ply'");
  }

  Header header;
  bool have_format = false;
  for (;;) {
    if (!lines.next(line)) {
      bad_input(file, fmt::format("the PLY header ends at line {} without 'end_header'",
                                  lines.line()));
    }
    const std::size_t n = lines.line();
    Tokens tokens(line);
    std::string_view keyword;
    if (!tokens.next(keyword)) continue;  // tolerate blank header lines
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      header.data_offset = lines.offset();
      header.data_line = n + 1;
      break;
    }
    if (keyword == "format") {
      std::string_view encoding;
      tokens.next(encoding);
      if (encoding == "ascii") {
        header.encoding = Encoding::ascii;
      } else if (encoding == "binary_little_endian") {
        header.encoding = Encoding::binary_little;
      } else if (encoding == "binary_big_endian") {
        header.encoding = Encoding::binary_big;
      } else {
        bad_input(file, fmt::format("line {}: unknown PLY format {}", n, quote(encoding)),
                  "PLY formats are ascii, binary_little_endian and binary_big_endian");
      }
      have_format = true;
    } else if (keyword == "element") {
      Element element;
      std::string_view name;
      std::string_view count;
      if (!tokens.next(name) || !tokens.next(count) || !parse_number(count, element.count)) {
        bad_input(file, fmt::format("line {}: expected 'element <name> <count>', got {}", n,
                                    quote(line)));
      }
      element.name = std::string(name);
      element.line = n;
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) {
        bad_input(file, fmt::format("line {}: property declared before any element", n));
      }
      Property property;
      std::string_view type;
      std::string_view name;
      tokens.next(type);
      if (type == "list") {
        std::string_view count_type;
        std::string_view item_type;
        tokens.next(count_type);
        tokens.next(item_type);
        const auto ct = parse_type(count_type);
        const auto it = parse_type(item_type);
        if (!ct || !it) {
          bad_input(file, fmt::format("line {}: unknown property type {}", n,
                                      quote(ct ? item_type : count_type)),
                    fmt::format("PLY types are {}", kTypeNames));
        }
        if (!is_integer(*ct)) {
          bad_input(file, fmt::format("line {}: a list count must have an integer type, not {}",
                                      n, quote(count_type)));
        }
        property.is_list = true;
        property.count_type = *ct;
        property.type = *it;
      } else {
        const auto t = parse_type(type);
        if (!t) {
          bad_input(file, fmt::format("line {}: unknown property type {}", n, quote(type)),
                    fmt::format("PLY types are {}", kTypeNames));
        }
        property.type = *t;
      }
      if (!tokens.next(name)) {
        bad_input(file, fmt::format("line {}: property without a name", n));
      }
      property.name = std::string(name);
      header.elements.back().properties.push_back(std::move(property));
    } else {
      bad_input(file, fmt::format("line {}: unknown PLY header keyword {}", n, quote(keyword)));
    }
  }
  if (!have_format) bad_input(file, "the PLY header has no 'format' line");
  return header;
}

// `face` holds polygons; `tristrips` (Cyberware scans, some old Stanford models) holds
// triangle strips whose index lists use -1 to start a new strip.
bool holds_polygons(const Element& element) {
  return element.name == "face" || element.name == "tristrips";
}
bool holds_strips(const Element& element) { return element.name == "tristrips"; }

// Gives each property of the vertex and face elements its meaning; checks that the ones we
// need are there and usable.
void assign_roles(const InputFile& file, Header& header, bool& has_normals, bool& has_values) {
  has_normals = false;
  has_values = false;
  for (Element& element : header.elements) {
    if (element.name == "vertex") {
      std::array<bool, 7> seen{};
      for (Property& p : element.properties) {
        if (p.is_list) continue;
        static constexpr std::array<std::pair<std::string_view, Role>, 7> kNames{{
            {"x", Role::x}, {"y", Role::y}, {"z", Role::z}, {"nx", Role::nx},
            {"ny", Role::ny}, {"nz", Role::nz}, {"value", Role::value},
        }};
        for (std::size_t i = 0; i < kNames.size(); ++i) {
          if (p.name == kNames[i].first && !seen[i]) {
            p.role = kNames[i].second;
            seen[i] = true;
          }
        }
      }
      for (std::size_t i = 0; i < 3; ++i) {
        if (!seen[i]) {
          bad_input(file, fmt::format("line {}: the vertex element has no '{}' property",
                                      element.line, "xyz"[i]));
        }
      }
      has_normals = seen[3] && seen[4] && seen[5];
      if (!has_normals) {
        // Part of a normal is no normal: treat the components as ordinary properties.
        for (Property& p : element.properties) {
          if (p.role == Role::nx || p.role == Role::ny || p.role == Role::nz) p.role = Role::skip;
        }
      }
      has_values = seen[6];
    } else if (holds_polygons(element)) {
      bool found = false;
      for (Property& p : element.properties) {
        if (found || (p.name != "vertex_indices" && p.name != "vertex_index")) continue;
        if (!p.is_list || !is_integer(p.type)) {
          bad_input(file, fmt::format("line {}: {} property '{}' must be a list of integers",
                                      element.line, element.name, p.name));
        }
        p.role = Role::corners;
        found = true;
      }
      if (!found && element.count > 0) {
        bad_input(file, fmt::format("line {}: the {} element has no 'vertex_indices' list",
                                    element.line, element.name));
      }
    }
  }
}

// ---- body ---------------------------------------------------------------------------------

// Everything the body readers fill in. read_ply fills the whole mesh; PlyPassReader (chunks
// set) a chunk of it at a time: mesh.positions holds vertices [vertex_base, vertex_base +
// its size), mesh.triangles the triangles from triangle_base on, each handed out when full.
struct Target {
  Mesh mesh;
  std::uint64_t vertex_count = 0;  // declared in the header (faces may precede vertices)
  std::vector<std::uint32_t> corners;  // scratch for one polygon or strip
  const PlyPassReader::Chunks* chunks = nullptr;
  std::uint64_t vertex_base = 0, triangle_base = 0;

  static constexpr std::size_t kChunk = std::size_t{1} << 16;  // records per chunk handed out
  // Vertex `v` is next: hands out the full chunk before it (passes only).
  void begin_vertex(std::uint64_t v) {
    if (chunks != nullptr && v - vertex_base == mesh.positions.size()) {
      flush_vertices();
      vertex_base = v;
      mesh.positions.resize(static_cast<std::size_t>(std::min<std::uint64_t>(kChunk, vertex_count - v)));
    }
  }
  void flush_vertices() {
    if (chunks == nullptr) return;
    if (!mesh.positions.empty()) chunks->vertices(vertex_base, mesh.positions.data(), mesh.positions.size());
    vertex_base += mesh.positions.size();
    mesh.positions.clear();
  }
  void flush_triangles(std::size_t at_least) {
    if (chunks == nullptr || mesh.triangles.size() < at_least || mesh.triangles.empty()) return;
    chunks->triangles(triangle_base, mesh.triangles.data(), mesh.triangles.size());
    triangle_base += mesh.triangles.size();
    mesh.triangles.clear();
  }
};

constexpr std::uint32_t kStripRestart = 0xffffffffu;  // a -1 in a tristrips list

template <class T>
double load_as_double(const char* p, bool big) {
  return static_cast<double>(load<T>(p, big));
}

double load_scalar(const char* p, PlyType t, bool big) {
  switch (t) {
    case PlyType::i8: return load_as_double<std::int8_t>(p, big);
    case PlyType::u8: return load_as_double<std::uint8_t>(p, big);
    case PlyType::i16: return load_as_double<std::int16_t>(p, big);
    case PlyType::u16: return load_as_double<std::uint16_t>(p, big);
    case PlyType::i32: return load_as_double<std::int32_t>(p, big);
    case PlyType::u32: return load_as_double<std::uint32_t>(p, big);
    case PlyType::f32: return load_as_double<float>(p, big);
    case PlyType::f64: return load<double>(p, big);
  }
  return 0;
}

float load_float(const char* p, PlyType t, bool big) {
  // float32 is by far the common case; keep it exact and cheap.
  if (t == PlyType::f32) return load<float>(p, big);
  return to_float(load_scalar(p, t, big));
}

std::int64_t load_integer(const char* p, PlyType t, bool big) {
  switch (t) {
    case PlyType::i8: return load<std::int8_t>(p, big);
    case PlyType::u8: return load<std::uint8_t>(p, big);
    case PlyType::i16: return load<std::int16_t>(p, big);
    case PlyType::u16: return load<std::uint16_t>(p, big);
    case PlyType::i32: return load<std::int32_t>(p, big);
    case PlyType::u32: return load<std::uint32_t>(p, big);
    case PlyType::f32: case PlyType::f64: break;  // excluded when the header is read
  }
  return 0;
}

void store_role(Target& target, Role role, std::uint64_t input_vertex, float value) {
  const auto vertex = static_cast<std::size_t>(input_vertex - target.vertex_base);
  switch (role) {
    case Role::x: target.mesh.positions[vertex][0] = value; break;
    case Role::y: target.mesh.positions[vertex][1] = value; break;
    case Role::z: target.mesh.positions[vertex][2] = value; break;
    case Role::nx: target.mesh.normals[vertex][0] = value; break;
    case Role::ny: target.mesh.normals[vertex][1] = value; break;
    case Role::nz: target.mesh.normals[vertex][2] = value; break;
    case Role::value: target.mesh.values[vertex] = value; break;
    case Role::skip: case Role::corners: break;
  }
}

// Checks one corner of polygon (or strip) `item` and records it; `where` describes the
// position for the message.
template <class Where>
void add_corner(const InputFile& file, Target& target, const Element& element, std::uint64_t item,
                std::int64_t index, const Where& where) {
  if (index == -1 && holds_strips(element)) {
    target.corners.push_back(kStripRestart);
    return;
  }
  if (index < 0 || static_cast<std::uint64_t>(index) >= target.vertex_count) {
    bad_input(file, fmt::format("{}: {} {} refers to vertex {}, but the file has {} vertices",
                                where(), element.name, item, index, target.vertex_count));
  }
  target.corners.push_back(static_cast<std::uint32_t>(index));
}

// Turns the corners of one face into triangles: a fan for a polygon; for a strip
// (a b c d ...) the triangles abc, cbd, cde, ... (every other one flipped, so that all keep
// the strip's orientation), restarting after each -1 and dropping the degenerate triangles
// that strips use to join their pieces.
void emit_polygons(Target& target, const Element& element) {
  const std::vector<std::uint32_t>& c = target.corners;
  if (!holds_strips(element)) {
    append_fan(target.mesh.triangles, c.data(), c.size());
    return;
  }
  std::size_t start = 0;
  for (std::size_t i = 0; i <= c.size(); ++i) {
    if (i < c.size() && c[i] != kStripRestart) continue;
    for (std::size_t k = start; k + 2 < i; ++k) {
      const bool flip = (k - start) % 2 == 1;
      const Triangle t = flip ? Triangle{c[k + 1], c[k], c[k + 2]}
                              : Triangle{c[k], c[k + 1], c[k + 2]};
      if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) target.mesh.triangles.push_back(t);
    }
    start = i + 1;
  }
}

void read_binary_body(const InputFile& file, const Header& header, Target& target) {
  const bool big = header.encoding == Encoding::binary_big;
  const std::uint64_t end = file.size();
  ChunkReader in(file, header.data_offset);
  // The file shrank since it was opened: the bytes the header's counts were checked against
  // are not all there.
  auto short_read = [&](const Element& element, std::uint64_t item) {
    bad_input(file, fmt::format("truncated: '{}' element {} ends at byte offset {}", element.name, item, in.offset()));
  };

  for (const Element& element : header.elements) {
    if (element.properties.empty()) continue;  // holds no bytes, whatever its count
    const bool is_vertex = element.name == "vertex";
    const bool is_face = holds_polygons(element);
    bool fixed = true;
    std::size_t record = 0;
    for (const Property& prop : element.properties) {
      fixed = fixed && !prop.is_list;
      record += type_size(prop.is_list ? prop.count_type : prop.type);
    }
    const std::uint64_t remaining = end - std::min(end, in.offset());
    // `record` is the exact size of a fixed record and a lower bound otherwise (empty lists),
    // so this both rejects absurd counts before anything is allocated and, for fixed
    // records, proves that the loop below stays in bounds.
    if (element.count > remaining / record) {
      bad_input(file, fmt::format("truncated: the header declares {} '{}' elements of at least "
                                  "{} bytes each at byte offset {}, but only {} bytes remain",
                                  element.count, element.name, record, in.offset(), remaining));
    }

    if (fixed && !is_face) {
      if (!is_vertex) {
        in.skip(element.count * record);
        continue;
      }
      // A chunk of whole records at a time.
      const std::uint64_t batch = std::max<std::uint64_t>(1, (std::uint64_t{1} << 20) / record);
      for (std::uint64_t v = 0; v < element.count;) {
        const auto n = static_cast<std::size_t>(std::min(batch, element.count - v));
        const std::string_view chunk = in.peek(n * record);
        if (chunk.size() < n * record) short_read(element, v + chunk.size() / record);
        const char* p = chunk.data();
        if (target.chunks != nullptr) {
          target.flush_vertices();
          target.vertex_base = v;
          target.mesh.positions.resize(n);
        }
        for (std::size_t i = 0; i < n; ++i, ++v) {
          for (const Property& prop : element.properties) {
            if (prop.role != Role::skip) {
              store_role(target, prop.role, v, load_float(p, prop.type, big));
            }
            p += type_size(prop.type);
          }
        }
        in.advance(n * record);
      }
      target.flush_vertices();
      continue;
    }

    for (std::uint64_t item = 0; item < element.count; ++item) {
      const std::uint64_t record_start = in.offset();
      if (is_vertex) target.begin_vertex(item);
      for (const Property& prop : element.properties) {
        if (!prop.is_list) {
          const std::size_t size = type_size(prop.type);
          const std::string_view bytes = in.peek(size);
          if (bytes.size() < size) {
            bad_input(file, fmt::format("truncated: '{}' element {} ends at byte offset {}",
                                        element.name, item, end));
          }
          if (is_vertex && prop.role != Role::skip) {
            store_role(target, prop.role, item, load_float(bytes.data(), prop.type, big));
          }
          in.advance(size);
          continue;
        }
        const std::size_t count_size = type_size(prop.count_type);
        const std::string_view count_bytes = in.peek(count_size);
        if (count_bytes.size() < count_size) {
          bad_input(file, fmt::format("truncated: '{}' element {} ends at byte offset {}",
                                      element.name, item, end));
        }
        const std::int64_t count = load_integer(count_bytes.data(), prop.count_type, big);
        if (count < 0) {
          bad_input(file, fmt::format("byte offset {}: '{}' element {} has a list of {} items",
                                      in.offset(), element.name, item, count));
        }
        in.advance(count_size);
        const std::size_t item_size = type_size(prop.type);
        if (static_cast<std::uint64_t>(count) > (end - std::min(end, in.offset())) / item_size) {
          bad_input(file, fmt::format("truncated: '{}' element {} at byte offset {} lists {} "
                                      "items, but the file ends at byte offset {}",
                                      element.name, item, record_start, count, end));
        }
        const std::size_t list_bytes = static_cast<std::size_t>(count) * item_size;
        if (is_face && prop.role == Role::corners) {
          const std::string_view items = in.peek(list_bytes);
          if (items.size() < list_bytes) short_read(element, item);
          target.corners.clear();
          for (std::int64_t i = 0; i < count; ++i) {
            const std::size_t at = static_cast<std::size_t>(i) * item_size;
            add_corner(file, target, element, item, load_integer(items.data() + at, prop.type, big),
                       [&] { return fmt::format("byte offset {}", in.offset() + at); });
          }
          emit_polygons(target, element);
          target.flush_triangles(Target::kChunk);
          in.advance(list_bytes);
        } else {
          in.skip(list_bytes);
        }
      }
    }
    if (is_vertex) target.flush_vertices();
    if (is_face) target.flush_triangles(1);
  }
}

void read_ascii_body(const InputFile& file, const Header& header, Target& target) {
  ChunkReader reader(file, header.data_offset);
  ChunkedTokens tokens(reader, header.data_line);
  std::string_view token;
  auto next = [&](const Element& element, std::uint64_t item) {
    if (!tokens.next(token)) {
      bad_input(file, fmt::format("line {}: the file ends inside '{}' element {} of {}",
                                  tokens.line(), element.name, item, element.count));
    }
  };

  for (const Element& element : header.elements) {
    if (element.properties.empty()) continue;
    const bool is_vertex = element.name == "vertex";
    const bool is_face = holds_polygons(element);
    for (std::uint64_t item = 0; item < element.count; ++item) {
      if (is_vertex) target.begin_vertex(item);
      for (const Property& prop : element.properties) {
        if (!prop.is_list) {
          next(element, item);
          if (is_vertex && prop.role != Role::skip) {
            float value = 0;
            if (!parse_number(token, value)) {
              bad_input(file, fmt::format("line {}: vertex {}: property '{}' is not a number: {}",
                                          tokens.line(), item, prop.name, quote(token)));
            }
            store_role(target, prop.role, item, value);
          }
          continue;
        }
        next(element, item);
        std::uint64_t count = 0;
        if (!parse_number(token, count)) {
          bad_input(file, fmt::format("line {}: '{}' element {}: list length {} is not a "
                                      "non-negative integer",
                                      tokens.line(), element.name, item, quote(token)));
        }
        const bool corners = is_face && prop.role == Role::corners;
        if (corners) target.corners.clear();
        for (std::uint64_t i = 0; i < count; ++i) {
          next(element, item);
          if (!corners) continue;
          std::int64_t index = 0;
          if (!parse_number(token, index)) {
            bad_input(file, fmt::format("line {}: {} {}: vertex index {} is not an integer",
                                        tokens.line(), element.name, item, quote(token)));
          }
          add_corner(file, target, element, item, index,
                     [&] { return fmt::format("line {}", tokens.line()); });
        }
        if (corners) {
          emit_polygons(target, element);
          target.flush_triangles(Target::kChunk);
        }
      }
    }
    if (is_vertex) target.flush_vertices();
    if (is_face) target.flush_triangles(1);
  }
}

// A header read and checked as read_ply needs it, with the elements it reads.
struct Layout {
  Header header;
  bool has_normals = false, has_values = false;
  const Element* vertex = nullptr;
  const Element* face = nullptr;
};

Layout read_layout(const InputFile& file) {
  Layout layout;
  Header& header = layout.header;
  header = parse_header(file);
  bool& has_normals = layout.has_normals;
  bool& has_values = layout.has_values;
  assign_roles(file, header, has_normals, has_values);

  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& element : header.elements) {
    if (element.name == "vertex" && vertex == nullptr) vertex = &element;
    if (element.name == "face" && face == nullptr) face = &element;
  }
  if (vertex == nullptr) bad_input(file, "the PLY header declares no 'vertex' element");
  for (const Element& element : header.elements) {
    if ((element.name == "vertex" && &element != vertex) ||
        (element.name == "face" && &element != face)) {
      bad_input(file, fmt::format("line {}: a second '{}' element", element.line, element.name));
    }
  }

  // Each record takes at least this many bytes of the body: its fixed-size part in binary,
  // one character and a separator per property in ASCII. Checked before allocating so that a
  // header claiming billions of vertices in a small file fails fast instead of exhausting
  // memory.
  const std::uint64_t body = file.size() - header.data_offset;
  auto guard = [&](const Element& element) {
    std::uint64_t minimum = 0;
    for (const Property& p : element.properties) {
      minimum += header.encoding == Encoding::ascii
                     ? 2
                     : type_size(p.is_list ? p.count_type : p.type);
    }
    if (minimum > 0 && element.count > (body + 1) / minimum) {
      bad_input(file, fmt::format("line {}: the header declares {} '{}' elements, but the {} "
                                  "bytes after the header can hold at most {}",
                                  element.line, element.count, element.name, body,
                                  (body + 1) / minimum));
    }
  };
  guard(*vertex);
  if (face != nullptr) guard(*face);
  check_vertex_count(file, vertex->count);
  layout.vertex = vertex;
  layout.face = face;
  return layout;
}

void read_body(const InputFile& file, const Header& header, Target& target) {
  if (header.encoding == Encoding::ascii) {
    read_ascii_body(file, header, target);
  } else {
    read_binary_body(file, header, target);
  }
}

}  // namespace

Mesh read_ply(const InputFile& file) {
  const Layout layout = read_layout(file);
  const Element* vertex = layout.vertex;
  const Element* face = layout.face;
  const bool has_normals = layout.has_normals, has_values = layout.has_values;
  Target target;
  target.vertex_count = vertex->count;
  const auto vertices = static_cast<std::size_t>(vertex->count);
  target.mesh.positions.resize(vertices);
  if (has_normals) target.mesh.normals.resize(vertices);
  if (has_values) target.mesh.values.resize(vertices);
  if (face != nullptr) target.mesh.triangles.reserve(static_cast<std::size_t>(face->count));
  read_body(file, layout.header, target);
  return std::move(target.mesh);
}

}  // namespace saddle::io

namespace saddle {

struct PlyPassReader::Impl {
  explicit Impl(const std::filesystem::path& path) : file(path), layout(io::read_layout(file)) {
    // Positions only: the other vertex properties are read past.
    for (io::Element& element : layout.header.elements)
      if (&element == layout.vertex)
        for (io::Property& p : element.properties)
          if (p.role != io::Role::x && p.role != io::Role::y && p.role != io::Role::z) p.role = io::Role::skip;
  }
  io::InputFile file;
  io::Layout layout;
};

PlyPassReader::PlyPassReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>(path)) {}
PlyPassReader::~PlyPassReader() = default;

std::uint64_t PlyPassReader::vertex_count() const noexcept { return impl_->layout.vertex->count; }

std::uint64_t PlyPassReader::face_count() const noexcept {
  return impl_->layout.face != nullptr ? impl_->layout.face->count : 0;
}

std::uint64_t PlyPassReader::mesh_vertex_bytes() const noexcept {
  return sizeof(Vec3f) * (impl_->layout.has_normals ? 2 : 1) + (impl_->layout.has_values ? sizeof(float) : 0);
}

void PlyPassReader::read(const Chunks& chunks) const {
  io::Target target;
  target.chunks = &chunks;
  target.vertex_count = impl_->layout.vertex->count;
  target.mesh.triangles.reserve(io::Target::kChunk + 4096);
  io::read_body(impl_->file, impl_->layout.header, target);
}

}  // namespace saddle

namespace saddle::io {

// ---- writer -------------------------------------------------------------------------------

// Binary records are encoded a batch at a time into the output buffer; when a vertex record
// is the position alone, the positions go to the file from the mesh's memory without being
// encoded (AtomicFile copies them through its small write buffer), in slices so that the
// progress observer still moves.
void write_ply_binary_body(const Mesh& mesh, OutputBuffer& out, const AtomicFile* check_for) {
  const encode::PlyLayout layout = encode::PlyLayout::of(mesh);
  const std::size_t vertices = mesh.vertex_count();
  if (layout.positions_only() && encode::kLittleEndianHost) {
    out.flush();
    constexpr std::size_t kSlice = std::size_t{16} << 20;
    const char* bytes = reinterpret_cast<const char*>(mesh.positions.data());
    const std::size_t total = vertices * sizeof(Vec3f);
    for (std::size_t at = 0; at < total; at += kSlice) out.write_through(bytes + at, std::min(kSlice, total - at));
  } else {
    const std::size_t record = layout.vertex_record();
    for (std::size_t first = 0; first < vertices; first += kRecordsPerBatch) {
      const std::size_t last = std::min(vertices, first + kRecordsPerBatch);
      encode::ply_binary_vertices(mesh, layout, first, last, out.claim((last - first) * record));
      out.flush_if_full();
    }
  }
  const std::size_t face_record = layout.face_record();
  const std::size_t triangles = mesh.triangle_count();
  // Batches small enough that the indices checked are still in the cache when they are
  // encoded, and the encoded bytes when they are handed on.
  constexpr std::size_t kFaceBatch = std::size_t{1} << 14;
  for (std::size_t first = 0; first < triangles; first += kFaceBatch) {
    const std::size_t last = std::min(triangles, first + kFaceBatch);
    if (check_for != nullptr) check_triangle_indices(mesh, first, last, check_for->target());
    encode::ply_binary_faces(mesh, layout, first, last, out.claim((last - first) * face_record));
    out.flush_if_full();
  }
}

void write_ply_ascii_body(const Mesh& mesh, OutputBuffer& out) {
  const encode::PlyLayout layout = encode::PlyLayout::of(mesh);
  for (std::size_t first = 0; first < mesh.vertex_count(); first += kTextRecordsPerBatch) {
    encode::ply_ascii_vertices(out.text(), mesh, layout, first, std::min(mesh.vertex_count(), first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
  for (std::size_t first = 0; first < mesh.triangle_count(); first += kTextRecordsPerBatch) {
    encode::ply_ascii_faces(out.text(), mesh, layout, first, std::min(mesh.triangle_count(), first + kTextRecordsPerBatch));
    out.flush_if_full();
  }
}

void write_ply_header(OutputBuffer& out, std::uint64_t vertices, std::uint64_t faces, bool normals, bool values,
                      bool components, bool ascii) {
  encode::ply_header(out.text(), encode::PlyLayout{normals, values, components}, vertices, faces, ascii,
                     writer_banner());
}

void write_ply(const Mesh& mesh, AtomicFile& file, bool ascii, bool check_indices) {
  OutputBuffer out(file);
  write_ply_header(out, mesh.vertex_count(), mesh.triangle_count(), mesh.has_normals(), mesh.has_values(),
                   mesh.has_components(), ascii);
  if (ascii) {
    if (check_indices) check_triangle_indices(mesh, 0, mesh.triangle_count(), file.target());
    write_ply_ascii_body(mesh, out);
  } else {
    write_ply_binary_body(mesh, out, check_indices ? &file : nullptr);
  }
  out.flush();
}

}  // namespace saddle::io

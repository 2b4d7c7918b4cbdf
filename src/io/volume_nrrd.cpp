// NRRD reader, following the NRRD file format specification (teem, NRRD0001-NRRD0005,
// http://teem.sourceforge.net/nrrd/format.html): a "NRRD000N" magic line, "field: value" lines
// ("key:=value" pairs and "#" comments ignored), ended by a blank line before attached data or by
// the end of a detached header (.nhdr). Supported: dimension 3; the spec's type names except
// 64-bit integers and "block"; encodings raw, gzip, ascii (text/txt) and hex; endian; spacings,
// or space / space dimension with space directions and space origin; axis mins with centers
// when there is no space; kinds (domain axes only); line skip and byte skip (-1 for raw: data
// at the end of the file), applied to each data file as the spec says (byte skip after
// decompression for gzip); data file as one name, a numbered "<format> <min> <max> <step>
// [<subdim>]" series, or "LIST [<subdim>]" with names on the following lines.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

enum class Encoding { raw, gzip, ascii, hex };

struct Field {
  std::string value;
  int line = 0;
};

struct NrrdHeader {
  std::map<std::string, Field> fields;
  std::vector<std::string> list_files;  // "data file: LIST": one name per following line
  std::uint64_t data_offset = 0;         // where attached data starts (after the blank line)
  bool blank_line = false;
};

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

// The spec spells a few fields two ways; teem accepts both.
std::string canonical_field(std::string_view name) {
  std::string f = lowercase(trim(name));
  if (f == "datafile") return "data file";
  if (f == "lineskip") return "line skip";
  if (f == "byteskip") return "byte skip";
  if (f == "centerings") return "centers";
  if (f == "spacedirections") return "space directions";
  if (f == "spaceorigin") return "space origin";
  if (f == "spacedimension") return "space dimension";
  return f;
}

NrrdHeader parse_header(ByteCursor& cursor, const std::string& context) {
  NrrdHeader h;
  std::string line;
  if (!cursor.read_line(line, 4096) || line.size() < 8 || line.compare(0, 7, "NRRD000") != 0 || line[7] < '1' ||
      line[7] > '9') {
    fail(context, fmt::format("not a NRRD file: the first line is {}, expected NRRD000<version>", quote_value(line)));
  }
  int line_no = 1;
  while (cursor.read_line(line)) {
    ++line_no;
    if (line_no > 100000) fail(context, "the NRRD header has more than 100000 lines");
    if (line.empty()) {
      h.blank_line = true;
      break;
    }
    if (line[0] == '#') continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) {
      fail(context, fmt::format("line {} of the NRRD header is not 'field: value': {}", line_no, quote_value(line)));
    }
    if (colon + 1 < line.size() && line[colon + 1] == '=') continue;  // key:=value pair, not a field
    const std::string field = canonical_field(std::string_view(line).substr(0, colon));
    const std::string value(trim(std::string_view(line).substr(colon + 1)));
    if (field.empty()) fail(context, fmt::format("line {} of the NRRD header has an empty field name", line_no));
    auto [it, inserted] = h.fields.try_emplace(field, Field{value, line_no});
    if (!inserted && it->second.value != value) {
      fail(context, fmt::format("field '{}' is given twice with different values (lines {} and {})", field,
                                it->second.line, line_no));
    }
    if (field == "data file" && istarts_with(value, "LIST") &&
        (value.size() == 4 || value[4] == ' ' || value[4] == '\t')) {
      // The spec makes LIST the last field: every following line names one data file.
      while (cursor.read_line(line)) {
        ++line_no;
        if (line.empty()) break;
        if (h.list_files.size() >= 1000000) fail(context, "data file: LIST names more than 1000000 files");
        h.list_files.emplace_back(trim(line));
      }
      break;
    }
  }
  h.data_offset = cursor.offset();
  return h;
}

const Field* find(const NrrdHeader& h, const char* name) {
  const auto it = h.fields.find(name);
  return it == h.fields.end() ? nullptr : &it->second;
}

const Field& require(const NrrdHeader& h, const char* name, const std::string& context) {
  const Field* f = find(h, name);
  if (!f) fail(context, fmt::format("the NRRD header has no '{}' field, which is required", name));
  return *f;
}

std::string where(const char* name, const Field& f) { return fmt::format("field '{}' (line {})", name, f.line); }

std::optional<ScalarType> nrrd_type(std::string_view raw, const std::string& context, const Field& f) {
  std::string name;
  for (std::string_view w : split_words(raw)) {
    if (!name.empty()) name += ' ';
    name += lowercase(w);
  }
  struct Entry { std::string_view name; ScalarType type; };
  static constexpr Entry table[] = {
      {"signed char", ScalarType::i8},        {"int8", ScalarType::i8},
      {"int8_t", ScalarType::i8},             {"uchar", ScalarType::u8},
      {"unsigned char", ScalarType::u8},      {"uint8", ScalarType::u8},
      {"uint8_t", ScalarType::u8},            {"short", ScalarType::i16},
      {"short int", ScalarType::i16},         {"signed short", ScalarType::i16},
      {"signed short int", ScalarType::i16},  {"int16", ScalarType::i16},
      {"int16_t", ScalarType::i16},           {"ushort", ScalarType::u16},
      {"unsigned short", ScalarType::u16},    {"unsigned short int", ScalarType::u16},
      {"uint16", ScalarType::u16},            {"uint16_t", ScalarType::u16},
      {"int", ScalarType::i32},               {"signed int", ScalarType::i32},
      {"int32", ScalarType::i32},             {"int32_t", ScalarType::i32},
      {"uint", ScalarType::u32},              {"unsigned int", ScalarType::u32},
      {"uint32", ScalarType::u32},            {"uint32_t", ScalarType::u32},
      {"float", ScalarType::f32},             {"double", ScalarType::f64},
  };
  for (const auto& e : table) {
    if (e.name == name) return e.type;
  }
  static constexpr std::string_view wide[] = {
      "longlong", "long long", "long long int", "signed long long", "signed long long int", "int64", "int64_t",
      "ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"};
  for (std::string_view w : wide) {
    if (w == name) {
      fail(context,
           fmt::format("{}: 64-bit integer samples ({}) are not supported", where("type", f), quote_value(raw)),
           "convert the volume to int32, float or double");
    }
  }
  return std::nullopt;
}

Encoding nrrd_encoding(const Field& f, const std::string& context) {
  const std::string e = lowercase(f.value);
  if (e == "raw") return Encoding::raw;
  if (e == "gz" || e == "gzip") return Encoding::gzip;
  if (e == "txt" || e == "text" || e == "ascii") return Encoding::ascii;
  if (e == "hex") return Encoding::hex;
  if (e == "bz2" || e == "bzip2") {
    fail(context, fmt::format("{}: bzip2 encoding is not supported", where("encoding", f)),
         "recompress with gzip (unu save -e gzip) or store raw");
  }
  fail(context, fmt::format("{}: unknown encoding {}", where("encoding", f), quote_value(f.value)),
       "NRRD encodings are raw, gzip, ascii, hex and bzip2");
}

std::int64_t int_field(const Field& f, const char* name, const std::string& context) {
  const auto v = parse_int(f.value);
  if (!v) fail(context, fmt::format("{}: {} is not an integer", where(name, f), quote_value(f.value)));
  return *v;
}

std::vector<double> numbers(const Field& f, const char* name, std::size_t count, const std::string& context) {
  const auto words = split_words(f.value);
  if (words.size() != count) {
    fail(context, fmt::format("{}: expected {} values, found {} in {}", where(name, f), count, words.size(),
                              quote_value(f.value)));
  }
  std::vector<double> out;
  for (std::string_view w : words) {
    const auto v = parse_double(w);
    if (!v) fail(context, fmt::format("{}: {} is not a number", where(name, f), quote_value(w)));
    out.push_back(*v);
  }
  return out;
}

// "(x,y,z)" with optional spaces; nullopt for "none".
std::optional<Vec3d> parse_vector(std::string_view text, const char* name, const Field& f, const std::string& context) {
  text = trim(text);
  if (text == "none") return std::nullopt;
  if (text.size() < 2 || text.front() != '(' || text.back() != ')') {
    fail(context, fmt::format("{}: {} is not a vector like (1,0,0)", where(name, f), quote_value(text)));
  }
  text = text.substr(1, text.size() - 2);
  Vec3d v{};
  std::size_t n = 0;
  while (true) {
    const std::size_t comma = text.find(',');
    const std::string_view part = text.substr(0, comma);
    if (n == 3) {
      fail(context, fmt::format("{}: vectors must have 3 components (space dimension 3)", where(name, f)));
    }
    const auto value = parse_double(part);
    if (!value || !std::isfinite(*value)) {
      fail(context, fmt::format("{}: {} is not a finite number", where(name, f), quote_value(trim(part))));
    }
    v[n++] = *value;
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  if (n != 3) fail(context, fmt::format("{}: vectors must have 3 components (space dimension 3)", where(name, f)));
  return v;
}

// Splits "space directions" into its per-axis entries: "(..)" groups or bare words ("none").
std::vector<std::string_view> direction_entries(std::string_view s, const Field& f, const std::string& context) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] == ' ' || s[i] == '\t') {
      ++i;
      continue;
    }
    const std::size_t start = i;
    if (s[i] == '(') {
      const std::size_t close = s.find(')', i);
      if (close == std::string_view::npos) {
        fail(context, fmt::format("{}: unbalanced parenthesis", where("space directions", f)));
      }
      i = close + 1;
    } else {
      while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    }
    out.push_back(s.substr(start, i - start));
  }
  return out;
}

int space_dimension_of(const Field& f, const std::string& context) {
  static constexpr std::string_view three[] = {"right-anterior-superior", "ras", "left-anterior-superior", "las",
                                               "left-posterior-superior", "lps", "scanner-xyz", "3d-right-handed",
                                               "3d-left-handed"};
  static constexpr std::string_view four[] = {"right-anterior-superior-time", "rast", "left-anterior-superior-time",
                                              "last", "left-posterior-superior-time", "lpst", "scanner-xyz-time",
                                              "3d-right-handed-time", "3d-left-handed-time"};
  const std::string s = lowercase(f.value);
  for (std::string_view n : three) {
    if (n == s) return 3;
  }
  for (std::string_view n : four) {
    if (n == s) return 4;
  }
  fail(context, fmt::format("{}: unknown space {}", where("space", f), quote_value(f.value)));
}

// For `saddle info`: the space a (valid, 3D) 'space' field names, with its short form.
std::string nrrd_space_label(const Field& f) {
  const std::string s = lowercase(f.value);
  if (s == "left-posterior-superior" || s == "lps") return "LPS (NRRD space left-posterior-superior)";
  if (s == "right-anterior-superior" || s == "ras") return "RAS (NRRD space right-anterior-superior)";
  if (s == "left-anterior-superior" || s == "las") return "LAS (NRRD space left-anterior-superior)";
  return "NRRD space " + s;
}

struct DataFiles {
  std::vector<std::string> names;  // empty: data attached to the header
  std::optional<int> subdim;
};

// `max_files`: each file holds at least one sample, so a series longer than the sample count
// is refused before its names are built.
DataFiles data_files(const NrrdHeader& h, std::uint64_t max_files, const std::string& context) {
  DataFiles d;
  const Field* f = find(h, "data file");
  if (!f) return d;
  const auto words = split_words(f->value);
  const auto subdim_of = [&](std::string_view w) {
    const auto s = parse_int(w);
    if (!s || *s < 1 || *s > 3) {
      fail(context, fmt::format("{}: subdim {} must be 1, 2 or 3", where("data file", *f), quote_value(w)));
    }
    return static_cast<int>(*s);
  };
  if (!words.empty() && iequals(words[0], "LIST")) {
    if (words.size() > 2) fail(context, fmt::format("{}: expected 'LIST [<subdim>]'", where("data file", *f)));
    if (words.size() == 2) d.subdim = subdim_of(words[1]);
    if (h.list_files.empty())
      fail(context, fmt::format("{}: LIST is followed by no file names", where("data file", *f)));
    d.names = h.list_files;
    return d;
  }
  // "<format> <min> <max> <step> [<subdim>]" when the words after the first are integers;
  // otherwise the whole value is one file name (which may contain spaces).
  if ((words.size() == 4 || words.size() == 5) && parse_int(words[1]) && parse_int(words[2]) && parse_int(words[3])) {
    if (words.size() == 5) d.subdim = subdim_of(words[4]);
    const auto numbers_list = numbered_range(*parse_int(words[1]), *parse_int(words[2]), *parse_int(words[3]),
                                             max_files, context, where("data file", *f));
    for (std::int64_t n : numbers_list) {
      d.names.push_back(format_numbered_name(words[0], n, context, where("data file", *f)));
    }
    return d;
  }
  d.names.push_back(f->value);
  return d;
}

// Positions a cursor after `line_skip` lines from `start`.
std::uint64_t skip_lines(const ByteSource& src, std::uint64_t start, std::int64_t line_skip, const std::string& context,
                         std::string_view name) {
  ByteCursor cursor(src, start);
  for (std::int64_t i = 0; i < line_skip; ++i) {
    if (!cursor.skip_line()) {
      fail(context, fmt::format("line skip {}: {} has only {} lines", line_skip, name, i));
    }
  }
  return cursor.offset();
}

void read_hex(ByteCursor& cursor, std::byte* dst, std::uint64_t count, const std::string& context) {
  const auto digit = [](int c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::uint64_t i = 0; i < count; ++i) {
    int nibbles[2];
    for (int& n : nibbles) {
      cursor.skip_whitespace();
      const std::uint64_t at = cursor.offset();
      const int c = cursor.get();
      if (c < 0) fail(context, fmt::format("truncated: the hex data ends after {} of {} bytes", i, count));
      n = digit(c);
      if (n < 0)
        fail(context,
             fmt::format("byte {}: {} is not a hex digit", at, quote_value(std::string(1, static_cast<char>(c)))));
    }
    dst[i] = static_cast<std::byte>(nibbles[0] * 16 + nibbles[1]);
  }
}

}  // namespace

Volume read_nrrd(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  const std::string& context = source.context();
  info.format = VolumeFormat::nrrd;
  ByteCursor cursor(source);
  const NrrdHeader h = parse_header(cursor, context);

  // ---- geometry and type
  const Field& dimension = require(h, "dimension", context);
  if (const std::int64_t d = int_field(dimension, "dimension", context); d != 3) {
    fail(context, fmt::format("{}: dimension is {}; saddle reads 3D scalar volumes (dimension: 3)",
                              where("dimension", dimension), d));
  }
  GridHeader grid;
  const Field& type = require(h, "type", context);
  const auto scalar = nrrd_type(type.value, context, type);
  if (!scalar) {
    fail(context, fmt::format("{}: unknown type {}", where("type", type), quote_value(type.value)),
         "NRRD types are e.g. uchar, short, ushort, int, float, double");
  }
  grid.type = *scalar;

  const Field& sizes = require(h, "sizes", context);
  {
    const auto words = split_words(sizes.value);
    if (words.size() != 3) {
      fail(context, fmt::format("{}: expected 3 sizes for dimension 3, found {}", where("sizes", sizes), words.size()));
    }
    for (std::size_t a = 0; a < 3; ++a) {
      const auto v = parse_int(words[a]);
      if (!v) fail(context, fmt::format("{}: {} is not an integer", where("sizes", sizes), quote_value(words[a])));
      grid.dims[a] = *v;
    }
    require_dims(grid.dims, context, where("sizes", sizes));
  }

  if (const Field* k = find(h, "kinds")) {
    for (std::string_view kind : split_words(k->value)) {
      const std::string lk = lowercase(kind);
      if (lk != "domain" && lk != "space" && lk != "time" && lk != "none" && lk != "???") {
        fail(context, fmt::format("{}: axis kind {} is not a spatial axis; saddle reads scalar volumes",
                                  where("kinds", *k), quote_value(kind)));
      }
    }
  }

  const Field* spacings = find(h, "spacings");
  const Field* directions = find(h, "space directions");
  if (spacings && directions) {
    fail(context, fmt::format("both 'spacings' (line {}) and 'space directions' (line {}) are given; the NRRD spec "
                              "allows only one", spacings->line, directions->line));
  }
  int space_dim = 0;
  if (const Field* space = find(h, "space")) {
    space_dim = space_dimension_of(*space, context);
    info.space = nrrd_space_label(*space);
  }
  if (const Field* sd = find(h, "space dimension")) {
    const std::int64_t n = int_field(*sd, "space dimension", context);
    if (space_dim != 0 && n != space_dim) {
      fail(context, fmt::format("{}: {} contradicts the 'space' field's dimension {}", where("space dimension", *sd), n,
                                space_dim));
    }
    space_dim = static_cast<int>(std::clamp<std::int64_t>(n, -1, 1000));
  }
  if (space_dim != 0 && space_dim != 3) {
    fail(context, fmt::format("the NRRD space has dimension {}; saddle reads 3D world spaces", space_dim));
  }
  if (spacings) {
    const auto s = numbers(*spacings, "spacings", 3, context);
    for (std::size_t a = 0; a < 3; ++a) {
      if (!std::isfinite(s[a]) || s[a] == 0.0) {
        // "nan" is how NRRD marks an axis without spacing; a caller's spacing makes it moot.
        if (layout.spacing) continue;
        fail(context, fmt::format("{}: spacing {} for axis {} is not a finite non-zero number",
                                  where("spacings", *spacings), s[a], "xyz"[a]));
      }
      // A negative spacing means the axis runs backwards: keep the step positive and the sign
      // in the direction matrix, as for "space directions".
      grid.spacing[a] = std::abs(s[a]);
      grid.direction[4 * a] = s[a] < 0 ? -1.0 : 1.0;
    }
  }
  if (directions) {
    if (space_dim == 0) {
      fail(context, fmt::format("{}: 'space directions' needs a 'space' or 'space dimension' field",
                                where("space directions", *directions)));
    }
    const auto entries = direction_entries(directions->value, *directions, context);
    if (entries.size() != 3) {
      fail(context, fmt::format("{}: expected 3 vectors, found {}", where("space directions", *directions),
                                entries.size()));
    }
    std::array<Vec3d, 3> axes{};
    for (std::size_t a = 0; a < 3; ++a) {
      const auto v = parse_vector(entries[a], "space directions", *directions, context);
      if (!v) {
        fail(context, fmt::format("{}: axis {} is 'none', but all three axes of a volume are spatial",
                                  where("space directions", *directions), "xyz"[a]));
      }
      axes[a] = *v;
    }
    set_axes_from_vectors(grid, axes, context, where("space directions", *directions));
  }
  if (const Field* origin = find(h, "space origin")) {
    if (space_dim == 0) {
      fail(context, fmt::format("{}: 'space origin' needs a 'space' or 'space dimension' field",
                                where("space origin", *origin)));
    }
    const auto o = parse_vector(origin->value, "space origin", *origin, context);
    if (!o) fail(context, fmt::format("{}: the origin is 'none'", where("space origin", *origin)));
    grid.origin = *o;
  } else if (const Field* mins = find(h, "axis mins"); mins && !directions) {
    // Without a world space, sample i sits at min + i * spacing (node centering) or at
    // min + (i + 0.5) * spacing (cell centering).
    const auto m = numbers(*mins, "axis mins", 3, context);
    std::vector<std::string_view> centers;
    if (const Field* c = find(h, "centers")) centers = split_words(c->value);
    for (std::size_t a = 0; a < 3; ++a) {
      if (!std::isfinite(m[a])) {
        fail(context,
             fmt::format("{}: axis min {} for axis {} is not finite", where("axis mins", *mins), m[a], "xyz"[a]));
      }
      const bool cell = a < centers.size() && iequals(centers[a], "cell");
      grid.origin[a] = m[a] + (cell ? 0.5 * grid.spacing[a] * grid.direction[4 * a] : 0.0);
    }
  }

  // ---- encoding and data location
  const Encoding encoding = nrrd_encoding(require(h, "encoding", context), context);
  info.encoding = encoding == Encoding::raw ? "raw" : encoding == Encoding::gzip ? "gzip"
                  : encoding == Encoding::ascii ? "ascii" : "hex";
  if (const Field* e = find(h, "endian")) {
    const std::string v = lowercase(e->value);
    if (v == "little") {
      grid.endian = Endian::little;
    } else if (v == "big") {
      grid.endian = Endian::big;
    } else {
      fail(context,
           fmt::format("{}: endian must be 'little' or 'big', not {}", where("endian", *e), quote_value(e->value)));
    }
  } else if (scalar_size(grid.type) > 1 && encoding != Encoding::ascii && !layout.endian) {
    fail(context, fmt::format("the NRRD header has no 'endian' field, which {} samples in {} encoding need",
                              scalar_name(grid.type), info.encoding),
         "add 'endian: little' or 'endian: big' to the header, or give --endian");
  }
  std::int64_t line_skip = 0, byte_skip = 0;
  if (const Field* f = find(h, "line skip")) {
    line_skip = int_field(*f, "line skip", context);
    if (line_skip < 0) fail(context, fmt::format("{}: line skip must be >= 0", where("line skip", *f)));
  }
  if (const Field* f = find(h, "byte skip")) {
    byte_skip = int_field(*f, "byte skip", context);
    if (byte_skip < -1) fail(context, fmt::format("{}: byte skip must be >= -1", where("byte skip", *f)));
    if (byte_skip == -1 && encoding != Encoding::raw) {
      fail(context, fmt::format("{}: byte skip -1 (data at the end of the file) works only with raw encoding",
                                where("byte skip", *f)));
    }
  }
  byte_skip = caller_skip(layout, byte_skip, "Byte skip", context, info);

  apply_layout(grid, layout, info);
  require_dims(grid.dims, context, "the dims");
  const std::uint64_t total_bytes = checked_byte_count(grid.dims, grid.type, context);
  const std::uint64_t total_samples = total_bytes / scalar_size(grid.type);

  const DataFiles files = data_files(h, total_samples, context);
  if (files.names.empty() && !h.blank_line) {
    fail(context, "the NRRD header has no 'data file' field and no blank line followed by attached data");
  }
  const std::uint64_t file_count = files.names.empty() ? 1 : files.names.size();
  if (total_samples % file_count != 0) {
    fail(context, fmt::format("{}: {} data files do not divide {} x {} x {} samples evenly",
                              where("data file", *find(h, "data file")), file_count, grid.dims[0], grid.dims[1],
                              grid.dims[2]));
  }
  // Each file holds an equal share. A given subdim fixes the share's shape: rows (1), slices
  // (2, the spec's default) or slabs of whole slices (3).
  if (files.subdim) {
    const auto ny = static_cast<std::uint64_t>(grid.dims[1]), nz = static_cast<std::uint64_t>(grid.dims[2]);
    const bool ok = *files.subdim == 1 ? file_count == ny * nz : *files.subdim == 2 ? file_count == nz
                                                                                    : nz % file_count == 0;
    if (!ok) {
      fail(context, fmt::format("{}: {} data files cannot each hold {}-dimensional pieces of {} x {} x {} samples",
                                where("data file", *find(h, "data file")), file_count, *files.subdim, grid.dims[0],
                                grid.dims[1], grid.dims[2]));
    }
  }
  const std::uint64_t per_file_samples = total_samples / file_count;
  const std::uint64_t per_file_bytes = per_file_samples * scalar_size(grid.type);

  // Where one file's data starts and how much of it there is, checked before allocating.
  struct Placement {
    std::uint64_t start = 0;  // after line skip (and byte skip for raw, ascii, hex)
    std::uint64_t length = 0;
  };
  const auto place = [&](const ByteSource& src, std::uint64_t begin, const std::string& name) {
    Placement p;
    p.start = skip_lines(src, begin, line_skip, context, name);
    const std::uint64_t rest = src.size() - p.start;
    if (encoding == Encoding::raw && byte_skip == -1) {
      require_data(context, per_file_bytes, rest, fmt::format("{} has {} after its header", name, rest));
      p.start = src.size() - per_file_bytes;
      p.length = per_file_bytes;
      return p;
    }
    const auto skip = static_cast<std::uint64_t>(byte_skip);
    if (encoding == Encoding::gzip) {
      // The byte skip counts decompressed bytes, so skip and samples share the inflate bound.
      const std::uint64_t bound = rest > UINT64_MAX / max_inflate_ratio ? UINT64_MAX : rest * max_inflate_ratio;
      if (skip > bound) {
        fail(context, fmt::format("byte skip {} is more than the {} bytes that {} ({} compressed bytes) can inflate to",
                                  skip, bound, name, rest));
      }
      require_data(context, per_file_bytes, bound - skip,
                   fmt::format("{} has {} compressed bytes, which inflate to at most {}{}", name, rest, bound,
                               skip ? fmt::format(" ({} after the byte skip)", bound - skip) : std::string()));
      p.length = rest;
      return p;
    }
    if (skip > rest) {
      fail(context, fmt::format("byte skip {} is past the end of {} ({} bytes after the header)", skip, name, rest));
    }
    p.start += skip;
    p.length = rest - skip;
    if (encoding == Encoding::raw) {
      require_exact_data(context, per_file_bytes, p.length, fmt::format("{} has {}", name, p.length));
    } else if (encoding == Encoding::hex) {
      require_data(
          context, per_file_bytes, p.length / 2,
          fmt::format("{} has {} characters of hex text, which hold at most {}", name, p.length, p.length / 2));
    } else {
      require_ascii_capacity(context, per_file_samples, p.length);
    }
    return p;
  };
  const auto read_into = [&](const ByteSource& src, const Placement& p, std::byte* dst, std::uint64_t first) {
    switch (encoding) {
      case Encoding::raw:
        src.read_exact(p.start, dst, per_file_bytes, "the sample data");
        break;
      case Encoding::gzip: {
        Inflater inflater(src, p.start, p.length);
        inflater.skip(static_cast<std::uint64_t>(byte_skip), "the skipped bytes");
        inflater.read_exact(dst, per_file_bytes, "the sample data");
        inflater.finish("the sample data");
        break;
      }
      case Encoding::ascii: {
        ByteCursor c(src, p.start);
        read_ascii_samples(c, dst, grid.type, per_file_samples, context, first);
        require_text_end(c, context, per_file_samples);
        break;
      }
      case Encoding::hex: {
        ByteCursor c(src, p.start);
        read_hex(c, dst, per_file_bytes, context);
        require_text_end(c, context, per_file_samples);
        break;
      }
    }
  };

  // Slab reading: where each file's samples are, once every file has been checked.
  const auto plan_piece = [&](const ByteSource& src, const Placement& p) {
    const bool gzip = encoding == Encoding::gzip;
    plan->pieces.push_back(SamplePiece{src.path(), p.start, gzip ? p.length : per_file_bytes,
                                       gzip ? static_cast<std::uint64_t>(byte_skip) : 0, per_file_bytes});
  };
  if (plan) {
    plan->grid = grid;
    plan->compressed = encoding == Encoding::gzip;
    if (encoding == Encoding::ascii || encoding == Encoding::hex) {
      plan->refusal = fmt::format("NRRD {} encoding", info.encoding);
    }
  }
  if (files.names.empty()) {
    const Placement p = place(source, h.data_offset, "the attached data");
    if (plan) {
      plan_piece(source, p);
      note_orientation(grid.direction, info);
      return {};
    }
    Volume volume = make_volume(grid, context);
    read_into(source, p, volume.bytes(), 0);
    if (encoding != Encoding::ascii) to_host_order(volume, grid.endian);
    note_orientation(grid.direction, info);
    return volume;
  }
  // Detached data: check every file first (they may be many), then read them one at a time so
  // that only one is open at once.
  const auto label = [](const std::string& name) { return fmt::format("data file '{}'", name); };
  // A missing file is named before any file's size is judged: it is the clearer problem.
  for (const std::string& name : files.names) source.open_detached(name, "data file");
  for (const std::string& name : files.names) {
    const ByteSource src = source.open_detached(name, "data file");
    const Placement p = place(src, 0, label(name));
    if (plan) plan_piece(src, p);
  }
  Volume volume;
  if (!plan) volume = make_volume(grid, context);
  for (std::size_t i = 0; !plan && i < files.names.size(); ++i) {
    const ByteSource src = source.open_detached(files.names[i], "data file");
    const Placement p = place(src, 0, label(files.names[i]));
    read_into(src, p, volume.bytes() + i * per_file_bytes, i * per_file_samples);
  }
  if (encoding != Encoding::ascii && !plan) to_host_order(volume, grid.endian);
  if (files.names.size() > 1) {
    add_note(info, fmt::format("Data read from {} files, {} to {}.", files.names.size(), files.names.front(),
                               files.names.back()));
  }
  note_orientation(grid.direction, info);
  return volume;
}

}  // namespace saddle::io_detail

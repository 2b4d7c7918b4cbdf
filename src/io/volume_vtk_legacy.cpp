// VTK legacy reader for DATASET STRUCTURED_POINTS, following "VTK File Formats" (VTK User's
// Guide, legacy format section; file versions 1.0 to 5.1): a "# vtk DataFile Version x.y" line,
// a title line, ASCII or BINARY (binary values are big-endian), then keyword lines: DIMENSIONS,
// SPACING (ASPECT_RATIO in version 1), ORIGIN, POINT_DATA / CELL_DATA and their attributes.
// The first one-component SCALARS array of the point data is read; every other attribute
// (VECTORS, NORMALS, TENSORS, TEXTURE_COORDINATES, COLOR_SCALARS, LOOKUP_TABLE, FIELD arrays,
// cell data, version 5 METADATA blocks) is skipped by computing its size from its declaration.
#include <fmt/format.h>

#include <cmath>
#include <map>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

std::string uppercase(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return out;
}

struct VtkType {
  std::optional<ScalarType> scalar;  // nullopt: can be skipped but not read as samples
  std::uint64_t size = 0;            // bytes per value in a binary file; 0 for "bit"
};

std::optional<VtkType> vtk_type(std::string_view name) {
  struct Entry { std::string_view name; VtkType type; };
  static const Entry table[] = {
      {"unsigned_char", {ScalarType::u8, 1}},   {"char", {ScalarType::i8, 1}},
      {"signed_char", {ScalarType::i8, 1}},     {"short", {ScalarType::i16, 2}},
      {"unsigned_short", {ScalarType::u16, 2}}, {"int", {ScalarType::i32, 4}},
      {"unsigned_int", {ScalarType::u32, 4}},   {"float", {ScalarType::f32, 4}},
      {"double", {ScalarType::f64, 8}},         {"vtktypeint8", {ScalarType::i8, 1}},
      {"vtktypeuint8", {ScalarType::u8, 1}},    {"vtktypeint16", {ScalarType::i16, 2}},
      {"vtktypeuint16", {ScalarType::u16, 2}},  {"vtktypeint32", {ScalarType::i32, 4}},
      {"vtktypeuint32", {ScalarType::u32, 4}},  {"vtktypefloat32", {ScalarType::f32, 4}},
      {"vtktypefloat64", {ScalarType::f64, 8}},
      // Readable only to skip: 64-bit integers, and vtkIdType, which the legacy writer stores
      // as a 4-byte int.
      {"long", {std::nullopt, 8}},              {"unsigned_long", {std::nullopt, 8}},
      {"vtktypeint64", {std::nullopt, 8}},      {"vtktypeuint64", {std::nullopt, 8}},
      {"vtkidtype", {std::nullopt, 4}},         {"bit", {std::nullopt, 0}},
  };
  const std::string lower = lowercase(name);
  for (const auto& e : table) {
    if (e.name == lower) return e.type;
  }
  return std::nullopt;
}

class LegacyReader {
 public:
  LegacyReader(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan)
      : source_(source), layout_(layout), info_(info), plan_(plan), context_(source.context()), cursor_(source) {}

  Volume read();

 private:
  // The next non-blank line split into words; false at the end of the file.
  bool next_line(std::vector<std::string_view>& words);
  [[noreturn]] void fail_at(std::string problem) const {
    // A header line the file ends in the middle of is wrong because the file was cut, not
    // because of what its first bytes happen to say ("STRUCTURED_PO").
    if (line_cut_) {
      fail(context_, fmt::format("truncated: the file ends in the middle of header line {} ({})", line_no_,
                                 quote_value(line_)),
           "the file is incomplete; copy or download it again");
    }
    fail(context_, fmt::format("line {}: {}", line_no_, std::move(problem)));
  }
  std::int64_t integer(std::string_view w, std::string_view what) const;
  double number(std::string_view w, std::string_view what) const;
  VtkType type_of(std::string_view w) const;
  void skip_values(std::uint64_t count, const VtkType& type, std::string_view what);
  void skip_metadata();
  void skip_field(std::string_view count_word);

  const ByteSource& source_;
  const VolumeLayout& layout_;
  VolumeInfo& info_;
  SamplePlan* plan_;
  std::string context_;
  ByteCursor cursor_;
  std::string line_;
  int line_no_ = 0;
  bool line_cut_ = false;  // the last line read is the end of the file, without its newline
  bool binary_ = false;
};

bool LegacyReader::next_line(std::vector<std::string_view>& words) {
  while (cursor_.read_line(line_, 65536)) {
    ++line_no_;
    unsigned char last = '\n';
    line_cut_ = cursor_.at_end() && source_.read_some(source_.size() - 1, &last, 1) == 1 && last != '\n';
    words = split_words(line_);
    if (!words.empty()) return true;
  }
  return false;
}

std::int64_t LegacyReader::integer(std::string_view w, std::string_view what) const {
  const auto v = parse_int(w);
  if (!v) fail_at(fmt::format("{} {} is not an integer", what, quote_value(w)));
  return *v;
}

double LegacyReader::number(std::string_view w, std::string_view what) const {
  const auto v = parse_double(w);
  if (!v || !std::isfinite(*v)) fail_at(fmt::format("{} {} is not a finite number", what, quote_value(w)));
  return *v;
}

VtkType LegacyReader::type_of(std::string_view w) const {
  const auto t = vtk_type(w);
  if (!t) {
    if (iequals(w, "string") || iequals(w, "utf8_string") || iequals(w, "variant")) {
      fail_at(fmt::format("{} arrays cannot be skipped by this reader", quote_value(w)));
    }
    fail_at(fmt::format("unknown data type {}", quote_value(w)));
  }
  return *t;
}

void LegacyReader::skip_values(std::uint64_t count, const VtkType& type, std::string_view what) {
  if (binary_) {
    const std::uint64_t bytes = type.size == 0 ? count / 8 + (count % 8 != 0)
                                               : checked_mul(count, type.size, context_, what);
    const std::uint64_t at = cursor_.offset();
    if (bytes > source_.size() - at) {
      fail(context_, fmt::format("truncated: {} needs {} bytes from byte {}, but the file has {} bytes", what, bytes,
                                 at, source_.size()));
    }
    cursor_.seek(at + bytes);
    return;
  }
  std::string_view token;
  for (std::uint64_t i = 0; i < count; ++i) {
    if (!cursor_.next_token(token)) {
      fail(context_, fmt::format("truncated: {} ends after {} of {} values", what, i, count));
    }
  }
}

void LegacyReader::skip_metadata() {
  // Version 5 METADATA blocks end at the first blank line.
  while (cursor_.read_line(line_, 65536)) {
    ++line_no_;
    if (trim(line_).empty()) return;
  }
}

void LegacyReader::skip_field(std::string_view count_word) {
  const std::int64_t arrays = integer(count_word, "FIELD array count");
  if (arrays < 0) fail_at("FIELD array count is negative");
  std::vector<std::string_view> w;
  for (std::int64_t i = 0; i < arrays;) {
    if (!next_line(w)) fail(context_, fmt::format("truncated: the FIELD data ends after {} of {} arrays", i, arrays));
    if (iequals(w[0], "METADATA")) {
      skip_metadata();
      continue;
    }
    ++i;
    if (iequals(w[0], "NULL_ARRAY")) continue;
    if (w.size() != 4) fail_at("a FIELD array must be declared as 'name components tuples type'");
    const std::int64_t components = integer(w[1], "FIELD components");
    const std::int64_t tuples = integer(w[2], "FIELD tuples");
    if (components < 0 || tuples < 0) fail_at("FIELD array sizes must not be negative");
    const VtkType type = type_of(w[3]);
    skip_values(checked_mul(static_cast<std::uint64_t>(components), static_cast<std::uint64_t>(tuples), context_,
                            "the FIELD array size"),
                type, fmt::format("FIELD array {}", quote_value(w[0])));
  }
}

Volume LegacyReader::read() {
  info_.format = VolumeFormat::vtk_legacy;
  std::string first;
  if (!cursor_.read_line(first, 1024) || !istarts_with(trim(first), "# vtk DataFile Version")) {
    fail(context_, fmt::format("not a VTK legacy file: the first line is {}, expected '# vtk DataFile Version x.y'",
                               quote_value(first)));
  }
  line_no_ = 1;
  {
    const std::string_view version = trim(trim(first).substr(22));
    const auto major = parse_int(version.substr(0, version.find('.')));
    if (!major || *major < 1 || *major > 5) {
      fail(context_, fmt::format("line 1: VTK file version {} is not one this reader knows (1.0 to 5.x)",
                                 quote_value(version)));
    }
  }
  std::string title;
  if (!cursor_.read_line(title, 65536)) fail(context_, "truncated: the file ends after the first line");
  // Version 1 files (ironProt) have blank lines between the title and the keywords.
  std::string mode;
  line_no_ = 2;
  do {
    if (!cursor_.read_line(mode, 1024)) fail(context_, "truncated: the file ends after the title line");
    ++line_no_;
  } while (trim(mode).empty());
  if (iequals(trim(mode), "BINARY")) {
    binary_ = true;
  } else if (!iequals(trim(mode), "ASCII")) {
    fail_at(fmt::format("expected ASCII or BINARY, found {}", quote_value(mode)));
  }
  info_.encoding = binary_ ? "binary" : "ascii";

  GridHeader grid;
  grid.endian = Endian::big;  // the legacy format's binary byte order
  bool dataset = false, have_dims = false, in_point_data = false;
  std::uint64_t section_count = 0;  // values per component in the current POINT_DATA / CELL_DATA
  std::optional<std::string> multi_component;  // first point SCALARS skipped for having > 1 component
  std::map<std::string, std::pair<int, std::vector<std::string>>> geometry;  // keyword -> line, values
  std::vector<std::string_view> w;
  while (next_line(w)) {
    const std::string kw = uppercase(w[0]);
    const auto need = [&](std::size_t n, const char* form) {
      if (w.size() < n) fail_at(fmt::format("expected '{}'", form));
    };
    if (!dataset) {
      if (kw != "DATASET") fail_at(fmt::format("expected 'DATASET STRUCTURED_POINTS', found {}", quote_value(line_)));
      need(2, "DATASET STRUCTURED_POINTS");
      if (!iequals(w[1], "STRUCTURED_POINTS")) {
        fail_at(fmt::format("dataset type {} is not supported; saddle reads STRUCTURED_POINTS (image data)",
                            quote_value(w[1])));
      }
      dataset = true;
      continue;
    }
    // A geometry keyword given twice must say the same thing both times.
    if (kw == "DIMENSIONS" || kw == "SPACING" || kw == "ASPECT_RATIO" || kw == "ORIGIN") {
      const std::string key = kw == "ASPECT_RATIO" ? "SPACING" : kw;
      std::vector<std::string> values(w.begin() + 1, w.end());
      const auto [it, inserted] = geometry.try_emplace(key, std::pair{line_no_, values});
      if (!inserted && it->second.second != values) {
        fail_at(fmt::format("{} contradicts line {}", kw, it->second.first));
      }
    }
    if (kw == "DIMENSIONS") {
      need(4, "DIMENSIONS nx ny nz");
      for (std::size_t a = 0; a < 3; ++a) grid.dims[a] = integer(w[a + 1], "dimension");
      require_dims(grid.dims, context_, fmt::format("DIMENSIONS (line {})", line_no_));
      have_dims = true;
    } else if (kw == "SPACING" || kw == "ASPECT_RATIO") {
      need(4, "SPACING sx sy sz");
      for (std::size_t a = 0; a < 3; ++a) {
        const double s = number(w[a + 1], "spacing");
        if (s == 0.0) fail_at(fmt::format("spacing along {} is 0", "xyz"[a]));
        grid.spacing[a] = std::abs(s);
        grid.direction[4 * a] = s < 0 ? -1.0 : 1.0;
      }
    } else if (kw == "ORIGIN") {
      need(4, "ORIGIN x y z");
      for (std::size_t a = 0; a < 3; ++a) grid.origin[a] = number(w[a + 1], "origin");
    } else if (kw == "FIELD") {
      need(3, "FIELD name arrays");
      skip_field(w[2]);
    } else if (kw == "METADATA") {
      skip_metadata();
    } else if (kw == "POINT_DATA" || kw == "CELL_DATA") {
      need(2, "POINT_DATA n");
      if (!have_dims) fail_at(fmt::format("{} comes before DIMENSIONS", kw));
      const std::int64_t n = integer(w[1], "count");
      const std::uint64_t points = checked_byte_count(grid.dims, ScalarType::u8, context_);
      const std::uint64_t cells = static_cast<std::uint64_t>(grid.dims[0] - 1) *
                                  static_cast<std::uint64_t>(grid.dims[1] - 1) *
                                  static_cast<std::uint64_t>(grid.dims[2] - 1);
      in_point_data = kw == "POINT_DATA";
      const std::uint64_t expected = in_point_data ? points : cells;
      if (n < 0 || static_cast<std::uint64_t>(n) != expected) {
        fail_at(fmt::format("{} {} does not match DIMENSIONS {} x {} x {} ({} {})", kw, n, grid.dims[0], grid.dims[1],
                            grid.dims[2], expected, in_point_data ? "points" : "cells"));
      }
      section_count = expected;
    } else if (kw == "SCALARS") {
      if (section_count == 0) fail_at("SCALARS outside POINT_DATA or CELL_DATA");
      need(3, "SCALARS name type [components]");
      const VtkType type = type_of(w[2]);
      std::int64_t components = 1;
      if (w.size() >= 4) components = integer(w[3], "component count");
      if (components < 1 || components > 4)
        fail_at(fmt::format("SCALARS has {} components (1 to 4 allowed)", components));
      const std::string name(w[1]);
      const std::string type_name(w[2]);
      const int scalars_line = line_no_;
      // An optional LOOKUP_TABLE line follows; in ASCII files the data may start right away.
      const std::uint64_t after_scalars = cursor_.offset();
      const int line_before = line_no_;
      if (next_line(w) && uppercase(w[0]) == "LOOKUP_TABLE") {
        // consumed
      } else {
        cursor_.seek(after_scalars);
        line_no_ = line_before;
      }
      if (!in_point_data || components != 1) {
        if (in_point_data && !multi_component) multi_component = name;
        skip_values(checked_mul(section_count, static_cast<std::uint64_t>(components), context_, "SCALARS size"), type,
                    fmt::format("SCALARS {}", quote_value(name)));
        continue;
      }
      if (!type.scalar) {
        fail(context_, fmt::format("line {}: SCALARS {} has type {}, which saddle does not read", scalars_line,
                                   quote_value(name), quote_value(type_name)),
             "use an 8-, 16- or 32-bit integer, float or double array");
      }
      grid.type = *type.scalar;
      if (layout_.header_skip) add_note(info_, "The header skip given by the caller is ignored for VTK files.");
      apply_layout(grid, layout_, info_);
      require_dims(grid.dims, context_, "the dims");
      const std::uint64_t bytes = checked_byte_count(grid.dims, grid.type, context_);
      const std::uint64_t at = cursor_.offset();
      const std::uint64_t rest = source_.size() - at;
      if (binary_) {
        require_data(context_, bytes, rest, fmt::format("file has {} after byte {}", rest, at));
      } else {
        require_ascii_capacity(context_, bytes / scalar_size(grid.type), rest);
      }
      Volume volume;
      if (plan_) {
        plan_->grid = grid;
        plan_->grid.endian = Endian::big;  // as below: whatever the caller's layout says
        plan_->pieces.push_back(SamplePiece{source_.path(), at, bytes, 0, bytes});
        if (!binary_) plan_->refusal = "VTK legacy ASCII data";
      } else if (binary_) {
        volume = make_volume(grid, context_);
        source_.read_exact(at, volume.bytes(), bytes, "the SCALARS data");
        to_host_order(volume, Endian::big);
      } else {
        volume = make_volume(grid, context_);
        read_ascii_samples(cursor_, volume.bytes(), grid.type, volume.sample_count(), context_);
      }
      if (name != "scalars") add_note(info_, fmt::format("Read the point SCALARS array {}.", quote_value(name)));
      note_orientation(grid.direction, info_);
      return volume;
    } else if (kw == "COLOR_SCALARS") {
      if (section_count == 0) fail_at("COLOR_SCALARS outside POINT_DATA or CELL_DATA");
      need(3, "COLOR_SCALARS name components");
      const std::int64_t n = integer(w[2], "component count");
      if (n < 1) fail_at("COLOR_SCALARS needs at least one component");
      // Binary files store unsigned chars; ASCII files floats in [0, 1].
      skip_values(checked_mul(section_count, static_cast<std::uint64_t>(n), context_, "COLOR_SCALARS size"),
                  VtkType{ScalarType::u8, 1}, "COLOR_SCALARS");
    } else if (kw == "LOOKUP_TABLE") {
      need(3, "LOOKUP_TABLE name size");
      const std::int64_t n = integer(w[2], "table size");
      if (n < 0) fail_at("LOOKUP_TABLE size is negative");
      skip_values(checked_mul(static_cast<std::uint64_t>(n), 4, context_, "LOOKUP_TABLE size"),
                  VtkType{ScalarType::u8, 1}, "LOOKUP_TABLE");
    } else if (kw == "VECTORS" || kw == "NORMALS" || kw == "TENSORS" || kw == "TENSORS6") {
      if (section_count == 0) fail_at(fmt::format("{} outside POINT_DATA or CELL_DATA", kw));
      need(3, "VECTORS name type");
      const std::uint64_t per = kw == "TENSORS" ? 9 : kw == "TENSORS6" ? 6 : 3;
      skip_values(checked_mul(section_count, per, context_, "attribute size"), type_of(w[2]), kw);
    } else if (kw == "TEXTURE_COORDINATES") {
      if (section_count == 0) fail_at("TEXTURE_COORDINATES outside POINT_DATA or CELL_DATA");
      need(4, "TEXTURE_COORDINATES name dim type");
      const std::int64_t dim = integer(w[2], "dimension");
      if (dim < 1 || dim > 3) fail_at("TEXTURE_COORDINATES dimension must be 1, 2 or 3");
      skip_values(checked_mul(section_count, static_cast<std::uint64_t>(dim), context_, "attribute size"),
                  type_of(w[3]), kw);
    } else if (kw == "DATASET") {
      fail_at("a second DATASET line");
    } else {
      fail_at(fmt::format("unknown keyword {}", quote_value(w[0])));
    }
  }
  if (!dataset) fail(context_, "the file ends before its DATASET line");
  if (!have_dims) fail(context_, "the file has no DIMENSIONS line");
  if (multi_component) {
    fail(context_, fmt::format("the point SCALARS array {} has several components; saddle reads one-component scalars",
                               quote_value(*multi_component)));
  }
  fail(context_, "the file has no one-component SCALARS array in its POINT_DATA");
}

}  // namespace

Volume read_vtk_legacy(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  return LegacyReader(source, layout, info, plan).read();
}

}  // namespace saddle::io_detail

// MetaImage reader (.mha with attached data, .mhd with detached data), following the MetaIO
// documentation (Kitware, "MetaIO" — https://itk.org/Wiki/ITK/MetaIO/Documentation): one
// "Key = Value" per line, ElementDataFile last; data right after it (LOCAL), in one named file,
// in files listed on the following lines (LIST [<n>D]) or in a numbered series
// ("<format> <min> <max> <step> [<n>D]"). Supported keys: ObjectType, NDims (3), DimSize,
// ElementType (MET_CHAR ... MET_DOUBLE; MET_LONG/MET_ULONG are 4 bytes as in MetaIO),
// ElementNumberOfChannels (1), ElementSpacing (else ElementSize), Offset / Origin / Position,
// TransformMatrix / Rotation / Orientation (one axis direction per triple),
// BinaryData (True, or False for ASCII values), BinaryDataByteOrderMSB / ElementByteOrderMSB,
// HeaderSize (bytes to skip in a detached file; -1: the data is the file's last bytes),
// CompressedData (zlib) and CompressedDataSize. Unknown keys are ignored, as MetaIO does.
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <map>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {
namespace {

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

struct Entry {
  std::string key;  // as written
  std::string value;
  int line = 0;
};

struct MetaHeader {
  std::map<std::string, Entry> entries;  // by lower-case key
  std::vector<std::string> list_files;
  std::uint64_t data_offset = 0;  // just after the ElementDataFile line (LOCAL data)
};

MetaHeader parse_header(ByteCursor& cursor, const std::string& context) {
  MetaHeader h;
  std::string line;
  int line_no = 0;
  bool found_data_file = false;
  while (cursor.read_line(line, 65536)) {
    ++line_no;
    if (line_no > 10000) break;
    if (trim(line).empty()) continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos) {
      fail(context,
           fmt::format("line {} of the MetaImage header is not 'Key = Value': {}", line_no, quote_value(line)));
    }
    Entry e{std::string(trim(std::string_view(line).substr(0, eq))),
            std::string(trim(std::string_view(line).substr(eq + 1))), line_no};
    if (e.key.empty()) fail(context, fmt::format("line {} of the MetaImage header has no key", line_no));
    const std::string key = lowercase(e.key);
    auto [it, inserted] = h.entries.try_emplace(key, e);
    if (!inserted && it->second.value != e.value) {
      fail(context, fmt::format("{} is given twice with different values (lines {} and {})", e.key, it->second.line,
                                line_no));
    }
    if (key == "elementdatafile") {
      found_data_file = true;
      const auto words = split_words(e.value);
      if (!words.empty() && iequals(words[0], "LIST")) {
        while (cursor.read_line(line, 65536)) {
          if (trim(line).empty()) continue;
          if (h.list_files.size() >= 1000000) fail(context, "ElementDataFile LIST names more than 1000000 files");
          h.list_files.emplace_back(trim(line));
        }
      }
      break;
    }
  }
  if (!found_data_file) {
    fail(context, line_no > 10000 ? "no ElementDataFile in the first 10000 lines; this is not a MetaImage header"
                                  : "the MetaImage header has no ElementDataFile (it must be the last key)");
  }
  h.data_offset = cursor.offset();
  return h;
}

const Entry* find(const MetaHeader& h, std::string_view key) {
  const auto it = h.entries.find(lowercase(key));
  return it == h.entries.end() ? nullptr : &it->second;
}

std::string where(const Entry& e) { return fmt::format("{} (line {})", e.key, e.line); }

// The first of several synonyms that is present; contradicting synonyms are an error.
const Entry* find_synonym(const MetaHeader& h, std::initializer_list<std::string_view> keys,
                          const std::string& context, bool numeric) {
  const Entry* first = nullptr;
  for (std::string_view k : keys) {
    const Entry* e = find(h, k);
    if (!e) continue;
    if (!first) {
      first = e;
      continue;
    }
    bool same = e->value == first->value;
    if (!same && numeric) {
      const auto a = split_words(first->value), b = split_words(e->value);
      same = a.size() == b.size();
      for (std::size_t i = 0; same && i < a.size(); ++i) same = parse_double(a[i]) == parse_double(b[i]);
    }
    if (!same) {
      fail(context, fmt::format("{} and {} contradict each other ({} vs {})", where(*first), where(*e),
                                quote_value(first->value), quote_value(e->value)));
    }
  }
  return first;
}

bool boolean(const Entry& e, const std::string& context) {
  const std::string v = lowercase(e.value);
  if (v == "true" || v == "1" || v == "yes") return true;
  if (v == "false" || v == "0" || v == "no") return false;
  fail(context, fmt::format("{}: {} is not True or False", where(e), quote_value(e.value)));
}

std::vector<double> numbers(const Entry& e, std::size_t count, const std::string& context) {
  const auto words = split_words(e.value);
  if (words.size() != count) {
    fail(context, fmt::format("{}: expected {} values, found {}", where(e), count, words.size()));
  }
  std::vector<double> out;
  for (std::string_view w : words) {
    const auto v = parse_double(w);
    if (!v || !std::isfinite(*v)) fail(context, fmt::format("{}: {} is not a finite number", where(e), quote_value(w)));
    out.push_back(*v);
  }
  return out;
}

ScalarType element_type(const Entry& e, const std::string& context) {
  struct Name { std::string_view name; ScalarType type; };
  static constexpr Name table[] = {
      {"MET_CHAR", ScalarType::i8},   {"MET_UCHAR", ScalarType::u8},  {"MET_SHORT", ScalarType::i16},
      {"MET_USHORT", ScalarType::u16}, {"MET_INT", ScalarType::i32},   {"MET_UINT", ScalarType::u32},
      {"MET_LONG", ScalarType::i32},  {"MET_ULONG", ScalarType::u32}, {"MET_FLOAT", ScalarType::f32},
      {"MET_DOUBLE", ScalarType::f64},
  };
  for (const auto& n : table) {
    if (iequals(n.name, e.value)) return n.type;
  }
  if (iequals(e.value, "MET_LONG_LONG") || iequals(e.value, "MET_ULONG_LONG")) {
    fail(context, fmt::format("{}: 64-bit integer samples ({}) are not supported", where(e), e.value),
         "convert the volume to int32, float or double");
  }
  if (istarts_with(e.value, "MET_") && e.value.find("_ARRAY") != std::string::npos) {
    fail(context, fmt::format("{}: {} holds several values per sample; saddle reads scalar volumes", where(e),
                              quote_value(e.value)));
  }
  fail(context, fmt::format("{}: unknown element type {}", where(e), quote_value(e.value)),
       "MetaImage element types are MET_CHAR, MET_UCHAR, MET_SHORT, MET_USHORT, MET_INT, MET_UINT, MET_FLOAT, "
       "MET_DOUBLE");
}

}  // namespace

Volume read_metaimage(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  const std::string& context = source.context();
  info.format = VolumeFormat::metaimage;
  ByteCursor cursor(source);
  const MetaHeader h = parse_header(cursor, context);

  const auto require = [&](std::string_view key) -> const Entry& {
    const Entry* e = find(h, key);
    if (!e) fail(context, fmt::format("the MetaImage header has no {}, which is required", key));
    return *e;
  };
  if (const Entry* t = find(h, "ObjectType"); t && !iequals(t->value, "Image")) {
    fail(context, fmt::format("{}: ObjectType is {}; saddle reads images", where(*t), quote_value(t->value)));
  }
  const Entry& ndims = require("NDims");
  if (const auto n = parse_int(ndims.value); !n || *n != 3) {
    fail(context,
         fmt::format("{}: NDims is {}; saddle reads 3D volumes (NDims = 3)", where(ndims), quote_value(ndims.value)));
  }
  if (const Entry* c = find(h, "ElementNumberOfChannels")) {
    if (const auto n = parse_int(c->value); !n || *n != 1) {
      fail(context,
           fmt::format("{}: {} channels per sample; saddle reads scalar volumes", where(*c), quote_value(c->value)));
    }
  }

  GridHeader grid;
  {
    const Entry& size = require("DimSize");
    const auto words = split_words(size.value);
    if (words.size() != 3) fail(context, fmt::format("{}: expected 3 sizes, found {}", where(size), words.size()));
    for (std::size_t a = 0; a < 3; ++a) {
      const auto v = parse_int(words[a]);
      if (!v) fail(context, fmt::format("{}: {} is not an integer", where(size), quote_value(words[a])));
      grid.dims[a] = *v;
    }
    require_dims(grid.dims, context, where(size));
  }
  grid.type = element_type(require("ElementType"), context);

  const Entry* spacing = find(h, "ElementSpacing");
  if (!spacing) spacing = find(h, "ElementSize");
  if (spacing) {
    const auto s = numbers(*spacing, 3, context);
    for (std::size_t a = 0; a < 3; ++a) {
      if (s[a] == 0.0) fail(context, fmt::format("{}: spacing for axis {} is 0", where(*spacing), "xyz"[a]));
      // Negative spacing flips the axis; the sign goes to the direction, as for NRRD.
      grid.spacing[a] = std::abs(s[a]);
      grid.direction[4 * a] = s[a] < 0 ? -1.0 : 1.0;
    }
  }
  if (const Entry* o = find_synonym(h, {"Offset", "Origin", "Position"}, context, true)) {
    const auto v = numbers(*o, 3, context);
    grid.origin = {v[0], v[1], v[2]};
  }
  if (const Entry* m = find_synonym(h, {"TransformMatrix", "Rotation", "Orientation"}, context, true)) {
    const auto v = numbers(*m, 9, context);
    // Each consecutive triple is the world direction of one index axis (ITK's MetaImageIO).
    std::array<Vec3d, 3> axes{};
    for (std::size_t a = 0; a < 3; ++a) {
      for (std::size_t r = 0; r < 3; ++r) axes[a][r] = v[3 * a + r] * grid.spacing[a] * grid.direction[4 * a];
    }
    set_axes_from_vectors(grid, axes, context, where(*m));
  }
  // MetaImage names no world space; ITK, which writes most of these files, works in LPS.
  info.space = "not named by the file (ITK writes MetaImage in LPS)";
  if (const Entry* msb = find_synonym(h, {"BinaryDataByteOrderMSB", "ElementByteOrderMSB", "ByteOrderMSB"}, context,
                                      false)) {
    grid.endian = boolean(*msb, context) ? Endian::big : Endian::little;
  }
  const bool binary = find(h, "BinaryData") ? boolean(*find(h, "BinaryData"), context) : true;
  const bool compressed = find(h, "CompressedData") ? boolean(*find(h, "CompressedData"), context) : false;
  if (compressed && !binary) fail(context, "CompressedData = True needs BinaryData = True");
  info.encoding = compressed ? "zlib" : binary ? "raw" : "ascii";
  std::optional<std::int64_t> compressed_size;
  if (const Entry* c = find(h, "CompressedDataSize")) {
    compressed_size = parse_int(c->value);
    if (!compressed_size || *compressed_size < 0) {
      fail(context, fmt::format("{}: {} is not a byte count", where(*c), quote_value(c->value)));
    }
  }
  std::int64_t header_size = 0;
  if (const Entry* hs = find(h, "HeaderSize")) {
    const auto v = parse_int(hs->value);
    if (!v || *v < -1)
      fail(context, fmt::format("{}: {} must be -1 or a byte count", where(*hs), quote_value(hs->value)));
    header_size = *v;
    if (header_size == -1 && (compressed || !binary)) {
      fail(context, fmt::format("{}: -1 (data at the end of the file) works only for uncompressed binary data",
                                where(*hs)));
    }
  }
  header_size = caller_skip(layout, header_size, "Header size", context, info);

  apply_layout(grid, layout, info);
  require_dims(grid.dims, context, "the dims");
  const std::uint64_t total_bytes = checked_byte_count(grid.dims, grid.type, context);
  const std::uint64_t total_samples = total_bytes / scalar_size(grid.type);

  // ---- where the data is
  const Entry& data_file = require("ElementDataFile");
  const auto words = split_words(data_file.value);
  std::vector<std::string> names;  // empty: LOCAL
  if (words.size() == 1 && iequals(words[0], "LOCAL")) {
    // attached
  } else if (!words.empty() && iequals(words[0], "LIST")) {
    if (h.list_files.empty()) fail(context, fmt::format("{}: LIST is followed by no file names", where(data_file)));
    names = h.list_files;
  } else if ((words.size() == 4 || words.size() == 5) && parse_int(words[1]) && parse_int(words[2]) &&
             parse_int(words[3])) {
    for (std::int64_t n : numbered_range(*parse_int(words[1]), *parse_int(words[2]), *parse_int(words[3]),
                                         total_samples, context, where(data_file))) {
      names.push_back(format_numbered_name(words[0], n, context, where(data_file)));
    }
  } else {
    names.push_back(data_file.value);
  }
  const std::uint64_t file_count = names.empty() ? 1 : names.size();
  if (total_samples % file_count != 0) {
    fail(context, fmt::format("{}: {} data files do not divide {} samples evenly", where(data_file), file_count,
                              total_samples));
  }
  const std::uint64_t per_file_samples = total_samples / file_count;
  const std::uint64_t per_file_bytes = per_file_samples * scalar_size(grid.type);
  if (names.empty() && header_size != 0) {
    add_note(info, "HeaderSize is ignored for LOCAL data, which follows the header.");
  }

  struct Placement {
    std::uint64_t start = 0, length = 0;
  };
  const auto place = [&](const ByteSource& src, std::uint64_t begin, const std::string& name, bool detached) {
    Placement p;
    const std::uint64_t rest = src.size() - begin;
    if (detached && header_size == -1) {
      require_data(context, per_file_bytes, rest, fmt::format("{} has {}", name, rest));
      p.start = src.size() - per_file_bytes;
      p.length = per_file_bytes;
      return p;
    }
    const std::uint64_t skip = detached ? static_cast<std::uint64_t>(header_size) : 0;
    if (skip > rest) fail(context, fmt::format("HeaderSize {} is past the end of {} ({} bytes)", skip, name, rest));
    p.start = begin + skip;
    p.length = rest - skip;
    if (compressed) {
      const std::uint64_t bound = p.length > UINT64_MAX / max_inflate_ratio ? UINT64_MAX : p.length * max_inflate_ratio;
      require_data(context, per_file_bytes, bound,
                   fmt::format("{} has {} compressed bytes, which inflate to at most {}", name, p.length, bound));
    } else if (binary) {
      require_exact_data(context, per_file_bytes, p.length, fmt::format("{} has {}", name, p.length));
    } else {
      require_ascii_capacity(context, per_file_samples, p.length);
    }
    return p;
  };
  const auto read_into = [&](const ByteSource& src, const Placement& p, std::byte* dst, std::uint64_t first) {
    if (compressed) {
      Inflater inflater(src, p.start, p.length);
      inflater.read_exact(dst, per_file_bytes, "the sample data");
      inflater.finish("the sample data");
    } else if (binary) {
      src.read_exact(p.start, dst, per_file_bytes, "the sample data");
    } else {
      ByteCursor c(src, p.start);
      read_ascii_samples(c, dst, grid.type, per_file_samples, context, first);
      require_text_end(c, context, per_file_samples);
    }
  };

  // Slab reading: where each file's samples are, once every file has been checked.
  const auto plan_piece = [&](const ByteSource& src, const Placement& p) {
    plan->pieces.push_back(SamplePiece{src.path(), p.start, compressed ? p.length : per_file_bytes, 0, per_file_bytes});
  };
  if (plan) {
    plan->grid = grid;
    plan->compressed = compressed;
    if (!binary) plan->refusal = "MetaImage ASCII data (BinaryData = False)";
  }
  Volume volume;
  if (names.empty()) {
    const Placement p = place(source, h.data_offset, "the file", false);
    if (compressed && compressed_size && static_cast<std::uint64_t>(*compressed_size) != p.length) {
      add_note(info, fmt::format("CompressedDataSize says {} bytes, the data after the header is {}; all of it was "
                                 "read.", *compressed_size, p.length));
    }
    if (plan) {
      plan_piece(source, p);
    } else {
      volume = make_volume(grid, context);
      read_into(source, p, volume.bytes(), 0);
    }
  } else {
    const auto label = [](const std::string& name) { return fmt::format("data file '{}'", name); };
    for (const std::string& name : names) {
      const ByteSource src = source.open_detached(name, "data file");
      const Placement p = place(src, 0, label(name), true);
      if (names.size() == 1 && compressed && compressed_size &&
          static_cast<std::uint64_t>(*compressed_size) != p.length) {
        // Kept as a note, not an error: real files (VTK's frogtissue) carry a stale value.
        add_note(info, fmt::format("CompressedDataSize says {} bytes, the data file has {}; all of it was read.",
                                   *compressed_size, p.length));
      }
      if (plan) plan_piece(src, p);
    }
    if (!plan) volume = make_volume(grid, context);
    for (std::size_t i = 0; !plan && i < names.size(); ++i) {
      const ByteSource src = source.open_detached(names[i], "data file");
      read_into(src, place(src, 0, label(names[i]), true), volume.bytes() + i * per_file_bytes, i * per_file_samples);
    }
    if (names.size() > 1) {
      add_note(info, fmt::format("Data read from {} files, {} to {}.", names.size(), names.front(), names.back()));
    }
  }
  if (binary && !plan) to_host_order(volume, grid.endian);
  note_orientation(grid.direction, info);
  return volume;
}

}  // namespace saddle::io_detail

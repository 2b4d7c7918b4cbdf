// The DICOM reader: GDCM parses and decodes (every transfer syntax it has a codec for), and
// saddle decides the geometry from the tags itself (dicom_stack.cpp), so that the rules of
// docs/formats.md hold whatever GDCM's own image helpers would guess.
//
// Two passes: every candidate file is parsed (not decoded) to group images by
// SeriesInstanceUID and to read their geometry; then the files of the chosen series are
// decoded into the grid in the order the positions give. GDCM never sees a file twice at once
// and every exception it throws becomes a saddle::Error naming the file.
#include "io/volume_dicom.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <set>
#include <sstream>

#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <gdcmUIDs.h>

#include "io/dicom_stack.hpp"
#include "io/read_progress.hpp"
#include "io/reader_module.hpp"
#include "io/volume_readers.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace saddle::io_detail {

namespace fs = std::filesystem;

namespace {

// ---- tags -------------------------------------------------------------------------------------
const gdcm::Tag kPixelData(0x7fe0, 0x0010);
const gdcm::Tag kRows(0x0028, 0x0010);
const gdcm::Tag kColumns(0x0028, 0x0011);
const gdcm::Tag kNumberOfFrames(0x0028, 0x0008);
const gdcm::Tag kBitsAllocated(0x0028, 0x0100);
const gdcm::Tag kSeriesInstanceUid(0x0020, 0x000e);
const gdcm::Tag kModality(0x0008, 0x0060);
const gdcm::Tag kSeriesDescription(0x0008, 0x103e);
const gdcm::Tag kImagePosition(0x0020, 0x0032);
const gdcm::Tag kImageOrientation(0x0020, 0x0037);
const gdcm::Tag kPixelSpacing(0x0028, 0x0030);
const gdcm::Tag kRescaleIntercept(0x0028, 0x1052);
const gdcm::Tag kRescaleSlope(0x0028, 0x1053);
const gdcm::Tag kGridFrameOffsets(0x3004, 0x000c);
const gdcm::Tag kDoseGridScaling(0x3004, 0x000e);
const gdcm::Tag kSharedGroups(0x5200, 0x9229);
const gdcm::Tag kPerFrameGroups(0x5200, 0x9230);
const gdcm::Tag kPlanePositionSeq(0x0020, 0x9113);
const gdcm::Tag kPlaneOrientationSeq(0x0020, 0x9116);
const gdcm::Tag kPixelMeasuresSeq(0x0028, 0x9110);
const gdcm::Tag kPixelValueTransformSeq(0x0028, 0x9145);

constexpr std::int64_t kMaxFrames = 1 << 20;

// GDCM reports through its own trace streams (to stderr by default); a library must not.
void silence_gdcm() {
  static std::once_flag once;
  std::call_once(once, [] {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetError(false);
  });
}

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

// Runs `body`, which calls GDCM, turning anything GDCM throws into Error(bad_input) about
// `what` (a file name); saddle's own errors and allocation failures pass through.
template <class F>
auto guarded(const std::string& context, const std::string& what, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    fail(context, fmt::format("{}: GDCM failed to read it: {}", what, printable(e.what(), 120)));
  } catch (...) {
    fail(context, fmt::format("{}: GDCM failed to read it", what));
  }
}

// GDCM is built with assertions on (Debian), and some corrupt files reach an assert, which
// aborts the process. So every GDCM call on a file runs first in a forked child: a child that
// dies by a signal becomes an Error naming the file, and saddle stays up. The child reports
// through a shared anonymous mapping and leaves with _exit (no atexit handlers, no stdio
// flush); its stderr goes to /dev/null so that GDCM's assertion text never reaches the user.
struct ChildReport {
  int outcome = -1;  // 0 done, 1 saddle::Error, 2 out of memory, 3 anything else
  int code = 0;
  std::size_t current = 0;
  char problem[2048] = {};
  char hint[512] = {};
};

class SharedMapping {
 public:
  explicit SharedMapping(std::size_t bytes) : size_(std::max<std::size_t>(bytes, 1)) {
    void* p = ::mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    data_ = static_cast<char*>(p);
  }
  ~SharedMapping() { ::munmap(data_, size_); }
  SharedMapping(const SharedMapping&) = delete;
  SharedMapping& operator=(const SharedMapping&) = delete;
  char* data() const noexcept { return data_; }
  std::size_t size() const noexcept { return size_; }

 private:
  std::size_t size_;
  char* data_ = nullptr;
};

void copy_text(char* dst, std::size_t capacity, const std::string& text) {
  const std::size_t n = std::min(text.size(), capacity - 1);
  std::memcpy(dst, text.data(), n);
  dst[n] = '\0';
}

// Runs `body` in a child process; returns when it finished, rethrows the Error it threw, and
// turns a crash into Error(bad_input) about `file`.
// `body` receives the report, whose `current` it sets to the index of the file it works on,
// and `names` names those files for a crash.
template <class F>
void run_isolated(const std::string& context, const std::vector<std::string>& names, F&& body) {
  SharedMapping shared(sizeof(ChildReport));
  auto* report = new (shared.data()) ChildReport();
  const pid_t pid = ::fork();
  if (pid < 0) fail(context, fmt::format("cannot start a process to read the DICOM files: {}", std::strerror(errno)));
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, STDERR_FILENO);
    try {
      body(*report);
      report->outcome = 0;
    } catch (const Error& e) {
      report->outcome = 1;
      report->code = static_cast<int>(e.code());
      copy_text(report->problem, sizeof report->problem, e.problem());
      copy_text(report->hint, sizeof report->hint, e.hint());
    } catch (const std::bad_alloc&) {
      report->outcome = 2;
    } catch (...) {
      report->outcome = 3;
    }
    ::_exit(0);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) fail(context, "lost the process reading the DICOM files");
  }
  const std::string file = report->current < names.size() ? names[report->current] : std::string("a file");
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    fail(context,
         fmt::format("{}: GDCM crashed reading it ({}): the file is corrupt", file,
                     sig == SIGABRT ? std::string("an assertion failed") : fmt::format("signal {}", sig)));
  }
  switch (report->outcome) {
    case 0: return;
    case 1: throw Error(static_cast<ErrorCode>(report->code), context, report->problem, report->hint);
    case 2: throw std::bad_alloc();
    default: fail(context, fmt::format("{}: GDCM failed to read it", file));
  }
}

// The value of a text element (string VRs: UI, CS, LO, DS, IS), without DICOM's padding.
std::optional<std::string> text(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  if (!ds.FindDataElement(tag)) return std::nullopt;
  const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
  if (!bv || bv->GetPointer() == nullptr) return std::nullopt;
  std::string s(bv->GetPointer(), bv->GetLength());
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  std::size_t start = 0;
  while (start < s.size() && s[start] == ' ') ++start;
  return s.substr(start);
}

// A backslash-separated list of decimal strings (DS); nullopt when absent or empty.
std::optional<std::vector<double>> numbers(const gdcm::DataSet& ds, const gdcm::Tag& tag, std::string_view name,
                                           const std::string& context, const std::string& file) {
  const std::optional<std::string> value = text(ds, tag);
  if (!value || value->empty()) return std::nullopt;
  std::vector<double> out;
  std::string_view rest = *value;
  while (true) {
    const std::size_t cut = rest.find('\\');
    const std::optional<double> v = parse_double(rest.substr(0, cut));
    if (!v || !std::isfinite(*v)) {
      fail(context, fmt::format("{}: {} {} is not a list of numbers", file, name, quote_value(*value)));
    }
    out.push_back(*v);
    if (cut == std::string_view::npos) break;
    rest.remove_prefix(cut + 1);
  }
  return out;
}

template <std::size_t N>
std::optional<std::array<double, N>> fixed_numbers(const gdcm::DataSet& ds, const gdcm::Tag& tag, std::string_view name,
                                                   const std::string& context, const std::string& file) {
  const auto values = numbers(ds, tag, name, context, file);
  if (!values) return std::nullopt;
  if (values->size() != N) {
    fail(context, fmt::format("{}: {} has {} values, expected {}", file, name, values->size(), N));
  }
  std::array<double, N> out{};
  std::copy(values->begin(), values->end(), out.begin());
  return out;
}

// An unsigned short (US) element; GDCM hands binary values over in host byte order.
std::optional<std::int64_t> ushort(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  if (!ds.FindDataElement(tag)) return std::nullopt;
  const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
  if (!bv || bv->GetLength() != 2 || bv->GetPointer() == nullptr) return std::nullopt;
  std::uint16_t v = 0;
  std::memcpy(&v, bv->GetPointer(), 2);
  return v;
}

// The sequences read so far: GetValueAsSQ may build a new SequenceOfItems (from an implicit VR
// value) whose items must outlive the pointers into them.
using KeptSequences = std::vector<gdcm::SmartPointer<gdcm::SequenceOfItems>>;

const gdcm::SequenceOfItems* sequence(const gdcm::DataSet& ds, const gdcm::Tag& tag, KeptSequences& keep) {
  if (!ds.FindDataElement(tag)) return nullptr;
  gdcm::SmartPointer<gdcm::SequenceOfItems> sq = ds.GetDataElement(tag).GetValueAsSQ();
  if (!sq) return nullptr;
  keep.push_back(sq);
  return sq;
}

// Item `index` (0-based) of a sequence element, or nullptr.
const gdcm::DataSet* sequence_item(const gdcm::DataSet& ds, const gdcm::Tag& tag, std::size_t index,
                                   KeptSequences& keep) {
  const gdcm::SequenceOfItems* sq = sequence(ds, tag, keep);
  if (!sq || index >= sq->GetNumberOfItems()) return nullptr;
  return &sq->GetItem(index + 1).GetNestedDataSet();  // GDCM numbers items from 1
}

std::size_t sequence_size(const gdcm::DataSet& ds, const gdcm::Tag& tag, KeptSequences& keep) {
  const gdcm::SequenceOfItems* sq = sequence(ds, tag, keep);
  return sq ? sq->GetNumberOfItems() : 0;
}

// ---- pass 1: what each file holds ---------------------------------------------------------------
struct Input {
  std::string name;  // for messages: relative to the directory, or the file's name
  fs::path path;     // empty for memory
  std::shared_ptr<const std::string> bytes;  // kept for a single file (read once)
};

struct Header {
  Input input;
  std::string series_uid, modality, description;
  bool has_pixels = false;
  std::int64_t rows = 0, columns = 0, frames = 1;
  std::vector<DicomImage> images;              // one per frame
  std::vector<std::array<double, 2>> rescale;  // slope, intercept per frame
};

std::shared_ptr<const std::string> load_file(const Input& input, const std::string& context) {
  if (input.bytes) return input.bytes;
  std::ifstream file(input.path, std::ios::binary);
  if (!file) fail(context, fmt::format("{}: cannot open it", printable(input.name)));
  auto bytes = std::make_shared<std::string>();
  file.seekg(0, std::ios::end);
  const std::streamoff size = file.tellg();
  if (size < 0) fail(context, fmt::format("{}: cannot read it", printable(input.name)));
  file.seekg(0);
  bytes->resize(static_cast<std::size_t>(size));
  if (!file.read(bytes->data(), size)) fail(context, fmt::format("{}: cannot read it", printable(input.name)));
  return bytes;
}

// The rescale of one frame: the frame's functional group, the shared one, the top level, or
// RT dose's DoseGridScaling.
std::array<double, 2> frame_rescale(const gdcm::DataSet& ds, const gdcm::DataSet* per_frame,
                                    const gdcm::DataSet* shared, const std::string& context,
                                    const std::string& file, KeptSequences& keep) {
  const gdcm::DataSet* where = &ds;
  for (const gdcm::DataSet* group : {per_frame, shared}) {
    if (!group) continue;
    if (const gdcm::DataSet* item = sequence_item(*group, kPixelValueTransformSeq, 0, keep)) {
      where = item;
      break;
    }
  }
  std::array<double, 2> out{1, 0};
  if (auto slope = fixed_numbers<1>(*where, kRescaleSlope, "RescaleSlope", context, file)) out[0] = (*slope)[0];
  if (auto intercept = fixed_numbers<1>(*where, kRescaleIntercept, "RescaleIntercept", context, file)) {
    out[1] = (*intercept)[0];
  }
  if (auto scaling = fixed_numbers<1>(ds, kDoseGridScaling, "DoseGridScaling", context, file)) out[0] = (*scaling)[0];
  if (out[0] == 0) fail(context, fmt::format("{}: the rescale slope is 0", file));
  return out;
}

Header parse_header(const Input& input, const gdcm::DataSet& ds, const std::string& context) {
  Header h;
  h.input = input;
  const std::string& file = printable(input.name);
  h.series_uid = text(ds, kSeriesInstanceUid).value_or("");
  h.modality = text(ds, kModality).value_or("");
  h.description = text(ds, kSeriesDescription).value_or("");
  h.has_pixels = ds.FindDataElement(kPixelData);
  if (!h.has_pixels) return h;
  h.rows = ushort(ds, kRows).value_or(0);
  h.columns = ushort(ds, kColumns).value_or(0);
  if (h.rows < 1 || h.columns < 1) fail(context, fmt::format("{}: Rows or Columns is missing or 0", file));
  if (const auto frames = text(ds, kNumberOfFrames); frames && !frames->empty()) {
    const std::optional<std::int64_t> n = parse_int(*frames);
    if (!n || *n < 1 || *n > kMaxFrames) {
      fail(context, fmt::format("{}: NumberOfFrames {} is not a count from 1 to {}", file, quote_value(*frames),
                                kMaxFrames));
    }
    h.frames = *n;
  }

  const auto frame_name = [&](std::int64_t f) {
    return h.frames > 1 ? fmt::format("{} frame {}", file, f + 1) : file;
  };
  KeptSequences keep;
  const gdcm::DataSet* shared = sequence_item(ds, kSharedGroups, 0, keep);
  const std::size_t per_frame_items = sequence_size(ds, kPerFrameGroups, keep);
  const gdcm::SequenceOfItems* per_frame_groups = sequence(ds, kPerFrameGroups, keep);
  const auto offsets = numbers(ds, kGridFrameOffsets, "GridFrameOffsetVector", context, file);
  if (per_frame_items > 0 && per_frame_items != static_cast<std::size_t>(h.frames)) {
    fail(context, fmt::format("{}: {} per-frame functional groups for {} frames", file, per_frame_items, h.frames));
  }
  if (offsets && offsets->size() != static_cast<std::size_t>(h.frames)) {
    fail(context, fmt::format("{}: GridFrameOffsetVector has {} values for {} frames", file, offsets->size(), h.frames));
  }
  if (h.frames > 1 && per_frame_items == 0 && !offsets) {
    fail(context,
         fmt::format("{}: {} frames and no per-frame positions (neither per-frame functional groups nor "
                     "GridFrameOffsetVector)",
                     file, h.frames),
         "saddle cannot tell where the frames lie");
  }

  // Looks a value up in the frame's functional group, then the shared group (item 1 of
  // `sequence` in each), then at the top level.
  const auto lookup = [&](const gdcm::DataSet* per_frame, const gdcm::Tag& seq) -> const gdcm::DataSet* {
    for (const gdcm::DataSet* group : {per_frame, shared}) {
      if (!group) continue;
      if (const gdcm::DataSet* item = sequence_item(*group, seq, 0, keep)) return item;
    }
    return &ds;
  };
  for (std::int64_t f = 0; f < h.frames; ++f) {
    const gdcm::DataSet* per_frame =
        per_frame_groups && per_frame_items > 0
            ? &per_frame_groups->GetItem(static_cast<gdcm::SequenceOfItems::SizeType>(f) + 1).GetNestedDataSet()
            : nullptr;
    DicomImage image;
    image.name = frame_name(f);
    image.rows = h.rows;
    image.columns = h.columns;
    image.position = [&]() -> std::optional<Vec3d> {
      auto p = fixed_numbers<3>(*lookup(per_frame, kPlanePositionSeq), kImagePosition, "ImagePositionPatient",
                                context, file);
      if (!p) return std::nullopt;
      return Vec3d{(*p)[0], (*p)[1], (*p)[2]};
    }();
    image.orientation = fixed_numbers<6>(*lookup(per_frame, kPlaneOrientationSeq), kImageOrientation,
                                         "ImageOrientationPatient", context, file);
    image.pixel_spacing =
        fixed_numbers<2>(*lookup(per_frame, kPixelMeasuresSeq), kPixelSpacing, "PixelSpacing", context, file);
    if (offsets && image.position && image.orientation) {
      // RT dose: the frames lie at the offsets along the normal from the first frame
      // (PS3.3 C.8.8.3.2; a first offset other than 0 makes them absolute, so subtract it).
      const auto& o = *image.orientation;
      const Vec3d normal{o[1] * o[5] - o[2] * o[4], o[2] * o[3] - o[0] * o[5], o[0] * o[4] - o[1] * o[3]};
      const double d = (*offsets)[static_cast<std::size_t>(f)] - (*offsets)[0];
      for (std::size_t a = 0; a < 3; ++a) (*image.position)[a] += d * normal[a];
    }
    h.images.push_back(std::move(image));
    h.rescale.push_back(frame_rescale(ds, per_frame, shared, context, file, keep));
  }
  return h;
}

// GDCM pads uncompressed pixel data that the file cuts short with zeros (a warning, no
// error), which would put a black band into the volume. The element is found as the last
// PixelData tag of the file (an icon sequence may hold an earlier one) and its declared length
// compared with the bytes after it.
void require_whole_pixel_data(const std::string& bytes, const gdcm::TransferSyntax& ts, const std::string& context,
                              const std::string& file) {
  if (ts.IsEncapsulated()) return;
  const bool big = ts == gdcm::TransferSyntax::ExplicitVRBigEndian;
  const bool explicit_vr = ts.IsExplicit();
  const std::string tag = big ? std::string("\x7f\xe0\x00\x10", 4) : std::string("\xe0\x7f\x10\x00", 4);
  const std::size_t at = bytes.rfind(tag);
  if (at == std::string::npos) return;
  const std::size_t length_at = at + (explicit_vr ? 8 : 4);
  if (length_at + 4 > bytes.size()) return;
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data() + length_at);
  const std::uint32_t length = big ? (std::uint32_t{b[0]} << 24 | std::uint32_t{b[1]} << 16 | std::uint32_t{b[2]} << 8 | b[3])
                                   : (std::uint32_t{b[3]} << 24 | std::uint32_t{b[2]} << 16 | std::uint32_t{b[1]} << 8 | b[0]);
  if (length == 0xffffffffu) return;  // undefined length: not native data
  const std::uint64_t present = bytes.size() - (length_at + 4);
  if (length > present) {
    fail(context, fmt::format("{}: the pixel data is cut short: its element says {} bytes, the file holds {}", file,
                              length, present));
  }
}

Header read_header(const Input& input, const std::string& context) {
  const std::shared_ptr<const std::string> bytes = load_file(input, context);
  const auto parse = [&] {
    std::istringstream stream(*bytes);
    gdcm::Reader reader;
    reader.SetStream(stream);
    if (!reader.Read()) fail(context, fmt::format("{}: not a DICOM file GDCM can read", printable(input.name)));
    require_whole_pixel_data(*bytes, reader.GetFile().GetHeader().GetDataSetTransferSyntax(), context,
                             printable(input.name));
    return parse_header(input, reader.GetFile().GetDataSet(), context);
  };
  return guarded(context, printable(input.name), parse);
}

// ---- pass 2: the pixels -------------------------------------------------------------------------
std::optional<ScalarType> sample_type(const gdcm::PixelFormat& pf) {
  switch (pf.GetScalarType()) {
    case gdcm::PixelFormat::UINT8: return ScalarType::u8;
    case gdcm::PixelFormat::INT8: return ScalarType::i8;
    case gdcm::PixelFormat::UINT16: return ScalarType::u16;
    case gdcm::PixelFormat::INT16: return ScalarType::i16;
    case gdcm::PixelFormat::UINT32: return ScalarType::u32;
    case gdcm::PixelFormat::INT32: return ScalarType::i32;
    case gdcm::PixelFormat::FLOAT32: return ScalarType::f32;
    case gdcm::PixelFormat::FLOAT64: return ScalarType::f64;
    default: return std::nullopt;
  }
}

std::string syntax_name(const gdcm::TransferSyntax& ts) {
  gdcm::UIDs uid;
  const char* id = ts.GetString();
  if (id && uid.SetFromUID(id) && uid.GetName()) {
    // "Implicit VR Little Endian: Default Transfer Syntax for DICOM" -> "Implicit VR Little Endian"
    const std::string name = uid.GetName();
    return name.substr(0, name.find(':'));
  }
  return id ? id : "unknown transfer syntax";
}

struct Decoded {
  ScalarType type = ScalarType::u8;
  unsigned bits_stored = 0;
  bool is_signed = false;
  std::string syntax;
  std::vector<char> pixels;  // rows * columns * frames samples
};

// Keeps the low `bits` bits of each integer sample and extends the sign for signed data: the
// bits above BitsStored may hold overlays or garbage.
template <class T>
void mask_stored_bits(T* samples, std::size_t count, unsigned bits, bool is_signed) {
  using U = std::make_unsigned_t<T>;
  const U mask = static_cast<U>((U{1} << bits) - 1);
  const U sign = static_cast<U>(U{1} << (bits - 1));
  for (std::size_t i = 0; i < count; ++i) {
    U u = static_cast<U>(static_cast<U>(samples[i]) & mask);
    if (is_signed && (u & sign)) u = static_cast<U>(u | static_cast<U>(~mask));
    samples[i] = static_cast<T>(u);
  }
}

Decoded decode_here(const Header& h, const std::string& context) {
  const std::shared_ptr<const std::string> bytes = load_file(h.input, context);
  const std::string file = printable(h.input.name);
  return guarded(context, file, [&] {
    std::istringstream stream(*bytes);
    gdcm::ImageReader reader;
    reader.SetStream(stream);
    if (!reader.Read()) fail(context, fmt::format("{}: GDCM cannot read its image", file));
    const gdcm::Image& image = reader.GetImage();
    const gdcm::PixelFormat& pf = image.GetPixelFormat();
    const gdcm::PhotometricInterpretation pi = image.GetPhotometricInterpretation();
    if (pf.GetSamplesPerPixel() != 1 ||
        (pi != gdcm::PhotometricInterpretation::MONOCHROME1 && pi != gdcm::PhotometricInterpretation::MONOCHROME2)) {
      fail(context,
           fmt::format("{}: {} with {} samples per pixel is not a grey-scale image", file,
                       std::string(trim(gdcm::PhotometricInterpretation::GetPIString(pi)
                                            ? gdcm::PhotometricInterpretation::GetPIString(pi)
                                            : "?")),
                       pf.GetSamplesPerPixel()),
           "saddle reads MONOCHROME1 and MONOCHROME2 images");
    }
    const std::optional<ScalarType> type = sample_type(pf);
    if (!type) {
      fail(context, fmt::format("{}: {}-bit samples (BitsAllocated {}) are not supported", file, pf.GetBitsStored(),
                                pf.GetBitsAllocated()));
    }
    const std::uint64_t frames = image.GetNumberOfDimensions() > 2 ? image.GetDimension(2) : 1;
    if (image.GetDimension(0) != static_cast<unsigned>(h.columns) ||
        image.GetDimension(1) != static_cast<unsigned>(h.rows) || frames != static_cast<std::uint64_t>(h.frames)) {
      fail(context, fmt::format("{}: GDCM decodes a {} x {} x {} image where the header says {} x {} x {}", file,
                                image.GetDimension(0), image.GetDimension(1), frames, h.columns, h.rows, h.frames));
    }
    const std::uint64_t samples =
        static_cast<std::uint64_t>(h.columns) * static_cast<std::uint64_t>(h.rows) * frames;
    const std::uint64_t expected = samples * scalar_size(*type);
    const gdcm::TransferSyntax& ts = reader.GetFile().GetHeader().GetDataSetTransferSyntax();
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    // Uncompressed pixel data must hold every sample: GDCM pads a truncated element with
    // zeros and carries on, which would put a black band into the volume.
    if (ds.FindDataElement(kPixelData)) {
      const gdcm::DataElement& de = ds.GetDataElement(kPixelData);
      if (const gdcm::ByteValue* bv = de.GetByteValue(); bv && !ts.IsEncapsulated()) {
        const auto bits = static_cast<std::uint64_t>(ushort(ds, kBitsAllocated).value_or(pf.GetBitsAllocated()));
        const std::uint64_t needed = (samples * bits + 7) / 8;
        if (bv->GetLength() < needed) {
          fail(context, fmt::format("{}: the pixel data has {} bytes, {} x {} x {} samples of {} bits need {}", file,
                                    bv->GetLength(), h.columns, h.rows, frames, bits, needed));
        }
      }
    }
    if (image.GetBufferLength() != expected) {
      fail(context, fmt::format("{}: GDCM decodes {} bytes of pixel data, {} x {} x {} samples of {} need {}", file,
                                image.GetBufferLength(), h.columns, h.rows, frames, scalar_name(*type), expected));
    }
    Decoded out;
    out.type = *type;
    out.bits_stored = pf.GetBitsStored();
    out.is_signed = pf.GetPixelRepresentation() == 1;
    out.syntax = syntax_name(ts);
    out.pixels.resize(static_cast<std::size_t>(expected));
    if (!image.GetBuffer(out.pixels.data())) {
      fail(context, fmt::format("{}: GDCM cannot decode its pixel data ({})", file, out.syntax));
    }
    // GDCM swaps 32-bit samples of Explicit VR Big Endian files as 16-bit words; the two
    // halves of each sample then come out exchanged (checked against pydicom on rtdose_expb.dcm).
    if (ts == gdcm::TransferSyntax::ExplicitVRBigEndian && scalar_size(*type) == 4) {
      for (std::size_t i = 0; i + 4 <= out.pixels.size(); i += 4) {
        std::swap(out.pixels[i], out.pixels[i + 2]);
        std::swap(out.pixels[i + 1], out.pixels[i + 3]);
      }
    }
    const unsigned allocated = static_cast<unsigned>(scalar_size(*type) * 8);
    if (!is_floating(*type) && out.bits_stored > 0 && out.bits_stored < allocated) {
      const auto count = static_cast<std::size_t>(samples);
      switch (*type) {
        case ScalarType::u8: mask_stored_bits(reinterpret_cast<std::uint8_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        case ScalarType::i8: mask_stored_bits(reinterpret_cast<std::int8_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        case ScalarType::u16: mask_stored_bits(reinterpret_cast<std::uint16_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        case ScalarType::i16: mask_stored_bits(reinterpret_cast<std::int16_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        case ScalarType::u32: mask_stored_bits(reinterpret_cast<std::uint32_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        case ScalarType::i32: mask_stored_bits(reinterpret_cast<std::int32_t*>(out.pixels.data()), count, out.bits_stored, out.is_signed); break;
        default: break;
      }
    }
    if (pi == gdcm::PhotometricInterpretation::MONOCHROME1) out.syntax += ", MONOCHROME1";
    return out;
  });
}

// ---- building the volume ------------------------------------------------------------------------
template <class F>
void dispatch(ScalarType type, F&& f) {
  switch (type) {
    case ScalarType::u8: f(std::uint8_t{}); break;
    case ScalarType::i8: f(std::int8_t{}); break;
    case ScalarType::u16: f(std::uint16_t{}); break;
    case ScalarType::i16: f(std::int16_t{}); break;
    case ScalarType::u32: f(std::uint32_t{}); break;
    case ScalarType::i32: f(std::int32_t{}); break;
    case ScalarType::f32: f(float{}); break;
    case ScalarType::f64: f(double{}); break;
  }
}

std::string series_label(const DicomSeries& s) {
  return s.uid.empty() ? std::string("(no SeriesInstanceUID)") : s.uid;
}

Volume build_series(const std::vector<Header>& files, const std::string& uid, const VolumeLayout& layout,
                    VolumeInfo& info, const std::string& context) {
  // Every image of the series, in file order, with the file and frame it comes from.
  std::vector<DicomImage> images;
  std::vector<std::pair<std::size_t, std::int64_t>> source;  // file index, frame
  std::vector<std::array<double, 2>> rescale;
  for (std::size_t f = 0; f < files.size(); ++f) {
    const Header& h = files[f];
    if (!h.has_pixels || h.series_uid != uid) continue;
    for (std::int64_t frame = 0; frame < h.frames; ++frame) {
      images.push_back(h.images[static_cast<std::size_t>(frame)]);
      source.emplace_back(f, frame);
      rescale.push_back(h.rescale[static_cast<std::size_t>(frame)]);
    }
  }
  const DicomStack stack = stack_images(images, layout.dicom_accept_tilt, context);
  const std::size_t n = images.size();
  std::vector<std::size_t> slice_of(n);
  for (std::size_t k = 0; k < n; ++k) slice_of[stack.order[k]] = k;

  GridHeader grid;
  grid.dims = {images[0].columns, images[0].rows, static_cast<std::int64_t>(n)};
  grid.spacing = layout.spacing.value_or(stack.spacing);
  grid.origin = layout.origin.value_or(stack.origin);
  grid.direction = stack.direction;
  const std::uint64_t slice_samples =
      static_cast<std::uint64_t>(grid.dims[0]) * static_cast<std::uint64_t>(grid.dims[1]);

  // Decode file by file, in one child process (see run_isolated), into a shared grid laid out
  // as the volume, with room for 8-byte samples (the widest GDCM hands out).
  struct Meta {
    ScalarType type;
    unsigned bits_stored;
    char syntaxes[512];
  };
  const std::uint64_t samples = slice_samples * static_cast<std::uint64_t>(n);
  SharedMapping meta_memory(sizeof(Meta));
  auto* meta = new (meta_memory.data()) Meta{};
  SharedMapping grid_memory(static_cast<std::size_t>(checked_mul(samples, 8, context, "the decoded pixel data")));
  std::vector<std::string> names;
  for (const Header& h : files) names.push_back(printable(h.input.name));
  run_isolated(context, names, [&](ChildReport& report) {
    std::optional<Decoded> format;  // the first file's, which every other must match
    std::set<std::string> syntaxes;
    std::size_t last_file = std::numeric_limits<std::size_t>::max();
    Decoded decoded;
    for (std::size_t i = 0; i < n; ++i) {
      const auto [f, frame] = source[i];
      if (f != last_file) {
        report.current = f;
        decoded = decode_here(files[f], context);
        last_file = f;
        syntaxes.insert(decoded.syntax);
        if (!format) {
          format = Decoded{decoded.type, decoded.bits_stored, decoded.is_signed, {}, {}};
        } else if (decoded.type != format->type || decoded.bits_stored != format->bits_stored) {
          fail(context, fmt::format("mixed pixel formats in the series: {} holds {} ({} bits stored), {} holds {} "
                                    "({} bits stored)",
                                    images[0].name, scalar_name(format->type), format->bits_stored,
                                    printable(files[f].input.name), scalar_name(decoded.type), decoded.bits_stored));
        }
      }
      const std::uint64_t bytes = slice_samples * scalar_size(decoded.type);
      std::memcpy(grid_memory.data() + slice_of[i] * bytes,
                  decoded.pixels.data() + static_cast<std::uint64_t>(frame) * bytes, static_cast<std::size_t>(bytes));
    }
    meta->type = format->type;
    meta->bits_stored = format->bits_stored;
    std::string joined;
    for (const std::string& s : syntaxes) joined += (joined.empty() ? "" : ", ") + s;
    copy_text(meta->syntaxes, sizeof meta->syntaxes, joined);
  });
  grid.type = meta->type;
  Volume stored_volume = make_volume(grid, context);
  std::memcpy(stored_volume.bytes(), grid_memory.data(), static_cast<std::size_t>(stored_volume.byte_count()));
  read_progress_add(stored_volume.byte_count());
  std::optional<Volume> stored(std::move(stored_volume));

  DicomInfo dicom;
  dicom.chosen_uid = uid;
  dicom.stored_type = std::string(scalar_name(grid.type));
  dicom.tilted = stack.tilted;
  dicom.slope_min = dicom.slope_max = rescale[0][0];
  dicom.intercept_min = dicom.intercept_max = rescale[0][1];
  bool identity = true, integral = true;
  for (const auto& [slope, intercept] : rescale) {
    dicom.slope_min = std::min(dicom.slope_min, slope);
    dicom.slope_max = std::max(dicom.slope_max, slope);
    dicom.intercept_min = std::min(dicom.intercept_min, intercept);
    dicom.intercept_max = std::max(dicom.intercept_max, intercept);
    if (slope != 1 || intercept != 0) identity = false;
    if (slope != 1 || intercept != std::floor(intercept) || std::abs(intercept) > 1e9) integral = false;
  }
  info.format = VolumeFormat::dicom;
  info.space = "LPS (DICOM patient coordinates)";
  info.encoding = meta->syntaxes;
  if (stack.pixel_spacing_missing && !layout.spacing) {
    add_note(info, "The images carry no PixelSpacing: the in-plane spacing is 1 (give --spacing to set it).");
  }
  if (stack.tilted) {
    add_note(info, fmt::format("Gantry tilt of {:.6g} degrees: the k axis follows the slice positions, a sheared "
                               "direction matrix (--accept-tilt).",
                               stack.tilt_degrees));
  }
  if (layout.spacing) add_note(info, "--spacing replaces the spacing the positions and PixelSpacing give.");
  if (layout.origin) add_note(info, "--origin replaces ImagePositionPatient of the first slice.");

  if (identity) {
    info.dicom = std::move(dicom);
    return std::move(*stored);
  }
  // Rescale: integers stay integers (int16) when the slope is 1, the intercepts are whole and
  // the rescaled range fits; anything else becomes float32.
  double low = std::numeric_limits<double>::infinity(), high = -low;
  if (integral) {
    dispatch(grid.type, [&](auto tag) {
      using T = decltype(tag);
      const T* data = stored->template data<T>();
      for (std::size_t k = 0; k < n; ++k) {
        const double intercept = rescale[stack.order[k]][1];
        for (std::uint64_t s = 0; s < slice_samples; ++s) {
          const double v = static_cast<double>(data[k * slice_samples + s]) + intercept;
          low = std::min(low, v);
          high = std::max(high, v);
        }
      }
    });
  }
  const bool to_int16 = integral && low >= std::numeric_limits<std::int16_t>::min() &&
                        high <= std::numeric_limits<std::int16_t>::max();
  grid.type = to_int16 ? ScalarType::i16 : ScalarType::f32;
  Volume out = make_volume(grid, context);
  dispatch(stored->type(), [&](auto tag) {
    using T = decltype(tag);
    const T* data = stored->template data<T>();
    for (std::size_t k = 0; k < n; ++k) {
      const auto [slope, intercept] = rescale[stack.order[k]];
      for (std::uint64_t s = 0; s < slice_samples; ++s) {
        const std::uint64_t at = k * slice_samples + s;
        const double v = slope * static_cast<double>(data[at]) + intercept;
        if (to_int16) {
          out.data<std::int16_t>()[at] = static_cast<std::int16_t>(v);
        } else {
          out.data<float>()[at] = static_cast<float>(v);
        }
      }
    }
  });
  dicom.rescaled = true;
  info.dicom = std::move(dicom);
  return out;
}

// Lists the series, picks one (the caller's, the only one, or the one with the most images)
// and builds it.
Volume read_inputs(const std::vector<Input>& inputs, const VolumeLayout& layout, VolumeInfo& info,
                   const std::string& context) {
  silence_gdcm();
  // Parsing is cheap: once in a child to learn that GDCM survives every file, then for real.
  std::vector<std::string> names;
  for (const Input& input : inputs) names.push_back(printable(input.name));
  run_isolated(context, names, [&](ChildReport& report) {
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      report.current = i;
      read_header(inputs[i], context);
    }
  });
  std::vector<Header> files;
  files.reserve(inputs.size());
  for (const Input& input : inputs) files.push_back(read_header(input, context));

  std::map<std::string, DicomSeries> by_uid;
  std::size_t without_pixels = 0;
  std::string without_pixels_example;
  for (const Header& h : files) {
    if (!h.has_pixels) {
      if (without_pixels++ == 0) without_pixels_example = printable(h.input.name);
      continue;
    }
    DicomSeries& s = by_uid[h.series_uid];
    if (s.files == 0) {
      s.uid = h.series_uid;
      s.modality = h.modality;
      s.description = h.description;
      s.dims = {h.columns, h.rows, 0};
    }
    ++s.files;
    s.images += static_cast<std::uint64_t>(h.frames);
    s.dims[2] = static_cast<std::int64_t>(s.images);
  }
  DicomInfo listing;
  for (auto& [uid, s] : by_uid) listing.series.push_back(s);
  if (listing.series.empty()) {
    fail(context,
         without_pixels > 0
             ? fmt::format("no images: the {} DICOM file{} hold{} no pixel data (e.g. {})", without_pixels,
                           without_pixels == 1 ? "" : "s", without_pixels == 1 ? "s" : "", without_pixels_example)
             : std::string("no DICOM files"));
  }
  const DicomSeries* chosen = nullptr;
  if (!layout.dicom_series.empty()) {
    for (const DicomSeries& s : listing.series) {
      if (s.uid == layout.dicom_series) chosen = &s;
    }
    if (!chosen) {
      std::string uids;
      for (const DicomSeries& s : listing.series) uids += (uids.empty() ? "" : ", ") + series_label(s);
      fail(context, fmt::format("no series {} here; the series are: {}", quote_value(layout.dicom_series), uids),
           "'saddle info' lists them with their sizes");
    }
  } else {
    for (const DicomSeries& s : listing.series) {
      if (!chosen || s.images > chosen->images) chosen = &s;
    }
  }
  const DicomSeries picked = *chosen;
  Volume volume = build_series(files, picked.uid, layout, info, context);
  info.dicom->series = std::move(listing.series);
  if (info.dicom->series.size() > 1) {
    add_note(info, fmt::format("{} series here; read {}{} ({}, {} images{}); pick another with --series UID "
                               "('saddle info' lists them).",
                               info.dicom->series.size(), layout.dicom_series.empty() ? "the largest, " : "",
                               series_label(picked), picked.modality.empty() ? "no modality" : picked.modality,
                               picked.images,
                               picked.description.empty() ? "" : ", " + quote_value(picked.description)));
  }
  if (without_pixels > 0) {
    add_note(info, fmt::format("Skipped {} DICOM file{} without pixel data (e.g. {}).", without_pixels,
                               without_pixels == 1 ? "" : "s", without_pixels_example));
  }
  if (layout.dims || layout.type || layout.endian || layout.header_skip) {
    add_note(info, "--dims, --type, --endian and --header-skip do not apply to DICOM and were ignored.");
  }
  for (const Header& h : files) {
    if (!h.input.path.empty()) info.files.push_back(h.input.path);
  }
  return volume;
}

}  // namespace

Volume module::read_dicom(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info) {
  auto bytes = std::make_shared<std::string>(static_cast<std::size_t>(source.size()), '\0');
  if (source.size() > 0) source.read_exact(0, bytes->data(), source.size(), "the DICOM file");
  Input input;
  input.name = source.path().filename().string();
  input.bytes = std::move(bytes);
  return read_inputs({input}, layout, info, source.context());
}

Volume module::read_dicom_directory(const fs::path& directory, const VolumeLayout& layout, VolumeInfo& info) {
  const std::string context = printable(directory.string());
  std::vector<Input> inputs;
  for (const fs::path& path : dicom_candidate_files(directory)) {
    Input input;
    input.path = path;
    input.name = path.lexically_relative(directory).string();
    inputs.push_back(std::move(input));
  }
  if (inputs.empty()) {
    fail(context, "no DICOM files in the directory (none has the DICM magic or a .dcm name)");
  }
  return read_inputs(inputs, layout, info, context);
}

}  // namespace saddle::io_detail

// The DICOM reader module's entry point (reader_module.hpp).
extern "C" const saddle::io_detail::ReaderModule* saddle_reader_module_v1(
    const saddle::io_detail::ReaderModuleHost* host) {
  using namespace saddle::io_detail;
  module::host = host;
  static const ReaderModule table = [] {
    ReaderModule t;
    t.read_dicom = [](const ByteSource& source, const saddle::VolumeLayout& layout, saddle::VolumeInfo& info,
                      saddle::Volume& out) noexcept {
      return module::catching([&] { out = module::read_dicom(source, layout, info); });
    };
    t.read_dicom_directory = [](const std::filesystem::path& directory, const saddle::VolumeLayout& layout,
                                saddle::VolumeInfo& info, saddle::Volume& out) noexcept {
      return module::catching([&] { out = module::read_dicom_directory(directory, layout, info); });
    };
    return t;
  }();
  return &table;
}

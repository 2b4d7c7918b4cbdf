// The extraction pipeline: count -> prefix sum -> fill, over the bricks the min-max octree
// lets through (or all of them for a one-shot plain scan). See docs/algorithms.md.
//
// Pass 1 (count, parallel over cell layers): colourings a row at a time, the face and
// interior decisions of every crossed cell, and per layer the crossed edges its cells own,
// its triangles and interior vertices, plus one record per crossed cell. Prefix sums over
// layers give every layer its first vertex and first triangle. Pass 2 (fill, parallel over
// slabs of layers): each worker walks the records, numbers the vertices of the layers it
// touches (assembly/vertex_ids.hpp), writes the vertices of the layers it owns and the
// triangles of its cells straight into the output arrays, allocated once at their final
// size. The order of vertices and triangles is a function of the volume and threshold only,
// so any thread count gives the same mesh. Memory beyond input and output: 8 bytes per
// crossed cell, and a few slices per worker.
#include <cstdlib>
#include <string>
#include <sys/mman.h>
#include <sys/resource.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>
#include <tbb/global_control.h>
#include <tbb/partitioner.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <limits>
#include <optional>
#include <memory>
#include <mutex>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <chrono>
#include <cmath>
#include <cstring>
#include <new>
#include <thread>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "accel/minmax_octree.hpp"
#include "assembly/vertex_ids.hpp"
#include "cases/cube.hpp"
#include "cases/triangulation.hpp"
#include "core/arenas.hpp"
#include "saddle/progress.hpp"
#include "core/dispatch.hpp"
#include "extract/array_values.hpp"
#include "extract/pipeline.hpp"
#include "saddle/error.hpp"
#include "topology/decide.hpp"
#include "topology/embed.hpp"
#include "topology/embedding.hpp"
#include "topology/trilinear.hpp"

namespace saddle::pipeline {
namespace {

using assembly::LayerIds;
using cases::Entry;
using cases::Tables;

// An edge parameter of exactly 0 or 1 would put a vertex on a sample point, where the
// vertices of several edges (and so triangles) would collapse. Parameters are clamped into
// [kEdgeClamp, 1 - kEdgeClamp]: the vertex moves by at most 1/256 of a cell, stays on its
// edge, and keeps the side of the sample it belongs to (docs/algorithms.md, "Ties"). 1/256
// keeps a clamped vertex clearly off the other edges of that sample (farther than verify's
// 1e-3 matching tolerance) and distinct in float32 up to 2^15 cells per axis. Interior
// vertices are kept the same distance inside their cell.
constexpr double kEdgeClamp = 1.0 / 256.0;

// The counting pass's unit along x (Kernel::for_cells): bit rows are computed, and kept from
// one cell row to the next, for chunks of this many cells (two bricks: the sixteen samples of
// one SSE2 compare-and-pack step).
constexpr std::int64_t kChunkCells = 16;
static_assert(kChunkCells == 2 * accel::kBrick);

struct LayerCounts {
  std::uint64_t edge_vertices = 0;      // crossed edges owned by the cells of this layer
  std::uint64_t interior_vertices = 0;  // in cells of this layer
  std::uint64_t triangles = 0;
  std::uint64_t crossed = 0, ambiguous = 0;
  std::uint32_t max_triangles = 0;
};

// Threshold test in the sample type: black(v) <=> double(v) >= t, exactly, without
// converting every sample to double.
// One crossed cell found by the counting pass, in cell order: its place in the layer, its
// colouring and the table entry chosen for it. The fill pass walks these instead of the
// layer, so it touches only crossed cells (8 bytes per crossed cell: about a third of what
// its triangles take in the output).
struct CellRecord {
  std::uint32_t pos;         // i + nx * j
  std::uint32_t case_entry;  // colouring (low 8 bits) | table entry index << 8
  // Bit 31 set: the cell's own triangles (Kernel::custom_), bits 8..30 their index in the
  // layer; otherwise bits 8..31 are the table entry.
  static constexpr std::uint32_t kCustom = 1u << 31;
  unsigned colouring() const { return case_entry & 0xFFu; }
  std::uint32_t entry() const { return case_entry >> 8; }
  bool custom() const { return case_entry & kCustom; }
  std::uint32_t custom_index() const { return (case_entry & ~kCustom) >> 8; }
};

template <class T>
struct BlackTest {
  explicit BlackTest(double t) {
    if constexpr (std::is_integral_v<T>) {
      const double c = std::ceil(t);
      lo = c <= -9.2e18 ? std::numeric_limits<std::int64_t>::min()
                        : c >= 9.2e18 ? std::numeric_limits<std::int64_t>::max() : static_cast<std::int64_t>(c);
    } else if constexpr (std::is_same_v<T, float>) {
      // The smallest float >= t.
      float f = static_cast<float>(t);
      if (static_cast<double>(f) < t) f = std::nextafter(f, std::numeric_limits<float>::infinity());
      flo = f;
    } else {
      dlo = t;
    }
  }
  bool operator()(T v) const {
    if constexpr (std::is_integral_v<T>) return static_cast<std::int64_t>(v) >= lo;
    else if constexpr (std::is_same_v<T, float>) return v >= flo;
    else return v >= dlo;
  }
  std::int64_t lo = 0;
  float flo = 0;
  double dlo = 0;
};

#if defined(__SSE2__)
// BlackTest on contiguous samples, sixteen at a time in SSE2 registers: bits(r, n, before) has
// bit q set where black(r[q]), for q < n <= 64, reading r[-before .. n) only: a tail of fewer
// than sixteen samples is taken from the sixteen that end with it when they lie there, else one
// sample at a time. The same comparison as
// BlackTest for every sample type: an integer threshold outside the type's range makes every
// sample black (or none), and one inside it is compared in the type's lanes (unsigned lanes
// through a signed compare after flipping their sign bits), float against the smallest float
// >= t, double against t.
template <class T>
class BlackBits {
 public:
  explicit BlackBits(const BlackTest<T>& black) : black_(black) {
    if constexpr (std::is_integral_v<T>) {
      const std::int64_t lo = black.lo;
      if (lo <= static_cast<std::int64_t>(std::numeric_limits<T>::min())) {
        constant_ = ~std::uint64_t{0};
      } else if (lo > static_cast<std::int64_t>(std::numeric_limits<T>::max())) {
        constant_ = 0;
      } else {
        constant_ = std::nullopt;
        // black(v) <=> v > lo - 1, lo - 1 within T's range.
        const std::int64_t below = lo - 1;
        if constexpr (sizeof(T) == 1) {
          if constexpr (std::is_unsigned_v<T>) t_ = _mm_set1_epi8(static_cast<char>(lo));  // max(v, lo) == v
          else t_ = _mm_set1_epi8(static_cast<char>(below));
        } else if constexpr (sizeof(T) == 2) {
          t_ = _mm_set1_epi16(static_cast<short>(std::is_unsigned_v<T> ? (below ^ 0x8000) : below));
        } else {
          t_ = _mm_set1_epi32(static_cast<int>(std::is_unsigned_v<T> ? (below ^ 0x80000000ll) : below));
        }
      }
    }
  }
  std::uint64_t bits(const T* r, std::int64_t n, std::int64_t before) const {
    if constexpr (std::is_integral_v<T>) {
      if (constant_) return n == 64 ? *constant_ : *constant_ & ((std::uint64_t{1} << n) - 1);
    }
    std::uint64_t m = 0;
    std::int64_t q = 0;
    for (; q + 16 <= n; q += 16) m |= std::uint64_t{sixteen(r + q)} << q;
    if (q < n && n - 16 >= -before) return m | std::uint64_t{sixteen(r + n - 16) >> (16 - (n - q))} << q;
    for (; q < n; ++q) m |= std::uint64_t{black_(r[q])} << q;
    return m;
  }

 private:
  static __m128i load(const void* p) { return _mm_loadu_si128(static_cast<const __m128i*>(p)); }
  unsigned sixteen(const T* p) const {
    if constexpr (std::is_same_v<T, float>) {
      const __m128 t = _mm_set1_ps(black_.flo);
      const __m128i a = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(p), t));
      const __m128i b = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(p + 4), t));
      const __m128i c = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(p + 8), t));
      const __m128i d = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(p + 12), t));
      return static_cast<unsigned>(_mm_movemask_epi8(_mm_packs_epi16(_mm_packs_epi32(a, b), _mm_packs_epi32(c, d))));
    } else if constexpr (std::is_same_v<T, double>) {
      const __m128d t = _mm_set1_pd(black_.dlo);
      __m128i q[4];
      for (int h = 0; h < 4; ++h) {
        // Two compares' 64-bit lanes, whose 32-bit halves are equal, as four 32-bit lanes.
        const __m128 a = _mm_castpd_ps(_mm_cmpge_pd(_mm_loadu_pd(p + 4 * h), t));
        const __m128 b = _mm_castpd_ps(_mm_cmpge_pd(_mm_loadu_pd(p + 4 * h + 2), t));
        q[h] = _mm_castps_si128(_mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
      }
      return static_cast<unsigned>(
          _mm_movemask_epi8(_mm_packs_epi16(_mm_packs_epi32(q[0], q[1]), _mm_packs_epi32(q[2], q[3]))));
    } else if constexpr (sizeof(T) == 1) {
      const __m128i v = load(p);
      if constexpr (std::is_unsigned_v<T>)
        return static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t_), v)));
      else
        return static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpgt_epi8(v, t_)));
    } else if constexpr (sizeof(T) == 2) {
      const __m128i flip = _mm_set1_epi16(std::is_unsigned_v<T> ? static_cast<short>(0x8000) : short{0});
      const __m128i a = _mm_cmpgt_epi16(_mm_xor_si128(load(p), flip), t_);
      const __m128i b = _mm_cmpgt_epi16(_mm_xor_si128(load(p + 8), flip), t_);
      return static_cast<unsigned>(_mm_movemask_epi8(_mm_packs_epi16(a, b)));
    } else {
      const __m128i flip = _mm_set1_epi32(std::is_unsigned_v<T> ? static_cast<int>(0x80000000u) : 0);
      const __m128i a = _mm_cmpgt_epi32(_mm_xor_si128(load(p), flip), t_);
      const __m128i b = _mm_cmpgt_epi32(_mm_xor_si128(load(p + 4), flip), t_);
      const __m128i c = _mm_cmpgt_epi32(_mm_xor_si128(load(p + 8), flip), t_);
      const __m128i d = _mm_cmpgt_epi32(_mm_xor_si128(load(p + 12), flip), t_);
      return static_cast<unsigned>(_mm_movemask_epi8(_mm_packs_epi16(_mm_packs_epi32(a, b), _mm_packs_epi32(c, d))));
    }
  }

  BlackTest<T> black_;
  __m128i t_ = _mm_setzero_si128();
  std::optional<std::uint64_t> constant_;  // integers: every sample black (all ones) or none
};
#endif

// Crossed cell edges of each colouring.
constexpr std::array<std::uint16_t, 256> make_crossed() {
  std::array<std::uint16_t, 256> m{};
  for (unsigned c = 0; c < 256; ++c)
    for (int e = 0; e < 12; ++e)
      if (cube::edge_crossed(c, e)) m[c] = static_cast<std::uint16_t>(m[c] | (1u << e));
  return m;
}
constexpr auto kCrossed = make_crossed();

// Where each cell edge's vertex id is kept: the point that owns it, relative to corner 0,
// and the axis.
struct EdgeSlot {
  int dx, dy, dz, axis;
};
constexpr std::array<EdgeSlot, 12> make_slots() {
  std::array<EdgeSlot, 12> s{};
  for (int e = 0; e < 12; ++e) {
    const auto p = cube::corner_position(cube::edge_corners(e)[0]);
    s[static_cast<std::size_t>(e)] = {p[0], p[1], p[2], cube::edge_axis(e)};
  }
  return s;
}
constexpr auto kSlots = make_slots();

// Edges a cell owns. Every grid edge belongs to exactly one cell: cell (i,j,k) owns the
// three edges of its corner 0, and cells on the upper faces of the grid also own the edges of
// the last sample row/column/layer. Vertices are numbered in cell order (layer, row, cell),
// within a cell by edge id: the order is fixed by the grid, not by the decomposition.
constexpr unsigned edge_bit(int e) { return 1u << e; }
constexpr unsigned kOwnBase = edge_bit(0) | edge_bit(4) | edge_bit(8);

// Bits set in a 12-bit mask (a table: the portable x86-64 target has no popcnt instruction).
constexpr std::array<std::uint8_t, 4096> make_bit_counts() {
  std::array<std::uint8_t, 4096> n{};
  for (unsigned m = 0; m < 4096; ++m) n[m] = static_cast<std::uint8_t>(std::popcount(m));
  return n;
}
constexpr auto kBitCounts = make_bit_counts();
inline std::uint64_t bit_count(unsigned mask12) { return kBitCounts[mask12]; }


// cases::analyse_entry without its triangles (embed_cell needs the loops and components only),
// computed once per configuration for the whole process. It is a pure function of (colouring,
// face decisions, interior connections), so a stored analysis is the one a fresh call would
// return and no byte of any mesh depends on the cache; reembed needs it only for cells whose
// table triangles cross, whose configurations are few and recur (white noise 64³: 467 such
// cells, 110 configurations). The triangulation step, which the tables already hold, was most
// of an analysis' cost (some 500,000 instructions, its exhaustive zip search). At most one entry
// per configuration of the case tables (a few thousand).
const cases::Analysis& cached_analysis(unsigned c, unsigned faces, unsigned interior) {
  static std::mutex mutex;
  static std::unordered_map<std::uint32_t, std::unique_ptr<const cases::Analysis>> analyses;
  const std::uint32_t key = c | faces << 8 | interior << 14;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (const auto it = analyses.find(key); it != analyses.end()) return *it->second;
  }
  auto fresh = std::make_unique<const cases::Analysis>(cases::analyse_entry(c, faces, interior, false));
  const std::lock_guard<std::mutex> lock(mutex);
  return *analyses.try_emplace(key, std::move(fresh)).first->second;
}

// WorkerScratch::colour holds two sample rows of colour bytes, WorkerScratch::bits four sample
// rows of colour bits, WorkerScratch::chunks three sets of chunk bits (one per kChunkCells cells).
constexpr std::int64_t scratch_colour_stride(std::int64_t nx) { return 64 * (nx / 64 + 2); }
constexpr std::int64_t scratch_bit_stride(std::int64_t nx) { return nx / 64 + 2; }
constexpr std::int64_t scratch_chunk_words(std::int64_t nx) { return (nx / kChunkCells) / 64 + 1; }

// Per-worker buffers, reused across layers and slabs, and kept between runs in a Workspace:
// O(slice) memory. Their contents carry nothing from one use to the next that a visited cell
// reads (stale ids sit in the slots of uncrossed edges, stale colours outside the spans),
// so reuse cannot change a mesh.
struct WorkerScratch {
  LayerIds ids[3];
  std::vector<std::uint8_t> colour;   // colour bytes of two rows (counting: rows other than float)
  std::vector<std::uint64_t> bits;    // four rows of colour bits
  std::vector<std::uint64_t> chunks;  // the chunks a cell row visits, those the last one did, all
  std::size_t records_hint = 0;      // crossed cells of the last layer counted
  void prepare(std::int64_t nx) {
    colour.resize(static_cast<std::size_t>(2 * scratch_colour_stride(nx)));
    bits.resize(static_cast<std::size_t>(4 * scratch_bit_stride(nx)));
    chunks.resize(static_cast<std::size_t>(3 * scratch_chunk_words(nx)));
  }
  std::uint64_t bytes() const {
    std::uint64_t b = colour.capacity() + (bits.capacity() + chunks.capacity()) * sizeof(std::uint64_t);
    for (const LayerIds& i : ids) b += i.capacity() * sizeof(std::uint32_t);
    return b;
  }
  // bytes() once prepared and reset for nx x ny layers.
  static std::uint64_t bytes_for(std::int64_t nx, std::int64_t ny) {
    return static_cast<std::uint64_t>(2 * scratch_colour_stride(nx) + 4 * scratch_bit_stride(nx) * 8 +
                                      3 * scratch_chunk_words(nx) * 8 + 3 * 3 * nx * ny * 4);
  }
};

template <class T>
class Kernel {
 public:
  // Samples are read through the view's element strides (any order and sign); the x stride
  // of a contiguous volume is 1, which keeps the row loops of for_cells vectorised.
  Kernel(const VolumeView& v, double iso, const ExtractOptions& o, const accel::CellRows& rows, Carriers* carriers)
      : data_(reinterpret_cast<const T*>(v.data)),
        nx_(v.dims[0]),
        ny_(v.dims[1]),
        nz_(v.dims[2]),
        sx_(v.strides[0]),
        sy_(v.strides[1]),
        sz_(v.strides[2]),
        t_(iso),
        black_(iso),
#if defined(__SSE2__)
        black_bits_(black_),
#endif
        frame_(frame_transform(v, o.frame)),
        reverse_(o.flip != frame_.mirrored),
        opt_(o),
        rows_(rows),
        tables_(Tables::get()),
        custom_(static_cast<std::size_t>(std::max<std::int64_t>(nz_ - 1, 0))),
        interior_memo_(custom_.size()),
        interior_memo_next_(custom_.size(), 0),
        carriers_(carriers) {
    for (int n = 0; n < 8; ++n) {
      const auto p = cube::corner_position(n);
      corner_offset_[n] = p[0] * sx_ + p[1] * sy_ + p[2] * sz_;
    }
    for (std::size_t e = 0; e < 12; ++e) {
      const EdgeSlot& slot = kSlots[e];
      id_offset_[e] = 3 * (slot.dx + nx_ * slot.dy) + slot.axis;
    }
    for (unsigned c = 0; c < 256; ++c) {
      Colouring& row = colourings_[c];
      row.owned = static_cast<std::uint8_t>(bit_count(kCrossed[c] & kOwnBase));
      row.ambiguous = is_ambiguous(c);
      if (const Entry* fixed = fixed_entry(c)) {
        const auto index = static_cast<std::uint32_t>(fixed - &tables_.entry_at(0));
        row.record = c | index << 8;
        row.count = fixed->count;
        row.interior = fixed->interior_count;
      } else {
        row.record = Colouring::kDecide;
        row.ambiguous = 1;
      }
    }
    constexpr std::array<double, 9> identity{1, 0, 0, 0, 1, 0, 0, 0, 1};
    const Vec3d& sc = frame_.scale;
    // The zero terms of the product are only zeros while every coordinate times its spacing
    // is finite (0 * inf is NaN): coordinates stay below the dims.
    axis_frame_ = frame_.rotation == identity && std::isfinite(static_cast<double>(nx_) * sc[0]) &&
                  std::isfinite(static_cast<double>(ny_) * sc[1]) && std::isfinite(static_cast<double>(nz_) * sc[2]);
    unit_scale_ = sc[0] == 1.0 && sc[1] == 1.0 && sc[2] == 1.0;
    identity_inverse_ = frame_.inverse == identity;
    stride_[0] = sx_;
    stride_[1] = sy_;
    stride_[2] = sz_;
    plain_corner_ = !carriers_ && axis_frame_ && !opt_.normals;
  }

  std::int64_t cell_layers() const { return nz_ - 1; }

  // extract_array_order's layout (pipeline::run's `layout`), which the vertex writers then
  // write in place of the index-frame positions, normals and values. Not called while a pass runs.
  void set_layout(const array_values::Layout* layout, const VolumeView& v) {
    layout_ = layout;
    if (layout) spreads_.emplace(v, layout->iso, nullptr);
    // The index frame with no offset (what extract_array_order runs in): world() is then the
    // index coordinates themselves (0 + x * 1 is x, and x is never -0), and normal_from needs
    // neither the spacing nor the matrix, so the corner writer can take its packed form.
    array_corner_ = layout && !carriers_ && axis_frame_ && unit_scale_ && identity_inverse_ &&
                    frame_.offset[0] == 0.0 && frame_.offset[1] == 0.0 && frame_.offset[2] == 0.0;
    normal_sign_ = opt_.flip ? 1.0 : -1.0;
    normal_negate_ = layout && layout->negate;
  }

  // Out-of-core runs (run_slabs): the samples are those of point layers from z0 on, stored at
  // `data` with the view's strides, and the mesh arrays hold vertices from `first_vertex` and
  // triangles from `first_triangle`. Not called while a pass runs.
  void set_window(const std::byte* data, std::int64_t z0) {
    data_ = reinterpret_cast<const T*>(data);
    z0_ = z0;
  }
  void set_output_base(std::uint64_t first_vertex, std::uint64_t first_triangle) {
    vout0_ = first_vertex;
    tout0_ = first_triangle;
  }
  // Frees what the counting pass kept for cell layer k once it is meshed.
  void release_layer(std::int64_t k) const {
    std::vector<topology::CellMesh>().swap(custom_[static_cast<std::size_t>(k)]);
    std::vector<InteriorMemo>().swap(interior_memo_[static_cast<std::size_t>(k)]);
  }

  // What a cell of one colouring adds to its layer's counts when its entry needs no values
  // (every colouring for mc and greedy, the unambiguous ones for saddle): one lookup in place
  // of the method switch, the case info and the entry.
  struct Colouring {
    static constexpr std::uint32_t kDecide = 0xFFFFFFFFu;  // saddle decides from the values
    std::uint32_t record = kDecide;  // CellRecord::case_entry
    std::uint8_t count = 0, interior = 0;
    std::uint8_t ambiguous = 0;  // counted in ExtractStats::ambiguous_cells
    std::uint8_t owned = 0;      // crossed edges among kOwnBase
  };

  using Scratch = WorkerScratch;

  // An interior vertex of a table entry, placed by reembed (interior_point) in cell `pos`
  // (i + nx * j of its layer) for the entry's edge mask `edges`.
  struct InteriorMemo {
    double p[3];
    std::uint32_t pos;
    std::uint16_t edges;
  };

  // ---- pass 1: counting -------------------------------------------------------------
  void count_layer(std::int64_t k, LayerCounts& result, std::vector<CellRecord>& records, Scratch& scratch) const {
    LayerCounts out;  // a local, so that the counters stay in registers
    records.clear();
    // About as many crossed cells as in the last layer this worker counted: few reallocations.
    records.reserve(scratch.records_hint + scratch.records_hint / 8);
    auto& custom = custom_[static_cast<std::size_t>(k)];
    custom.clear();
    auto& memo = interior_memo_[static_cast<std::size_t>(k)];
    memo.clear();
    interior_memo_next_[static_cast<std::size_t>(k)] = 0;
    scratch.prepare(nx_);
    const bool last_layer = k + 2 == nz_;
    for_cells(k, scratch.colour.data(), scratch.bits.data(), scratch.chunks.data(), [&](std::int64_t i, std::int64_t j, unsigned c) {
      const Colouring& row = colourings_[c];
      const bool border = last_layer | (j + 2 == ny_) | (i + 2 == nx_);
      out.edge_vertices += border ? bit_count(kCrossed[c] & owned_edges(i, j, k)) : row.owned;
      ++out.crossed;
      out.ambiguous += row.ambiguous;  // mc and greedy: what saddle would have decided
      const auto pos = static_cast<std::uint32_t>(i + nx_ * j);
      if (row.record != Colouring::kDecide) {
        records.push_back({pos, row.record});
        out.triangles += row.count;
        out.interior_vertices += row.interior;
        out.max_triangles = std::max<std::uint32_t>(out.max_triangles, row.count);
        return;
      }
      double s[8];
      load(i, j, k, s);
      const std::uint32_t index = decide(c, s);
      if (tables_.entry_at(index).check && reembed(i, j, k, c, s, index, custom, memo)) {
        const topology::CellMesh& m = custom.back();
        records.push_back({pos, c | static_cast<std::uint32_t>(custom.size() - 1) << 8 | CellRecord::kCustom});
        out.triangles += m.count;
        out.interior_vertices += m.interior_count;
        out.max_triangles = std::max<std::uint32_t>(out.max_triangles, m.count);
        return;
      }
      const Entry& e = tables_.entry_at(index);
      records.push_back({pos, c | index << 8});
      out.triangles += e.count;
      out.interior_vertices += e.interior_count;
      out.max_triangles = std::max<std::uint32_t>(out.max_triangles, e.count);
    });
    scratch.records_hint = records.size();
    result = out;
  }

  // Meshes cell layers [k0, k1). vbase/tbase: first vertex / triangle of every cell layer.
  // After each layer, `next_layer()` says whether to go on (false: a stop was requested).
  template <class NextLayer>
  void fill_slab(std::int64_t k0, std::int64_t k1, const std::vector<std::uint64_t>& vbase,
                 const std::vector<std::uint64_t>& tbase, const std::vector<LayerCounts>& counts,
                 const std::vector<std::vector<CellRecord>>& records, Mesh& mesh, Scratch& scratch,
                 NextLayer&& next_layer, bool write_top = false) const {
    for (auto& ids : scratch.ids) ids.reset(nx_, ny_);
    LayerIds* lower = &scratch.ids[0];
    LayerIds* upper = &scratch.ids[1];
    LayerIds* top = &scratch.ids[2];
    auto rec = [&](std::int64_t k) -> const std::vector<CellRecord>& { return records[static_cast<std::size_t>(k)]; };
    // Layer k's owned edges land in point layers k and, for the last cell layer, k+1.
    number_layer(k0, vbase[static_cast<std::size_t>(k0)], *lower, *upper, rec(k0), &mesh);
    for (std::int64_t k = k0; k < k1; ++k) {
      if (k + 1 < cell_layers()) {
        // The next layer's numbers are needed for this layer's top face; its vertices are
        // written by whoever owns it (and, with write_top, here too: an out-of-core group's
        // STL facets need their positions).
        number_layer(k + 1, vbase[static_cast<std::size_t>(k + 1)], *upper, *top, rec(k + 1),
                     k + 1 < k1 || write_top ? &mesh : nullptr);
      }
      fill_cells(k, *lower, *upper, rec(k), vbase[static_cast<std::size_t>(k)] + counts[static_cast<std::size_t>(k)].edge_vertices,
                 tbase[static_cast<std::size_t>(k)], mesh);
      std::swap(lower, upper);
      std::swap(upper, top);
      if (!next_layer()) return;
    }
  }

 private:
  std::int64_t index(std::int64_t i, std::int64_t j, std::int64_t k) const { return i * sx_ + j * sy_ + (k - z0_) * sz_; }
  // The logical linear index i + nx (j + ny k), whatever the strides: carriers' keys.
  std::int64_t linear(std::int64_t i, std::int64_t j, std::int64_t k) const { return i + nx_ * (j + ny_ * k); }

  // 1 where a sample is black, for samples [i0, i1) of a row. The threshold is copied to a
  // local so that the byte stores cannot alias it and the loop vectorises.
  void colour_row(const T* __restrict row, std::uint8_t* __restrict out, std::int64_t i0, std::int64_t i1) const {
    const BlackTest<T> black = black_;
    if (sx_ == 1) {
      for (std::int64_t i = i0; i < i1; ++i) out[i] = black(row[i]);
    } else {
      const std::int64_t sx = sx_;
      for (std::int64_t i = i0; i < i1; ++i) out[i] = black(row[i * sx]);
    }
  }
  static std::uint64_t byteswap(std::uint64_t w) {
    std::uint64_t r = 0;
    for (int b = 0; b < 8; ++b) r |= ((w >> (8 * b)) & 0xFFu) << (8 * (7 - b));
    return r;
  }

#if defined(__SSE2__)
  // The colours of the sixteen contiguous float samples at r as bits: four compares, packed.
  static std::uint64_t float_bits16(const float* r, __m128 t) {
    const __m128i a = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(r), t));
    const __m128i b = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(r + 4), t));
    const __m128i c = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(r + 8), t));
    const __m128i d = _mm_castps_si128(_mm_cmpge_ps(_mm_loadu_ps(r + 12), t));
    return static_cast<unsigned>(_mm_movemask_epi8(_mm_packs_epi16(_mm_packs_epi32(a, b), _mm_packs_epi32(c, d))));
  }
#endif
  // Eight colour bytes (0 or 1) as bits.
  static std::uint64_t byte_bits8(const std::uint8_t* p) {
    std::uint64_t v;
    std::memcpy(&v, p, 8);
    if constexpr (std::endian::native == std::endian::big) v = byteswap(v);
    // Bytes of 0 or 1: the product moves byte n's bit to bit 56 + n, with no carries.
    return (v * 0x0102040810204080ull) >> 56;
  }

  // Bit rows of two sample rows r (0, 1): bit i of words[r][i / 64] = black(rows[r][i]) for the
  // samples i of [i0, i1), i0 a multiple of kChunkCells; the other bits of those words keep
  // what they held (the chunks of the row computed before). Whole words are written at once,
  // sixteen samples otherwise. Contiguous rows, where SSE2 is there, are compared sixteen
  // samples a compare-and-pack step (float32 here, every other type by BlackBits, the same
  // comparison as black()); strided rows get their colour bytes (colour_row,
  // into `bytes`: two rows of scratch_colour_stride, bytes 0 or 1 only) packed eight at a time.
  [[gnu::always_inline]] void row_bits(const T* const rows[2], std::uint64_t* const words[2], std::uint8_t* bytes,
                                       std::uint64_t i0, std::uint64_t i1) const {
    const std::int64_t bytes_stride = scratch_colour_stride(nx_);
    bool direct = false;
#if defined(__SSE2__)
    __m128 t = _mm_setzero_ps();
    direct = sx_ == 1;
    if constexpr (std::is_same_v<T, float>) {
      t = _mm_set1_ps(black_.flo);
      if (direct && i1 == i0 + kChunkCells + 4) {
        // One chunk and the four samples after it (a run of one chunk, the octree's commonest).
        const std::uint64_t w = i0 >> 6, s = i0 & 63;
        for (int r = 0; r < 2; ++r) {
          const std::uint64_t m =
              float_bits16(rows[r] + i0, t) |
              std::uint64_t(static_cast<unsigned>(_mm_movemask_ps(_mm_cmpge_ps(_mm_loadu_ps(rows[r] + i0 + 16), t)))) << 16;
          words[r][w] = (words[r][w] & ~(std::uint64_t{0xFFFFF} << s)) | m << s;
          if (s == 48) words[r][w + 1] = (words[r][w + 1] & ~std::uint64_t{0xF}) | m >> 16;
        }
        return;
      }
    }
#endif
    if (!direct)
      for (int r = 0; r < 2; ++r)
        colour_row(rows[r], bytes + r * bytes_stride, static_cast<std::int64_t>(i0), static_cast<std::int64_t>(i1));
    auto bits16 = [&](int r, std::uint64_t i) -> std::uint64_t {
#if defined(__SSE2__)
      if constexpr (std::is_same_v<T, float>) {
        if (direct) return float_bits16(rows[r] + i, t);
      } else {
        if (direct) return black_bits_.bits(rows[r] + i, 16, static_cast<std::int64_t>(i));
      }
#endif
      const std::uint8_t* b = bytes + r * bytes_stride + i;
      return byte_bits8(b) | byte_bits8(b + 8) << 8;
    };
    std::uint64_t i = i0;
    while (i + kChunkCells <= i1) {
      const std::uint64_t w = i >> 6, s = i & 63;
      if (s == 0 && i + 64 <= i1) {
        for (int r = 0; r < 2; ++r)
          words[r][w] = bits16(r, i) | bits16(r, i + 16) << 16 | bits16(r, i + 32) << 32 | bits16(r, i + 48) << 48;
        i += 64;
        continue;
      }
      for (int r = 0; r < 2; ++r) words[r][w] = (words[r][w] & ~(std::uint64_t{0xFFFF} << s)) | bits16(r, i) << s;
      i += kChunkCells;
    }
    if (i == i1) return;
    // Fewer than sixteen samples left, in one word (i is a multiple of sixteen).
    const std::uint64_t w = i >> 6, s = i & 63, n = i1 - i;
    const std::uint64_t low = (std::uint64_t{1} << n) - 1;
    for (int r = 0; r < 2; ++r) {
      std::uint64_t m = 0;
      if (direct) {
#if defined(__SSE2__)
        if constexpr (std::is_same_v<T, float>) {
          std::uint64_t q = 0;
          for (; q + 4 <= n; q += 4)
            m |= std::uint64_t(static_cast<unsigned>(_mm_movemask_ps(_mm_cmpge_ps(_mm_loadu_ps(rows[r] + i + q), t))))
                 << q;
          for (; q < n; ++q) m |= std::uint64_t{rows[r][i + q] >= black_.flo} << q;
        } else {
          m = black_bits_.bits(rows[r] + i, static_cast<std::int64_t>(n), static_cast<std::int64_t>(i));
        }
#endif
      } else {
        const std::uint8_t* b = bytes + r * bytes_stride + i;
        m = (byte_bits8(b) | (n > 8 ? byte_bits8(b + 8) << 8 : 0)) & low;
      }
      words[r][w] = (words[r][w] & ~(low << s)) | m << s;
    }
  }

  static std::int64_t bit_stride(std::int64_t nx) { return scratch_bit_stride(nx); }

  // Calls f(c0, c1) for each run [c0, c1) of consecutive set bits of `x`, whose bit b is chunk
  // 64 q + b, in increasing order.
  template <class F>
  static void for_runs(std::uint64_t x, std::int64_t q, F&& f) {
    while (x) {
      const int c0 = std::countr_zero(x);
      const std::uint64_t rest = ~(x >> c0);
      const int n = rest ? std::countr_zero(rest) : 64 - c0;
      f(64 * q + c0, 64 * q + c0 + n);
      x = c0 + n >= 64 ? 0 : x & ~std::uint64_t{0} << (c0 + n);
    }
  }

  // Visits the crossed cells of layer k that the rows_ visit (every cell, or the bricks the
  // octree lets through), row by row in increasing x, with their colouring. A cell row visits
  // chunks of kChunkCells cells (each visited brick's): for those, the colours of its four sample
  // rows are computed as bit rows (row_bits; a chunk's run also computes the sample after it,
  // the last cell's upper corner), and a cell is crossed unless its eight corner bits are
  // equal, which word operations decide for 64 cells at once; only crossed cells are visited
  // and only their colourings are assembled. The upper sample rows of a cell row are the lower
  // ones of the next: their chunks are kept, and the next row computes only the chunks it
  // visits that this one did not. Cells outside the visited chunks are never crossed (rows_
  // covers every crossed cell), so the chunk masks only keep stale bits out.
  template <class F>
  void for_cells(std::int64_t k, std::uint8_t* colour, std::uint64_t* bit_rows, std::uint64_t* chunk_rows, F&& f) const {
    const std::int64_t bs = bit_stride(nx_), cells = nx_ - 1;
    if (cells <= 0) return;
    std::uint64_t* m0 = bit_rows;
    std::uint64_t* m1 = bit_rows + bs;
    std::uint64_t* m2 = bit_rows + 2 * bs;
    std::uint64_t* m3 = bit_rows + 3 * bs;
    const std::int64_t chunks = (cells + kChunkCells - 1) / kChunkCells, cw = (chunks + 63) / 64;
    const std::int64_t words = (cells + 63) / 64;  // of cells
    std::uint64_t* need = chunk_rows;    // the chunks row j visits
    std::uint64_t* have = chunk_rows + cw;  // those row j - 1 visited: its upper sample rows hold them
    std::fill_n(have, cw, std::uint64_t{0});
    const bool whole = rows_.whole();
    // Every chunk of a row.
    std::uint64_t* full = chunk_rows + 2 * cw;
    std::fill_n(full, cw, ~std::uint64_t{0});
    if (chunks % 64) full[cw - 1] = (std::uint64_t{1} << (chunks % 64)) - 1;
    if (whole) std::copy_n(full, cw, need);
    bool had = false;  // whether `have` holds any chunk
    std::uint64_t group_rows = 0;
    // The 16 cells of each chunk of a word's four.
    static constexpr auto kChunkMasks = [] {
      std::array<std::uint64_t, 16> m{};
      for (unsigned n = 0; n < 16; ++n)
        for (int c = 0; c < 4; ++c)
          if (n >> c & 1) m[n] |= std::uint64_t{0xFFFF} << (16 * c);
      return m;
    }();
    for (std::int64_t j = 0; j + 1 < ny_; ++j) {
      // Row j - 1's upper sample rows are row j's lower ones.
      std::swap(m0, m1);
      std::swap(m2, m3);
      if (!whole) {
        // The cell rows any brick of this brick row visits.
        if (j % accel::kBrick == 0) {
          group_rows = 0;
          for (const accel::MarkedBrick* b = rows_.begin(j, k); b != rows_.end(j, k); ++b) group_rows |= b->rows;
        }
        const int bit = accel::CellRows::row_bit(j, k);
        if (!(group_rows >> bit & 1)) {
          if (had) std::fill_n(have, cw, std::uint64_t{0});
          had = false;
          continue;
        }
        if (cw == 1) need[0] = 0;
        else std::fill_n(need, cw, std::uint64_t{0});
        for (const accel::MarkedBrick* b = rows_.begin(j, k); b != rows_.end(j, k); ++b)
          need[b->bx >> 7] |= (b->rows >> bit & 1) << (b->bx >> 1 & 63);
        // Where the visited chunks leave gaps of up to three, the row visits the gaps too: a run
        // costs more than the chunks it would skip (and a dense surface's rows become whole
        // rows, what a plain scan computes). Extra chunks hold no crossed cell, so the cells
        // visited stay the same.
        std::int64_t visited = 0;
        for (std::int64_t q = 0; q < cw; ++q) {
          for (int pass = 0; pass < 2; ++pass) {
            const std::uint64_t x = need[q];
            need[q] = x | ((x << 1 | x << 2) & (x >> 1 | x >> 2));
          }
          visited += std::popcount(need[q]);
        }
        // A row that visits three quarters of its chunks visits all of them: one run, whole
        // words, and the next row's lower sample rows all kept (the plain scan's row).
        if (4 * visited >= 3 * chunks) std::copy_n(full, cw, need);
      }
      const T* r00 = data_ + index(0, j, k);
      const T* r10 = r00 + sy_;
      const T* r01 = r00 + sz_;
      const T* r11 = r01 + sy_;
      for (std::int64_t q = 0; q < cw; ++q) {
        const std::uint64_t upper = need[q], lower = upper & ~have[q];
        have[q] = upper;
        // A run of chunks [c0, c1) takes samples 16 c0 .. 16 c1 (the last cell's upper corner),
        // and up to three after it (one compare of four).
        const T* const lower_rows[2] = {r00, r01};
        const T* const upper_rows[2] = {r10, r11};
        std::uint64_t* const lower_words[2] = {m0, m2};
        std::uint64_t* const upper_words[2] = {m1, m3};
        for_runs(lower, q, [&](std::int64_t c0, std::int64_t c1) {
          row_bits(lower_rows, lower_words, colour, static_cast<std::uint64_t>(kChunkCells * c0),
                   static_cast<std::uint64_t>(std::min(kChunkCells * c1 + 4, nx_)));
        });
        for_runs(upper, q, [&](std::int64_t c0, std::int64_t c1) {
          row_bits(upper_rows, upper_words, colour, static_cast<std::uint64_t>(kChunkCells * c0),
                   static_cast<std::uint64_t>(std::min(kChunkCells * c1 + 4, nx_)));
        });
      }
      had = true;
      // Word w: cells 64 w .. 64 w + 63, chunks 4 w .. 4 w + 3 (bits 4 (w % 16) .. of need[w / 16]).
      // A plain scan visits every word; otherwise the first word from `from` with a visited chunk.
      auto next_word = [&](std::int64_t from) -> std::int64_t {
        if (whole) return from;
        for (std::int64_t q = from >> 4; q < cw; ++q) {
          const std::uint64_t x = q == from >> 4 ? need[q] & ~std::uint64_t{0} << (4 * (from & 15)) : need[q];
          if (x) return 16 * q + std::countr_zero(x) / 4;
        }
        return words;
      };
      for (std::int64_t w = next_word(0); w < words; w = next_word(w + 1)) {
        std::uint64_t visit = whole ? ~std::uint64_t{0} : kChunkMasks[need[w >> 4] >> (4 * (w & 15)) & 0xFu];
        if (64 * w + 64 > cells) visit &= (std::uint64_t{1} << (cells - 64 * w)) - 1;
        // Corner bits of cells 64w .. 64w + 63: the samples at i (x) and at i + 1 (y).
        const std::uint64_t x0 = m0[w], x1 = m1[w], x2 = m2[w], x3 = m3[w];
        const std::uint64_t y0 = x0 >> 1 | m0[w + 1] << 63, y1 = x1 >> 1 | m1[w + 1] << 63;
        const std::uint64_t y2 = x2 >> 1 | m2[w + 1] << 63, y3 = x3 >> 1 | m3[w + 1] << 63;
        const std::uint64_t all = x0 & y0 & x1 & y1 & x2 & y2 & x3 & y3;
        const std::uint64_t any = x0 | y0 | x1 | y1 | x2 | y2 | x3 | y3;
        std::uint64_t crossed = any & ~all & visit;
        while (crossed) {
          const int d = std::countr_zero(crossed);
          const std::int64_t i = 64 * w + d;
          crossed &= crossed - 1;
          unsigned c;
          if (d < 63) {
            // Corners i and i + 1 are bits d and d + 1.
            c = static_cast<unsigned>((x0 >> d & 3) | (x1 >> d & 3) << 2 | (x2 >> d & 3) << 4 | (x3 >> d & 3) << 6);
          } else {
            c = static_cast<unsigned>(x0 >> 63 | (y0 >> 63) << 1 | (x1 >> 63) << 2 | (y1 >> 63) << 3 |
                                      (x2 >> 63) << 4 | (y2 >> 63) << 5 | (x3 >> 63) << 6 | (y3 >> 63) << 7);
          }
          f(i, j, c);  // one call site: the counting lambda is inlined once here
        }
      }
    }
  }

  void load(std::int64_t i, std::int64_t j, std::int64_t k, double* s) const {
    const T* p = data_ + index(i, j, k);
    for (int n = 0; n < 8; ++n) s[n] = static_cast<double>(p[corner_offset_[n]]) - t_;
  }

  bool is_ambiguous(unsigned c) const {
    const cases::CaseInfo& ci = tables_.info(c);
    return ci.ambiguous != 0 || ci.needs_interior;
  }

  // The entry when no value is needed to choose it; nullptr when saddle must decide.
  const Entry* fixed_entry(unsigned c) const {
    switch (opt_.method) {
      case Method::mc: return &tables_.mc(c);
      case Method::greedy: return &tables_.greedy(c);
      case Method::saddle: break;
    }
    const cases::CaseInfo& ci = tables_.info(c);
    if (ci.ambiguous == 0 && !ci.needs_interior) return &tables_.entry_at(ci.base);
    return nullptr;
  }

  // Face and interior decisions of a cell saddle must decide: the entry's index.
  std::uint32_t decide(unsigned c, const double* s) const {
    const cases::CaseInfo& ci = tables_.info(c);
    const unsigned faces = topology::packed_face_decisions(s, ci);
    const unsigned interior = ci.needs_interior ? topology::interior_connections(s) : 0u;
    return ci.base + (ci.needs_interior ? (faces << 4 | interior) : faces);
  }

  // Embedding (docs/algorithms.md, "Embedding"): the cell's table triangles, at their
  // positions as the mesh will hold them, tested pairwise with exact predicates; when two
  // cross, the configuration is re-triangulated at those positions (topology/embed.hpp) and
  // appended to `custom`. True then. Runs only for entries with several sheets, a tube or an
  // interior vertex (Entry::check).
  bool reembed(std::int64_t i, std::int64_t j, std::int64_t k, unsigned c, const double* s, std::uint32_t index,
               std::vector<topology::CellMesh>& custom, std::vector<InteriorMemo>& memo) const {
    const Entry& e = tables_.entry_at(index);
    topology::CellGeometry g;
    g.s = s;
    double edge_u[12];  // the crossed edges' parameters, for g.edge_local when re-triangulating
    for (unsigned bits = kCrossed[c]; bits; bits &= bits - 1) {
      const auto edge = static_cast<std::size_t>(std::countr_zero(bits));
      const EdgeSlot& slot = kSlots[edge];
      const std::int64_t pi = i + slot.dx, pj = j + slot.dy, pk = k + slot.dz;
      const double u = edge_parameter(pi, pj, pk, slot.axis);
      // The same arithmetic as write_edge_vertex, so the positions are the written ones.
      double p[3] = {static_cast<double>(pi), static_cast<double>(pj), static_cast<double>(pk)};
      p[slot.axis] += u;
      g.positions[edge] = world(p[0], p[1], p[2]);
      edge_u[edge] = u;
    }
    const std::uint16_t* masks = tables_.interior(e);
    // The table's interior vertices must keep topology::kInteriorSeparation from each other;
    // where two do not, the cell is re-triangulated as if its triangles crossed.
    // They are kept in `memo` for the fill, which takes them back instead of repeating the
    // Newton steps, unless the cell is re-triangulated.
    const std::size_t memo_mark = memo.size();
    const auto cell = static_cast<std::uint32_t>(i + nx_ * j);
    bool separated = true;
    for (unsigned n = 0; n < e.interior_count; ++n) {
      InteriorMemo& placed = memo.emplace_back();
      placed.pos = cell;
      placed.edges = masks[n];
      double* p = placed.p;
      interior_point(s, masks[n], p);
      g.positions[cases::kInterior + n] =
          world(static_cast<double>(i) + p[0], static_cast<double>(j) + p[1], static_cast<double>(k) + p[2]);
      for (unsigned m = 0; m < n; ++m) separated &= topology::interior_separated(p, memo[memo_mark + m].p);
    }
    topology::LocalTri tris[topology::kMaxCellTriangles];
    const std::uint8_t* t = tables_.triangles(e);
    for (unsigned n = 0; n < e.count; ++n, t += 3) tris[n] = {t[0], t[1], t[2]};
    // A centre vertex's fan (a run of triangles that start with it), or a disc's open fan from
    // one of its vertices (two triangles or more), certified embedded at these positions needs
    // no pair test within it (topology::fan_certainly_embedded, open_fan_certainly_embedded).
    std::uint8_t group[topology::kMaxCellTriangles];
    bool grouped = false, whole = true;
    {
      std::uint8_t next_group = 1;
      for (unsigned a = 0, b; a < e.count; a = b) {
        const std::uint8_t centre = tris[a][0];
        for (b = a + 1; b < e.count && tris[b][0] == centre; ++b) {
        }
        const bool fan = centre >= cases::kInterior ? topology::fan_certainly_embedded(g.positions.data(), tris + a, b - a)
                         : b - a >= 2            ? topology::open_fan_certainly_embedded(g.positions.data(), tris + a, b - a)
                                                 : false;
        std::fill(group + a, group + b, fan ? next_group : std::uint8_t{0});
        next_group = static_cast<std::uint8_t>(next_group + fan);
        grouped |= fan;
        whole &= fan;
      }
      // One certified fan holding every triangle leaves no pair to test: intersecting_pairs
      // would answer 0 without looking at a position.
      if (separated && whole && next_group == 2) return false;
    }
    // Pairs the tables prove apart for every edge position, where this volume's rounding keeps
    // their margin (static_apart_), are not tested.
    static_assert(kEdgeClamp * cases::kEdgeMarginInverse == 1.0, "the tables' apart pairs assume this clamp");
    const std::uint16_t* apart = static_apart_ ? tables_.apart(e) : nullptr;
    if (separated && topology::intersecting_pairs(g.positions.data(), tris, grouped ? group : nullptr, apart, e.count, 1) == 0)
      return false;
    const cases::CaseInfo& ci = tables_.info(c);
    unsigned faces = 0;
    for (int f = 0; f < 6; ++f)
      if ((ci.ambiguous >> f) & 1u) faces |= static_cast<unsigned>(topology::face_joins_black(s, f)) << f;
    const unsigned interior = ci.needs_interior ? topology::interior_connections(s) : 0u;
    const cases::Analysis& a = cached_analysis(c, faces, interior);
    for (unsigned bits = kCrossed[c]; bits; bits &= bits - 1) {
      const auto edge = static_cast<std::size_t>(std::countr_zero(bits));
      const EdgeSlot& slot = kSlots[edge];
      g.edge_local[edge] = {double(slot.dx), double(slot.dy), double(slot.dz)};
      g.edge_local[edge][static_cast<std::size_t>(slot.axis)] += edge_u[edge];
    }
    g.world = [&](const std::array<double, 3>& p) {
      return world(static_cast<double>(i) + p[0], static_cast<double>(j) + p[1], static_cast<double>(k) + p[2]);
    };
    topology::CellMesh m;
    if (!a.valid || !topology::embed_cell(a, g, m)) return false;
    custom.push_back(m);
    memo.resize(memo_mark);
    return true;
  }

  // Index-space gradient at a sample point (central differences, one-sided at the border).
  // Halving is a multiplication by 0.5 (exact, as the division by 2 it stands for).
  std::array<double, 3> gradient(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t idx = index(i, j, k);
    if ((i > 0) & (i + 1 < nx_) & (j > 0) & (j + 1 < ny_) & (k > 0) & (k + 1 < nz_)) return inner_gradient(data_ + idx);
    std::array<double, 3> g{};
    const std::int64_t n[3] = {nx_, ny_, nz_}, stride[3] = {sx_, sy_, sz_}, c[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      const bool lo = c[a] > 0, hi = c[a] + 1 < n[a];
      const double f1 = static_cast<double>(data_[hi ? idx + stride[a] : idx]);
      const double f0 = static_cast<double>(data_[lo ? idx - stride[a] : idx]);
      g[static_cast<std::size_t>(a)] = (hi && lo) ? (f1 - f0) * 0.5 : f1 - f0;
    }
    return g;
  }

  // The gradient at an interior point whose samples are at p. Inlined (as normal_from): a call
  // per vertex end cost as much as the arithmetic, the arrays passing through memory.
  [[gnu::always_inline]] std::array<double, 3> inner_gradient(const T* p) const {
    return {(static_cast<double>(p[sx_]) - static_cast<double>(p[-sx_])) * 0.5,
            (static_cast<double>(p[sy_]) - static_cast<double>(p[-sy_])) * 0.5,
            (static_cast<double>(p[sz_]) - static_cast<double>(p[-sz_])) * 0.5};
  }

  // Unit normal from an index-space gradient: the gradient is a covector, so its frame
  // components are divided (not multiplied) by the spacing and turned by the inverse transpose
  // of the direction matrix. Points toward decreasing values (black -> white) unless flipped.
  [[gnu::always_inline]] Vec3f normal_from(const std::array<double, 3>& g) const {
    // FrameTransform::covector, inline; a division by a spacing of 1 is skipped (x / 1 is x).
    const Vec3d& sc = frame_.scale;
    const double v0 = unit_scale_ ? g[0] : g[0] / sc[0], v1 = unit_scale_ ? g[1] : g[1] / sc[1],
                 v2 = unit_scale_ ? g[2] : g[2] / sc[2];
    const auto& m = frame_.inverse;
    // The identity's row (1 * v0 + 0 * v1) + 0 * v2 as v0 + (0 * v1 + 0 * v2), the same bits:
    // for finite v the zero terms are signed zeros, and a sum of signed zeros and v0 is -0
    // only when all are -0 whichever way it is grouped; an infinite or NaN v makes both NaN.
    const Vec3d w = identity_inverse_ ? Vec3d{v0 + (0.0 * v1 + 0.0 * v2), v1 + (0.0 * v0 + 0.0 * v2),
                                              v2 + (0.0 * v0 + 0.0 * v1)}
                                      : Vec3d{m[0] * v0 + m[3] * v1 + m[6] * v2, m[1] * v0 + m[4] * v1 + m[7] * v2,
                                              m[2] * v0 + m[5] * v1 + m[8] * v2};
    const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    const double sign = opt_.flip ? 1.0 : -1.0;
    if (!(len > 0.0)) return {0.0f, 0.0f, 0.0f};
    return {static_cast<float>(sign * w[0] / len), static_cast<float>(sign * w[1] / len),
            static_cast<float>(sign * w[2] / len)};
  }

  Vec3f world(double x, double y, double z) const {
    if (axis_frame_)
      return {static_cast<float>(frame_.offset[0] + x * frame_.scale[0]),
              static_cast<float>(frame_.offset[1] + y * frame_.scale[1]),
              static_cast<float>(frame_.offset[2] + z * frame_.scale[2])};
    const Vec3d p = frame_.to_frame({x, y, z});
    return {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
  }

  // Edges cell (i, j, k) owns (see kOwnBase).
  unsigned owned_edges(std::int64_t i, std::int64_t j, std::int64_t k) const {
    unsigned owned = kOwnBase;
    const bool last_col = i + 2 == nx_, last_row = j + 2 == ny_, last_layer = k + 2 == nz_;
    if (last_col) owned |= edge_bit(5) | edge_bit(9);
    if (last_row) owned |= edge_bit(1) | edge_bit(10);
    if (last_col && last_row) owned |= edge_bit(11);
    if (last_layer) {
      owned |= edge_bit(2) | edge_bit(6);
      if (last_row) owned |= edge_bit(3);
      if (last_col) owned |= edge_bit(7);
    }
    return owned;
  }

  // write_edge_vertex<false> for the edges of a cell's corner 0 (`bits`, the cell away from the
  // upper faces) when plain_corner_ holds (no normals, no carriers, an axis-aligned frame): the
  // same arithmetic and bits, with the axis a template argument (the edge's coordinates in
  // registers instead of an indexed array), the corner's sample, its fixed coordinates and the
  // members read once per cell. Returns `next`.
  [[gnu::always_inline]] std::uint64_t write_plain_corner(std::int64_t i, std::int64_t j, std::int64_t k, unsigned bits,
                                                          const T* p, std::uint64_t next, std::uint32_t* out,
                                                          Mesh& mesh) const {
    const std::int64_t st[3] = {sx_, sy_, sz_};
    const std::uint64_t vout0 = vout0_;
    const double t = t_;
    Vec3f* const positions = mesh.positions.data();
    float* const values = opt_.values ? mesh.values.data() : nullptr;
    const double c[3] = {static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)};
    const double off[3] = {frame_.offset[0], frame_.offset[1], frame_.offset[2]};
    const double sc[3] = {frame_.scale[0], frame_.scale[1], frame_.scale[2]};
    // world()'s coordinates of the corner: an edge vertex differs from them on its own axis only.
    const Vec3f corner = {static_cast<float>(off[0] + c[0] * sc[0]), static_cast<float>(off[1] + c[1] * sc[1]),
                          static_cast<float>(off[2] + c[2] * sc[2])};
    const double f0 = static_cast<double>(p[0]);
    auto edge = [&]<int A>(std::integral_constant<int, A>) {
      if (!(bits & edge_bit(4 * A))) return;
      const auto id = static_cast<std::uint32_t>(next++);
      out[A] = id;
      const double f1 = static_cast<double>(p[st[A]]);
      const double s = std::clamp((t - f0) / (f1 - f0), kEdgeClamp, 1.0 - kEdgeClamp);
      const std::size_t at = id - vout0;
      Vec3f q = corner;
      q[A] = static_cast<float>(off[A] + (c[A] + s) * sc[A]);
      positions[at] = q;
      if (values) values[at] = static_cast<float>(f0 + s * (f1 - f0));
    };
    edge(std::integral_constant<int, 0>{});
    edge(std::integral_constant<int, 1>{});
    edge(std::integral_constant<int, 2>{});
    return next;
  }

  // Numbers the crossed edges owned by the crossed cells of layer k, from `base`, into point
  // layers k (`ids`) and k+1 (`ids_above`, used by the last cell layer only); writes the
  // vertices into `mesh` when given (the layer's owner), in extract_array_order's layout when
  // set_layout gave one (a separate instance, so extract()'s writer pays nothing for it).
  void number_layer(std::int64_t k, std::uint64_t base, LayerIds& ids, LayerIds& ids_above,
                    const std::vector<CellRecord>& records, Mesh* mesh) const {
    if (layout_)
      number_layer_as<true>(k, base, ids, ids_above, records, mesh);
    else
      number_layer_as<false>(k, base, ids, ids_above, records, mesh);
  }
  template <bool kArray>
  void number_layer_as(std::int64_t k, std::uint64_t base, LayerIds& ids, LayerIds& ids_above,
                       const std::vector<CellRecord>& records, Mesh* mesh) const {
    std::uint64_t next = base;
    const bool last_layer = k + 2 == nz_;
    std::uint32_t* const layer[2] = {ids.data(), ids_above.data()};
#if defined(__SSE2__)
    // The corner writer's values from the spreads of the crossed cells around each edge (four
    // of them, all crossed as the edge is): each cell's spread computed once, here, before its
    // own vertices and those of the cells after it in the layer take it, and kept in ids_above
    // for the next layer's numbering; the lower layer's, where this worker numbered it just
    // before (not at the first layer of a slab, whose edges along x and y take inner_value).
    float* cells = nullptr;
    const float* cells_below = nullptr;
    std::uint32_t filled = 0;  // cells[pos] holds cell pos's value for the pos of records below this
    CornerFrame frame{};
    if constexpr (kArray) {
      if (array_corner_ && mesh) {
        cells = ids_above.cells_for(k, ny_);
        cells_below = ids.cells_of(k - 1);
        frame = corner_frame(*mesh);
      }
    }
#endif
    RowCursor rows(nx_);
    // What the cells of one row share, taken when the walk enters the row: the samples at its
    // first cell, whether it lies on an upper face, whether its cells' corners can be interior.
    std::int64_t row = -1;
    const T* row_samples = nullptr;
    bool row_border = false, row_inner = false;
    const std::int64_t sx = sx_;
    for (const CellRecord& r : records) {
      const std::int64_t i = rows.column(r.pos), j = rows.row();
      if (j != row) {
        row = j;
        row_samples = data_ + index(0, j, k);
        row_border = last_layer | (j + 2 == ny_);
        row_inner = (j > 0) & (k > 0);
      }
      const T* p = row_samples + i * sx;
#if defined(__SSE2__)
      if constexpr (kArray) {
        // Up to four cells of the row at once (records come in cell order: those not crossed
        // get values no edge reads).
        if (cells && r.pos >= filled)
          filled = r.pos + static_cast<std::uint32_t>(layout_->cell_values(p, nx_ - 1 - i, cells + r.pos));
      }
#endif
      const bool border = row_border | (i + 2 == nx_);
      unsigned bits = kCrossed[r.colouring()] & (border ? owned_edges(i, j, k) : kOwnBase);
      if (!bits) continue;
      const std::int64_t slot0 = 3 * static_cast<std::int64_t>(r.pos);  // ids.slot(i, j)
      if (!border && mesh) {
        // Away from the upper faces a cell owns the three edges of its corner 0: their vertices
        // share that sample and its gradient, and their far ends are interior points whenever
        // the corner is.
        const bool inner = (i > 0) & row_inner;
#if defined(__SSE2__)
        if constexpr (kArray) {
          if (array_corner_) {
            const bool known = inner && cells;
            next = write_array_corner(i, j, k, bits, p, inner, next, layer[0] + slot0, known ? cells + r.pos : nullptr,
                                      known && cells_below ? cells_below + r.pos : nullptr, frame);
            continue;
          }
        }
#endif
        if constexpr (!kArray) {
          if (plain_corner_) {
            next = write_plain_corner(i, j, k, bits, p, next, layer[0] + slot0, *mesh);
            continue;
          }
        }
        std::array<double, 3> g0{};
        if (opt_.normals) g0 = inner ? inner_gradient(p) : gradient(i, j, k);
        std::uint32_t* out = layer[0] + slot0;
        for (int a = 0; a < 3; ++a) {
          if (!(bits & edge_bit(4 * a))) continue;
          const auto id = static_cast<std::uint32_t>(next++);
          out[a] = id;
          write_edge_vertex<kArray>(i, j, k, a, p, &g0, inner, id, *mesh);
        }
        continue;
      }
      while (bits) {
        const auto e = static_cast<std::size_t>(std::countr_zero(bits));
        bits &= bits - 1;
        const EdgeSlot& slot = kSlots[e];
        const auto id = static_cast<std::uint32_t>(next++);
        layer[slot.dz][slot0 + id_offset_[e]] = id;
        if (mesh) write_edge_vertex<kArray>(i + slot.dx, j + slot.dy, k + slot.dz, slot.axis, id, *mesh);
      }
    }
  }

  // local[e] = the id of cell edge e, from the cell's four rows of slots (dz, dy).
  template <std::size_t... E>
  static void gather_ids(std::uint32_t* local, const std::uint32_t* const rows[4], std::index_sequence<E...>) {
    ((local[E] = rows[2 * kSlots[E].dz + kSlots[E].dy][3 * kSlots[E].dx + kSlots[E].axis]), ...);
  }

  // The row and column of each record's cell, without a division: records come in cell order,
  // so the row only ever moves forward.
  class RowCursor {
   public:
    explicit RowCursor(std::int64_t nx) : nx_(nx) {}
    std::int64_t column(std::uint32_t pos) {
      while (pos - start_ >= nx_) {
        start_ += nx_;
        ++row_;
      }
      return pos - start_;
    }
    std::int64_t row() const { return row_; }

   private:
    std::int64_t nx_, row_ = 0, start_ = 0;  // start_ = nx_ * row_
  };

  // Parameter along the grid edge leaving point (i, j, k) along axis a, clamped.
  double edge_parameter(std::int64_t i, std::int64_t j, std::int64_t k, int a) const {
    const std::int64_t stride[3] = {sx_, sy_, sz_};
    const std::int64_t idx = index(i, j, k);
    const double f0 = static_cast<double>(data_[idx]), f1 = static_cast<double>(data_[idx + stride[a]]);
    return std::clamp((t_ - f0) / (f1 - f0), kEdgeClamp, 1.0 - kEdgeClamp);
  }

  template <bool kArray>
  void write_edge_vertex(std::int64_t i, std::int64_t j, std::int64_t k, int a, std::uint32_t id, Mesh& mesh) const {
    write_edge_vertex<kArray>(i, j, k, a, data_ + index(i, j, k), nullptr, false, id, mesh);
  }
  // The same with the samples of (i, j, k) at p, and, for normals, the gradient there when the
  // caller has it (g0) and whether the edge's far end is an interior point (far_inner). The
  // arithmetic of the parameter is edge_parameter's, so reembed sees these positions.
  // Inlined: nine arguments, four on the stack, and the saved registers cost a fifth of its
  // arithmetic per vertex. kArray: extract_array_order's layout (layout_), whose values take
  // the unchecked common path when far_inner (the cell is away from the upper faces and p from
  // the lower ones, so the nine columns around any of p's edges lie inside the grid).
  template <bool kArray>
  [[gnu::always_inline]] void write_edge_vertex(std::int64_t i, std::int64_t j, std::int64_t k, int a, const T* p,
                                                const std::array<double, 3>* g0, bool far_inner, std::uint32_t id,
                                                Mesh& mesh) const {
    const std::int64_t step = stride_[a];
    const double f0 = static_cast<double>(p[0]), f1 = static_cast<double>(p[step]);
    const double s = std::clamp((t_ - f0) / (f1 - f0), kEdgeClamp, 1.0 - kEdgeClamp);
    double q[3] = {static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)};
    q[a] += s;
    const std::size_t at = id - vout0_;
    const Vec3f position = world(q[0], q[1], q[2]);
    if (carriers_) carriers_->vertex[id] = static_cast<std::uint64_t>(3 * linear(i, j, k) + a);
    if constexpr (kArray) {
      // Normals are on (extract_array_order asks for them).
      mesh.positions[at] = layout_->position(position);
      const auto h0 = g0 ? *g0 : gradient(i, j, k);
      const auto h1 = far_inner ? inner_gradient(p + step) : gradient(i + (a == 0), j + (a == 1), k + (a == 2));
      mesh.normals[at] = layout_->normal(
          normal_from({h0[0] + s * (h1[0] - h0[0]), h0[1] + s * (h1[1] - h0[1]), h0[2] + s * (h1[2] - h0[2])}));
      mesh.values[at] = far_inner ? layout_->inner_value(p, a)
                                  : layout_->edge_value(*spreads_, p, array_values::Place{{i, j, k}, a});
    } else {
      mesh.positions[at] = position;
      if (opt_.normals) {
        const auto h0 = g0 ? *g0 : gradient(i, j, k);
        const auto h1 = far_inner ? inner_gradient(p + step) : gradient(i + (a == 0), j + (a == 1), k + (a == 2));
        mesh.normals[at] =
            normal_from({h0[0] + s * (h1[0] - h0[0]), h0[1] + s * (h1[1] - h0[1]), h0[2] + s * (h1[2] - h0[2])});
      }
      if (opt_.values) mesh.values[at] = static_cast<float>(f0 + s * (f1 - f0));
    }
  }

#if defined(__SSE2__)
  // What write_array_corner reads for every cell, taken once per layer by number_layer_as: in a
  // local, the compiler keeps these in registers or reloads them from the stack, where read
  // through the kernel and the mesh they were reloaded and spilled again for every cell.
  struct CornerFrame {
    std::int64_t st[3];  // sx_, sy_, sz_
    std::int64_t nx;
    std::uint64_t vout0;
    Vec3f* positions;
    Vec3f* normals;
    float* values;
    double t;
    float scale;
    bool scaled;
  };
  CornerFrame corner_frame(Mesh& mesh) const {
    return {{sx_, sy_, sz_}, nx_, vout0_, mesh.positions.data(), mesh.normals.data(), mesh.values.data(), t_,
            layout_->scale, layout_->scaled};
  }

  // write_edge_vertex<true> for the edges of a cell's corner 0 (`bits`, the cell away from the
  // upper faces), when array_corner_ holds; the same bits, with fewer instructions per vertex:
  // the corner's gradient and its place computed once for its up to three edges, the axis a
  // template argument (the stencils and strides constants), the strides in registers (a store
  // through the mesh's arrays could otherwise alias the members they are read from), and the
  // normal in packed doubles in the layout's (k, j, i) columns (array_normal). `cell`, when
  // given (inner only), is the cell's Layout::cell_value in number_layer_as's row of this layer,
  // `cell_below` the one of the cell below it: the values are then the largest of the four
  // cells' around each edge, the bits of inner_value. Returns `next`.
  [[gnu::always_inline]] std::uint64_t write_array_corner(std::int64_t i, std::int64_t j, std::int64_t k, unsigned bits,
                                                          const T* p, bool inner, std::uint64_t next, std::uint32_t* out,
                                                          const float* cell, const float* cell_below,
                                                          const CornerFrame& f) const {
    const std::int64_t* const st = f.st;
    const std::int64_t nx = f.nx;
    const std::uint64_t vout0 = f.vout0;
    Vec3f* const positions = f.positions;
    Vec3f* const normals = f.normals;
    float* const values = f.values;
    __m128d g0zy, g0x;
    if (inner) {
      inner_gradient_zy(p, st, g0zy, g0x);
    } else {
      const auto g = gradient(i, j, k);
      g0zy = _mm_setr_pd(g[2], g[1]);
      g0x = _mm_set_sd(g[0]);
    }
    const std::int64_t c[3] = {i, j, k};
    const float scale = f.scale;
    const bool scaled = f.scaled;
    float corner[3];
    for (int a = 0; a < 3; ++a) {
      corner[a] = static_cast<float>(static_cast<double>(c[a]));
      if (scaled) corner[a] *= scale;
    }
    auto edge = [&]<int A>(std::integral_constant<int, A>) {
      if (!(bits & edge_bit(4 * A))) return;
      const auto id = static_cast<std::uint32_t>(next++);
      out[A] = id;
      const std::int64_t step = st[A];
      const double f0 = static_cast<double>(p[0]), f1 = static_cast<double>(p[step]);
      const double s = std::clamp((f.t - f0) / (f1 - f0), kEdgeClamp, 1.0 - kEdgeClamp);
      const std::size_t at = id - vout0;
      // world(): the index coordinates, with s added along the edge; then Layout::position.
      float q[3] = {corner[0], corner[1], corner[2]};
      q[A] = static_cast<float>(static_cast<double>(c[A]) + s);
      if (scaled) q[A] *= scale;
      positions[at] = {q[2], q[1], q[0]};
      __m128d g1zy, g1x;
      if (inner) {
        inner_gradient_zy(p + step, st, g1zy, g1x);
      } else {
        const auto g = gradient(i + (A == 0), j + (A == 1), k + (A == 2));
        g1zy = _mm_setr_pd(g[2], g[1]);
        g1x = _mm_set_sd(g[0]);
      }
      array_normal(g0zy, g0x, g1zy, g1x, s, normals[at]);
      // The cells around the edge: (i, j - 1..j, k - 1..k) along x, (i - 1..i, j, k - 1..k)
      // along y, (i - 1..i, j - 1..j, k) along z.
      using array_values::upper;
      if (A == 2 && cell)
        values[at] = upper(upper(cell[0], cell[-1]), upper(cell[-nx], cell[-nx - 1]));
      else if (A < 2 && cell_below) {
        const std::int64_t d = A == 0 ? nx : 1;
        values[at] = upper(upper(cell[0], cell[-d]), upper(cell_below[0], cell_below[-d]));
      } else {
        values[at] = inner ? layout_->inner_value(p, A) : layout_->edge_value(*spreads_, p, array_values::Place{{i, j, k}, A});
      }
    };
    edge(std::integral_constant<int, 0>{});
    edge(std::integral_constant<int, 1>{});
    edge(std::integral_constant<int, 2>{});
    return next;
  }

  // inner_gradient's components, z and y packed (the layout's first two columns), x alone: the
  // same differences and halvings, lane by lane.
  [[gnu::always_inline]] static void inner_gradient_zy(const T* p, const std::int64_t* st, __m128d& zy, __m128d& x) {
    const __m128d half = _mm_set1_pd(0.5);
    zy = _mm_mul_pd(_mm_sub_pd(_mm_setr_pd(static_cast<double>(p[st[2]]), static_cast<double>(p[st[1]])),
                               _mm_setr_pd(static_cast<double>(p[-st[2]]), static_cast<double>(p[-st[1]]))),
                    half);
    x = _mm_set_sd((static_cast<double>(p[st[0]]) - static_cast<double>(p[-st[0]])) * 0.5);
  }

  // Layout::normal(normal_from(h0 + s (h1 - h0))) with unit spacing and the identity matrix,
  // the z and y components in one register: each lane does the scalar form's operations in
  // its order (the zero terms of the identity's rows included, the squares summed x, y, z),
  // the flip's sign multiplies before the division, and 'ascent's negation flips the float's
  // sign bit as Layout::normal's minus does, so the bits are the scalar form's.
  [[gnu::always_inline]] void array_normal(__m128d h0zy, __m128d h0x, __m128d h1zy, __m128d h1x, double s,
                                           Vec3f& out) const {
    const __m128d sv = _mm_set1_pd(s);
    const __m128d gzy = _mm_add_pd(h0zy, _mm_mul_pd(sv, _mm_sub_pd(h1zy, h0zy)));
    const __m128d gx = _mm_add_sd(h0x, _mm_mul_sd(sv, _mm_sub_sd(h1x, h0x)));
    const __m128d zero = _mm_setzero_pd();
    const __m128d zzy = _mm_mul_pd(zero, gzy);                      // (0 gz, 0 gy)
    const __m128d zx = _mm_mul_sd(zero, gx);                        // (0 gx, -)
    const __m128d zyz = _mm_shuffle_pd(zzy, zzy, 1);                // (0 gy, 0 gz)
    // w_z = gz + (0 gx + 0 gy), w_y = gy + (0 gx + 0 gz), w_x = gx + (0 gy + 0 gz).
    const __m128d wzy = _mm_add_pd(gzy, _mm_add_pd(_mm_unpacklo_pd(zx, zx), zyz));
    const __m128d wx = _mm_add_sd(gx, _mm_add_sd(zyz, _mm_unpackhi_pd(zyz, zyz)));
    const __m128d sq = _mm_mul_pd(wzy, wzy);
    const double x = _mm_cvtsd_f64(wx);
    const double len = std::sqrt((x * x + _mm_cvtsd_f64(_mm_unpackhi_pd(sq, sq))) + _mm_cvtsd_f64(sq));
    __m128 n;  // (z, y, x, -)
    if (!(len > 0.0)) {
      n = _mm_setzero_ps();
    } else {
      const __m128d sign = _mm_set1_pd(normal_sign_), lv = _mm_set1_pd(len);
      const __m128 nzy = _mm_cvtpd_ps(_mm_div_pd(_mm_mul_pd(sign, wzy), lv));
      const __m128 nx = _mm_cvtsd_ss(_mm_setzero_ps(), _mm_div_sd(_mm_mul_sd(sign, wx), lv));
      n = _mm_movelh_ps(nzy, nx);
    }
    if (normal_negate_) n = _mm_xor_ps(n, _mm_set1_ps(-0.0f));
    _mm_storel_pi(reinterpret_cast<__m64*>(out.data()), n);
    out[2] = _mm_cvtss_f32(_mm_movehl_ps(n, n));
  }
#endif

  // An interior vertex (the centre of a large disc, or a ring vertex of a tube): the centroid
  // of the edge vertices in its mask, moved onto the isosurface by Newton steps along the
  // gradient (at most six; stopped once the value is within rounding of t), and kept inside
  // the cell. The trilinear function is evaluated in the monomial form of docs/algorithms.md.
  void write_interior(std::int64_t i, std::int64_t j, std::int64_t k, const double* s, std::uint16_t edges,
                      std::uint32_t id, Mesh& mesh) const {
    double p[3];
    if (!take_interior(i, j, k, edges, p)) interior_point(s, edges, p);
    write_interior_at(i, j, k, s, p, id, mesh);
  }

  // The next interior vertex the counting pass kept for layer k, when it is this one (cell and
  // edge mask): interior_point's result for it, computed from the same values.
  bool take_interior(std::int64_t i, std::int64_t j, std::int64_t k, std::uint16_t edges, double* p) const {
    const auto layer = static_cast<std::size_t>(k);
    const std::vector<InteriorMemo>& memo = interior_memo_[layer];
    std::size_t& next = interior_memo_next_[layer];
    if (next == memo.size()) return false;
    const InteriorMemo& m = memo[next];
    if (m.pos != static_cast<std::uint32_t>(i + nx_ * j) || m.edges != edges) return false;
    std::copy(m.p, m.p + 3, p);
    ++next;
    return true;
  }

  // Where write_interior puts the interior vertex of `edges`, in cell coordinates.
  static void interior_point(const double* s, std::uint16_t edges, double* p) {
    p[0] = p[1] = p[2] = 0;
    int n = 0;
    for (unsigned bits = edges; bits; bits &= bits - 1) {
      const EdgeSlot& e = kSlots[static_cast<std::size_t>(std::countr_zero(bits))];
      const int c0 = e.dx + 2 * e.dy + 4 * e.dz, c1 = c0 + (1 << e.axis);
      const double u = std::clamp(-s[c0] / (s[c1] - s[c0]), kEdgeClamp, 1.0 - kEdgeClamp);
      p[0] += e.dx + (e.axis == 0 ? u : 0.0);
      p[1] += e.dy + (e.axis == 1 ? u : 0.0);
      p[2] += e.dz + (e.axis == 2 ? u : 0.0);
      ++n;
    }
    for (int a = 0; a < 3; ++a) p[a] /= n;
    topology::newton_to_surface(topology::Trilinear(s), s, kEdgeClamp, 6, p);
  }

  // Writes an interior vertex at cell point p (its normal and value from the interpolant).
  void write_interior_at(std::int64_t i, std::int64_t j, std::int64_t k, const double* s, const double* p,
                         std::uint32_t id, Mesh& mesh) const {
    const std::size_t at = id - vout0_;
    const Vec3f position =
        world(static_cast<double>(i) + p[0], static_cast<double>(j) + p[1], static_cast<double>(k) + p[2]);
    mesh.positions[at] = layout_ ? layout_->position(position) : position;
    if (carriers_) carriers_->vertex[id] = Carriers::kInteriorBit | static_cast<std::uint64_t>(linear(i, j, k));
    if (opt_.normals || opt_.values) {
      double g[3];
      const double f = topology::Trilinear(s).value_and_gradient(p, g);
      if (opt_.normals) {
        const Vec3f n = normal_from({g[0], g[1], g[2]});
        mesh.normals[at] = layout_ ? layout_->normal(n) : n;
      }
      if (opt_.values && !layout_) mesh.values[at] = static_cast<float>(f + t_);
    }
    // scikit-image's value: the spread of the one cell that holds the vertex.
    if (layout_) mesh.values[at] = spreads_->value(array_values::Place{{i, j, k}, -1});
  }

  // fill_cells' common cells from `at` on (table entries without interior vertices, no
  // carriers): their triangles, each corner's id read from the layers at `lower_at` (the lower
  // layer's ids, as an address) plus corner_bytes[edge] from the cell's slot. Stops at the first
  // other cell; returns it (or `end`), `next_tri` moved past the triangles written.
  template <bool kReverse>
  [[gnu::always_inline]] const CellRecord* common_cells(const CellRecord* at, const CellRecord* end, std::intptr_t lower_at,
                                                        const std::intptr_t* corner_bytes, Mesh& mesh,
                                                        std::uint64_t& next_tri) const {
    const Tables& tables = tables_;
    Triangle* const triangles = mesh.triangles.data();
    const std::uint64_t first = next_tri - tout0_;
    std::uint64_t tri = first;
    for (; at != end; ++at) {
      const CellRecord r = *at;
      if (r.custom()) break;
      const Entry& e = tables.entry_at(r.entry());
      if (e.interior_count) break;
      const std::intptr_t cell = lower_at + static_cast<std::intptr_t>(3 * sizeof(std::uint32_t) * r.pos);
      const auto id = [&](std::uint8_t c) { return *reinterpret_cast<const std::uint32_t*>(cell + corner_bytes[c]); };
      const std::uint8_t* t = tables.triangles(e);
      std::uint32_t* out = triangles[tri].data();
      const unsigned count = e.count;
      for (unsigned n = 0; n < count; ++n, t += 3, out += 3) {
        out[0] = id(t[0]);
        out[1] = id(t[kReverse ? 2 : 1]);
        out[2] = id(t[kReverse ? 1 : 2]);
      }
      tri += count;
    }
    next_tri += tri - first;
    return at;
  }

  void fill_cells(std::int64_t k, const LayerIds& lower, const LayerIds& upper, const std::vector<CellRecord>& records,
                  std::uint64_t interior_base, std::uint64_t tri_base, Mesh& mesh) const {
    std::uint64_t next_interior = interior_base, next_tri = tri_base;
    const std::uint32_t* const layer[2] = {lower.data(), upper.data()};
    const std::int64_t row_slots = lower.slot(0, 1);
    // The common cell (a table entry without interior vertices, no carriers) reads each
    // triangle corner's id straight from the layers: corner_bytes[e] is where edge e's id lies
    // from the cell's slot in the lower layer (slot(i, j) = 3 * pos), in bytes, the upper
    // layer's ids reached through the distance between the two arrays. No row or column, no
    // gathering of the twelve ids: one load per corner after its edge number's.
    std::intptr_t corner_bytes[12];
    const auto lower_at = reinterpret_cast<std::intptr_t>(layer[0]);
    const std::intptr_t upper_from_lower = reinterpret_cast<std::intptr_t>(layer[1]) - lower_at;
    for (std::size_t e = 0; e < 12; ++e)
      corner_bytes[e] = (kSlots[e].dz ? upper_from_lower : 0) +
                        static_cast<std::intptr_t>(sizeof(std::uint32_t)) * static_cast<std::intptr_t>(id_offset_[e]);
    const bool direct = !carriers_;
    RowCursor rows(nx_);
    const CellRecord* const end = records.data() + records.size();
    for (const CellRecord* at = records.data(); at != end; ++at) {
      if (direct) {
        at = reverse_ ? common_cells<true>(at, end, lower_at, corner_bytes, mesh, next_tri)
                      : common_cells<false>(at, end, lower_at, corner_bytes, mesh, next_tri);
        if (at == end) break;
      }
      const CellRecord& r = *at;
      const std::int64_t i = rows.column(r.pos), j = rows.row();
      std::uint32_t local[cases::kInterior + cases::kMaxInterior];
      // All twelve edges' ids, crossed or not, without a branch (an uncrossed edge's slot holds
      // a stale id that no triangle of the cell uses).
      const std::int64_t slot0 = lower.slot(i, j);
      const std::uint32_t* const rows_of_cell[4] = {layer[0] + slot0, layer[0] + slot0 + row_slots, layer[1] + slot0,
                                                    layer[1] + slot0 + row_slots};
      gather_ids(local, rows_of_cell, std::make_index_sequence<12>{});
      if (r.custom()) {
        const topology::CellMesh& m = custom_[static_cast<std::size_t>(k)][r.custom_index()];
        double s[8];
        load(i, j, k, s);
        for (unsigned n = 0; n < m.interior_count; ++n) {
          local[cases::kInterior + n] = static_cast<std::uint32_t>(next_interior++);
          write_interior_at(i, j, k, s, m.interior[n].data(), local[cases::kInterior + n], mesh);
        }
        Triangle* out = mesh.triangles.data() + (next_tri - tout0_);
        for (unsigned n = 0; n < m.count; ++n) {
          const auto& t = m.tris[n];
          out[n] = reverse_ ? Triangle{local[t[0]], local[t[2]], local[t[1]]} : Triangle{local[t[0]], local[t[1]], local[t[2]]};
        }
        if (carriers_) std::fill_n(carriers_->triangle_cell.data() + next_tri, m.count, static_cast<std::uint64_t>(linear(i, j, k)));
        next_tri += m.count;
        continue;
      }
      const Entry& e = tables_.entry_at(r.entry());
      if (e.interior_count) {
        double s[8];
        load(i, j, k, s);
        const std::uint16_t* masks = tables_.interior(e);
        for (unsigned n = 0; n < e.interior_count; ++n) {
          local[cases::kInterior + n] = static_cast<std::uint32_t>(next_interior++);
          write_interior(i, j, k, s, masks[n], local[cases::kInterior + n], mesh);
        }
      }
      const std::uint8_t* t = tables_.triangles(e);
      Triangle* out = mesh.triangles.data() + (next_tri - tout0_);
      if (reverse_)
        for (unsigned n = 0; n < e.count; ++n, t += 3) out[n] = {local[t[0]], local[t[2]], local[t[1]]};
      else
        for (unsigned n = 0; n < e.count; ++n, t += 3) out[n] = {local[t[0]], local[t[1]], local[t[2]]};
      if (carriers_) std::fill_n(carriers_->triangle_cell.data() + next_tri, e.count, static_cast<std::uint64_t>(linear(i, j, k)));
      next_tri += e.count;
    }
  }

  const T* data_;
  std::int64_t nx_, ny_, nz_;
  std::int64_t sx_, sy_, sz_;  // element strides of the view
  double t_;
  BlackTest<T> black_;
#if defined(__SSE2__)
  BlackBits<T> black_bits_;  // black_ on sixteen contiguous samples at a time
#endif
  FrameTransform frame_;
  // Reversed vertex order: --flip, or a mirroring direction matrix (det < 0), under which the
  // index-space winding would otherwise face the other way in the frame.
  bool reverse_;
  const ExtractOptions& opt_;
  const accel::CellRows& rows_;
  const Tables& tables_;
  std::int64_t corner_offset_[8];
  // Per cell edge, its vertex id's place in a LayerIds relative to the cell's own slot.
  std::int64_t id_offset_[12];
  // What the counting pass adds for a cell of each colouring (see Colouring).
  std::array<Colouring, 256> colourings_{};
  // The frame has no rotation (index and axis-aligned frames, identity direction matrices):
  // world() is then offset + scale * index, the same bits as the full product: its zero terms
  // add a signed zero to x * scale, which changes nothing unless x * scale is -0, and cell
  // coordinates are never -0 (see the constructor for the other condition).
  bool axis_frame_ = false;
  bool unit_scale_ = false;  // spacing 1 on every axis (normal_from skips dividing by it)
  bool identity_inverse_ = false;  // frame_.inverse is the identity (normal_from skips the product)
  bool plain_corner_ = false;  // write_plain_corner writes the corners of number_layer_as<false>
  std::int64_t stride_[3];   // sx_, sy_, sz_ by axis
  // Per cell layer, the triangles of the cells whose table triangles cross (written by the
  // one task that counts the layer, read by the fill pass).
  mutable std::vector<std::vector<topology::CellMesh>> custom_;
  // Per cell layer, the interior vertices reembed placed for cells that keep their table
  // entry, in record order (written by the task that counts the layer), and how many of them
  // the task that fills it has taken (write_interior).
  mutable std::vector<std::vector<InteriorMemo>> interior_memo_;
  mutable std::vector<std::size_t> interior_memo_next_;
  Carriers* carriers_;  // nullptr unless a later pass moves vertices
  const array_values::Layout* layout_ = nullptr;  // set_layout
  bool array_corner_ = false;  // set_layout: write_array_corner writes layout_'s corners
  bool normal_negate_ = false;  // layout_->negate
  double normal_sign_ = -1.0;   // normal_from's sign
  std::optional<array_values::Spreads<T>> spreads_;  // with layout_: scikit-image's values
  std::int64_t z0_ = 0;           // point layer at data_ (run_slabs; 0 in memory)
  std::uint64_t vout0_ = 0, tout0_ = 0;  // first vertex and triangle the mesh arrays hold
  // reembed may skip the pairs the tables prove apart (cases::Tables::apart): world() is
  // offset + x * scale rounded to float, and that rounding keeps their index-space margin
  // (topology::apart_margin_holds). Frames with a rotation are always tested.
  bool static_apart_ = [this] {
    constexpr std::array<double, 9> identity{1, 0, 0, 0, 1, 0, 0, 0, 1};
    const std::int64_t extent[3] = {nx_, ny_, nz_};
    return frame_.rotation == identity && topology::apart_margin_holds(frame_.offset.data(), frame_.scale.data(), extent);
  }();
};

}  // namespace

// ---- Working memory kept between runs -----------------------------------------------------

// Everything run() allocates besides the mesh. Kept in a WorkspacePool between runs: the
// records of a layer keep their capacity, so a warm run neither allocates them nor takes the
// page faults of fresh memory, which glibc would otherwise return to the system on every
// free once the blocks pass its mmap threshold (measured: a third of a warm 160³ run).
struct Workspace {
  std::vector<LayerCounts> counts;
  std::vector<std::vector<CellRecord>> records;
  std::vector<std::uint64_t> vbase, tbase;
  std::vector<WorkerScratch> scratch;  // by arena slot (tbb::this_task_arena::current_thread_index)
  std::int64_t nx = 0, ny = 0;         // of the latest run
  std::uint64_t kept = 0;              // bytes() when it went idle (the pools' accounting)

  // Sized for a run over a volume of nx x ny x (layers + 1) samples on `workers` threads.
  // Every count, prefix and record is rewritten by the run.
  void prepare(std::int64_t layers, int workers, std::int64_t x, std::int64_t y) {
    const auto n = static_cast<std::size_t>(layers);
    counts.assign(n, LayerCounts{});
    records.resize(n);
    vbase.assign(n + 1, 0);
    tbase.assign(n + 1, 0);
    scratch.resize(static_cast<std::size_t>(workers));
    nx = x;
    ny = y;
  }
  // What is kept follows the latest run: prepare() already freed the records of layers and
  // the scratch of workers it did not have (a larger volume's, more threads'); here a layer's
  // records or a worker's scratch more than twice the size that run needed (a denser or wider
  // volume's) are given back too. A steady workload keeps everything.
  void trim() {
    for (auto& r : records)
      if (r.capacity() > 2 * r.size() + 64) r.shrink_to_fit();
    const std::uint64_t enough = 2 * WorkerScratch::bytes_for(nx, ny);
    for (auto& w : scratch)
      if (w.bytes() > enough) w = WorkerScratch{};
  }
  std::uint64_t bytes() const {
    std::uint64_t b = sizeof(Workspace) + counts.capacity() * sizeof(LayerCounts) +
                      records.capacity() * sizeof(std::vector<CellRecord>) +
                      (vbase.capacity() + tbase.capacity()) * sizeof(std::uint64_t) +
                      scratch.capacity() * sizeof(WorkerScratch);
    for (const auto& r : records) b += r.capacity() * sizeof(CellRecord);
    for (const auto& w : scratch) b += w.bytes();
    return b;
  }
};

namespace {

// Every pool of the process, for release_working_memory(), and what they keep idle together.
struct PoolRegistry {
  std::mutex mutex;
  std::vector<WorkspacePool*> pools;
  std::atomic<std::uint64_t> idle{0};
  std::atomic<std::uint64_t> limit{kDefaultWorkingMemoryLimit};
};
// Never destroyed, as shared_workspaces() (a pool may be released after static destructors).
PoolRegistry& registry() {
  static PoolRegistry* r = new PoolRegistry;
  return *r;
}

// Adds `bytes` to the registry's idle total if the total stays under the limit.
bool reserve_idle(std::uint64_t bytes) {
  PoolRegistry& r = registry();
  const std::uint64_t limit = r.limit.load(std::memory_order_relaxed);
  std::uint64_t idle = r.idle.load(std::memory_order_relaxed);
  do {
    if (bytes > limit || idle > limit - bytes) return false;
  } while (!r.idle.compare_exchange_weak(idle, idle + bytes, std::memory_order_relaxed));
  return true;
}

// The workspace of one run, given back to its pool when the run returns, freed when it throws
// (after std::bad_alloc especially, the memory is better returned).
class WorkspaceLease {
 public:
  explicit WorkspaceLease(WorkspacePool& pool) : pool_(pool), ws_(pool.take()), exceptions_(std::uncaught_exceptions()) {}
  ~WorkspaceLease() {
    if (std::uncaught_exceptions() == exceptions_) pool_.give_back(std::move(ws_));
  }
  WorkspaceLease(const WorkspaceLease&) = delete;
  WorkspaceLease& operator=(const WorkspaceLease&) = delete;
  Workspace& operator*() const noexcept { return *ws_; }

 private:
  WorkspacePool& pool_;
  std::unique_ptr<Workspace> ws_;
  int exceptions_;
};

// The calling worker's scratch (inside arena.execute: slots 0 .. workers - 1).
WorkerScratch& local_scratch(Workspace& ws) {
  return ws.scratch[static_cast<std::size_t>(tbb::this_task_arena::current_thread_index())];
}

}  // namespace

WorkspacePool::WorkspacePool() {
  PoolRegistry& r = registry();
  std::lock_guard lock(r.mutex);
  r.pools.push_back(this);
}

WorkspacePool::~WorkspacePool() {
  {
    PoolRegistry& r = registry();
    std::lock_guard lock(r.mutex);
    r.pools.erase(std::find(r.pools.begin(), r.pools.end(), this));
  }
  release();
}

std::unique_ptr<Workspace> WorkspacePool::take() {
  {
    std::lock_guard lock(mutex_);
    if (!idle_.empty()) {
      std::unique_ptr<Workspace> w = std::move(idle_.back());
      idle_.pop_back();
      idle_bytes_ -= w->kept;
      registry().idle.fetch_sub(w->kept, std::memory_order_relaxed);
      return w;
    }
  }
  return std::make_unique<Workspace>();
}

void WorkspacePool::give_back(std::unique_ptr<Workspace> w) noexcept {
  try {
    w->trim();
  } catch (...) {  // std::bad_alloc (shrinking copies): not kept
    return;
  }
  std::vector<std::unique_ptr<Workspace>> evicted;  // freed after the lock is dropped
  const std::uint64_t bytes = w->bytes();
  {
    std::lock_guard lock(mutex_);
    bool kept = reserve_idle(bytes);
    while (!kept && !idle_.empty()) {
      // push_back cannot throw: `evicted` never outgrows idle_, whose capacity it reserves.
      if (evicted.capacity() < idle_.size()) {
        try {
          evicted.reserve(idle_.size());
        } catch (...) {
          break;
        }
      }
      std::unique_ptr<Workspace> old = std::move(idle_.front());
      idle_.erase(idle_.begin());
      idle_bytes_ -= old->kept;
      registry().idle.fetch_sub(old->kept, std::memory_order_relaxed);
      evicted.push_back(std::move(old));
      kept = reserve_idle(bytes);
    }
    if (kept) {
      try {
        w->kept = bytes;
        idle_.push_back(std::move(w));
        idle_bytes_ += bytes;
      } catch (...) {  // std::bad_alloc: the workspace is freed instead
        registry().idle.fetch_sub(bytes, std::memory_order_relaxed);
      }
    }
  }
}

std::uint64_t WorkspacePool::release() noexcept {
  std::vector<std::unique_ptr<Workspace>> freed;
  std::uint64_t bytes = 0;
  {
    std::lock_guard lock(mutex_);
    freed.swap(idle_);
    bytes = idle_bytes_;
    idle_bytes_ = 0;
    registry().idle.fetch_sub(bytes, std::memory_order_relaxed);
  }
  return bytes;
}

std::uint64_t WorkspacePool::idle_bytes() const noexcept {
  std::lock_guard lock(mutex_);
  return idle_bytes_;
}

WorkspacePool& shared_workspaces() {
  static WorkspacePool* p = new WorkspacePool;
  return *p;
}

}  // namespace saddle::pipeline

namespace saddle {

std::uint64_t retained_working_memory() noexcept {
  return pipeline::registry().idle.load(std::memory_order_relaxed);
}

std::uint64_t working_memory_limit() noexcept {
  return pipeline::registry().limit.load(std::memory_order_relaxed);
}

void set_working_memory_limit(std::uint64_t bytes) noexcept {
  pipeline::registry().limit.store(bytes, std::memory_order_relaxed);
  if (retained_working_memory() > bytes) (void)release_working_memory();
}

std::uint64_t release_working_memory() noexcept {
  pipeline::PoolRegistry& r = pipeline::registry();
  std::lock_guard lock(r.mutex);
  std::uint64_t freed = 0;
  for (pipeline::WorkspacePool* p : r.pools) freed += p->release();
  return freed;
}

}  // namespace saddle

namespace saddle::pipeline {

namespace {
// TBB ends the process (std::terminate, exit 134) when it cannot create a worker thread, and
// under an address-space limit (ulimit -v) creating one fails once the space is used up: each
// worker takes a stack (4 MB) and, once it allocates, a malloc arena (64 MB of reserved space).
// So while such a limit is set, the workers are capped at what the space left can hold,
// probed by reserving it (a PROT_NONE mapping costs no memory). Fewer workers give the same
// mesh; running out of memory later is a std::bad_alloc, which becomes an Error.
int workers_that_fit(int workers) {
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return workers;
  constexpr std::size_t per_worker = std::size_t{68} << 20;
  while (workers > 1) {
    const std::size_t bytes = static_cast<std::size_t>(workers - 1) * per_worker;
    void* p = ::mmap(nullptr, bytes, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p != MAP_FAILED) {
      ::munmap(p, bytes);
      break;
    }
    workers /= 2;
  }
  return workers;
}
}  // namespace

int worker_count(int requested) {
  // More workers than hardware threads gain nothing; TBB would cap them anyway (and say so
  // on stderr). The mesh does not depend on the count.
  if (requested == 1) return 1;  // without asking TBB (its first question starts it)
  const int hw = tbb::info::default_concurrency();
  return workers_that_fit(requested > 0 ? std::min(requested, hw) : hw);
}

// Calls body(k0, k1) over [0, layers): TBB's partition, or exactly `slabs` contiguous slabs.
template <class Body>
void for_layer_ranges(std::int64_t layers, int slabs, const Body& body) {
  if (slabs <= 0) {
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, layers, 4),
                      [&](const tbb::blocked_range<std::int64_t>& r) { body(r.begin(), r.end()); });
    return;
  }
  tbb::parallel_for(
      tbb::blocked_range<int>(0, slabs, 1),
      [&](const tbb::blocked_range<int>& r) {
        for (int s = r.begin(); s < r.end(); ++s) {
          const std::int64_t k0 = layers * s / slabs, k1 = layers * (s + 1) / slabs;
          if (k0 < k1) body(k0, k1);
        }
      },
      tbb::simple_partitioner());
}

// The fill pass's ranges of cell layers on several workers (run() without a forced partition):
// boundaries 0 = b[0] < b[1] < ... < b[n] = layers. A range costs more than its layers (fill_slab
// numbers the layer above it a second time, and its first layer's edges lack the cell values of
// the layer below), so there are few of them, four per worker, each of about the same work by
// the counting pass's counts: a vertex costs about ten times a triangle or a crossed cell's walk.
// (TBB's partition, which the counting pass keeps, cuts gyroid-128's 127 layers into 32 ranges of
// 2 to 4 on 2 workers: 5.8% more instructions in all than on 1; 8 ranges cost 1.0%.) The mesh
// does not depend on the ranges.
std::vector<std::int64_t> fill_ranges(const std::vector<LayerCounts>& counts, int workers) {
  const auto layers = static_cast<std::int64_t>(counts.size());
  auto weight = [](const LayerCounts& c) { return 1 + 10 * (c.edge_vertices + c.interior_vertices) + c.triangles + c.crossed; };
  std::uint64_t total = 0;
  for (const LayerCounts& c : counts) total += weight(c);
  const std::uint64_t ranges = static_cast<std::uint64_t>(std::min<std::int64_t>(layers, 4 * std::int64_t{workers}));
  std::vector<std::int64_t> bounds{0};
  std::uint64_t sum = 0, r = 1;
  for (std::int64_t k = 0; k + 1 < layers && r < ranges; ++k) {
    sum += weight(counts[static_cast<std::size_t>(k)]);
    // Layer k closes range r - 1 once the work through it reaches r / ranges of the total.
    if (sum * ranges >= total * r) {
      bounds.push_back(k + 1);
      while (r < ranges && sum * ranges >= total * r) ++r;
    }
  }
  bounds.push_back(layers);
  return bounds;
}

// A function-try-block: std::bad_alloc from a TBB task reaches this thread (TBB rethrows a
// task's exception in the thread that waits for the parallel_for) and becomes one Error.
Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats, const Partition& partition, Carriers* carriers, WorkspacePool* workspaces,
         const array_values::Layout* layout) {
  return run(volume, iso, options,
             active ? accel::CellRows::bricks(volume.dims, *active) : accel::CellRows::all(volume.dims), stats, partition,
             carriers, workspaces, layout);
}

Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const accel::CellRows& rows,
         ExtractStats* stats, const Partition& partition, Carriers* carriers, WorkspacePool* workspaces,
         const array_values::Layout* layout) try {
  const auto start = std::chrono::steady_clock::now();
  if (!std::isfinite(iso))
    throw Error(ErrorCode::usage, "threshold", fmt::format("{} is not a finite threshold", iso));
  if (volume.dims[0] * volume.dims[1] > std::int64_t{0xFFFFFFFF})
    throw Error(ErrorCode::too_large, "extract",
                fmt::format("a {} x {} slice exceeds the 2^32 cells per layer the pipeline indexes", volume.dims[0],
                            volume.dims[1]));
  const Index3 bricks = accel::MinMaxOctree::brick_grid(volume.dims);
  const std::uint64_t visited = rows.visited_bricks();
  // Every crossed edge is owned by a cell that contains it, which is then crossed and lies
  // in a visited cell row: skipping the other rows loses no vertex.

  // A forced partition also gets its worker count past the hardware cap.
  std::optional<tbb::global_control> forced_workers;
  if (partition.slabs > 0)
    forced_workers.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(partition.slabs));
  // One worker: the calling thread runs both passes itself, outside TBB. Its first call in a
  // process then skips TBB's start (loading its allocator, probing the system: about 130
  // system calls and their page faults), and no call enters an arena. The mesh is the same.
  const int workers = partition.slabs > 0 ? partition.slabs : worker_count(options.threads);
  const bool serial = partition.slabs <= 0 && workers == 1;
  std::optional<ArenaLease> arena;
  if (!serial) arena.emplace(workers);
  auto in_workers = [&](auto&& body) {
    if (arena)
      arena->execute(body);
    else
      body();
  };
  auto layer_ranges = [&](std::int64_t layers, const auto& body) {
    if (serial)
      body(std::int64_t{0}, layers);
    else
      for_layer_ranges(layers, partition.slabs, body);
  };
  WorkspaceLease lease(workspaces ? *workspaces : shared_workspaces());
  Workspace& ws = *lease;
  Mesh mesh;
  // Progress and stop requests: the calling thread reports between cell layers (it takes part
  // in both passes); every worker checks the stop flag before each layer.
  ProgressPoll poll(options.progress);
  dispatch_scalar(volume.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    Kernel<T> kernel(volume, iso, options, rows, carriers);
    kernel.set_layout(layout, volume);
    const std::int64_t layers = kernel.cell_layers();
    ws.prepare(layers, workers, volume.dims[0], volume.dims[1]);
    auto scratch = [&]() -> WorkerScratch& { return serial ? ws.scratch[0] : local_scratch(ws); };
    std::vector<LayerCounts>& counts = ws.counts;
    std::vector<std::vector<CellRecord>>& records = ws.records;
    std::atomic<std::int64_t> done{0};
    // After a layer: false when the work is to stop. Fractions stay below the pass's end,
    // which is reported once the pass is complete (so 1 comes once, at the very end).
    auto next_layer = [&](double base, double weight) {
      const std::int64_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
      return poll.poll(base + weight * static_cast<double>(d) / static_cast<double>(layers + 1));
    };
    in_workers([&] {
      layer_ranges(layers, [&](std::int64_t k0, std::int64_t k1) {
        for (std::int64_t k = k0; k < k1 && !poll.stopped(); ++k) {
          kernel.count_layer(k, counts[static_cast<std::size_t>(k)], records[static_cast<std::size_t>(k)], scratch());
          if (!next_layer(0.0, 0.4)) return;
        }
      });
    });
    poll.throw_if_stopped("extract");
    if (!poll.report(0.4)) poll.throw_if_stopped("extract");
    // Prefix sums.
    std::vector<std::uint64_t>& vbase = ws.vbase;
    std::vector<std::uint64_t>& tbase = ws.tbase;
    ExtractStats st;
    for (std::size_t k = 0; k < counts.size(); ++k) {
      vbase[k + 1] = vbase[k] + counts[k].edge_vertices + counts[k].interior_vertices;
      tbase[k + 1] = tbase[k] + counts[k].triangles;
      st.crossed_cells += counts[k].crossed;
      st.ambiguous_cells += counts[k].ambiguous;
      st.interior_vertices += counts[k].interior_vertices;
      st.max_triangles_per_cell = std::max(st.max_triangles_per_cell, counts[k].max_triangles);
    }
    const std::uint64_t nv = vbase.back(), nt = tbase.back();
    if (nv > vertex_index_limit())
      throw Error(ErrorCode::too_large, "extract",
                  fmt::format("the mesh would have {} vertices; 32-bit indices allow at most {}", nv,
                              grouped(vertex_index_limit())),
                  "extract a sub-volume or a coarser sampling, or split the mesh into parts (saddle extract "
                  "--split-vertices)");
    try {
      mesh.positions.resize(nv);
      if (options.normals) mesh.normals.resize(nv);
      if (options.values || layout) mesh.values.resize(nv);
      mesh.triangles.resize(nt);
      if (carriers) {
        carriers->vertex.resize(nv);
        carriers->triangle_cell.resize(nt);
      }
    } catch (const std::bad_alloc&) {
      const std::uint64_t wanted = nv * (sizeof(Vec3f) * (1 + (options.normals ? 1 : 0)) +
                                         (options.values || layout ? sizeof(float) : 0)) +
                                   nt * sizeof(Triangle);
      throw Error(ErrorCode::too_large, "extract",
                  fmt::format("out of memory: a mesh of {} vertices and {} triangles needs {} bytes", nv, nt, wanted),
                  "use a machine with more memory, or crop or downsample the volume");
    }
    done = 0;
    auto fill = [&](std::int64_t k0, std::int64_t k1) {
      if (poll.stopped()) return;
      kernel.fill_slab(k0, k1, vbase, tbase, counts, records, mesh, scratch(), [&] { return next_layer(0.4, 0.6); });
    };
    in_workers([&] {
      if (serial || partition.slabs > 0) {
        layer_ranges(layers, fill);
        return;
      }
      const std::vector<std::int64_t> bounds = fill_ranges(counts, workers);
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, bounds.size() - 1, 1),
          [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t s = r.begin(); s < r.end(); ++s) fill(bounds[s], bounds[s + 1]);
          },
          tbb::simple_partitioner());
    });
    poll.throw_if_stopped("extract");
    st.visited_bricks = visited;
    st.total_bricks = static_cast<std::uint64_t>(bricks[0] * bricks[1] * bricks[2]);
    if (stats) *stats = st;
  });
  if (!poll.report(1.0)) poll.throw_if_stopped("extract");
  if (stats) stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return mesh;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, "extract",
              fmt::format("out of memory while extracting the isosurface at iso {} from a {} x {} x {} volume of {} "
                          "bytes",
                          iso, volume.dims[0], volume.dims[1], volume.dims[2], volume.sample_count() * scalar_size(volume.type)),
              "use a machine with more memory, or crop or downsample the volume");
}

std::uint64_t vertex_index_limit() {
  static const std::uint64_t limit = [] {
    constexpr std::uint64_t kLimit = 0xFFFFFFFEull;
    const char* text = std::getenv("SADDLE_TEST_INDEX_LIMIT");
    if (!text || !*text) return kLimit;
    const std::uint64_t n = std::strtoull(text, nullptr, 10);
    return n > 0 && n < kLimit ? n : kLimit;
  }();
  return limit;
}

std::uint64_t stl_triangle_limit() { return vertex_index_limit() + 1; }

std::string grouped(std::uint64_t n) {
  std::string digits = std::to_string(n);
  for (auto at = static_cast<std::ptrdiff_t>(digits.size()) - 3; at > 0; at -= 3)
    digits.insert(static_cast<std::size_t>(at), ",");
  return digits;
}

std::int64_t SlabPlan::ghost_below(const ExtractOptions& options) { return options.normals ? 1 : 0; }
std::int64_t SlabPlan::ghost_above(const ExtractOptions& options, bool write_top) {
  return 1 + (write_top && options.normals ? 1 : 0);
}

bool part_holds(const SlabPlan& plan, std::uint64_t vertices, std::uint64_t shared, std::uint64_t triangles) {
  return vertices + shared <= plan.part_vertices && (plan.part_triangles == 0 || triangles <= plan.part_triangles);
}

Error layer_exceeds_part(double iso, std::int64_t layer, std::uint64_t vertices, std::uint64_t shared,
                         std::uint64_t part_vertices) {
  return Error(ErrorCode::too_large, "extract",
               fmt::format("the surface at iso {} has {} vertices in cell layer {} alone (with the {} it shares with the "
                           "next layer), more than the {} a part may hold",
                           iso, vertices, layer, shared, grouped(part_vertices)),
               "give --split-vertices a larger count");
}

// The greedy cut of run_slabs below, over counts known in advance: a part takes the next layer
// while it holds it, and a layer that does not fit begins the next part.
std::vector<std::int64_t> cut_parts(const SlabPlan& plan, const std::vector<LayerTally>& layers, double iso) {
  const auto n = static_cast<std::int64_t>(layers.size());
  std::vector<std::int64_t> firsts{0};
  std::uint64_t vertices = 0, triangles = 0;  // of the current part, through layer k
  for (std::int64_t k = 0; k < n; ++k) {
    const LayerTally& layer = layers[static_cast<std::size_t>(k)];
    const std::uint64_t shared = k + 1 < n ? layers[static_cast<std::size_t>(k) + 1].edge_vertices : 0;
    vertices += layer.vertices;
    triangles += layer.triangles;
    if (part_holds(plan, vertices, shared, triangles)) continue;
    if (k > firsts.back()) {
      firsts.push_back(k);
      vertices = layer.vertices;
      triangles = layer.triangles;
      if (part_holds(plan, vertices, shared, triangles)) continue;
    }
    throw layer_exceeds_part(iso, k, layer.vertices + shared, shared, plan.part_vertices);
  }
  return firsts;
}

// A part's last group (SlabPlan::part_vertices): of the next layer's edge vertices that follow
// the group's own `own` vertices in `chunk` (numbered from `top_first`), keeps those its
// triangles use, in their order, renumbering the triangles; returns how many it kept. The
// others belong to the next layer's cells alone, and a part holds no unused vertex.
static std::uint64_t keep_used_top(Mesh& chunk, std::uint64_t top_first, std::uint64_t own) {
  const std::size_t top = chunk.positions.size() - static_cast<std::size_t>(own);
  if (top == 0) return 0;
  constexpr std::uint32_t kUnused = 0xFFFFFFFFu;
  std::vector<std::uint32_t> renumber(top, kUnused);
  for (const Triangle& t : chunk.triangles)
    for (std::uint32_t id : t)
      if (id >= top_first) renumber[id - top_first] = 0;
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < top; ++i) {
    if (renumber[i] == kUnused) continue;
    const std::size_t from = static_cast<std::size_t>(own) + i, to = static_cast<std::size_t>(own) + next;
    chunk.positions[to] = chunk.positions[from];
    if (!chunk.normals.empty()) chunk.normals[to] = chunk.normals[from];
    if (!chunk.values.empty()) chunk.values[to] = chunk.values[from];
    renumber[i] = next++;
  }
  for (Triangle& t : chunk.triangles)
    for (std::uint32_t& id : t)
      if (id >= top_first) id = static_cast<std::uint32_t>(top_first) + renumber[id - top_first];
  return next;
}

// The out-of-core pipeline (docs/algorithms.md, "Streaming slabs"): per slab of cell layers
// [a, b), the layers not yet counted up to b (the next slab's first layer: filling b - 1
// numbers it) are counted in parallel, the running prefix sums extended, and the slab filled
// in groups whose mesh arrays fit plan.output_bytes, each handed to the feed in order. The
// counts, records and prefix sums are those run() computes, so the vertex and triangle
// numbering, and every byte of the mesh, is the same.
std::vector<ExtractStats> run_slabs(const VolumeView& geometry, const std::vector<double>& isos,
                                    const ExtractOptions& options, const SlabPlan& plan, SlabFeed& feed,
                                    const Partition& partition, std::vector<SlabTotals>* totals) try {
  for (double iso : isos)
    if (!std::isfinite(iso)) throw Error(ErrorCode::usage, "threshold", fmt::format("{} is not a finite threshold", iso));
  if (geometry.dims[0] * geometry.dims[1] > std::int64_t{0xFFFFFFFF})
    throw Error(ErrorCode::too_large, "extract",
                fmt::format("a {} x {} slice exceeds the 2^32 cells per layer the pipeline indexes", geometry.dims[0],
                            geometry.dims[1]));
  const Index3 bricks = accel::MinMaxOctree::brick_grid(geometry.dims);
  const accel::CellRows rows = accel::CellRows::all(geometry.dims);
  std::optional<tbb::global_control> forced_workers;
  if (partition.slabs > 0)
    forced_workers.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(partition.slabs));
  ArenaLease arena(partition.slabs > 0 ? partition.slabs : worker_count(options.threads));
  const std::int64_t nz = geometry.dims[2], layers = nz - 1;
  const std::int64_t first = std::clamp<std::int64_t>(plan.first_layer, 0, layers);
  const std::int64_t end = plan.end_layer < 0 ? layers : std::clamp<std::int64_t>(plan.end_layer, first, layers);
  const std::int64_t slab = std::max<std::int64_t>(plan.slab_layers, 1);
  const bool splitting = plan.part_vertices > 0;
  const bool cut_given = splitting && !plan.part_firsts.empty();
  if (splitting && !plan.count_only && !cut_given &&
      (first != 0 || plan.end_layer >= 0 || plan.first_vertex != 0 || plan.first_triangle != 0))
    throw Error(ErrorCode::internal, "extract", "a split into parts runs over every cell layer, or is given its cut");
  if (cut_given && isos.size() != 1) throw Error(ErrorCode::internal, "extract", "a given cut is one surface's");
  // A part's last group carries the next layer's edge vertices, as write_top does.
  const bool write_top = plan.write_top || (splitting && !plan.count_only);
  // A split decides whether the layer after a slab starts a part from the counts of the layer
  // after that (its edge vertices are what the part would share): one more layer is counted
  // ahead, and read. A given cut needs none.
  const bool look_ahead = splitting && !cut_given && !plan.count_only;
  const std::int64_t below = SlabPlan::ghost_below(options),
                     above = SlabPlan::ghost_above(options, write_top) + (look_ahead ? 1 : 0);
  const std::uint64_t vertex_bytes =
      sizeof(Vec3f) * (options.normals ? 2 : 1) + (options.values ? sizeof(float) : 0);
  ProgressPoll poll(options.progress);
  std::vector<ExtractStats> result(isos.size());
  dispatch_scalar(geometry.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    using Scratch = typename Kernel<T>::Scratch;
    struct Surface {
      Surface(const VolumeView& v, double iso, const ExtractOptions& o, const accel::CellRows& r, std::int64_t n)
          : kernel(v, iso, o, r, nullptr),
            counts(static_cast<std::size_t>(n)),
            records(static_cast<std::size_t>(n)),
            vbase(static_cast<std::size_t>(n) + 1),
            tbase(static_cast<std::size_t>(n) + 1) {}
      Kernel<T> kernel;
      std::vector<LayerCounts> counts;
      std::vector<std::vector<CellRecord>> records;
      std::vector<std::uint64_t> vbase, tbase;
      ExtractStats stats;
      // Splitting: the current part's first cell layer, number, and first vertex and triangle
      // in the unsplit mesh, and the bases of the layers counted from those (what fill_slab
      // numbers with).
      std::int64_t part_first = 0;
      std::size_t part = 0;
      std::uint64_t part_v0 = 0, part_t0 = 0;
      std::vector<std::uint64_t> part_vbase, part_tbase;
    };
    std::vector<std::unique_ptr<Surface>> surfaces;
    for (double iso : isos) {
      surfaces.push_back(std::make_unique<Surface>(geometry, iso, options, rows, layers));
      surfaces.back()->vbase[static_cast<std::size_t>(first)] = plan.first_vertex;
      surfaces.back()->tbase[static_cast<std::size_t>(first)] = plan.first_triangle;
    }
    tbb::enumerable_thread_specific<Scratch> scratch;
    Mesh chunk;
    std::int64_t counted = first;  // cell layers [first, counted) are counted (for every surface)
    std::atomic<std::int64_t> done{0};
    const double total = static_cast<double>(end - first + 1) * static_cast<double>(isos.size()) * 2.0 + 1.0;
    auto next_layer = [&] {
      const std::int64_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
      return poll.poll(static_cast<double>(d) / total);
    };
    for (std::int64_t a = first; a < end; a += slab) {
      const std::int64_t b = std::min(end, a + slab);
      const std::int64_t count_end = std::min(layers, b + (look_ahead ? 2 : 1));
      const std::int64_t z0 = std::max<std::int64_t>(0, a - below), z1 = std::min(nz, b + 1 + above);
      const std::byte* samples = feed.layers(z0, z1);
      for (std::size_t s = 0; s < surfaces.size(); ++s) {
        Surface& sf = *surfaces[s];
        sf.kernel.set_window(samples, z0);
        arena.execute([&] {
          for_layer_ranges(count_end - counted, partition.slabs, [&](std::int64_t r0, std::int64_t r1) {
            for (std::int64_t k = counted + r0; k < counted + r1 && !poll.stopped(); ++k) {
              sf.kernel.count_layer(k, sf.counts[static_cast<std::size_t>(k)], sf.records[static_cast<std::size_t>(k)],
                                    scratch.local());
              if (!next_layer()) return;
            }
          });
        });
        poll.throw_if_stopped("extract");
        for (auto k = static_cast<std::size_t>(counted); k < static_cast<std::size_t>(count_end); ++k) {
          const LayerCounts& c = sf.counts[k];
          sf.vbase[k + 1] = sf.vbase[k] + c.edge_vertices + c.interior_vertices;
          sf.tbase[k + 1] = sf.tbase[k] + c.triangles;
          if (static_cast<std::int64_t>(k) >= end) continue;  // the next range's first layer
          sf.stats.crossed_cells += c.crossed;
          sf.stats.ambiguous_cells += c.ambiguous;
          sf.stats.interior_vertices += c.interior_vertices;
          sf.stats.max_triangles_per_cell = std::max(sf.stats.max_triangles_per_cell, c.max_triangles);
        }
        if (!splitting && sf.vbase[static_cast<std::size_t>(count_end)] > vertex_index_limit())
          throw Error(ErrorCode::too_large, "extract",
                      fmt::format("the mesh would have more than {} vertices (32-bit indices) by cell layer {}",
                                  grouped(vertex_index_limit()), count_end - 1),
                      "extract a sub-volume or a coarser sampling, or split the mesh into parts (saddle extract "
                      "--split-vertices)");
        // Whether the current part can take cell layers up to k (k + 1 < count_end), with the
        // edge vertices of layer k + 1 that it would share.
        auto shared_above = [&](std::int64_t k) {
          return k + 1 < layers ? sf.counts[static_cast<std::size_t>(k) + 1].edge_vertices : 0;
        };
        auto holds_through = [&](std::int64_t k) {
          const auto e = static_cast<std::size_t>(k) + 1;
          return part_holds(plan, sf.vbase[e] - sf.part_v0, shared_above(k), sf.tbase[e] - sf.part_t0);
        };
        // Whether cell layer k (< layers) starts a new part.
        auto starts_part = [&](std::int64_t k) {
          if (!splitting || k <= sf.part_first) return false;
          if (cut_given) return std::binary_search(plan.part_firsts.begin(), plan.part_firsts.end(), k);
          return !holds_through(k);
        };
        if (splitting && a == first) {
          sf.part_first = 0;
          sf.part = 0;
          if (cut_given) {
            // The part holding the range's first layer, begun below it.
            const auto at = std::upper_bound(plan.part_firsts.begin(), plan.part_firsts.end(), first) - 1;
            sf.part = static_cast<std::size_t>(at - plan.part_firsts.begin());
            sf.part_first = *at;
            sf.part_v0 = plan.part_first_vertex;
            sf.part_t0 = plan.part_first_triangle;
          }
          sf.part_vbase.assign(static_cast<std::size_t>(layers) + 1, 0);
          sf.part_tbase.assign(static_cast<std::size_t>(layers) + 1, 0);
          if (!plan.count_only) feed.begin_part(s, sf.part, sf.part_first);
        }
        // Groups of layers [g0, g1) whose arrays fit the output budget; the top layer's edge
        // vertices ride along (write_top) for the facets of g1 - 1.
        auto group_bytes = [&](std::int64_t g0, std::int64_t g1) {
          const std::uint64_t top = write_top && g1 < layers ? sf.counts[static_cast<std::size_t>(g1)].edge_vertices : 0;
          return (sf.vbase[static_cast<std::size_t>(g1)] - sf.vbase[static_cast<std::size_t>(g0)] + top) * vertex_bytes +
                 (sf.tbase[static_cast<std::size_t>(g1)] - sf.tbase[static_cast<std::size_t>(g0)]) * sizeof(Triangle);
        };
        for (std::int64_t g0 = a; g0 < b && !plan.count_only;) {
          if (starts_part(g0)) {
            sf.part_first = g0;
            sf.part_v0 = sf.vbase[static_cast<std::size_t>(g0)];
            sf.part_t0 = sf.tbase[static_cast<std::size_t>(g0)];
            feed.begin_part(s, ++sf.part, g0);
          }
          // (A given cut was checked by cut_parts.)
          if (splitting && !cut_given && g0 == sf.part_first && !holds_through(g0)) {
            const auto k = static_cast<std::size_t>(g0);
            throw layer_exceeds_part(isos[s], g0, sf.vbase[k + 1] - sf.vbase[k] + shared_above(g0), shared_above(g0),
                                     plan.part_vertices);
          }
          std::int64_t g1 = g0 + 1;
          if (plan.output_bytes > 0 && group_bytes(g0, g1) > plan.output_bytes)
            throw Error(ErrorCode::too_large, "extract",
                        fmt::format("the surface at iso {} has {} bytes of mesh in cell layer {} alone, more than the {} "
                                    "the memory limit leaves for the mesh being written",
                                    isos[s], group_bytes(g0, g1), g0, plan.output_bytes),
                        fmt::format("raise the memory limit by at least {} bytes", group_bytes(g0, g1) - plan.output_bytes));
          while (g1 < b && !starts_part(g1) && (plan.output_bytes == 0 || group_bytes(g0, g1 + 1) <= plan.output_bytes))
            ++g1;
          // The part ends with this group: its triangles' shared vertices above are its last.
          const bool part_end = splitting && (g1 == layers || starts_part(g1));
          const std::vector<std::uint64_t>* vbase = &sf.vbase;
          const std::vector<std::uint64_t>* tbase = &sf.tbase;
          if (splitting) {
            for (auto k = static_cast<std::size_t>(g0); k <= static_cast<std::size_t>(g1); ++k) {
              sf.part_vbase[k] = sf.vbase[k] - sf.part_v0;
              sf.part_tbase[k] = sf.tbase[k] - sf.part_t0;
            }
            vbase = &sf.part_vbase;
            tbase = &sf.part_tbase;
          }
          const std::uint64_t v0 = (*vbase)[static_cast<std::size_t>(g0)], t0 = (*tbase)[static_cast<std::size_t>(g0)];
          const std::uint64_t top = write_top && g1 < layers ? sf.counts[static_cast<std::size_t>(g1)].edge_vertices : 0;
          const std::uint64_t nv = (*vbase)[static_cast<std::size_t>(g1)] - v0;
          // An array that must grow is freed first: fill_slab writes every element, and growing
          // it in place would hold the old and the new array at once, which the memory plan (a
          // group's arrays, plan.output_bytes) does not count.
          const auto regrow = [](auto& v, std::uint64_t n) {
            if (n > v.capacity()) {
              std::remove_reference_t<decltype(v)>().swap(v);
              v.reserve(static_cast<std::size_t>(n + n / 2));  // the pages past n stay untouched
            }
            v.resize(static_cast<std::size_t>(n));
          };
          regrow(chunk.positions, nv + top);
          regrow(chunk.normals, options.normals ? nv + top : 0);
          regrow(chunk.values, options.values ? nv + top : 0);
          regrow(chunk.triangles, (*tbase)[static_cast<std::size_t>(g1)] - t0);
          sf.kernel.set_output_base(v0, t0);
          arena.execute([&] {
            for_layer_ranges(g1 - g0, partition.slabs, [&](std::int64_t r0, std::int64_t r1) {
              if (poll.stopped()) return;
              sf.kernel.fill_slab(g0 + r0, g0 + r1, *vbase, *tbase, sf.counts, sf.records, chunk, scratch.local(),
                                  next_layer, write_top && g0 + r1 == g1);
            });
          });
          poll.throw_if_stopped("extract");
          const std::uint64_t kept = part_end ? keep_used_top(chunk, v0 + nv, nv) : 0;
          feed.emit(s, chunk, v0, static_cast<std::size_t>(nv + kept));
          g0 = g1;
        }
        for (std::int64_t k = a; k < b; ++k) {
          std::vector<CellRecord>().swap(sf.records[static_cast<std::size_t>(k)]);
          sf.kernel.release_layer(k);
        }
      }
      counted = count_end;
    }
    if (totals) totals->clear();
    for (std::size_t s = 0; s < surfaces.size(); ++s) {
      const Surface& sf = *surfaces[s];
      if (totals) {
        SlabTotals t;
        t.vertices = sf.vbase[static_cast<std::size_t>(end)] - sf.vbase[static_cast<std::size_t>(first)];
        t.triangles = sf.tbase[static_cast<std::size_t>(end)] - sf.tbase[static_cast<std::size_t>(first)];
        for (auto k = static_cast<std::size_t>(first); k < static_cast<std::size_t>(end); ++k) {
          const LayerCounts& c = sf.counts[k];
          t.layers.push_back({c.edge_vertices + c.interior_vertices, c.edge_vertices, c.triangles});
        }
        totals->push_back(std::move(t));
      }
      result[s] = surfaces[s]->stats;
      result[s].visited_bricks = result[s].total_bricks = static_cast<std::uint64_t>(bricks[0] * bricks[1] * bricks[2]);
    }
  });
  if (!poll.report(1.0)) poll.throw_if_stopped("extract");
  return result;
} catch (const std::bad_alloc&) {
  throw Error(ErrorCode::too_large, "extract",
              fmt::format("out of memory while extracting slabs of a {} x {} x {} volume", geometry.dims[0],
                          geometry.dims[1], geometry.dims[2]),
              "give a lower memory limit, so that slabs are smaller");
}

double edge_clamp() { return kEdgeClamp; }

}  // namespace saddle::pipeline

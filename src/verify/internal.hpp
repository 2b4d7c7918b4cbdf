// Internal pieces of the verify module, shared by its .cpp files only.
//
// verify is deliberately independent of the extractor (src/cases, src/topology,
// src/assembly, src/extract): it includes only the public headers saddle/{error,volume,mesh}.hpp
// and this folder, and derives every table it needs (corner, edge and face numbering) by code.
// tests/verify/independence_test.cpp enforces the rule.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <new>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "saddle/progress.hpp"
#include "saddle/mesh.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace saddle::verify_detail {

// ---------------------------------------------------------------------------------------------
// Cell numbering, derived rather than typed in.
//   corner n = x + 2y + 4z, (x, y, z) in {0,1}^3;
//   cell edge: the two corners differing in one axis bit; edge id = 4*axis + (index of the
//              lower corner among the four corners whose `axis` bit is 0, in increasing order);
//   cell face: id = 2*axis + side (the face x_axis = side).

constexpr int corner_bit(int corner, int axis) { return (corner >> axis) & 1; }

struct CellEdge {
  int axis = 0;
  int lower = 0;  // corner with the axis bit 0
  int upper = 0;  // lower | (1 << axis)
  std::array<int, 2> faces{};  // the two cell faces containing the edge
};

constexpr std::array<CellEdge, 12> make_cell_edges() {
  std::array<CellEdge, 12> edges{};
  for (int axis = 0; axis < 3; ++axis) {
    int slot = 0;
    for (int c = 0; c < 8; ++c) {
      if (corner_bit(c, axis) != 0) continue;
      CellEdge& e = edges[static_cast<std::size_t>(4 * axis + slot)];
      e.axis = axis;
      e.lower = c;
      e.upper = c | (1 << axis);
      int f = 0;
      for (int other = 0; other < 3; ++other) {
        if (other == axis) continue;
        e.faces[static_cast<std::size_t>(f++)] = 2 * other + corner_bit(c, other);
      }
      ++slot;
    }
  }
  return edges;
}
inline constexpr std::array<CellEdge, 12> kCellEdges = make_cell_edges();

// The cell edge joining two corners that differ in exactly one bit; -1 otherwise.
constexpr int cell_edge_between(int a, int b) {
  for (int e = 0; e < 12; ++e) {
    const CellEdge& edge = kCellEdges[static_cast<std::size_t>(e)];
    if ((edge.lower == a && edge.upper == b) || (edge.lower == b && edge.upper == a)) return e;
  }
  return -1;
}

// ---------------------------------------------------------------------------------------------
// Union-find with path halving, over a dense index range.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n = 0) { reset(n); }
  void reset(std::size_t n) {
    parent_.resize(n);
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  // Joins the sets of a and b; the smaller root becomes the representative (deterministic).
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent_[b] = a; else parent_[a] = b;
  }
  std::size_t size() const noexcept { return parent_.size(); }

 private:
  std::vector<std::uint32_t> parent_;
};

// Union-find over the 8 corners of one cell (no allocation).
struct CornerSets {
  std::array<std::uint8_t, 8> parent{0, 1, 2, 3, 4, 5, 6, 7};
  int find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)];
    return x;
  }
  void join(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent[static_cast<std::size_t>(b)] = static_cast<std::uint8_t>(a);
    else parent[static_cast<std::size_t>(a)] = static_cast<std::uint8_t>(b);
  }
};

// Insertion sort for the few-element fixed arrays of this module (std::sort on them trips
// GCC 12's -Warray-bounds false positive).
template <class T>
void sort_small(T* first, int count) {
  for (int i = 1; i < count; ++i)
    for (int j = i; j > 0 && first[j] < first[j - 1]; --j) std::swap(first[j], first[j - 1]);
}

// Relabels a partition of the 8 corners to 0, 1, 2, ... in order of first appearance, so that
// two partitions are equal iff their canonical labels are equal.
std::array<std::uint8_t, 8> canonical_labels(const std::array<std::uint8_t, 8>& labels);

// The frame the mesh positions are in (index_coords is the older spelling of Frame::index).
inline Frame mesh_frame(const VerifyOptions& options) { return options.index_coords ? Frame::index : options.frame; }

// ---------------------------------------------------------------------------------------------
// Deterministic parallel loop: [0, count) is cut into chunks of `grain`; workers take chunks in
// any order, but each chunk's result lands in its own slot, so callers that merge slots in
// index order get the same answer for every thread count.
//
// Failures: an exception in any worker (std::bad_alloc, an Error) stops the other workers at
// their next chunk and is rethrown in the caller once every thread has joined; an exception
// escaping a std::thread would call std::terminate. A thread that cannot be created (the
// system's thread or memory limit) is not an error: the chunks run on the threads that
// exist, the caller's included, and the result is the same.
//
// Progress: while verify_mesh runs, its ProgressPoll is the calling thread's active_poll().
// Every worker checks it before each chunk (a stop request ends the loop at the next chunk,
// and the caller throws Error(cancelled) once every thread has joined); the calling thread
// also reports through it, so long stages keep the callback alive.
int resolve_threads(int requested);

ProgressPoll*& active_poll() noexcept;

// Between pieces of serial work on verify_mesh's calling thread (every 64 Ki items of a long
// loop, between sorts): reports (at most every 10 ms) and throws Error(cancelled) once a stop
// was requested. Without a callback, or on another thread, it does nothing.
// How many times this thread has polled with a callback active: tests bound the serial work
// between two polls by counting them (a stop request waits for the next one).
inline std::uint64_t& polls_made() noexcept {
  thread_local std::uint64_t polls = 0;
  return polls;
}
inline void poll_progress() {
  if (ProgressPoll* p = active_poll()) {
    ++polls_made();
    if (!p->poll(p->in_stage())) p->throw_if_stopped("verify");
  }
}
inline void poll_progress(std::size_t item) {
  if ((item & 0xFFFF) == 0) poll_progress();
}

// std::sort that polls (poll_progress above) every 2^20 comparisons: a sort of tens of
// millions of items runs for a fifth of a second, too long to leave a stop request waiting. An
// Error(cancelled) thrown from the comparison leaves the range in some order, which callers
// discard.
template <class It>
void polled_sort(It first, It last) {
  std::uint32_t calls = 0;
  std::sort(first, last, [&calls](const auto& a, const auto& b) {
    if ((++calls & 0xFFFFFu) == 0) poll_progress();
    return a < b;
  });
}

template <class Body>
void parallel_chunks(std::size_t count, std::size_t grain, int threads, Body&& body) {
  if (count == 0) return;
  ProgressPoll* const poll = active_poll();
  grain = std::max<std::size_t>(grain, 1);
  const std::size_t chunks = (count + grain - 1) / grain;
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), chunks);
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto run = [&]() noexcept {
    try {
      for (;;) {
        if (poll && !poll->poll(poll->in_stage())) return;
        const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
        if (c >= chunks) return;
        const std::size_t begin = c * grain;
        body(c, begin, std::min(count, begin + grain));
      }
    } catch (...) {
      next.store(chunks, std::memory_order_relaxed);
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  };
  if (workers > 1) {
    std::vector<std::thread> pool;
    try {
      pool.reserve(workers - 1);
      for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(run);
    } catch (const std::system_error&) {
      // Fewer threads than asked for: carry on with those that started.
    } catch (const std::bad_alloc&) {
    }
    run();
    for (std::thread& t : pool) t.join();
  } else {
    run();
  }
  if (failure) std::rethrow_exception(failure);
  if (poll) poll->throw_if_stopped("verify");
}

inline std::size_t chunk_count(std::size_t count, std::size_t grain) {
  return count == 0 ? 0 : (count + std::max<std::size_t>(grain, 1) - 1) / std::max<std::size_t>(grain, 1);
}

// ---------------------------------------------------------------------------------------------
// The sampled field: reads any scalar type as double, colours corners, evaluates the trilinear
// interpolant. Cells are addressed by their corner 0 (i, j, k), 0 <= i < nx-1, ...
class SampleGrid {
 public:
  SampleGrid(const VolumeView& volume, double iso);
  // A slab of the volume (verify_streaming.cpp): `slab` holds point layers [first_layer,
  // first_layer + slab.dims[2]) of a volume of `dims`; every address stays that of the whole
  // volume, and only the slab's layers may be read.
  SampleGrid(const VolumeView& slab, double iso, const Index3& dims, std::int64_t first_layer);

  const Index3& dims() const noexcept { return dims_; }
  double iso() const noexcept { return iso_; }
  std::int64_t cell_dim(int axis) const noexcept { return dims_[static_cast<std::size_t>(axis)] - 1; }
  std::uint64_t cell_count() const noexcept;
  std::uint64_t point_index(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return static_cast<std::uint64_t>(i + dims_[0] * (j + dims_[1] * k));
  }
  std::uint64_t cell_index(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return static_cast<std::uint64_t>(i + (dims_[0] - 1) * (j + (dims_[1] - 1) * k));
  }
  Index3 cell_of_index(std::uint64_t cell) const noexcept;
  Index3 point_of_index(std::uint64_t point) const noexcept;

  double value(std::uint64_t point) const noexcept {
    if (contiguous_) return sample(static_cast<std::int64_t>(point) - base_);
    const Index3 p = point_of_index(point);
    return value(p[0], p[1], p[2]);
  }
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return sample(i * strides_[0] + j * strides_[1] + k * strides_[2] - base_);
  }
  // Cell indices of the loaded layers: [first_cell(), end_cell()).
  std::uint64_t first_cell() const noexcept { return cell_index(0, 0, first_layer_); }
  std::uint64_t end_cell() const noexcept { return cell_index(0, 0, first_layer_ + layers_ - 1); }
  std::int64_t first_layer() const noexcept { return first_layer_; }
  std::int64_t layers() const noexcept { return layers_; }
  bool black(std::uint64_t point) const noexcept { return value(point) >= iso_; }
  std::array<double, 8> cell_values(const Index3& cell) const noexcept;
  static int case_index(const std::array<double, 8>& values, double iso) noexcept;

  // Trilinear value and index-space gradient at a point of the box [0, n-1]^3 (clamped).
  double interpolate(const std::array<double, 3>& p) const noexcept;
  std::array<double, 3> gradient(const std::array<double, 3>& p) const noexcept;
  // Cell containing p (each coordinate clamped into the valid cell range).
  Index3 cell_containing(const std::array<double, 3>& p) const noexcept;

 private:
  double sample(std::int64_t offset) const noexcept;  // the sample `offset` elements from bytes_

  const std::byte* bytes_;
  ScalarType type_;
  Index3 dims_;
  std::array<std::int64_t, 3> strides_;  // of the view, in elements
  bool contiguous_;                      // strides {1, nx, nx*ny}: offset = point index
  double iso_;
  std::int64_t first_layer_ = 0;         // the first loaded point layer
  std::int64_t layers_ = 0;              // loaded point layers
  std::int64_t base_ = 0;                // first_layer_ * strides_[2]
};

// ---------------------------------------------------------------------------------------------
// Where each (welded) vertex sits relative to the grid.
enum class VertexKind : std::uint8_t {
  edge,           // on a crossed grid edge (within the tolerance)
  uncrossed_edge, // on a grid edge whose end colours agree
  face,           // on a cell face (to float32 rounding) but on no grid edge
  interior,       // strictly inside a cell
  outside,        // outside the volume's box
};

struct VertexInfo {
  VertexKind kind = VertexKind::interior;
  std::uint8_t axis = 0;          // edge axis (edge / uncrossed_edge)
  Index3 lower{0, 0, 0};          // edge: lower grid point; face/interior: the cell
  double param = 0.0;             // position along the edge in [0, 1]
  bool at_grid_point = false;     // edge vertex whose parameter is exactly 0 or 1
  std::int8_t plane_axis = -1;    // face: the axis of the grid plane it lies on
  std::int64_t plane = 0;         // face: that plane's coordinate
};

// Grid-edge key: 3 * point index + axis (increasing key = the order the grid visits edges).
inline std::uint64_t edge_key(std::uint64_t point, int axis) {
  return 3 * point + static_cast<std::uint64_t>(axis);
}

// Which items a pass counts. The in-memory pass counts everything; a slab of the streamed
// verification (verify_streaming.cpp) holds its own cell layers [cell_k0, cell_k1) and point
// layers [point_k0, point_k1) plus ghost layers around them, and counts only what it owns, so
// that every vertex, edge, triangle, cell and sample point is counted by exactly one slab:
//   a cell or a sample point by its layer; a welded vertex on a grid edge by the edge's lower
//   point, any other by its cell (an outside vertex: its z clamped into the cell layers); an
//   edge of the mesh by its lower vertex; a triangle by the cell layer of its lowest input
//   vertex (clamped), given by the caller per input triangle.
struct Ownership {
  static constexpr std::int64_t kAll = std::numeric_limits<std::int64_t>::max();
  std::int64_t cell_k0 = 0, cell_k1 = kAll, point_k0 = 0, point_k1 = kAll;
  bool cell_layer(std::int64_t k) const noexcept { return k >= cell_k0 && k < cell_k1; }
  bool point_layer(std::int64_t k) const noexcept { return k >= point_k0 && k < point_k1; }
};

// The mesh after welding, in index coordinates.
struct WorkMesh {
  std::vector<std::array<double, 3>> index_pos;   // per welded vertex, index coordinates
  std::vector<VertexInfo> info;                   // per welded vertex
  std::vector<Triangle> triangles;                // welded indices, repeated-index ones removed
  std::vector<std::uint8_t> used;                 // per welded vertex: referenced by a triangle
  std::vector<std::uint32_t> source_triangle;     // per triangle: its index in the input mesh
  // Ownership (above); both empty when everything is owned.
  std::vector<std::uint8_t> owned_vertex;         // per welded vertex
  std::vector<std::uint8_t> owned_triangle;       // per triangle
  bool owns_vertex(std::size_t v) const noexcept { return owned_vertex.empty() || owned_vertex[v] != 0; }
  bool owns_triangle(std::size_t t) const noexcept { return owned_triangle.empty() || owned_triangle[t] != 0; }
};

struct WeldResult {
  std::uint64_t duplicate_vertices = 0;   // input vertices merged into another
  std::uint64_t unreferenced = 0;         // input vertices no triangle uses
  std::uint64_t repeated_index_input = 0; // triangles with a repeated index as given
  std::uint64_t collapsed_by_weld = 0;    // triangles whose corners merged when welding
};

// Maps positions to index coordinates, welds coincident vertices, classifies each vertex.
// With `owned_input_triangle` (per input triangle; empty: all), the weld counts and the
// ownership flags follow `own`.
WorkMesh build_work_mesh(const SampleGrid& grid, const VolumeView& volume, const Mesh& mesh,
                         const VerifyOptions& options, int threads, WeldResult& weld);
WorkMesh build_work_mesh(const SampleGrid& grid, const VolumeView& volume, const Mesh& mesh,
                         const VerifyOptions& options, int threads, WeldResult& weld, const Ownership& own,
                         const std::vector<std::uint8_t>& owned_input_triangle);

// ---------------------------------------------------------------------------------------------
// Assignment of triangles to cells.
struct CellAssignment {
  // Triangles sorted by cell: cells[i] is the cell index of triangles_by_cell[i].
  std::vector<std::uint64_t> cells;
  std::vector<std::uint32_t> triangles_by_cell;
  std::vector<std::uint32_t> spanning;    // triangles whose vertices share no cell
  std::uint64_t on_cell_boundary = 0;     // triangles that fit several cells (lie on a face)
  std::uint32_t max_per_cell = 0;
  std::uint64_t max_cell = 0;             // a cell with max_per_cell triangles
};
CellAssignment assign_triangles_to_cells(const SampleGrid& grid, const WorkMesh& mesh, int threads);
// Range [first, last) of cell `cell` in CellAssignment::cells (empty when it has no triangle).
std::pair<std::size_t, std::size_t> triangles_of_cell(const CellAssignment& a, std::uint64_t cell);

// Topology of the mesh piece inside one cell, computed combinatorially (cell_pieces.cpp).
struct PieceTopology {
  int components = 0, loops = 0, euler = 0;
  bool well_formed = true;          // every boundary edge on one cell face, manifold boundary,
                                    // consistent sides
  bool touches_grid_point = false;  // a vertex sits exactly on a cell corner
  std::string problem;              // why it is not well formed
  std::array<std::uint8_t, 8> corner_region{};  // canonical; all zero when not well formed
};
// Buffers analyze_piece reuses from cell to cell (one per worker).
struct PieceScratch {
  struct LocalEdge {
    std::uint32_t a, b;
  };
  std::vector<std::uint32_t> verts, roots, distinct_roots;
  std::vector<unsigned> mask;
  std::vector<LocalEdge> edges, boundary;
  std::vector<int> degree;
  std::vector<std::array<int, 2>> incident_face;
  DisjointSets components, loops;
};
PieceTopology analyze_piece(const Index3& cell, const std::uint32_t* triangles, std::size_t count,
                            const WorkMesh& mesh, PieceScratch& scratch);

// ---------------------------------------------------------------------------------------------
// The checks, in report order; each appends its VerifyCheck(s) (and offending cells) to `report`.

// A sum of non-negative finite doubles that does not depend on the order or the grouping of
// its terms: each term is added exactly, as an integer multiple of a power of two, into one
// 128-bit bin per exponent, and the bins are rounded to a double in one fixed order. The
// streamed verification sums the normals' areas slab by slab and must print what the
// in-memory pass prints.
class ExactSum {
 public:
  void add(double x);
  void add(const ExactSum& other);
  double value() const;

 private:
  __extension__ typedef unsigned __int128 Bin;
  std::vector<std::pair<int, Bin>> bins_;  // (exponent, sum of 53-bit mantissas), by exponent
};

// What the hygiene checks counted (over the owned items: see Ownership).
struct HygieneTally {
  WeldResult weld;
  std::uint64_t welded_vertices = 0, triangles = 0, zero = 0;
  ExactSum toward_decreasing, toward_increasing;
  std::uint64_t edges = 0, boundary = 0, holes = 0, nonmanifold = 0, interior = 0, misoriented = 0;
  std::uint64_t nonmanifold_vertices = 0, used_vertices = 0, duplicates = 0;
  void add(const HygieneTally& o);
};
// welded, degenerate_triangles, duplicate_triangles, manifold_edges, manifold_vertices, holes,
// orientation, normals (mesh_hygiene.cpp).
void check_hygiene(const SampleGrid& grid, const VolumeView& volume, const WorkMesh& mesh,
                   const WeldResult& weld, const VerifyOptions& options, int threads,
                   VerifyReport& report);
HygieneTally tally_hygiene(const SampleGrid& grid, const VolumeView& volume, const WorkMesh& mesh,
                           const WeldResult& weld, const VerifyOptions& options, int threads);
void report_hygiene(const HygieneTally& tally, const VerifyOptions& options, VerifyReport& report);
// triangles_per_cell (cell_checks.cpp).
struct CellSizeTally {
  std::uint32_t max_per_cell = 0;
  std::uint64_t max_cell = 0;  // the lowest cell with max_per_cell triangles
  std::uint64_t assigned = 0, spanning = 0, on_cell_boundary = 0;
  void add(const CellSizeTally& o);  // o: later cells
};
// The "subset" entry of a report for a filtered mesh (VerifyOptions::subset), the same for the
// in-memory and the streamed checks.
void add_subset_check(VerifyReport& report);

void check_cell_sizes(const SampleGrid& grid, const CellAssignment& cells, const VerifyOptions& options,
                      VerifyReport& report);
// Over the owned triangles and the cells of layers [k0, k1).
CellSizeTally tally_cell_sizes(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                               std::int64_t k0, std::int64_t k1);
void report_cell_sizes(const SampleGrid& grid, const CellSizeTally& tally, const VerifyOptions& options,
                       VerifyReport& report);
// crossings (crossings.cpp).
struct CrossingTally {
  std::uint64_t crossed = 0, missing = 0, extra = 0, uncrossed = 0, on_face = 0, outside = 0, interior = 0;
  std::uint64_t max_interior = 0;
  double worst_param = 0.0;
  void add(const CrossingTally& o);
};
void check_crossings(const SampleGrid& grid, const WorkMesh& mesh, int threads, VerifyReport& report);
// Over the owned vertices and the sample points of point layers [k0, k1).
CrossingTally tally_crossings(const SampleGrid& grid, const WorkMesh& mesh, int threads, std::int64_t k0,
                              std::int64_t k1);
void report_crossings(const CrossingTally& tally, VerifyReport& report);
// partition and topology (cell_checks.cpp).
// When every cell's mesh partition equals the truth's, the global regions are counted a z-layer
// at a time (two point layers in memory); otherwise two union-finds over every sample point
// compare them (16 bytes per point). Setting this makes check_cells take the second way
// always, so that tests can hold the two to the same report.
inline bool& always_full_partition_union_find() noexcept {
  static bool always = false;
  return always;
}
void check_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                 const VerifyOptions& options, int threads, VerifyReport& report);

// The regions of the sample points when every cell's mesh partition equals the truth's,
// counted a cell layer at a time (cell_checks.cpp): the union-find holds two point layers, and
// the upper layer's sets carry over to the next cell layer, so that slabs can be fed in order.
class LayerRegions {
 public:
  explicit LayerRegions(const Index3& dims);
  std::uint64_t regions = 0, black = 0;
  // Cell layers [k0, k1), after every layer below k0; `codes` holds (cell, packed truth
  // partition) in cell order for the cells of those layers that have one.
  void add(const SampleGrid& grid, const std::vector<std::pair<std::uint64_t, std::uint32_t>>& codes,
           std::int64_t k0, std::int64_t k1);

 private:
  Index3 dims_;
  DisjointSets sets_;
  std::vector<std::uint32_t> upper_of_, carried_;
};

// The two global partitions compared a cell layer at a time, for a mesh whose cells do not all
// join corners as the truth does (cell_checks.cpp). It gives check_cells' numbers without its
// 16 bytes per sample point: each partition is a union-find over the two point layers of the
// current cell layer whose sets stand for regions; a region records its first sample point (the
// one check_cells meets first) and the other partition's region of that point (its anchor), and
// every sample point is counted once into the pair (its true region, its mesh region). A point
// is in a region the mesh splits when its pair's mesh region is not its true region's anchor,
// in one it merges when its pair's true region is not its mesh region's anchor. A pair is
// settled as soon as regions that can no longer grow decide it, and then forgotten; what is
// held besides the two layers is the regions still open, the pairs not yet settled and the
// regions they name.
class PartitionCompare {
 public:
  using Codes = std::vector<std::pair<std::uint64_t, std::uint32_t>>;
  explicit PartitionCompare(const Index3& dims);
  // Cell layers [k0, k1), after every layer below k0; `truth` and `mesh` hold (cell, packed
  // corner partition) in cell order for the cells of those layers whose partition is not 0.
  void add(const SampleGrid& grid, const Codes& truth, const Codes& mesh, std::int64_t k0, std::int64_t k1);
  // The partition summary's global part and its verdict, after the last layer.
  std::string text() const;
  bool agree() const noexcept { return split_ == 0 && merged_ == 0; }
  // What it holds now, in bytes.
  std::uint64_t bytes() const noexcept;

  struct Region {
    std::uint64_t first;  // the region's first sample point
    std::uint32_t anchor;  // the other partition's region of that point
    std::uint8_t state;    // kClosed, kOpen, or (within a layer) kPending
    std::uint8_t black;
  };
  struct Pair {
    std::uint32_t t, m;
    std::uint8_t split_settled, merged_settled;
    std::uint64_t count;
  };

 private:
  void layer(const SampleGrid& grid, const Codes& truth, std::size_t& rt, const Codes& mesh, std::size_t& rm,
             std::int64_t k);
  void settle(bool last);
  Index3 dims_;
  std::uint64_t points_ = 0, true_regions_ = 0, black_ = 0, mesh_regions_ = 0, split_ = 0, merged_ = 0;
  std::uint64_t split_agree_ = 0, merged_agree_ = 0;
  bool started_ = false;
  DisjointSets slots_t_, slots_m_;
  std::vector<std::uint32_t> lower_t_, lower_m_;      // the region of each point of the lower layer
  std::vector<std::uint32_t> root_t_, root_m_;        // a slot root's region within a layer
  std::vector<Region> t_, m_;                         // the regions, by id
  std::vector<std::uint32_t> parent_t_, parent_m_;    // their union-find
  std::vector<Pair> pairs_;
};

// What the partition and topology checks counted over cell layers [k0, k1).
struct CellTally {
  std::uint64_t crossed = 0, analyzed = 0, topology_failed = 0, partition_failed = 0;
  std::uint64_t malformed = 0, touching = 0;
  std::int64_t true_c = 0, true_l = 0, true_chi = 0, mesh_c = 0, mesh_l = 0, mesh_chi = 0;
  std::vector<OffendingCell> topology_cells, partition_cells;  // the first max_listed_cells of each
  bool partitions_agree = true;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> codes;  // (cell, truth) for LayerRegions
  std::vector<std::pair<std::uint64_t, std::uint32_t>> mesh_codes;  // (cell, mesh), when asked for
  // A slab's offending cells by the whole volume's chunk of cells they are in (each chunk lists
  // its first max_listed_cells), which add() cuts as the whole volume's chunks are cut.
  std::vector<std::pair<std::uint64_t, OffendingCell>> listed;
  std::uint64_t chunk_ = ~std::uint64_t{0}, chunk_listed_ = 0;
  void add(CellTally&& o, std::size_t cap);
};
// `mesh_codes`: keep the mesh's partitions too (for PartitionCompare).
CellTally tally_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                      const VerifyOptions& options, int threads, std::int64_t k0, std::int64_t k1, bool mesh_codes);
// partition and topology from the tally; `global` is the global comparison's part of the
// partition summary and `global_ok` its verdict.
void report_cells(CellTally&& tally, const std::string& global, bool global_ok, const VerifyOptions& options,
                  VerifyReport& report);
// The partition summary's global part when every cell agrees ("; globally ...").
std::string agreeing_regions_text(const LayerRegions& regions);
// The global part of the partition summary from the two partitions' counts.
std::string global_regions_text(std::uint64_t true_regions, std::uint64_t black, std::uint64_t mesh_regions,
                                std::uint64_t split, std::uint64_t merged);
inline constexpr std::uint64_t kGlobalPartitionLimit = std::uint64_t{1} << 31;
inline constexpr const char* kGlobalPartitionSkipped = "; global union-find skipped (more than 2^31 sample points)";
// geometry (geometry.cpp).
struct GeometryTally {
  std::uint64_t mesh_samples = 0, mesh_far = 0, surface_samples = 0, surface_far = 0, displaced = 0;
  double largest = 0.0;
  void add(const GeometryTally& o);
};
void check_geometry(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                    int threads, double max_displacement, VerifyReport& report);
// Over the owned vertices and triangles and the sample points of point layers [k0, k1).
GeometryTally tally_geometry(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                             int threads, double max_displacement, std::int64_t k0, std::int64_t k1);
void report_geometry(const GeometryTally& tally, double max_displacement, VerifyReport& report);

// self_intersections (self_intersections.cpp, the only file that uses CGAL).
// One intersecting pair as the report lists it: input triangle indices (first < second), their
// input vertices and cells (kNoPairCell when a triangle spans cells).
inline constexpr std::uint64_t kNoPairCell = ~std::uint64_t{0};
struct PairInfo {
  std::array<std::uint64_t, 2> triangles{};
  std::array<Triangle, 2> vertices{};
  std::array<std::uint64_t, 2> cells{kNoPairCell, kNoPairCell};
};
struct SelfIntersectionTally {
  bool by_cell = true;  // the pairs were searched cell by cell (every owned triangle in its cell)
  std::uint64_t tested = 0, degenerate = 0;
  std::vector<PairInfo> pairs;  // input indices of the given mesh
  std::vector<std::pair<std::uint64_t, std::array<double, 8>>> cell_values;  // of the pairs' cells
};
// Over the owned triangles and the runs of cell layers [k0, k1): cell by cell (by_cell false
// and no pairs when the mesh does not allow it), or with `boxes` the pairs of overlapping boxes
// whose overlap's lowest corner lies in those layers (by_cell false): the pairs, and the count,
// the in-memory uniform grid tests, whatever the grid, since it tests each such pair once.
SelfIntersectionTally tally_self_intersections(const SampleGrid& grid, const WorkMesh& mesh,
                                               const CellAssignment& cells, const Mesh& input, int threads,
                                               std::int64_t k0, std::int64_t k1, bool boxes = false);
// The check from every pair (sorted by triangles), the pairs' cells' values and the counts.
void report_self_intersections(const SampleGrid& grid, SelfIntersectionTally&& tally, const VerifyOptions& options,
                               VerifyReport& report);
void check_self_intersections(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                              const Mesh& input, const VerifyOptions& options, int threads,
                              VerifyReport& report);

// The volume of {F >= t} ∩ box in cell units (closed_checks.cpp): non-crossed cells exactly, each
// crossed cell by the exact length along z integrated with a 16 x 16 midpoint rule; `error` is
// the sum over crossed cells of |16 x 16 - 8 x 8|, the rule's own error estimate.
struct SolidVolume {
  double volume = 0.0, error = 0.0;
  std::uint64_t crossed_cells = 0;
};
SolidVolume integrate_black_volume(const SampleGrid& grid, int threads);

// A check's result: passed when nothing failed (mesh_hygiene.cpp).
VerifyCheck make_check(std::string name, std::uint64_t tested, std::uint64_t failed, std::string summary);

// verify_mesh with options.closed (closed_checks.cpp); options already validated.
VerifyReport verify_closed(const VolumeView& volume, double iso, const Mesh& mesh, const VerifyOptions& options,
                           int threads);

// ---------------------------------------------------------------------------------------------
// Streamed verification (verify_streaming.cpp).

// Point layers [k0, k1) of the volume as a view: into the caller's volume, or read into
// `buffer` (`copies`: those bytes count against the limit).
struct SlabLoader {
  std::function<VolumeView(std::int64_t k0, std::int64_t k1, std::vector<std::byte>& buffer)> read;
  bool copies = false;
  VolumeView operator()(std::int64_t k0, std::int64_t k1, std::vector<std::byte>& buffer) const {
    return read(k0, k1, buffer);
  }
};
// The checks of verify_mesh (options.closed false, options validated, poll active) a slab of
// cell layers at a time within `limit` bytes of working memory; the report verify_mesh gives.
// Error(too_large) naming the minimum when one cell layer does not fit.
VerifyReport verify_streamed(const VolumeView& geometry, const SlabLoader& load, double iso, const Mesh& mesh,
                             const VerifyOptions& options, int threads, std::uint64_t limit, ProgressPoll& poll);
// verify_streamed of a mesh read in passes (VerifyMeshPasses) and spilled to a temporary file
// in slab buckets instead of held: options.memory_limit (less mesh.held_elsewhere) counts the
// z per vertex, the buckets' buffers and one slab.
VerifyReport verify_spilled(const VolumeView& geometry, const SlabLoader& load, double iso,
                            const VerifyMeshPasses& mesh, const VerifyOptions& options, int threads,
                            ProgressPoll& poll);
// Tests: the bytes the last verify_spilled wrote to its spill file (0 before it spilled).
std::uint64_t& spilled_bytes() noexcept;
// Tests: a disk that is full past this many bytes of spill file (0: the real disk).
std::uint64_t& spill_capacity() noexcept;
// Tests: stream with this many cell layers per slab, whatever the limit (0: by the limit).
std::int64_t& forced_slab_layers() noexcept;
// Tests: the most the last streamed run's partition comparison held after a slab (0: none).
std::uint64_t& peak_partition_bytes() noexcept;
// Tests: the slabs the last streamed run checked.
std::int64_t& streamed_slabs() noexcept;
// Tests: why the last streamed run fell back to the in-memory checks; nullptr: every mesh streams
// now, and the tests hold it to that.
const char*& fallback_reason() noexcept;
// require_finite on layers [first_layer, ...) of a volume of `dims`, naming the sample by its
// place in the whole volume.
void require_finite_layers(const VolumeView& layers, std::int64_t first_layer, const Index3& dims);

// A byte count as --memory-limit takes it, rounded up: "6.2G", "350M".
std::string byte_size_text(std::uint64_t bytes);

// "1234567" -> "1,234,567" for report lines.
std::string group_digits(std::uint64_t n);

}  // namespace saddle::verify_detail

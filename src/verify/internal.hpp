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
inline void poll_progress() {
  if (ProgressPoll* p = active_poll(); p && !p->poll(p->in_stage())) p->throw_if_stopped("verify");
}
inline void poll_progress(std::size_t item) {
  if ((item & 0xFFFF) == 0) poll_progress();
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
    if (contiguous_) return sample(static_cast<std::int64_t>(point));
    const Index3 p = point_of_index(point);
    return value(p[0], p[1], p[2]);
  }
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const noexcept {
    return sample(i * strides_[0] + j * strides_[1] + k * strides_[2]);
  }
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

// The mesh after welding, in index coordinates.
struct WorkMesh {
  std::vector<std::array<double, 3>> index_pos;   // per welded vertex, index coordinates
  std::vector<VertexInfo> info;                   // per welded vertex
  std::vector<Triangle> triangles;                // welded indices, repeated-index ones removed
  std::vector<std::uint8_t> used;                 // per welded vertex: referenced by a triangle
  std::vector<std::uint32_t> source_triangle;     // per triangle: its index in the input mesh
};

struct WeldResult {
  std::uint64_t duplicate_vertices = 0;   // input vertices merged into another
  std::uint64_t unreferenced = 0;         // input vertices no triangle uses
  std::uint64_t repeated_index_input = 0; // triangles with a repeated index as given
  std::uint64_t collapsed_by_weld = 0;    // triangles whose corners merged when welding
};

// Maps positions to index coordinates, welds coincident vertices, classifies each vertex.
WorkMesh build_work_mesh(const SampleGrid& grid, const VolumeView& volume, const Mesh& mesh,
                         const VerifyOptions& options, int threads, WeldResult& weld);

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

// welded, degenerate_triangles, duplicate_triangles, manifold_edges, manifold_vertices, holes,
// orientation, normals (mesh_hygiene.cpp).
void check_hygiene(const SampleGrid& grid, const VolumeView& volume, const WorkMesh& mesh,
                   const WeldResult& weld, const VerifyOptions& options, int threads,
                   VerifyReport& report);
// triangles_per_cell (cell_checks.cpp).
void check_cell_sizes(const SampleGrid& grid, const CellAssignment& cells, const VerifyOptions& options,
                      VerifyReport& report);
// crossings (crossings.cpp).
void check_crossings(const SampleGrid& grid, const WorkMesh& mesh, int threads, VerifyReport& report);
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
// geometry (geometry.cpp).
void check_geometry(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                    int threads, double max_displacement, VerifyReport& report);

// self_intersections (self_intersections.cpp, the only file that uses CGAL).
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

// A byte count as --memory-limit takes it, rounded up: "6.2G", "350M".
std::string byte_size_text(std::uint64_t bytes);

// "1234567" -> "1,234,567" for report lines.
std::string group_digits(std::uint64_t n);

}  // namespace saddle::verify_detail

#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "accel/cell_rows.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"

namespace saddle::array_values {
struct Layout;
}

namespace saddle::pipeline {

// Workers for a requested thread count (0: all hardware threads).
int worker_count(int requested);

// The clamp of edge parameters into [c, 1 - c] (pipeline.cpp): the closing of a surface on the
// box (closed.cpp) recomputes the positions of the vertices on the box faces with it.
double edge_clamp();

// How the cell layers are cut into units of work. Internal (tests only): the public API lets
// TBB choose, with at most as many workers as hardware threads, so a small machine could
// never exercise a many-slab decomposition.
struct Partition {
  // 0: TBB's automatic partition. N > 0: exactly N contiguous slabs of layers (some empty
  // when N exceeds the layer count), run by up to N workers whatever the hardware.
  int slabs = 0;
};

// What each vertex and triangle lies on, recorded for the passes that move vertices after
// extraction (extract/smooth.hpp); only when asked for, so plain extraction pays nothing.
struct Carriers {
  // Edge vertex: 3 * (linear index of the edge's lower sample) + axis. Interior vertex:
  // kInteriorBit | linear index of its cell's corner 0.
  static constexpr std::uint64_t kInteriorBit = std::uint64_t{1} << 63;
  Buffer<std::uint64_t> vertex;
  Buffer<std::uint64_t> triangle_cell;  // linear index of the cell's corner 0
};

// ---- Working memory kept between runs (saddle/extract.hpp, "Working memory") ------------

// A run's working storage besides its mesh: per-layer counts, records and prefix sums, and
// per-worker scratch (pipeline.cpp).
struct Workspace;

// Workspaces given back by runs that ended, for the next runs to reuse: as many as runs held
// at once, while the idle bytes of every pool of the process together stay under
// working_memory_limit(). Thread-safe. Pools register themselves, so that
// release_working_memory() reaches every one.
class WorkspacePool {
 public:
  WorkspacePool();
  ~WorkspacePool();  // frees its idle workspaces
  WorkspacePool(const WorkspacePool&) = delete;
  WorkspacePool& operator=(const WorkspacePool&) = delete;

  // The workspace given back last (its pages are the likeliest to be warm), or a new one.
  std::unique_ptr<Workspace> take();
  // Keeps `w` idle if it fits under the limit, first freeing this pool's oldest idle
  // workspaces that stand in the way; otherwise frees it.
  void give_back(std::unique_ptr<Workspace> w) noexcept;
  // Frees every idle workspace; returns their bytes.
  std::uint64_t release() noexcept;
  std::uint64_t idle_bytes() const noexcept;

 private:
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Workspace>> idle_;  // oldest first
  std::uint64_t idle_bytes_ = 0;
};

// The pool of the one-shot entry points (extract(), extract_array_order()). Never destroyed:
// a call may come from a thread that outlives main().
WorkspacePool& shared_workspaces();

// Runs the pipeline on the bricks marked in `active` (nullptr: all bricks, a plain scan).
// The volume must already have passed require_valid_view and require_finite. Throws
// Error(cancelled) when options.progress asks to stop. `carriers`, when given, is filled for
// every vertex and triangle. The working storage comes from `workspaces` (nullptr: the
// shared pool) and goes back to it when the run returns; a run that throws frees it.
// `layout`, when given (extract_array_order without a mask: index frame, normals on, values
// off), has the vertex writer write positions and normals in its array-axis layout and fill
// `values` with scikit-image's measure (extract/array_values.hpp).
Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats, const Partition& partition = {}, Carriers* carriers = nullptr,
         WorkspacePool* workspaces = nullptr, const array_values::Layout* layout = nullptr);
// The same over the cell rows and bricks of `rows` (accel/cell_rows.hpp), which must cover
// every crossed cell.
Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const accel::CellRows& rows,
         ExtractStats* stats, const Partition& partition = {}, Carriers* carriers = nullptr,
         WorkspacePool* workspaces = nullptr, const array_values::Layout* layout = nullptr);
inline Mesh run(const Volume& volume, double iso, const ExtractOptions& options,
                const std::vector<std::uint8_t>* active, ExtractStats* stats, const Partition& partition = {},
                Carriers* carriers = nullptr, WorkspacePool* workspaces = nullptr) {
  return run(volume.view(), iso, options, active, stats, partition, carriers, workspaces);
}

// ---- Out-of-core: the same pipeline over z-slabs (extract/stream.cpp drives it) ----------

// What run_slabs asks of its caller: samples a range of point layers at a time, and a place
// for each finished part of every surface.
class SlabFeed {
 public:
  virtual ~SlabFeed() = default;
  // Point layers [z0, z1) of the volume, x fastest (the geometry's contiguous strides), valid
  // until the next call. Calls come with increasing ranges, each overlapping the last by the
  // ghost layers.
  virtual const std::byte* layers(std::int64_t z0, std::int64_t z1) = 0;
  // The next part of surface `surface`: `chunk` holds vertices [first_vertex, first_vertex +
  // vertices) of the mesh followed (SlabPlan::write_top) by the edge vertices of the next cell
  // layer, and the triangles that follow the previous part's; its indices are global.
  virtual void emit(std::size_t surface, const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices) = 0;
  // With SlabPlan::part_vertices: the parts of `surface` emitted from now on belong to its part
  // number `part` (0, 1, ...), a mesh of its own, numbered from 0. Called before the part's
  // first emit, part 0 included; the part begins with cell layer `first_layer`.
  virtual void begin_part(std::size_t surface, std::size_t part, std::int64_t first_layer) {
    (void)surface;
    (void)part;
    (void)first_layer;
  }
};

// The most vertices one mesh (or one part of a split mesh) may number: 2^32 - 2, the last
// 32-bit index kept free. SADDLE_TEST_INDEX_LIMIT=N (decimal, smaller) lowers it, so that the
// tests can reach the limit and the split with small volumes (docs/scaling.md).
std::uint64_t vertex_index_limit();
// The most triangles a binary STL file counts: 2^32 - 1, or the lowered vertex limit + 1.
std::uint64_t stl_triangle_limit();
// 4294967294 as "4,294,967,294", for messages.
std::string grouped(std::uint64_t n);

struct SlabPlan {
  std::int64_t slab_layers = 64;   // cell layers per slab (>= 1)
  std::uint64_t output_bytes = 0;  // most bytes of mesh arrays held at once (0: a slab's worth)
  // Parts also carry the positions of the next layer's edge vertices, which their triangles
  // use (STL writes positions per facet).
  bool write_top = false;
  // The range of cell layers to run, [first_layer, end_layer) (end_layer < 0: to the last),
  // and the numbers of its first vertex and triangle: what a rank of a distributed run holds,
  // its bases being the exclusive prefix sums of the other ranks' totals. With count_only the
  // range is only counted (no part is emitted), which gives those totals.
  std::int64_t first_layer = 0, end_layer = -1;
  std::uint64_t first_vertex = 0, first_triangle = 0;
  bool count_only = false;
  // Split every surface into parts of consecutive cell layers, each a mesh numbered from 0
  // (docs/scaling.md, "Past 2^32 - 2 vertices"): a part takes the next cell layer while its
  // vertices, with a reserve of 3 nx ny for the edge vertices it shares with the next layer,
  // number at most part_vertices, and its triangles at most part_triangles (0: any number). A
  // part ends with the shared edge vertices its triangles use, which the next part numbers
  // again. The cut depends on the layers' counts alone, never on slabs or threads. 0: one mesh.
  // Only for a run of every layer (first_layer 0, end_layer -1, bases 0), or of a range given its
  // cut (part_firsts below); a count_only run of a range just counts, past the vertex limit too.
  std::uint64_t part_vertices = 0, part_triangles = 0;
  // A split of a range whose cut is given (a rank's layers of a distributed split; one surface
  // only): the first cell layer of every part over the whole volume, as cut_parts gives it, and
  // the numbers in the unsplit mesh of the first vertex and triangle of the part holding
  // first_layer. Empty: the cut is decided as the layers are counted, which needs every layer.
  std::vector<std::int64_t> part_firsts;
  std::uint64_t part_first_vertex = 0, part_first_triangle = 0;
  // Point layers read besides a slab's own [a, b]: below a for the central differences of
  // normals, above b for counting the next layer (and its normals with write_top).
  static std::int64_t ghost_below(const ExtractOptions& options);
  static std::int64_t ghost_above(const ExtractOptions& options, bool write_top);
};

// One cell layer's counts, what a split's cut depends on: its vertices (edge and interior),
// its edge vertices (those a part ending below it keeps as well), its triangles.
struct LayerTally {
  std::uint64_t vertices = 0, edge_vertices = 0, triangles = 0;
};

// Vertices and triangles of one surface in the layers a run covered, and per cell layer.
struct SlabTotals {
  std::uint64_t vertices = 0, triangles = 0;
  std::vector<LayerTally> layers;  // the run's cell layers [first_layer, end), in order
};

// Whether a part of a split (SlabPlan::part_vertices) holds its layers: `vertices` and
// `triangles` of their own, and the `shared` edge vertices of the layer after its last.
bool part_holds(const SlabPlan& plan, std::uint64_t vertices, std::uint64_t shared, std::uint64_t triangles);
// Error(too_large) for a cell layer whose `vertices` (with the `shared` ones of the next layer)
// are more than a part of `part_vertices` holds.
Error layer_exceeds_part(double iso, std::int64_t layer, std::uint64_t vertices, std::uint64_t shared,
                         std::uint64_t part_vertices);
// The cut run_slabs makes of the surface at `iso` whose every cell layer counts `layers`: the
// first layer of each part, from 0. Throws layer_exceeds_part's error for the first layer
// that alone does not fit a part.
std::vector<std::int64_t> cut_parts(const SlabPlan& plan, const std::vector<LayerTally>& layers, double iso);

// Runs the pipeline over slabs of plan.slab_layers cell layers read through `feed`, for every
// threshold in one pass, handing each surface's parts to feed.emit in vertex order. The parts
// joined are, byte for byte, run()'s mesh for the same options (closed, smooth and
// interpolant ignored: callers refuse them); the parts of consecutive layer ranges, each run
// with the totals of those before as its bases, join to the same mesh. `totals`, when given,
// receives each surface's counts over the range. Throws what run() throws, and
// Error(too_large) when one cell layer's mesh exceeds plan.output_bytes.
std::vector<ExtractStats> run_slabs(const VolumeView& geometry, const std::vector<double>& isos,
                                    const ExtractOptions& options, const SlabPlan& plan, SlabFeed& feed,
                                    const Partition& partition = {}, std::vector<SlabTotals>* totals = nullptr);

}  // namespace saddle::pipeline

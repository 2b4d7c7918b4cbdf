// saddle — isosurface extraction.
//
// Three methods (docs/algorithms.md):
//   mc      classic marching cubes (Lorensen & Cline 1987): ambiguous faces resolved by the
//           colour in the minority, complement symmetric. Can leave cracks.
//   greedy  Natarajan 1991, Appendix A: every ambiguity resolved toward joining the white
//           corners. Crack-free, not topologically correct.
//   saddle  Natarajan 1991, Propositions 1-3, completed to the full trilinear topology: the
//           asymptotic decider on faces and an exact interior test. The default.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "saddle/io.hpp"
#include "saddle/mesh.hpp"
#include "saddle/progress.hpp"
#include "saddle/volume.hpp"

namespace saddle {

enum class Method : std::uint8_t { mc, greedy, saddle };
std::string_view method_name(Method m);
std::optional<Method> parse_method(std::string_view name);

// Where vertices are placed (docs/algorithms.md, "Trimonotonic interpolants"). The topology
// decisions are those of the trilinear interpolant in every case: a trimonotonic interpolant
// F(w(x), w(y), w(z)) with a strictly increasing weight w of [0, 1] onto itself has the same
// sign pattern, face decisions and interior connections in every cell.
//   trilinear   vertices on the trilinear surface (the default)
//   smoothstep  vertices on the surface of F(w(x), w(y), w(z)), w(u) = 3u^2 - 2u^3, a C^1
//               interpolant of the samples
enum class Interpolant : std::uint8_t { trilinear, smoothstep };
std::string_view interpolant_name(Interpolant i);
std::optional<Interpolant> parse_interpolant(std::string_view name);

struct ExtractOptions {
  Method method = Method::saddle;
  bool normals = false;   // per-vertex normals from the gradient (in `frame`, unit length)
  bool values = false;    // per-vertex interpolated sample value (always the threshold, or
                          // the clamped position's value)
  bool flip = false;      // reverse orientation: normals toward black (increasing values)
  // Close the surface on the volume's box faces, so that every component is a closed,
  // oriented, manifold surface bounding the solid {F >= iso} ∩ box ({F < iso} ∩ box with
  // flip). The caps are the solid's part of each box face, bounded by the surface's own
  // boundary edges there (for the saddle method: the asymptotic decider of the face's bilinear
  // interpolant), welded to it; their vertices at sample points come after the surface's, their
  // triangles after its triangles, so the open mesh is a prefix of the closed one. Cap vertices
  // get the box's outward normal (`normals`) and their sample value (`values`). Needs a
  // crack-free method: Error(usage) for Method::mc, whose ambiguous interior faces can crack.
  bool closed = false;
  // Frame of the positions and normals. world: origin + D · (spacing ∘ index), D the volume's
  // direction matrix, in the file's own space (LPS for NRRD/MetaImage, RAS for NIfTI); the
  // winding is reversed when det D < 0, so that in every frame the right-hand-rule normal and
  // the gradient normal point from >= iso toward < iso (toward >= iso with flip).
  // axis_aligned: origin + spacing ∘ index (D ignored). index: sample indices.
  Frame frame = Frame::world;
  int threads = 0;        // 0: all hardware threads
  Interpolant interpolant = Interpolant::trilinear;
  // Constrained Taubin smoothing, this many λ/μ iterations (0: none; docs/algorithms.md,
  // "Constrained smoothing"): every edge vertex stays on its own crossed grid edge and every
  // interior vertex inside its cell, at least kSmoothMargin of a cell from their ends and
  // faces; moves that would make two triangles of a cell cross or collapse are backed off.
  // The topology certificate is kept. With smoothing or a non-trilinear interpolant, `normals`
  // are the area-weighted normals of the triangles around each vertex and `values` the
  // interpolant's value at the vertex.
  int smooth = 0;
  // Called on the calling thread with non-decreasing fractions ending at 1, at least every
  // ~20 ms of work; may be empty. A callback returning false stops the extraction, which
  // then throws Error(cancelled) (saddle/progress.hpp).
  Progress progress;
};

struct ExtractStats {
  std::uint64_t crossed_cells = 0;       // cells with corners of both colours
  std::uint64_t ambiguous_cells = 0;     // cells that needed a face or interior decision
  std::uint64_t interior_vertices = 0;   // vertices placed inside cells
  std::uint32_t max_triangles_per_cell = 0;
  std::uint64_t visited_bricks = 0;      // bricks the min-max octree let through
  std::uint64_t total_bricks = 0;
  // Vertices moved after extraction (smoothing, a non-trilinear interpolant) that had to stay
  // where they were at least once because the move would have made a cell's triangles cross
  // or collapse.
  std::uint64_t held_vertices = 0;
  double smooth_seconds = 0.0;           // of `seconds`, the time spent moving vertices
  double seconds = 0.0;
};

// How far (in cells) moved vertices keep from the samples at the ends of their edge and from
// the faces of their cell: 1/256, the extractor's own clamp, more than verify's default edge
// tolerance (1e-3), so that a moved vertex is never taken for one on a neighbouring edge.
inline constexpr double kSmoothMargin = 1.0 / 256.0;

// Extracts the isosurface F = iso. Throws Error(usage) for a non-finite iso, a negative `smooth` or an
// impossible --closed request (mc, moved vertices), Error(bad_input)
// for an empty (default-constructed) volume, a view require_valid_view refuses or NaN/Inf
// samples (first index in the message), Error(too_large) when the mesh would need more than
// 2^32-1 vertices, Error(cancelled) when options.progress asked to stop.
//
// A VolumeView is read in place through its strides, whatever their order and signs: the mesh
// is byte for byte the one extract() returns for a contiguous copy of the same samples (same
// dims, spacing, origin, direction). `extract(volume)` is `extract(volume.view())`.
//
// The result owns its arrays (saddle/mesh.hpp): moving the Mesh into a heap object moves the
// buffers without copying them, which is how a caller shares them with another runtime.
//
// Orientation: triangles wind counter-clockwise seen from the side where F < iso, so their
// right-hand normals (and the --normals gradient normals) point from F >= iso toward F < iso,
// i.e. toward decreasing values; `flip` reverses both. For a signed distance field that is
// negative inside, pass iso 0 and flip = true to get outward normals.
//
// Thread safety: extract() may run concurrently from several threads, on the same volume or
// not, as long as no thread modifies the volume meanwhile.
Mesh extract(const VolumeView& volume, double iso, const ExtractOptions& options = {},
             ExtractStats* stats = nullptr);
Mesh extract(const Volume& volume, double iso, const ExtractOptions& options = {},
             ExtractStats* stats = nullptr);

// Meshes in a NumPy array's axis order, laid out as scikit-image's marching_cubes returns them.
//
// A NumPy caller indexes samples as volume[k, j, i] (i = x, the view's fastest axis).
// extract_array_order() gives the mesh of extract() with
//   positions  scale · (k, j, i): columns in array-axis order (index frame of `volume`),
//   triangles  wound by the right-hand rule in those columns toward increasing values (`descent`,
//              scikit-image's default: its left-hand rule toward decreasing values) or toward
//              decreasing values (`descent` false, scikit-image's 'ascent'),
//   normals    always: unit index-space normals toward decreasing values, (k, j, i) columns,
//   values     always: scikit-image's measure — for each vertex the largest spread
//              max(0, max(v - iso)) - min(0, min(v - iso)) of the corner samples v (as float32)
//              of the cells whose triangles use it,
// written in that layout by the extraction's vertex writer (with a mask: finished in place by
// one parallel pass over the kept vertices), with no further pass or copy, so a binding hands
// them over as they are.
// The vertices and triangles are those of extract() in the same order (less those a mask
// drops), the same for any thread count.
struct ArrayOrderOptions {
  Method method = Method::saddle;
  double scale = 1.0;    // > 0; scikit-image's step_size, for a view of every step-th sample
  bool descent = true;
  // Optional, with volume's dims and a 1-byte type: the cell with lowest corner (i, j, k) is kept
  // when the mask is nonzero at its highest corner (i + 1, j + 1, k + 1), scikit-image's rule.
  // Triangles of other cells are dropped, then the vertices no kept triangle uses (the others
  // keep their order).
  const VolumeView* mask = nullptr;
  int threads = 0;       // 0: all hardware threads
  Progress progress;     // as ExtractOptions::progress
};

// Throws what extract() throws, and Error(usage) for a scale that is not finite and positive or a
// mask of other dims or type.
Mesh extract_array_order(const VolumeView& volume, double iso, const ArrayOrderOptions& options = {},
                         ExtractStats* stats = nullptr);

// ---- Working memory kept between extractions ----------------------------------------------
//
// An extraction's working storage besides its mesh (one 8-byte record per crossed cell, the
// per-layer counts, and per worker thread a few slices of vertex ids and colours) is kept when
// the call returns, for the next call to reuse: a warm call then neither allocates it nor pays
// the page faults of fresh memory (glibc returns large blocks to the system on every free, and
// a fault costs microseconds on a virtual machine). extract() and extract_array_order() draw
// from one process-wide pool, each Extractor from its own, freed with it. A pool keeps one
// workspace per call that ran at once; a call that throws frees its own. Reuse never changes a
// mesh: every call returns the bytes it would return in a fresh process.
//
// Bound: the idle working memory of all pools together stays at or under
// working_memory_limit() (default kDefaultWorkingMemoryLimit). A call whose workspace does not
// fit, after its pool's older idle workspaces are freed, frees it when it returns. A call keeps
// only what its own run needed (the records of its volume's layers, scratch for its rows and
// threads, none of it more than about twice its use), so a smaller volume after a larger one
// gives most of the larger one's back. Out-of-core passes (extract_stream) keep nothing.
inline constexpr std::uint64_t kDefaultWorkingMemoryLimit = std::uint64_t{256} << 20;  // 256 MiB
// Idle working memory held now, in bytes, by every pool of the process.
std::uint64_t retained_working_memory() noexcept;
std::uint64_t working_memory_limit() noexcept;
// Sets the limit for the workspaces given back from now on (0: keep none); when more than the
// new limit is idle, all of it is freed at once.
void set_working_memory_limit(std::uint64_t bytes) noexcept;
// Frees the idle working memory of every pool (the process-wide one and every Extractor's);
// returns the bytes freed. Calls running meanwhile keep theirs and give it back as usual.
std::uint64_t release_working_memory() noexcept;

// Holds a volume's min-max octree so that several thresholds reuse it.
//
// Lifetime: the Extractor keeps a view of the samples, not a copy (volumes are often
// gigabytes); they must outlive the Extractor and stay unchanged while it is used. A
// temporary Volume would be destroyed at the end of the constructor's full-expression, so
// constructing from an rvalue Volume does not compile. A view's owner can instead be handed
// over as `keep_alive`, which the Extractor holds (shares) until it is destroyed: a Python
// array, a std::shared_ptr<std::vector<float>>, a shared_ptr<const Volume>.
//
// `progress` watches the NaN/Inf scan and the octree build (fractions from 0 to 1) and may
// stop them: the constructor then throws Error(cancelled).
//
// Thread safety: extract() is const and may be called concurrently from several threads on one
// Extractor (the octree is only read; each call has its own worker arena and workspace);
// every call returns the same mesh it would return alone.
//
// Working memory: the Extractor keeps its calls' workspaces between calls (see "Working
// memory kept between extractions" above), within the process-wide limit, until it is
// destroyed or release_working_memory() is called.
class Extractor {
 public:
  // Builds the octree; throws as extract() does for an empty volume, an invalid view or
  // NaN/Inf samples.
  explicit Extractor(const Volume& volume, int threads = 0, Progress progress = {});
  Extractor(const Volume&& volume, int threads = 0, Progress progress = {}) = delete;  // catches every rvalue
  explicit Extractor(const VolumeView& volume, int threads = 0, std::shared_ptr<const void> keep_alive = {},
                     Progress progress = {});
  ~Extractor();
  Extractor(const Extractor&) = delete;
  Extractor& operator=(const Extractor&) = delete;

  Mesh extract(double iso, const ExtractOptions& options = {}, ExtractStats* stats = nullptr) const;

  // The samples this Extractor reads (a view of the Volume it was built from).
  const VolumeView& volume() const noexcept;
  double octree_build_seconds() const noexcept;
  std::uint64_t octree_bytes() const noexcept;
  // Idle working memory this Extractor keeps for its next calls, in bytes.
  std::uint64_t working_memory_bytes() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- Out-of-core extraction: z-slabs read on demand, meshes written as they are made ---------
//
// A SlabSource (saddle/io.hpp, open_slab_source) is read a slab of z-layers at a time, with
// the ghost layers the cells and the normals' central differences need; every threshold is
// extracted in the same pass, and each surface streams into its own file. The files are byte
// for byte those write_mesh(extract(volume, iso, options)) writes, for every slab size and
// thread count (docs/algorithms.md, "Streaming slabs"). A rank of a distributed run is the same
// loop over its own range of slabs.

// One surface of a streaming pass.
struct StreamTarget {
  double iso = 0.0;
  std::filesystem::path path;  // written atomically (a temporary file, then rename)
  MeshWriteOptions write;      // format (PLY, STL, OBJ, OFF), ascii; progress is not called
  int fd = -1;                 // >= 0: written to this open descriptor instead, `path` naming it
};

struct StreamOptions {
  // Peak resident memory of the whole process (bytes; what /proc reports as VmHWM) the pass
  // keeps under: the slab size is chosen from it. 0: no limit, slabs of `slab_layers`.
  std::uint64_t memory_limit = 0;
  std::int64_t slab_layers = 0;  // cell layers per slab without a limit (0: 64)
  // > 0: every surface is written as parts by z-range, each a mesh of at most this many
  // vertices (<= 4,294,967,294), in the files part_path(target, 0), part_path(target, 1), ...
  // (docs/scaling.md, "Past 2^32 - 2 vertices"). The cut depends on the surface alone, never on
  // the limit or the threads. Not for a target written to a descriptor (fd >= 0).
  std::uint64_t split_vertices = 0;
};

// The most vertices one mesh file (or one part of a split) may number: 4,294,967,294 (2^32 - 2),
// or less under the tests' SADDLE_TEST_INDEX_LIMIT (docs/scaling.md).
std::uint64_t max_mesh_vertices();

// Part `part` of a split target: "mesh.ply" -> "mesh-part0.ply", "mesh-part1.ply", ...
std::filesystem::path part_path(const std::filesystem::path& target, std::size_t part);

// One part of a split surface, as written.
struct StreamPart {
  std::filesystem::path path;
  std::uint64_t vertices = 0, triangles = 0, bytes_written = 0;
  std::int64_t first_layer = 0, end_layer = 0;  // its cell layers [first_layer, end_layer)
};

// How a pass will run (plan_stream): its slabs and its memory.
struct StreamPlan {
  std::int64_t slab_layers = 0;     // cell layers per slab
  std::uint64_t slab_bytes = 0;     // the sample buffer: a slab and its ghost layers
  std::uint64_t output_bytes = 0;   // the most bytes of mesh arrays held at once (0: unbounded)
  std::uint64_t estimated_peak = 0; // the peak resident memory the plan allows for
  // Memory for the sections written after the vertices (faces; OBJ normals), held until
  // their offset is known and then written once; what does not fit is spooled to disk and
  // copied (0 without a memory limit: everything after the vertices is spooled).
  std::uint64_t hold_bytes = 0;
  std::uint64_t minimum_limit = 0;  // the smallest memory limit that holds one slab now
  // The limit a refusal suggests: the minimum in whole MiB and 4 MiB more for what the
  // process holds when it plans, which varies between launches (libraries' pages, the heap).
  std::uint64_t suggested_limit = 0;
};

struct StreamStats {
  StreamPlan plan;
  std::vector<ExtractStats> surfaces;  // per target, in order
  // Per target: over all its parts when split (vertices then count the shared ones once per
  // part holding them).
  std::vector<std::uint64_t> vertices, triangles, bytes_written;
  std::vector<std::vector<StreamPart>> parts;  // per target, with StreamOptions::split_vertices
  std::int64_t slabs = 0;
  std::uint64_t bytes_read = 0;  // sample bytes, ghost layers read once
  double read_seconds = 0.0, write_seconds = 0.0, seconds = 0.0;
  // Parts of write_seconds: the files' completion at the end (headers, the spooled sections
  // copied into place), and the time the extraction waited for the writing thread (the disk
  // or the page cache slower than the extraction).
  double finish_seconds = 0.0, write_wait_seconds = 0.0;
  // Per target: bytes of the later sections written once from memory at their offset, and
  // those that went through a spool (written twice); the most bytes held at once, in all.
  std::vector<std::uint64_t> held_bytes, spooled_bytes;
  std::uint64_t held_peak_bytes = 0;
};

// The slabs and memory of a pass over `geometry` (a SlabSource's) for `targets` surfaces
// with these options: with a memory limit, the largest slab whose samples, ghost layers,
// per-layer records (at most 8 bytes per cell and surface), the workers' scratch, the
// writers' buffers and a quarter of the room left for mesh arrays fit under the limit
// together with what the process already holds, up to a quarter of the room (or 8 layers per
// worker); most of the rest is hold_bytes. Throws Error(too_large) when not even one
// layer fits, giving the minimum limit in the message.
StreamPlan plan_stream(const VolumeView& geometry, std::size_t targets, const ExtractOptions& options,
                       const StreamOptions& stream, std::uint64_t source_working_bytes = 0);

// Extracts every target's surface from `source` in one pass over its layers and writes each
// to its file. Throws Error(usage) for options that need the whole mesh at once (closed,
// smooth, a non-trilinear interpolant) and for VTP or GLB targets; what extract() and
// write_mesh throw otherwise (NaN/Inf samples are found as the slabs arrive); Error(too_large)
// as plan_stream, or when one cell layer's mesh alone outgrows the room the limit leaves.
// No output file is left behind on any failure; split targets' parts are renamed into place
// only once every part of every target is complete.
StreamStats extract_stream(SlabSource& source, const std::vector<StreamTarget>& targets,
                           const ExtractOptions& options = {}, const StreamOptions& stream = {});

// The resident memory of this process now and at its peak (VmRSS and VmHWM of
// /proc/self/status; 0 where unknown), and the memory available for new allocations
// (MemAvailable of /proc/meminfo; 0 where unknown).
std::uint64_t resident_bytes() noexcept;
std::uint64_t peak_resident_bytes() noexcept;
std::uint64_t available_memory_bytes() noexcept;

}  // namespace saddle

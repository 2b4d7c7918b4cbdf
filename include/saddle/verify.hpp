// saddle — certify a triangle mesh against the exact topology of the trilinear isosurface.
//
// verify_mesh() checks any indexed triangle mesh (saddle's own, or VTK's, scikit-image's,
// MeshLab's ...) against a volume and a threshold t: mesh hygiene, one vertex per crossed grid
// edge, the paper's criterion (b) (the mesh partitions the sample points exactly as {F = t}
// does), per-cell topology (components, boundary loops, Euler characteristic: this is what
// sees a missing or an invented tunnel) and criterion (a) (mesh and surface within one cell of
// each other). It shares no tables or decision code with the extractor, so a bug in one cannot
// hide in the other.
//
// Tie convention (the whole project follows it). Every decision is taken as if the threshold
// were lowered by an infinitesimal, t⁻:
//   * a corner with F == t is black;
//   * a face whose asymptotic-decider products are equal (A'C' == B'D', A' = A - t, ...)
//     joins its black diagonal;
//   * an interior critical point exactly at t joins the black side.
// Equivalently, black is the closed set {F >= t} and white the open set {F < t}. The face test
// compares the two diagonal products A'C' and B'D' (no division, no epsilon); each product is
// formed from the face's own two values, so both cells sharing the face agree bit for bit.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "saddle/mesh.hpp"
#include "saddle/progress.hpp"
#include "saddle/volume.hpp"

namespace saddle {

// Which way triangle normals (right-hand rule on the vertex order) are expected to point.
enum class NormalDirection : std::uint8_t {
  toward_decreasing,  // from black toward white: saddle's default output
  toward_increasing,  // from white toward black: saddle's --flip output
  either,             // only consistency is checked (the "orientation" check)
};

struct VerifyOptions {
  // Frame of the mesh positions (saddle/volume.hpp): world, origin + D · (spacing ∘ index),
  // what saddle extract writes by default; axis_aligned, origin + spacing ∘ index; or index.
  // Positions are mapped back to index coordinates by the inverse of that affine map, and the
  // expected normal direction is judged in the frame (a mirroring D reverses the winding).
  Frame frame = Frame::world;
  // Shorthand for frame = Frame::index (takes precedence when set).
  bool index_coords = false;
  // Largest distance, in cell units, between a vertex and a grid edge for the vertex to count
  // as lying on that edge (measured perpendicular to the edge, per axis). Must be >= 0 and
  // < 0.25. A vertex farther from every edge is "interior" when it is strictly inside a cell
  // (however close to a face) and "off-edge" when it lies on a cell face (to float32 rounding).
  double edge_tolerance = 1e-3;
  // Criterion (a), sampled at every vertex, every triangle centroid, every true edge crossing
  // and a few exact surface points per crossed cell.
  bool check_geometry = true;
  // The geometry check also fails when a vertex is farther than this (in cells) from the
  // trilinear surface (VerifyReport::max_displacement). Unlimited by default: a mesh moved on
  // its carriers (saddle extract --smooth, --interpolant smoothstep) still meets criterion (a)
  // and keeps every topological check, and the check states how far it was moved.
  double max_displacement = std::numeric_limits<double>::infinity();
  // The "self_intersections" check: no two triangles share a point other than a common vertex
  // or a point of a common edge (exact predicates).
  bool check_self_intersections = true;
  // Worker threads; 0 = all hardware threads. The report is identical for any value.
  int threads = 0;
  // The mesh is a closed solid (extract --closed): the surface inside the box plus caps on the
  // box faces. Triangles with all three corners on one box face plane (within 1e-4 cells) are
  // caps; every check above runs on the rest (the surface), and the closed checks on the whole
  // mesh: closed (no boundary edge), manifold_edges, manifold_vertices, orientation,
  // degenerate and duplicate triangles, caps, enclosed_volume, self_intersections (see
  // verify_mesh). The solid is {F >= t} ∩ box when normals face decreasing values, {F < t} ∩
  // box when they face increasing ones.
  bool closed = false;
  // The mesh holds only some components of the surface (extract --largest, --min-triangles,
  // --min-volume): the checks that compare it with the whole surface — crossings, partition,
  // topology, geometry, the caps' coverage and enclosed_volume — are left out (a "subset"
  // line says so), and what holds for every component on its own is checked: hygiene,
  // manifoldness, holes or closedness, orientation, normals, triangles per cell,
  // self-intersections.
  bool subset = false;
  // enclosed_volume passes when |mesh volume - solid volume| <= volume_tolerance * crossed
  // cells + the quadrature's own error estimate + 1e-9 of the box (rounding), in cell units. The mesh's solid and the true one
  // can differ only inside crossed cells, so 1 is a bound no correct mesh can exceed; the
  // default is far tighter than that and still far above what saddle's meshes reach.
  double volume_tolerance = 0.05;
  NormalDirection normals = NormalDirection::toward_decreasing;
  // The "normals" check passes when at least this area-weighted fraction of the triangles
  // points the expected way (sampled against the gradient at each centroid).
  double normal_agreement = 0.9;
  // Upper bound for the "triangles_per_cell" check (criterion (c): O(M) triangles). MC33 needs
  // at most 12 per cell; a few more allow fans around interior vertices.
  int max_triangles_per_cell = 24;
  // At most this many offending cells are listed in the report (all are counted).
  std::size_t max_listed_cells = 64;
  // Most bytes of working memory verify_mesh may use besides the caller's volume and mesh
  // (with a VerifySlabReader: besides the mesh, the slabs of samples included); 0 = no limit.
  // When verify_memory_estimate says more, the checks stream: a z-slab of cell layers at a
  // time, each with the triangles within three layers of it, the global checks merging slab
  // boundaries (the partition's regions carry the top layer's union-find labels forward); the
  // report is the in-memory one, bit for bit. When one cell layer does not fit, verify_mesh
  // throws Error(too_large) before any check runs, naming the minimum that would do. Three
  // kinds of mesh need the whole mesh at once and are checked in memory, Error(too_large)
  // naming the need when that does not fit: a triangle spanning more than two cell layers
  // (no extractor makes one); below 2^31 sample points, a mesh whose cells disagree with the
  // truth's partition (the comparison of the two global partitions needs 16 bytes per sample
  // point on top, see "partition"); and one whose self-intersections cannot be searched cell
  // by cell (a triangle outside its cell, two vertices on one grid edge). With `closed` the
  // checks do not stream: the limit refuses what would not fit.
  std::uint64_t memory_limit = 0;
  // When set, called on the calling thread with the fraction of the work done: 0 first, after
  // each stage of the checks, and within stages at least every ~20 ms of work; increasing,
  // from 0 to 1 (1 when the report is complete). A callback returning false stops the checks,
  // and verify_mesh throws Error(cancelled) (saddle/progress.hpp).
  Progress progress;
};

// One check. `name` is stable (documented in verify_mesh below); `summary` says in words what
// was measured; `tested`/`failed` count the items the check looked at and those that failed.
struct VerifyCheck {
  std::string name;
  bool passed = true;
  std::string summary;
  std::uint64_t tested = 0;
  std::uint64_t failed = 0;
};

// A cell where the mesh disagrees with the trilinear truth.
struct OffendingCell {
  Index3 cell{0, 0, 0};                 // (i, j, k) of the cell's corner 0
  int case_index = 0;                   // bit n set when corner n is black (n = x + 2y + 4z)
  std::array<double, 8> values{};       // the 8 corner values, corner order n = x + 2y + 4z
  std::string check;                    // the check that flagged it ("topology", "partition")
  std::string problem;                  // what failed, e.g. "mesh C=2 L=2 chi=2, true C=1 L=2 chi=0"
};

// Two triangles that share a point which is neither a common vertex nor on a common edge.
struct IntersectingPair {
  std::array<std::uint64_t, 2> triangles{};               // input triangle indices, first < second
  std::array<std::array<std::uint32_t, 3>, 2> vertices{};  // their input vertex indices
  std::array<Index3, 2> cells{};       // the cell each triangle was assigned to (see
                                       // triangles_per_cell); {-1, -1, -1} when it spans cells
};

struct VerifyReport {
  std::vector<VerifyCheck> checks;
  // The first intersecting pairs (at most VerifyOptions::max_listed_cells, in triangle order)
  // and how many there are in all.
  std::vector<IntersectingPair> intersecting_pairs;
  std::uint64_t intersecting_pair_count = 0;
  std::vector<OffendingCell> offending_cells;  // at most VerifyOptions::max_listed_cells
  std::uint64_t offending_cell_count = 0;      // all offending cells (a cell flagged by
                                               // several checks counts once per check)
  // What was examined.
  std::uint64_t input_vertices = 0, input_triangles = 0;
  std::uint64_t welded_vertices = 0;           // distinct vertices after welding by position
  std::uint64_t crossed_cells = 0, crossed_edges = 0;
  // The largest displacement of a vertex from the trilinear surface, in cells (index units),
  // measured by the geometry check (0 when it is skipped): for a vertex on a crossed grid
  // edge, its distance along the edge to the edge's crossing; for an interior vertex, the
  // first-order distance |F - t| / |grad F| at its position, at most the cell diagonal sqrt 3.
  double max_displacement = 0.0;
  // With VerifyOptions::closed: the mesh's signed enclosed volume and the solid's volume from
  // the independent integration, in cell units (index space), and the allowed difference.
  double mesh_volume = 0.0, solid_volume = 0.0, volume_bound = 0.0;
  double seconds = 0.0;

  bool passed() const;                                  // every check passed
  const VerifyCheck* find(std::string_view name) const; // nullptr when absent
  std::string text() const;   // one line per check (PASS/FAIL with numbers), the first
                              // offending cells, and a final verdict line
  std::string json() const;   // the full report as one JSON object
};

// Checks `mesh` against {F = iso} of `volume`, its positions in options.frame.
// Checks, in report order:
//   welded               no two vertices at the same position (float32 coordinates within 2
//                        units in the last place); the remaining checks run on the mesh welded
//                        by position
//   degenerate_triangles no repeated vertex index, no zero-area triangle
//   duplicate_triangles  no two triangles on the same three vertices
//   manifold_edges       no edge with more than two triangles
//   manifold_vertices    every vertex has a single fan of triangles
//   holes                every edge with one triangle lies on the volume's box boundary
//   orientation          every edge with two triangles is used once in each direction
//   normals              area-weighted fraction of normals pointing as options.normals asks
//   triangles_per_cell   the most triangles assigned to one cell (criterion (c))
//   crossings            every crossed grid edge carries exactly one vertex; no vertex off the
//                        crossed edges except interior ones (strictly inside a cell)
//   partition            criterion (b): per cell and globally (union-find over the grid), the
//                        mesh partitions the sample points as {F >= t} / {F < t} does
//   topology             per cell: components, boundary loops and Euler characteristic of the
//                        mesh piece equal those of the isosurface (analyze_cell)
//   geometry             criterion (a), sampled both ways, and the largest vertex displacement
//                        against options.max_displacement (skipped unless check_geometry)
//   self_intersections   no two triangles meet except in a common vertex or along a common edge,
//                        decided with exact predicates on the welded mesh in index coordinates
//                        (skipped unless check_self_intersections); triangles with collinear
//                        corners are left to degenerate_triangles
// With options.closed, in this order: welded, degenerate_triangles, duplicate_triangles,
// manifold_edges, manifold_vertices (whole mesh); closed (no edge with one triangle);
// orientation (whole mesh); holes, normals, triangles_per_cell, crossings, partition, topology,
// geometry (the surface without its caps); then
//   caps                 every cap vertex at a sample point is a sample of the solid, and
//                        every sample of the solid on the box faces is a cap vertex
//   enclosed_volume      the signed volume the mesh encloses (divergence theorem, index space)
//                        equals the solid's volume, integrated independently: exactly along z
//                        (the interpolant is linear there) and by a 16 x 16 midpoint rule
//                        across each crossed cell, within options.volume_tolerance per crossed
//                        cell plus the quadrature's error estimate (16 x 16 against 8 x 8)
//   self_intersections   on the whole mesh, caps included
// With options.subset, the whole-surface checks are replaced by one passing "subset" line.
// Throws Error(usage) for a non-finite iso or invalid options, Error(bad_input) for a volume
// with NaN/Inf samples or a view require_valid_view refuses, a triangle index out of range
// or non-finite positions, Error(cancelled) when options.progress asked to stop. A view is
// read in place through its strides; the report is the one a contiguous copy would get.
VerifyReport verify_mesh(const VolumeView& volume, double iso, const Mesh& mesh,
                         const VerifyOptions& options = {});
VerifyReport verify_mesh(const Volume& volume, double iso, const Mesh& mesh,
                         const VerifyOptions& options = {});

// Reads point layers [k0, k1) (0 <= k0 < k1 <= nz) of the volume into `out`: (k1 - k0) * nx * ny
// samples of the volume's type, x fastest, in host byte order (what saddle::SlabSource::read
// does, saddle/io.hpp). Called on verify_mesh's thread.
using VerifySlabReader = std::function<void(std::int64_t k0, std::int64_t k1, void* out)>;
// verify_mesh of a volume that is read as it is checked: `geometry` gives its type, dims,
// spacing, origin and direction (its data and strides are not used). Under
// options.memory_limit (which here counts the slabs of samples too) the checks stream a slab
// at a time as above, each slab read with a margin of a few layers; without a limit, or when
// the whole volume and the in-memory checks fit in it, the volume is read whole. The report is
// the one verify_mesh gives on the whole volume.
VerifyReport verify_mesh(const VolumeView& geometry, const VerifySlabReader& read, double iso, const Mesh& mesh,
                         const VerifyOptions& options = {});
// A mesh read in passes, never held whole (saddle::PlyPassReader, saddle/io.hpp, reads a PLY
// file this way): for verifying a mesh larger than memory.
struct VerifyMeshPasses {
  using Vertices = std::function<void(std::uint64_t first, const Vec3f* positions, std::size_t count)>;
  using Triangles = std::function<void(std::uint64_t first, const Triangle* triangles, std::size_t count)>;
  std::string name = "mesh";  // the context of its errors (the file)
  std::uint64_t vertices = 0;  // known before a pass (a PLY header's count)
  // One pass over the whole mesh: calls `vertices` and `triangles` with consecutive chunks of
  // each, from index 0 on, in any interleaving (a PLY file's element order); throws for a
  // malformed mesh (an index out of range included) as reading it whole would.
  std::function<void(const Vertices& vertices, const Triangles& triangles)> read;
  // The whole mesh, for the checks that need it at once (see VerifyOptions::memory_limit), and
  // the bytes per vertex it takes (positions 12, with normals 24, values 4 more).
  std::function<Mesh()> read_whole;
  std::uint64_t whole_vertex_bytes = 12;
  // Where the spill file goes: an unnamed file, removed from the directory as soon as it is
  // created, so that no exit (error, cancellation, a crash or kill) leaves it behind. Empty:
  // $TMPDIR, or /tmp.
  std::string spill_directory;
  // Bytes of VerifyOptions::memory_limit the caller holds besides (the program, the volume's
  // reader): the checks keep within the rest, and the needs named in errors include them.
  std::uint64_t held_elsewhere = 0;
};
// verify_mesh of a volume read as it is checked (as above) and of a mesh read in passes:
// instead of holding the mesh (12 bytes per vertex and per triangle), one pass computes each
// vertex's index-space z (4 bytes per vertex, held) and places the triangles in the slabs'
// layer ranges, another writes each slab's triangles and vertices (16 bytes each, with the
// margins the slabs share) to the spill file, and each slab reads its own back. Within
// options.memory_limit (0: no limit), which counts the z, the spill buffers and one slab; a
// limit too small for one cell layer is Error(too_large) naming the minimum. The meshes that
// need the whole mesh at once (VerifyOptions::memory_limit) read it with read_whole and are
// checked in memory when the whole volume, mesh and checks fit the limit, Error(too_large)
// naming the need otherwise. A spill file that cannot be created or written (the disk full) is
// Error(output) naming the directory and the bytes it needs. options.closed is Error(usage).
// The report is the one verify_mesh gives on the whole volume and mesh.
VerifyReport verify_mesh(const VolumeView& geometry, const VerifySlabReader& read, double iso,
                         const VerifyMeshPasses& mesh, const VerifyOptions& options = {});
// The least VerifyOptions::memory_limit with which that verify_mesh runs: the smaller of the
// whole volume's samples plus verify_memory_estimate, and the largest one-layer slab of the
// streamed checks (only the former for a closed mesh or one that needs the whole mesh at once,
// see memory_limit).
std::uint64_t verify_streaming_minimum(const VolumeView& geometry, const Mesh& mesh, const VerifyOptions& options = {});

// Bytes of working memory verify_mesh needs at most for a mesh of `vertices` and `triangles`
// against a volume of `dims` (with options.closed: the solid's checks too), besides the
// volume's samples and the mesh itself. An upper bound fitted to measured peaks (gyroid and
// white noise meshes, 3 to 81 million triangles) with a margin; for a mesh that fails the
// per-cell partition check, the global comparison adds 16 bytes per sample point (see
// VerifyOptions::memory_limit).
std::uint64_t verify_memory_estimate(const Index3& dims, std::uint64_t vertices, std::uint64_t triangles,
                                     bool closed = false);

// Exact topology of {F = iso} inside one cell of the trilinear interpolant, under the tie
// convention above (the topology of {F = iso - ε} for every small enough ε > 0).
// Corner order n = x + 2y + 4z. Black = F >= iso.
struct CellTopology {
  int components = 0;  // C: connected components of the isosurface in the closed cell
  int loops = 0;       // L: boundary loops of the isosurface on the cell faces
  int euler = 0;       // chi = 2C - L (every piece of a trilinear isosurface has genus 0)
  // Equal labels <=> the corners are joined inside the closed cell by a path not crossing the
  // isosurface. Labels are 0, 1, 2, ... in order of first appearance by corner index.
  std::array<std::uint8_t, 8> corner_region{};
};
CellTopology analyze_cell(const std::array<double, 8>& values, double iso);

}  // namespace saddle

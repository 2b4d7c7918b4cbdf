// saddle — one extraction run by several MPI processes, written into one file.
//
// Only in builds configured with -DSADDLE_MPI=ON (Open MPI or any MPI-3 library), as the
// saddle_distributed library that the `saddle` program links; not installed with the package,
// and free of MPI's own headers. `mpirun -n P saddle extract ...` runs extract() on every rank
// (docs/scaling.md):
//   1. every rank opens the volume as a SlabSource and scans an equal share of its layers for
//      the cells each threshold crosses (a min-max test per cell; NaN/Inf are found here);
//   2. the per-layer counts are gathered, and the layers cut into z-slabs of equal estimated
//      work (split.hpp), one per rank (empty ranks when there are more ranks than layers);
//   3. each rank counts its slab's vertices and triangles (reading only its slab and the ghost
//      layers), an exclusive prefix sum over the ranks gives its first vertex and triangle;
//   4. rank 0 creates each output's temporary file, every rank fills its slab and writes its
//      vertex and face records at their byte offsets with MPI-IO, rank 0 the header;
//   5. rank 0 renames the files into place once every rank has written its part.
// With Options::split_vertices every surface becomes part files, each written the same way
// (docs/scaling.md, "How a run goes").
// The files are byte for byte those of a single process (write_mesh(extract(...))), for every
// number of ranks.
//
// Errors: every rank-local step ends in an agreement (Session::agree): a failure on any rank
// is thrown, as the same Error (the lowest failing rank's), on every rank, and no output file
// is left behind. No rank waits in a collective that another rank will not reach.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle::distributed {

// Whether this process was started by an MPI launcher: mpirun/mpiexec of Open MPI
// (OMPI_COMM_WORLD_SIZE), or a PMI/PMIx launcher such as Slurm's srun or MPICH's hydra
// (PMIX_RANK, PMI_RANK, PMI_SIZE). A program started otherwise never initialises MPI.
bool launched() noexcept;

// MPI for the life of the object: initialised (thread support "funneled": only the calling
// thread calls MPI) on construction, finalised on destruction. One per process.
class Session {
 public:
  Session();
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int rank() const noexcept { return rank_; }
  int size() const noexcept { return size_; }
  // Ranks on this rank's node (sharing its memory).
  int local_size() const noexcept { return local_size_; }

  // Runs `step` on this rank, then agrees with every other rank on the outcome: returns on
  // every rank when `step` returned on every rank; otherwise throws, on every rank, the Error
  // of the lowest rank whose step failed (std::bad_alloc counts as Error(too_large), any
  // other exception as Error(internal)). Every rank must call agree() the same number of
  // times, and `step` must not call MPI itself.
  void agree(const std::function<void()>& step);

  // Bytes this rank has passed to collectives so far (payloads, not MPI's own traffic).
  std::uint64_t bytes_communicated() const noexcept { return communicated_; }

 private:
  friend struct Collectives;
  int rank_ = 0, size_ = 1, local_size_ = 1;
  std::uint64_t communicated_ = 0;
};

// One surface of the run: its threshold and its file (binary PLY or STL).
struct Target {
  double iso = 0.0;
  std::filesystem::path path;
  MeshFormat format = MeshFormat::ply;
};

struct Options {
  // Peak resident memory per rank (bytes), as StreamOptions::memory_limit: the rank's slab is
  // then read in several parts, twice (counting, then filling). 0: each rank reads its slab
  // whole, once.
  std::uint64_t memory_limit = 0;
  // As StreamOptions::split_vertices: each surface is written as parts of at most this many
  // vertices, part_path(target, 0), part_path(target, 1), ..., the same files as one process
  // writes (0: one file per surface). The ranks gather every layer's counts after counting, so
  // that each cuts where one process would, and exchange the vertices each part's end keeps.
  std::uint64_t split_vertices = 0;
  // Called on every rank with what the reader learnt of the input once it is opened, before
  // anything is read or written (the program's check that no output is one of the volume's
  // data files); what it throws ends every rank alike.
  std::function<void(const VolumeInfo&)> check_input;
};

// What one rank did.
struct RankStats {
  std::int64_t first_layer = 0, end_layer = 0;  // the cell layers it extracted
  double estimated_work = 0.0;                   // of those layers, by the pre-pass
  int threads = 1;
  std::int64_t slabs = 0;                        // reads of its slab (parts, both passes)
  std::uint64_t bytes_read = 0;                  // sample bytes: pre-pass share + slab + ghosts
  std::uint64_t bytes_written = 0;               // mesh bytes, all targets
  std::uint64_t bytes_communicated = 0;          // payloads passed to collectives
  double prepass_seconds = 0.0;                  // the min-max scan of its share, reading included
  double read_seconds = 0.0;                     // reading its slab (both passes)
  double extract_seconds = 0.0;                  // counting and filling, reading and writing excluded
  double write_seconds = 0.0;                    // MPI-IO writes, header included
  double seconds = 0.0;                          // the whole run on this rank
  // The balanced phase: from the cut to the last write (reading, extracting, writing).
  double slab_seconds() const noexcept { return read_seconds + extract_seconds + write_seconds; }
};

struct Stats {
  std::vector<RankStats> ranks;        // every rank's, on every rank
  std::vector<ExtractStats> surfaces;  // per target, summed over the ranks
  std::vector<std::uint64_t> vertices, triangles, bytes_written;  // per target (a split's parts summed)
  std::vector<std::vector<StreamPart>> parts;  // per target, with Options::split_vertices
  // The slowest rank's slab_seconds() over their mean (1: perfect balance).
  double imbalance = 1.0;
  double seconds = 0.0;                // rank 0's whole run
};

// Extracts every target's surface from the volume at `input` (a format open_slab_source
// reads) on all ranks of `session`; every rank must call it with the same arguments. Throws,
// on every rank alike: Error(usage) for options that need the whole mesh (closed, smooth, a
// non-trilinear interpolant), or a target that is not binary PLY or STL; what open_slab_source,
// extract() and write_mesh throw; Error(too_large) past 2^32 - 2 vertices (32-bit indices) or,
// for STL, 2^32 - 1 triangles (a split: for a cell layer larger than a part, as
// extract_stream); Error(output) when a rank cannot open or write the output
// (every rank must see the output's directory: a shared file system).
Stats extract(Session& session, const std::filesystem::path& input, const VolumeLayout& layout,
              const std::vector<Target>& targets, const ExtractOptions& options, const Options& run = {});

}  // namespace saddle::distributed

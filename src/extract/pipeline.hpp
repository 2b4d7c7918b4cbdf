#pragma once

#include <cstdint>
#include <vector>

#include "saddle/extract.hpp"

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

// Runs the pipeline on the bricks marked in `active` (nullptr: all bricks, a plain scan).
// The volume must already have passed require_valid_view and require_finite. Throws
// Error(cancelled) when options.progress asks to stop. `carriers`, when given, is filled for
// every vertex and triangle.
Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats, const Partition& partition = {}, Carriers* carriers = nullptr);
inline Mesh run(const Volume& volume, double iso, const ExtractOptions& options,
                const std::vector<std::uint8_t>* active, ExtractStats* stats, const Partition& partition = {},
                Carriers* carriers = nullptr) {
  return run(volume.view(), iso, options, active, stats, partition, carriers);
}

}  // namespace saddle::pipeline

#pragma once

#include <cstdint>
#include <vector>

#include "saddle/extract.hpp"

namespace saddle::pipeline {

// Workers for a requested thread count (0: all hardware threads).
int worker_count(int requested);

// How the cell layers are cut into units of work. Internal (tests only): the public API lets
// TBB choose, with at most as many workers as hardware threads, so a small machine could
// never exercise a many-slab decomposition.
struct Partition {
  // 0: TBB's automatic partition. N > 0: exactly N contiguous slabs of layers (some empty
  // when N exceeds the layer count), run by up to N workers whatever the hardware.
  int slabs = 0;
};

// Runs the pipeline on the bricks marked in `active` (nullptr: all bricks, a plain scan).
// The volume must already have passed require_valid_view and require_finite. Throws
// Error(cancelled) when options.progress asks to stop.
Mesh run(const VolumeView& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats, const Partition& partition = {});
inline Mesh run(const Volume& volume, double iso, const ExtractOptions& options,
                const std::vector<std::uint8_t>* active, ExtractStats* stats, const Partition& partition = {}) {
  return run(volume.view(), iso, options, active, stats, partition);
}

}  // namespace saddle::pipeline

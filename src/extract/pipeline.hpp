#pragma once

#include <cstdint>
#include <vector>

#include "saddle/extract.hpp"

namespace saddle::pipeline {

// Workers for a requested thread count (0: all hardware threads).
int worker_count(int requested);

// Runs the pipeline on the bricks marked in `active` (nullptr: all bricks, a plain scan).
// The volume must already have passed require_finite.
Mesh run(const Volume& volume, double iso, const ExtractOptions& options, const std::vector<std::uint8_t>* active,
         ExtractStats* stats);

}  // namespace saddle::pipeline

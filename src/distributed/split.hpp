// saddle — where a distributed run cuts the volume: z-slabs of equal estimated work.
#pragma once

#include <cstdint>
#include <vector>

namespace saddle::distributed {

// The weight the pre-pass gives a cell that no surface crosses, against 1 for each surface
// crossing a cell: every cell is classified (and its samples read), only crossed cells make
// vertices and triangles. Measured (docs/scaling.md, "A model of the time"): a cell no surface
// crosses costs 1/38 to 1/24 of a crossed one, reading its sample included.
inline constexpr double kPlainCellWeight = 1.0 / 32.0;

// Estimated work of each cell layer: crossed[k] (cells crossed by any surface, counted once per
// surface) plus kPlainCellWeight for each of the layer's `cells`.
std::vector<double> layer_work(const std::vector<std::uint64_t>& crossed, std::uint64_t cells);

// Cuts layers [0, work.size()) into `ranks` contiguous ranges of about equal total work:
// returns ranks + 1 boundaries, first 0 and last work.size(), non-decreasing; rank r gets
// [b[r], b[r + 1]) (empty when there are more ranks than layers, or when one layer outweighs
// a rank's share). Rank r's range starts at the layer boundary whose preceding work is
// nearest r / ranks of the total: the same cut on every rank for the same weights.
std::vector<std::int64_t> split_layers(const std::vector<double>& work, int ranks);

// Layers [0, layers) cut into `ranks` ranges of equal count (the pre-pass's shares).
std::vector<std::int64_t> equal_shares(std::int64_t layers, int ranks);

}  // namespace saddle::distributed

// Vertex ownership and numbering, so that every vertex is computed once and no merging pass
// is needed (the scheme of VTK's Flying Edges: count, prefix sum, fill).
//
// Every grid edge is owned by exactly one cell that contains it: cell (i, j, k) owns the three
// edges leaving its corner 0, and the cells on the upper faces of the grid also own the edges
// of the last sample row, column and layer. Vertices are numbered in one global order that no
// decomposition can change:
//   cell layer k = 0 .. nz-2, then within it rows j, cells i, edges by id (only crossed
//   edges get a number), followed by the interior vertices of the layer's cells in cell order.
// A worker that meshes cell layer k numbers the edges of layers k and k+1 itself, from the
// per-layer counts of the first pass, so two workers always agree on a shared layer. Ids are
// kept per point and axis (the owning sample point of each grid edge).
#pragma once

#include <cstdint>
#include <vector>

namespace saddle::assembly {

// Vertex ids of the three owned edges of every point in one point layer.
class LayerIds {
 public:
  void reset(std::int64_t nx, std::int64_t ny) {
    nx_ = nx;
    const auto n = static_cast<std::size_t>(3 * nx * ny);
    if (ids_.size() < n) ids_.resize(n);
    cells_layer_ = -1;
  }
  std::uint32_t& at(std::int64_t i, std::int64_t j, int axis) {
    return ids_[static_cast<std::size_t>(3 * (i + nx_ * j) + axis)];
  }
  std::uint32_t at(std::int64_t i, std::int64_t j, int axis) const {
    return ids_[static_cast<std::size_t>(3 * (i + nx_ * j) + axis)];
  }
  // The ids in slot order: at(i, j, axis) is data()[slot(i, j) + axis]. The kernel's inner
  // loops add a cell's slot to per-edge offsets (slot(dx, dy) + axis) instead of recomputing
  // the whole index for each of a cell's edges.
  std::int64_t slot(std::int64_t i, std::int64_t j) const { return 3 * (i + nx_ * j); }
  std::uint32_t* data() { return ids_.data(); }
  // Entries held, ids and cell values, 4 bytes each (memory accounting).
  std::size_t capacity() const noexcept { return ids_.capacity() + cells_.capacity(); }
  const std::uint32_t* data() const { return ids_.data(); }

  // One float per cell (at i + nx j) of the cell layer below this point layer, which the
  // kernel that numbers cell layer `layer` writes for itself and for the next layer's
  // numbering (extract_array_order's values); reset() forgets them.
  float* cells_for(std::int64_t layer, std::int64_t ny) {
    const auto n = static_cast<std::size_t>(nx_ * ny);
    if (cells_.size() < n) cells_.resize(n);
    cells_layer_ = layer;
    return cells_.data();
  }
  // Those of cell layer `layer`, or nullptr when this layer holds no others since reset().
  const float* cells_of(std::int64_t layer) const { return cells_layer_ == layer ? cells_.data() : nullptr; }

 private:
  static_assert(sizeof(float) == sizeof(std::uint32_t));
  std::int64_t nx_ = 0;
  std::vector<std::uint32_t> ids_;
  std::vector<float> cells_;
  std::int64_t cells_layer_ = -1;
};

}  // namespace saddle::assembly

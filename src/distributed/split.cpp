#include "distributed/split.hpp"

#include <algorithm>

namespace saddle::distributed {

std::vector<double> layer_work(const std::vector<std::uint64_t>& crossed, std::uint64_t cells) {
  std::vector<double> work(crossed.size());
  for (std::size_t k = 0; k < crossed.size(); ++k)
    work[k] = static_cast<double>(crossed[k]) + kPlainCellWeight * static_cast<double>(cells);
  return work;
}

std::vector<std::int64_t> split_layers(const std::vector<double>& work, int ranks) {
  const auto layers = static_cast<std::int64_t>(work.size());
  std::vector<double> before(work.size() + 1, 0.0);  // work of layers [0, k)
  for (std::size_t k = 0; k < work.size(); ++k) before[k + 1] = before[k] + work[k];
  const double total = before.back();
  std::vector<std::int64_t> bounds(static_cast<std::size_t>(ranks) + 1, layers);
  bounds[0] = 0;
  for (int r = 1; r < ranks; ++r) {
    const double goal = total * static_cast<double>(r) / static_cast<double>(ranks);
    // The first boundary k whose preceding work reaches the goal, or the one before it when
    // that is nearer (the layer between straddles the goal).
    auto k = static_cast<std::int64_t>(std::lower_bound(before.begin(), before.end(), goal) - before.begin());
    if (k > 0 && k <= layers && goal - before[static_cast<std::size_t>(k - 1)] < before[static_cast<std::size_t>(k)] - goal) --k;
    bounds[static_cast<std::size_t>(r)] = std::clamp<std::int64_t>(k, bounds[static_cast<std::size_t>(r) - 1], layers);
  }
  return bounds;
}

std::vector<std::int64_t> equal_shares(std::int64_t layers, int ranks) {
  std::vector<std::int64_t> bounds(static_cast<std::size_t>(ranks) + 1);
  for (int r = 0; r <= ranks; ++r) bounds[static_cast<std::size_t>(r)] = layers * r / ranks;
  return bounds;
}

}  // namespace saddle::distributed

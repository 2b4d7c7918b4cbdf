// A SlabSource over a Volume in memory, for the out-of-core tests: the slabs come from the
// same samples extract() reads, and every read is recorded.
#pragma once

#include <cstring>
#include <utility>
#include <vector>

#include "saddle/io.hpp"
#include "saddle/volume.hpp"

namespace saddle::testing {

class VolumeSlabSource final : public SlabSource {
 public:
  explicit VolumeSlabSource(const Volume& volume) : volume_(volume) {
    geometry_ = volume.view();
    geometry_.data = nullptr;
  }
  const VolumeView& geometry() const noexcept override { return geometry_; }
  const VolumeInfo& info() const noexcept override { return info_; }
  void read(std::int64_t k0, std::int64_t k1, std::byte* out) override {
    const std::size_t layer = static_cast<std::size_t>(geometry_.dims[0] * geometry_.dims[1]) * scalar_size(geometry_.type);
    std::memcpy(out, volume_.bytes() + static_cast<std::size_t>(k0) * layer, static_cast<std::size_t>(k1 - k0) * layer);
    reads.emplace_back(k0, k1);
  }
  std::uint64_t working_bytes() const noexcept override { return 0; }

  std::vector<std::pair<std::int64_t, std::int64_t>> reads;

 private:
  const Volume& volume_;
  VolumeView geometry_;
  VolumeInfo info_;
};

}  // namespace saddle::testing

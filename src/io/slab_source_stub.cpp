// open_slab_source until the slab readers land: every format is refused as not readable a slab
// at a time, so callers take their read-whole path. Replaced by the real readers.
#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle {

std::unique_ptr<SlabSource> open_slab_source(const std::filesystem::path& path, const VolumeLayout&) {
  throw Error(ErrorCode::bad_input, path.string(), "this build cannot read a volume a slab at a time",
              "read it whole");
}

}  // namespace saddle

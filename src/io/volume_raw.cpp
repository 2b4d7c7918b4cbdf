// Raw volumes: no header, so the caller's VolumeLayout is the whole description. The samples are
// nx*ny*nz values of one type, x fastest, after `header_skip` bytes, in the given byte order
// (little-endian unless told otherwise) — the convention of the VolVis and Open SciVis
// collections' .raw files.
#include <fmt/format.h>

#include "io/volume_readers.hpp"
#include "saddle/error.hpp"

namespace saddle::io_detail {

GridHeader raw_header(const VolumeLayout& layout, const std::string& context, VolumeInfo& info) {
  info.format = VolumeFormat::raw;
  info.encoding = "raw";
  GridHeader header;
  header.dims = *layout.dims;
  header.type = *layout.type;
  header.endian = layout.endian.value_or(Endian::little);
  if (layout.spacing) header.spacing = *layout.spacing;
  if (layout.origin) header.origin = *layout.origin;
  require_dims(header.dims, context, "--dims");
  return header;
}

Volume read_raw(const ByteSource& source, const VolumeLayout& layout, VolumeInfo& info, SamplePlan* plan) {
  const std::string& context = source.context();
  if (!layout.dims || !layout.type) {
    const char* missing = !layout.dims && !layout.type ? "dimensions and sample type"
                          : !layout.dims               ? "dimensions"
                                                       : "sample type";
    throw Error(ErrorCode::bad_input, context, fmt::format("a raw volume has no header; its {} must be given", missing),
                "give --dims NX NY NZ and --type uint8|int8|uint16|int16|uint32|int32|float32|float64");
  }
  const GridHeader header = raw_header(layout, context, info);
  const std::uint64_t bytes = checked_byte_count(header.dims, header.type, context);
  const std::uint64_t skip = layout.header_skip.value_or(0);
  if (skip > source.size()) {
    throw Error(ErrorCode::bad_input, context,
                fmt::format("header skip of {} bytes is past the end of the file ({} bytes)", skip, source.size()));
  }
  const std::uint64_t available = source.size() - skip;
  require_exact_data(context, bytes, available,
                     skip ? fmt::format("file has {} after skipping {}", available, skip)
                          : fmt::format("file has {}", available),
                     fmt::format("dims {} x {} x {} of {} say", header.dims[0], header.dims[1], header.dims[2],
                                 scalar_name(header.type)),
                     "check --dims, --type and --header-skip (a header before the samples is skipped with "
                     "--header-skip)");

  if (plan) {
    plan->grid = header;
    plan->pieces.push_back(SamplePiece{source.path(), skip, bytes, 0, bytes});
    return {};
  }
  Volume volume = make_volume(header, context);
  source.read_exact(skip, volume.bytes(), bytes, "the sample data");
  to_host_order(volume, header.endian);
  return volume;
}

}  // namespace saddle::io_detail

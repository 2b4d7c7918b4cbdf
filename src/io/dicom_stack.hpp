// Stacking DICOM images into one grid: pure geometry, no GDCM, so that the rules (order by
// position along the slice normal, spacing from positions, tilt, missing slices) are tested on
// their own. docs/formats.md states the rules and tolerances.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/volume_readers.hpp"
#include "saddle/volume.hpp"

namespace saddle::io_detail {

// One 2D image of a series: a single-frame file or one frame of a multi-frame object.
struct DicomImage {
  std::string name;  // for messages: "IM0001.dcm", "rtdose.dcm frame 3"
  std::int64_t rows = 0, columns = 0;
  std::optional<Vec3d> position;                    // ImagePositionPatient (mm, LPS)
  std::optional<std::array<double, 6>> orientation; // ImageOrientationPatient: row, column cosines
  std::optional<std::array<double, 2>> pixel_spacing;  // PixelSpacing: between rows, between columns
};

// Slice positions may scatter this much, relative to the slice spacing, before the spacing
// counts as non-uniform; the absolute term absorbs the rounding of decimal strings.
inline constexpr double kSliceSpacingRelativeTolerance = 0.01;
inline constexpr double kSliceSpacingAbsoluteTolerance = 1e-4;  // mm
// Orientation cosines of two images that differ by more than this are different orientations.
inline constexpr double kOrientationTolerance = 1e-4;

struct DicomStack {
  std::vector<std::size_t> order;  // indices into the images, first slice first
  Vec3d origin{0, 0, 0};           // position of the first slice
  Vec3d spacing{1, 1, 1};          // column spacing, row spacing, slice spacing
  Direction direction = identity_direction;
  bool tilted = false;             // the third column is the slice step, not the normal
  bool pixel_spacing_missing = false;
  double tilt_degrees = 0;         // angle between the slice step and the slice normal
};

// Orders the images by their position projected on the slice normal and derives the grid.
// Throws Error(bad_input) with `context` naming the offending images for: fewer than two
// images, mixed sizes, orientations or pixel spacings, a missing position or orientation, two
// images at one position, a missing slice, non-uniform spacing, and (unless `accept_tilt`)
// slices that step sideways.
DicomStack stack_images(const std::vector<DicomImage>& images, bool accept_tilt, const std::string& context);

}  // namespace saddle::io_detail

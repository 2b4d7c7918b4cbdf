#include "io/dicom_stack.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "saddle/error.hpp"

namespace saddle::io_detail {

namespace {

// A stack whose step leaves the slice normal by more than this fraction of the slice spacing
// (about 0.06 degrees) is tilted; 300 slices then drift at most 0.3 slice spacings sideways.
constexpr double kTiltRelativeTolerance = 1e-3;
// Positions closer than this along the normal are the same position.
constexpr double kSamePosition = 1e-3;  // mm

double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d scaled(const Vec3d& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double norm(const Vec3d& a) { return std::sqrt(dot(a, a)); }

std::string num(double v) { return fmt::format("{:.6g}", v); }
std::string cosines(const std::array<double, 6>& o) {
  return fmt::format("{}\\{}\\{}\\{}\\{}\\{}", num(o[0]), num(o[1]), num(o[2]), num(o[3]), num(o[4]), num(o[5]));
}

[[noreturn]] void fail(const std::string& context, std::string problem, std::string hint = {}) {
  throw Error(ErrorCode::bad_input, context, std::move(problem), std::move(hint));
}

// The row and column direction cosines, normalised; refuses cosines that are not two
// perpendicular directions.
std::array<Vec3d, 2> unit_axes(const DicomImage& image, const std::string& context) {
  const auto& o = *image.orientation;
  Vec3d r{o[0], o[1], o[2]}, c{o[3], o[4], o[5]};
  const double lr = norm(r), lc = norm(c);
  if (!std::isfinite(lr) || !std::isfinite(lc) || lr < 0.5 || lc < 0.5 ||
      std::abs(dot(r, c)) > 1e-2 * lr * lc) {
    fail(context, fmt::format("{}: ImageOrientationPatient {} is not two perpendicular directions", image.name,
                              cosines(o)));
  }
  return {scaled(r, 1 / lr), scaled(c, 1 / lc)};
}

}  // namespace

DicomStack stack_images(const std::vector<DicomImage>& images, bool accept_tilt, const std::string& context) {
  if (images.size() < 2) {
    fail(context,
         images.empty() ? std::string("no images in the series")
                        : fmt::format("one image ({}): a volume needs at least 2 slices", images[0].name),
         "give the directory that holds the whole series");
  }
  const DicomImage& first = images[0];
  for (const DicomImage& image : images) {
    if (image.rows != first.rows || image.columns != first.columns) {
      fail(context, fmt::format("mixed image sizes in the series: {} is {} x {}, {} is {} x {} (columns x rows)",
                                first.name, first.columns, first.rows, image.name, image.columns, image.rows));
    }
    if (!image.orientation) fail(context, fmt::format("{} has no ImageOrientationPatient", image.name));
    if (!image.position) fail(context, fmt::format("{} has no ImagePositionPatient", image.name));
    for (std::size_t a = 0; a < 6; ++a) {
      if (std::abs((*image.orientation)[a] - (*first.orientation)[a]) > kOrientationTolerance) {
        fail(context, fmt::format("mixed orientations in the series: {} has ImageOrientationPatient {}, {} has {}",
                                  first.name, cosines(*first.orientation), image.name, cosines(*image.orientation)),
             "a series that holds several stacks (localizers, several planes) cannot be one volume");
      }
    }
    if (image.pixel_spacing.has_value() != first.pixel_spacing.has_value() ||
        (image.pixel_spacing &&
         (std::abs((*image.pixel_spacing)[0] - (*first.pixel_spacing)[0]) > 1e-6 * (*first.pixel_spacing)[0] ||
          std::abs((*image.pixel_spacing)[1] - (*first.pixel_spacing)[1]) > 1e-6 * (*first.pixel_spacing)[1]))) {
      const auto text = [](const DicomImage& i) {
        return i.pixel_spacing ? fmt::format("{}\\{}", num((*i.pixel_spacing)[0]), num((*i.pixel_spacing)[1]))
                               : std::string("none");
      };
      fail(context, fmt::format("mixed pixel spacings in the series: {} has PixelSpacing {}, {} has {}", first.name,
                                text(first), image.name, text(image)));
    }
  }
  for (const DicomImage& image : images) {
    for (double v : *image.position) {
      if (!std::isfinite(v)) fail(context, fmt::format("{}: ImagePositionPatient is not finite", image.name));
    }
  }

  const auto [row, column] = unit_axes(first, context);
  const Vec3d normal = cross(row, column);
  std::vector<double> along(images.size());
  for (std::size_t i = 0; i < images.size(); ++i) along[i] = dot(normal, *images[i].position);

  DicomStack stack;
  stack.order.resize(images.size());
  std::iota(stack.order.begin(), stack.order.end(), std::size_t{0});
  std::stable_sort(stack.order.begin(), stack.order.end(),
                   [&](std::size_t a, std::size_t b) { return along[a] < along[b]; });
  const std::size_t n = images.size();
  const auto& order = stack.order;
  const auto name = [&](std::size_t k) -> const std::string& { return images[order[k]].name; };

  std::vector<double> gaps(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    gaps[k] = along[order[k + 1]] - along[order[k]];
    if (gaps[k] < kSamePosition) {
      fail(context,
           fmt::format("{} and {} lie at the same position along the slice normal ({} mm)", name(k), name(k + 1),
                       num(along[order[k]])),
           "the series holds repeated images (several echoes, phases or acquisitions); give a directory with one "
           "of them");
    }
  }
  std::vector<double> sorted_gaps = gaps;
  std::nth_element(sorted_gaps.begin(), sorted_gaps.begin() + static_cast<std::ptrdiff_t>(sorted_gaps.size() / 2),
                   sorted_gaps.end());
  const double median = sorted_gaps[sorted_gaps.size() / 2];
  const double tolerance = kSliceSpacingRelativeTolerance * median + kSliceSpacingAbsoluteTolerance;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double gap = gaps[k];
    if (std::abs(gap - median) <= tolerance) continue;
    const double multiple = std::round(gap / median);
    if (multiple >= 2 && std::abs(gap - multiple * median) <= multiple * tolerance) {
      const auto missing = static_cast<long long>(multiple) - 1;
      fail(context,
           fmt::format("{} missing: {} and {} are {} mm apart along the slice normal, {} times the {} mm between "
                       "the other slices",
                       missing == 1 ? std::string("a slice is") : fmt::format("{} slices are", missing), name(k),
                       name(k + 1), num(gap), missing + 1, num(median)),
           "add the missing files to the directory");
    }
    fail(context,
         fmt::format("non-uniform slice spacing: {} and {} are {} mm apart along the slice normal, the other slices "
                     "{} mm (tolerance 1% + 0.0001 mm)",
                     name(k), name(k + 1), num(gap), num(median)),
         "saddle needs a uniform grid; resample the series first");
  }

  const Vec3d p0 = *images[order[0]].position;
  const Vec3d step = scaled(sub(*images[order[n - 1]].position, p0), 1.0 / static_cast<double>(n - 1));
  const double step_along = dot(step, normal);
  // Every position must lie on the line p0 + k * step (within the spacing tolerance).
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const Vec3d off = sub(sub(*images[order[k]].position, p0), scaled(step, static_cast<double>(k)));
    if (norm(off) > kSliceSpacingRelativeTolerance * step_along + kSliceSpacingAbsoluteTolerance) {
      fail(context, fmt::format("the slice positions do not lie on one line: {} is {} mm off the line from {} to {}",
                                name(k), num(norm(off)), name(0), name(n - 1)));
    }
  }
  const Vec3d sideways = sub(step, scaled(normal, step_along));
  const double drift = norm(sideways);
  stack.tilt_degrees = std::atan2(drift, step_along) * 180.0 / 3.14159265358979323846;
  if (drift > kTiltRelativeTolerance * step_along + kSliceSpacingAbsoluteTolerance) {
    if (!accept_tilt) {
      fail(context,
           fmt::format("gantry tilt: the slices from {} to {} step {} mm sideways per {} mm along the slice normal "
                       "({} degrees)",
                       name(0), name(n - 1), num(drift), num(step_along), num(stack.tilt_degrees)),
           "give --accept-tilt to build the volume with a sheared direction matrix (world coordinates stay exact)");
    }
    stack.tilted = true;
  }

  const Vec3d k_axis = stack.tilted ? scaled(step, 1.0 / norm(step)) : normal;
  stack.direction = {row[0], column[0], k_axis[0], row[1], column[1], k_axis[1], row[2], column[2], k_axis[2]};
  stack.origin = p0;
  const double slice_spacing = stack.tilted ? norm(step) : step_along;
  if (first.pixel_spacing) {
    // PixelSpacing is (between rows, between columns): the first is the step along a column
    // (the j axis), the second the step along a row (the i axis).
    stack.spacing = {(*first.pixel_spacing)[1], (*first.pixel_spacing)[0], slice_spacing};
  } else {
    stack.spacing = {1, 1, slice_spacing};
    stack.pixel_spacing_missing = true;
  }
  for (double s : stack.spacing) {
    if (!std::isfinite(s) || s <= 0) {
      fail(context, fmt::format("{}: PixelSpacing {} is not positive", first.name,
                                fmt::format("{}\\{}", num(stack.spacing[1]), num(stack.spacing[0]))));
    }
  }
  return stack;
}

}  // namespace saddle::io_detail

// The index-to-frame affine map shared by the extractor (positions, normals, winding) and
// verify (mapping a mesh back to index coordinates), and the direction matrix's validation.
#include <fmt/format.h>

#include <cmath>

#include "saddle/error.hpp"
#include "saddle/volume.hpp"

namespace saddle {
namespace {

using Mat3 = std::array<double, 9>;

double determinant(const Mat3& m) noexcept {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
         m[2] * (m[3] * m[7] - m[4] * m[6]);
}

bool is_identity(const Mat3& m) noexcept { return m == Mat3{1, 0, 0, 0, 1, 0, 0, 0, 1}; }

// The inverse by the adjugate. For a signed permutation (every entry 0 or ±1, det ±1) this is
// exact, so flipped and permuted volumes map back to index coordinates without rounding.
Mat3 invert(const Mat3& m) noexcept {
  const double det = determinant(m);
  const Mat3 adj{m[4] * m[8] - m[5] * m[7], m[2] * m[7] - m[1] * m[8], m[1] * m[5] - m[2] * m[4],
                 m[5] * m[6] - m[3] * m[8], m[0] * m[8] - m[2] * m[6], m[2] * m[3] - m[0] * m[5],
                 m[3] * m[7] - m[4] * m[6], m[1] * m[6] - m[0] * m[7], m[0] * m[4] - m[1] * m[3]};
  Mat3 inv{};
  for (std::size_t i = 0; i < 9; ++i) inv[i] = adj[i] / det;
  return inv;
}

Vec3d multiply(const Mat3& m, const Vec3d& v) noexcept {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

Vec3d multiply_transposed(const Mat3& m, const Vec3d& v) noexcept {
  return {m[0] * v[0] + m[3] * v[1] + m[6] * v[2], m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
          m[2] * v[0] + m[5] * v[1] + m[8] * v[2]};
}

}  // namespace

std::string_view frame_name(Frame f) {
  switch (f) {
    case Frame::world: return "world";
    case Frame::axis_aligned: return "axis-aligned";
    case Frame::index: return "index";
  }
  return "world";
}

std::optional<Frame> parse_frame(std::string_view name) {
  if (name == "world") return Frame::world;
  if (name == "axis-aligned") return Frame::axis_aligned;
  if (name == "index") return Frame::index;
  return std::nullopt;
}

void require_valid_direction(const std::array<double, 9>& d, std::string_view context) {
  for (double x : d)
    if (!std::isfinite(x))
      throw Error(ErrorCode::bad_input, std::string(context), "the direction matrix has a non-finite entry");
  // Judge singularity on unit columns, so that the threshold does not depend on how long the
  // caller's axis vectors are: |det| is then the volume of the parallelepiped of the three
  // axis directions (1 for orthogonal axes, 0 for colinear or coplanar ones).
  Mat3 unit = d;
  for (std::size_t c = 0; c < 3; ++c) {
    const double len = std::sqrt(d[c] * d[c] + d[3 + c] * d[3 + c] + d[6 + c] * d[6 + c]);
    for (std::size_t r = 0; r < 3; ++r) unit[3 * r + c] = len > 0 ? d[3 * r + c] / len : 0.0;
  }
  const double det = determinant(unit);
  if (!(std::abs(det) >= 1e-6)) {
    const auto column = [&](std::size_t c) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", d[c], d[3 + c], d[6 + c]); };
    throw Error(ErrorCode::bad_input, std::string(context),
                fmt::format("the direction matrix is singular: the index axes x, y, z point along {}, {}, {}, "
                            "which are colinear or coplanar (determinant {:.3g})",
                            column(0), column(1), column(2), det),
                "each index axis needs its own, independent world direction");
  }
}

void Volume::set_direction(const std::array<double, 9>& d, std::string_view context) {
  require_valid_direction(d, context);
  direction_ = d;
}

Vec3d FrameTransform::vector(const Vec3d& d) const noexcept {
  return multiply(rotation, {d[0] * scale[0], d[1] * scale[1], d[2] * scale[2]});
}

Vec3d FrameTransform::to_frame(const Vec3d& index) const noexcept {
  const Vec3d v = vector(index);
  return {offset[0] + v[0], offset[1] + v[1], offset[2] + v[2]};
}

Vec3d FrameTransform::to_index(const Vec3d& p) const noexcept {
  const Vec3d v = multiply(inverse, {p[0] - offset[0], p[1] - offset[1], p[2] - offset[2]});
  return {v[0] / scale[0], v[1] / scale[1], v[2] / scale[2]};
}

Vec3d FrameTransform::covector(const Vec3d& g) const noexcept {
  // A gradient transforms with the inverse transpose (normals stay normal under shear).
  return multiply_transposed(inverse, {g[0] / scale[0], g[1] / scale[1], g[2] / scale[2]});
}

FrameTransform frame_transform(const Volume& v, Frame f) { return frame_transform(v.view(), f); }

FrameTransform frame_transform(const VolumeView& v, Frame f) {
  FrameTransform t;
  if (f == Frame::index) return t;
  t.offset = v.origin;
  t.scale = v.spacing;
  if (f == Frame::world && !is_identity(v.direction)) {
    t.rotation = v.direction;
    t.inverse = invert(t.rotation);
    t.mirrored = determinant(t.rotation) < 0;
  }
  return t;
}

}  // namespace saddle

// Closing the isosurface on the box (ExtractOptions::closed).
//
// Inside the box the surface is closed already; it ends only on the six box faces, in chords
// of the face squares (the squares of the grid on a box face, each the face of one boundary
// cell). Within one face square those chords are the boundary of the solid's part of the
// square: the method decided them on that face (the saddle method with the asymptotic decider
// of the face's bilinear interpolant), and since a box face belongs to one cell only, no other
// cell disagrees. So each square's cap is found by walking the square's boundary through its
// solid corners and jumping along the mesh's chord at every crossing: one polygon per solid
// region of the square, convex (its vertices lie on the square's boundary, at most two per
// side), fanned into triangles. The chords are taken from the mesh itself, so the caps meet
// the surface exactly at its boundary edges, sharing its vertices.
//
// The surface vertices on the box are found by position: their positions are recomputed with
// the pipeline's own arithmetic (same parameter, same clamp, same frame map) and matched bit
// for bit, which needs no change to the pipeline's numbering. The work is proportional to the
// box surface and done on the calling thread, in face and square order: the result is the same
// for every thread count.
#include "extract/closed.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <unordered_map>
#include <vector>

#include "extract/pipeline.hpp"
#include "extract/view_samples.hpp"
#include "saddle/error.hpp"

namespace saddle::closing {
namespace {

struct PosKey {
  std::array<std::uint32_t, 3> bits;
  bool operator==(const PosKey&) const = default;
};
struct PosHash {
  std::size_t operator()(const PosKey& k) const noexcept {
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (std::uint32_t b : k.bits) h = (h ^ b) * 0x100000001B3ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};
PosKey key_of(const Vec3f& p) {
  PosKey k{};
  for (std::size_t a = 0; a < 3; ++a) std::memcpy(&k.bits[a], &p[a], sizeof(float));
  return k;
}

Error broken(const std::string& what) {
  return Error(ErrorCode::internal, "extract", "closing the surface on the box: " + what,
               "this is a bug in saddle; please report it with the volume and threshold");
}

class Closer {
 public:
  Closer(const VolumeView& v, double iso, const ExtractOptions& o, Mesh& mesh)
      : v_(v), iso_(iso), opt_(o), mesh_(mesh), frame_(frame_transform(v, o.frame)), n_(v.dims) {}

  void run() {
    find_box_vertices();
    collect_chords();
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) cap_face(axis, side);
  }

 private:
  // Grid-edge key: 3 * linear point index + axis.
  std::uint64_t edge_key(const Index3& p, int axis) const { return 3 * v_.linear_index(p[0], p[1], p[2]) + static_cast<std::uint64_t>(axis); }
  bool black(double value) const { return value >= iso_; }
  bool solid(double value) const { return black(value) != opt_.flip; }

  Vec3f to_frame(const Vec3d& index) const {
    const Vec3d p = frame_.to_frame(index);
    return {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])};
  }

  // Where the pipeline puts the vertex of the crossed grid edge leaving p along `axis`: the
  // same expression as its write_edge_vertex, so the float position is the one it wrote.
  Vec3f edge_vertex_position(const Index3& p, int axis) const {
    const double f0 = v_.value(p[0], p[1], p[2]);
    Index3 q = p;
    ++q[static_cast<std::size_t>(axis)];
    const double f1 = v_.value(q[0], q[1], q[2]);
    const double c = pipeline::edge_clamp();
    const double s = std::clamp((iso_ - f0) / (f1 - f0), c, 1.0 - c);
    double x[3] = {static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])};
    x[axis] += s;
    return to_frame({x[0], x[1], x[2]});
  }

  bool on_box(const Index3& p) const {
    for (std::size_t a = 0; a < 3; ++a)
      if (p[a] == 0 || p[a] == n_[a] - 1) return true;
    return false;
  }

  // Every crossed grid edge on the box surface, and the mesh vertex on it.
  void find_box_vertices() {
    std::unordered_map<PosKey, std::uint64_t, PosHash> wanted;  // position -> edge key
    auto visit_edge = [&](const Index3& p, int axis) {
      Index3 q = p;
      ++q[static_cast<std::size_t>(axis)];
      if (black(v_.value(p[0], p[1], p[2])) == black(v_.value(q[0], q[1], q[2]))) return;
      const std::uint64_t key = edge_key(p, axis);
      if (edge_vertex_.count(key)) return;
      edge_vertex_[key] = kNone;
      const auto [at, inserted] = wanted.emplace(key_of(edge_vertex_position(p, axis)), key);
      if (!inserted && at->second != key)
        throw Error(ErrorCode::too_large, "extract",
                    "two vertices on the box coincide in float32 coordinates, so the caps cannot tell them apart",
                    "extract in --frame index, or use smaller coordinates (origin, spacing)");
    };
    // Edges lying in a box face: both ends on the same face plane.
    for (int axis = 0; axis < 3; ++axis)
      for_box_faces([&](int face_axis, std::int64_t plane) {
        if (face_axis == axis) return;
        const int a = face_axis, b = 3 - face_axis - axis;  // the third axis
        Index3 p{};
        p[static_cast<std::size_t>(a)] = plane;
        for (std::int64_t x = 0; x + 1 < n_[static_cast<std::size_t>(axis)]; ++x)
          for (std::int64_t y = 0; y < n_[static_cast<std::size_t>(b)]; ++y) {
            p[static_cast<std::size_t>(axis)] = x;
            p[static_cast<std::size_t>(b)] = y;
            visit_edge(p, axis);
          }
      });
    box_vertex_.assign(mesh_.positions.size(), 0);
    for (std::size_t id = 0; id < mesh_.positions.size() && found_ < wanted.size(); ++id) {
      const auto at = wanted.find(key_of(mesh_.positions[id]));
      if (at == wanted.end()) continue;
      std::uint32_t& slot = edge_vertex_[at->second];
      if (slot != kNone) throw broken("two surface vertices on one grid edge of the box");
      slot = static_cast<std::uint32_t>(id);
      box_vertex_[id] = 1;
      ++found_;
    }
    if (found_ != wanted.size())
      throw broken(fmt::format("{} crossed grid edges on the box carry no surface vertex", wanted.size() - found_));
  }

  template <class F>
  void for_box_faces(F&& f) const {
    for (int a = 0; a < 3; ++a) {
      f(a, std::int64_t{0});
      f(a, n_[static_cast<std::size_t>(a)] - 1);
    }
  }

  // The mesh's edges between two surface vertices on the box that only one triangle uses: the
  // chords. Stored with the direction the triangle traverses them.
  void collect_chords() {
    if (box_vertex_.empty()) return;
    struct Use {
      std::uint32_t from;  // the first vertex of its first use
      std::uint32_t count;
    };
    std::unordered_map<std::uint64_t, Use> uses;  // lo << 32 | hi
    for (const Triangle& t : mesh_.triangles)
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t a = t[static_cast<std::size_t>(c)], b = t[static_cast<std::size_t>((c + 1) % 3)];
        if (!box_vertex_[a] || !box_vertex_[b]) continue;
        const std::uint64_t key = a < b ? (std::uint64_t{a} << 32 | b) : (std::uint64_t{b} << 32 | a);
        ++uses.emplace(key, Use{a, 0}).first->second.count;
      }
    for (const auto& [key, use] : uses)
      if (use.count == 1) chord_from_[key] = use.from;
  }

  // The direction of the chord between mesh vertices a and b: +1 when the surface traverses
  // it a -> b, -1 when b -> a, 0 when there is no chord.
  int chord(std::uint32_t a, std::uint32_t b) const {
    const std::uint64_t key = a < b ? (std::uint64_t{a} << 32 | b) : (std::uint64_t{b} << 32 | a);
    const auto at = chord_from_.find(key);
    if (at == chord_from_.end()) return 0;
    return at->second == a ? 1 : -1;
  }

  std::uint32_t corner_vertex(const Index3& p) {
    const std::uint64_t linear = v_.linear_index(p[0], p[1], p[2]);
    const auto [at, inserted] = corner_vertex_.emplace(linear, 0u);
    if (!inserted) return at->second;
    const std::size_t id = mesh_.positions.size();
    if (id > 0xFFFFFFFEull)
      throw Error(ErrorCode::too_large, "extract", "the closed mesh would need more than 2^32-1 vertices",
                  "extract a sub-volume or a coarser sampling");
    at->second = static_cast<std::uint32_t>(id);
    mesh_.positions.push_back(to_frame({static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])}));
    if (opt_.normals) {
      // The box's outward normal (at an edge or corner of the box, the sum of its faces'), a
      // covector like every gradient normal.
      Vec3d out{0, 0, 0};
      for (std::size_t a = 0; a < 3; ++a) {
        if (p[a] == 0) out[a] -= 1.0;
        if (p[a] == n_[a] - 1) out[a] += 1.0;
      }
      const Vec3d w = frame_.covector(out);
      const double len = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
      mesh_.normals.push_back({static_cast<float>(w[0] / len), static_cast<float>(w[1] / len), static_cast<float>(w[2] / len)});
    }
    if (opt_.values) mesh_.values.push_back(static_cast<float>(v_.value(linear)));
    return at->second;
  }

  // The caps of the face x_axis = 0 (side 0) or n - 1 (side 1). (u, v, axis) is right-handed,
  // so counter-clockwise in (u, v) faces +axis.
  void cap_face(int axis, int side) {
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    const auto ua = static_cast<std::size_t>(u), wa = static_cast<std::size_t>(w);
    const std::int64_t plane = side ? n_[static_cast<std::size_t>(axis)] - 1 : 0;
    // Outward is -axis on side 0; a mirroring frame reverses every winding.
    const bool reverse = (side == 0) != frame_.mirrored;
    for (std::int64_t cw = 0; cw + 1 < n_[wa]; ++cw)
      for (std::int64_t cu = 0; cu + 1 < n_[ua]; ++cu) {
        std::array<Index3, 4> corner{};
        for (int c = 0; c < 4; ++c) {
          Index3& p = corner[static_cast<std::size_t>(c)];
          p[static_cast<std::size_t>(axis)] = plane;
          p[ua] = cu + (c == 1 || c == 2);
          p[wa] = cw + (c >= 2);
        }
        cap_square(corner, u, w, reverse);
      }
  }

  void cap_square(const std::array<Index3, 4>& corner, int u, int w, bool reverse) {
    std::array<bool, 4> in{};
    int solid_count = 0;
    for (std::size_t c = 0; c < 4; ++c) {
      in[c] = solid(v_.value(corner[c][0], corner[c][1], corner[c][2]));
      solid_count += in[c];
    }
    if (solid_count == 0) return;
    // Edge e runs from corner e to corner e + 1; its grid edge leaves the lower of the two.
    std::array<std::uint32_t, 4> crossing{};
    std::array<bool, 4> crossed{};
    for (std::size_t e = 0; e < 4; ++e) {
      crossed[e] = in[e] != in[(e + 1) % 4];
      if (!crossed[e]) continue;
      const Index3& lower = e < 2 ? corner[e] : corner[(e + 1) % 4];
      const int edge_axis = e % 2 == 0 ? u : w;
      const auto at = edge_vertex_.find(edge_key(lower, edge_axis));
      if (at == edge_vertex_.end() || at->second == kNone) throw broken("a crossed box edge without its vertex");
      crossing[e] = at->second;
    }
    // The chord leaving each crossing, to the crossing of another edge of this square.
    std::array<int, 4> partner{-1, -1, -1, -1};
    for (std::size_t e = 0; e < 4; ++e)
      for (std::size_t f = 0; f < 4; ++f)
        if (e != f && crossed[e] && crossed[f] && chord(crossing[e], crossing[f]) != 0) {
          if (partner[e] >= 0) throw broken("a crossing with two chords in one face square");
          partner[e] = static_cast<int>(f);
        }
    for (std::size_t e = 0; e < 4; ++e)
      if (crossed[e] && partner[e] < 0) throw broken("a crossing on the box without a boundary edge of the surface");

    std::array<bool, 4> visited{};
    std::vector<std::uint32_t>& polygon = polygon_;
    for (std::size_t start = 0; start < 4; ++start) {
      if (!in[start] || visited[start]) continue;
      polygon.clear();
      std::size_t c = start;
      for (int steps = 0;; ++steps) {
        if (steps > 4 || visited[c] || !in[c]) throw broken("the solid part of a face square does not close up");
        visited[c] = true;
        polygon.push_back(corner_vertex(corner[c]));
        const std::size_t e = c;  // the edge after corner c
        if (crossed[e]) {
          const auto f = static_cast<std::size_t>(partner[e]);
          // The surface traverses its chord one way; the cap, on the other side of it, the other.
          const int along = chord(crossing[e], crossing[f]);
          if ((along == 1) != reverse) throw broken("a cap would run along the surface's boundary the same way");
          polygon.push_back(crossing[e]);
          polygon.push_back(crossing[f]);
          c = (f + 1) % 4;
        } else {
          c = (c + 1) % 4;
        }
        if (c == start) break;
      }
      for (std::size_t i = 1; i + 1 < polygon.size(); ++i) {
        const Triangle t = reverse ? Triangle{polygon[0], polygon[i + 1], polygon[i]}
                                   : Triangle{polygon[0], polygon[i], polygon[i + 1]};
        mesh_.triangles.push_back(t);
      }
    }
  }

  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;
  extract_detail::ViewSamples v_;
  double iso_;
  const ExtractOptions& opt_;
  Mesh& mesh_;
  FrameTransform frame_;
  Index3 n_;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_vertex_;  // box grid edge -> vertex
  std::vector<std::uint8_t> box_vertex_;                           // per mesh vertex
  std::size_t found_ = 0;
  std::unordered_map<std::uint64_t, std::uint32_t> chord_from_;    // chord -> its first vertex
  std::unordered_map<std::uint64_t, std::uint32_t> corner_vertex_;  // sample -> cap vertex
  std::vector<std::uint32_t> polygon_;
};

}  // namespace

void close_on_box(const VolumeView& volume, double iso, const ExtractOptions& options, Mesh& mesh) {
  Closer(volume, iso, options, mesh).run();
}

}  // namespace saddle::closing

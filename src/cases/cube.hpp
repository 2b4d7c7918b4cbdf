// The unit cell: corner, edge and face numbering, and the colour rule (docs/algorithms.md).
//
// Corner n sits at (x, y, z) = (n & 1, (n >> 1) & 1, (n >> 2) & 1).
// Edge e runs along axis a = e / 4; its position among the four parallel edges is
// p = e % 4, giving the two fixed coordinates (the other axes in increasing order) as
// (p & 1, p >> 1). So edges 0-3 run along x at (y, z) = (0,0), (1,0), (0,1), (1,1);
// edges 4-7 along y at (x, z); edges 8-11 along z at (x, y). An edge's first corner has the
// smaller index.
// Face f lies on the plane axis a = f / 2 at side s = f % 2 (x=0, x=1, y=0, y=1, z=0, z=1).
//
// The colour rule, stated once: a corner is black when F >= t, white when F < t. All
// decisions (faces, interior) are taken as if t were lowered by an infinitesimal, so ties go
// to black everywhere (docs/algorithms.md, "Ties").
#pragma once

#include <array>
#include <cstdint>

namespace saddle::cube {

constexpr int kCorners = 8;
constexpr int kEdges = 12;
constexpr int kFaces = 6;

constexpr std::array<int, 3> corner_position(int n) { return {n & 1, (n >> 1) & 1, (n >> 2) & 1}; }
constexpr int corner_at(int x, int y, int z) { return x + 2 * y + 4 * z; }

constexpr int edge_axis(int e) { return e / 4; }

// The two corners of edge e (first has the smaller index).
constexpr std::array<int, 2> edge_corners(int e) {
  const int a = e / 4, p = e % 4;
  int c[3] = {0, 0, 0};
  const int u = a == 0 ? 1 : 0, w = a == 2 ? 1 : 2;  // the other two axes, increasing
  c[u] = p & 1;
  c[w] = p >> 1;
  const int first = corner_at(c[0], c[1], c[2]);
  return {first, first + (1 << a)};
}

// Edge along axis `a` whose first corner is n (n must have bit a clear).
constexpr int edge_from(int n, int a) {
  const auto c = corner_position(n);
  const int u = a == 0 ? 1 : 0, w = a == 2 ? 1 : 2;
  return 4 * a + c[static_cast<std::size_t>(u)] + 2 * c[static_cast<std::size_t>(w)];
}

// Face geometry. The in-plane axes are u = (a+1) % 3 and w = (a+2) % 3, so that
// e_u x e_w = e_a. `corners` lists the face's corners in the canonical order
// (u,w) = (0,0), (1,0), (1,1), (0,1): this order depends only on the face's position in the
// grid, never on which of the two cells sharing it asks, so the face decision (A*C vs B*D on
// this order) is bit-identical from both sides. `ccw` is the same cycle oriented
// counter-clockwise as seen from outside the cell, and `ccw_edges[i]` joins ccw[i] and
// ccw[i+1].
struct Face {
  int axis, side;
  std::array<int, 4> corners;
  std::array<int, 4> ccw;
  std::array<int, 4> ccw_edges;
};

constexpr int edge_between(int c0, int c1) {
  const int lo = c0 < c1 ? c0 : c1, hi = c0 < c1 ? c1 : c0;
  const int d = hi - lo;
  const int a = d == 1 ? 0 : d == 2 ? 1 : 2;
  return edge_from(lo, a);
}

constexpr Face make_face(int f) {
  Face face{};
  face.axis = f / 2;
  face.side = f % 2;
  const int u = (face.axis + 1) % 3, w = (face.axis + 2) % 3;
  const int uw[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int i = 0; i < 4; ++i) {
    int c[3] = {0, 0, 0};
    c[face.axis] = face.side;
    c[u] = uw[i][0];
    c[w] = uw[i][1];
    face.corners[static_cast<std::size_t>(i)] = corner_at(c[0], c[1], c[2]);
  }
  // (u,w) order is counter-clockwise seen from +axis; the side-0 face is seen from -axis.
  for (int i = 0; i < 4; ++i)
    face.ccw[static_cast<std::size_t>(i)] =
        face.side == 1 ? face.corners[static_cast<std::size_t>(i)] : face.corners[static_cast<std::size_t>((4 - i) % 4)];
  for (int i = 0; i < 4; ++i)
    face.ccw_edges[static_cast<std::size_t>(i)] =
        edge_between(face.ccw[static_cast<std::size_t>(i)], face.ccw[static_cast<std::size_t>((i + 1) % 4)]);
  return face;
}

inline constexpr std::array<Face, 6> kFaceTable = {make_face(0), make_face(1), make_face(2),
                                                   make_face(3), make_face(4), make_face(5)};

// A face is ambiguous when one diagonal is black and the other white.
constexpr bool face_ambiguous(unsigned black_mask, int f) {
  const auto& c = kFaceTable[static_cast<std::size_t>(f)].corners;
  const bool a = (black_mask >> c[0]) & 1u, b = (black_mask >> c[1]) & 1u, cc = (black_mask >> c[2]) & 1u,
             d = (black_mask >> c[3]) & 1u;
  return a == cc && b == d && a != b;
}

constexpr bool edge_crossed(unsigned black_mask, int e) {
  const auto c = edge_corners(e);
  return ((black_mask >> c[0]) & 1u) != ((black_mask >> c[1]) & 1u);
}

// Faces that contain edge e (two of them).
constexpr std::array<int, 2> edge_faces(int e) {
  std::array<int, 2> out{-1, -1};
  int k = 0;
  for (int f = 0; f < 6; ++f)
    for (int i = 0; i < 4; ++i)
      if (kFaceTable[static_cast<std::size_t>(f)].ccw_edges[static_cast<std::size_t>(i)] == e) out[static_cast<std::size_t>(k++)] = f;
  return out;
}

// True when the two edges lie on one common face.
constexpr bool edges_share_face(int e0, int e1) {
  for (int f = 0; f < 6; ++f) {
    int hits = 0;
    for (int i = 0; i < 4; ++i) {
      const int e = kFaceTable[static_cast<std::size_t>(f)].ccw_edges[static_cast<std::size_t>(i)];
      hits += (e == e0) + (e == e1);
    }
    if (hits == 2) return true;
  }
  return false;
}

}  // namespace saddle::cube

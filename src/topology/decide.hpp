// Pure decisions from a cell's eight values: the face test (asymptotic decider) and the
// interior test (the x-sweep). Inputs are shifted values s[n] = F[n] - t, corner order of
// cases/cube.hpp.
//
// Face test (Natarajan 1991, Proposition 2; Nielson & Hamann 1991): on an ambiguous face with
// corners A, B, C, D in the canonical order, the diagonal A-C is joined iff A'C' > B'D'.
// Ties join the black diagonal. Computed as a comparison of two products of the face's own
// values, so both cells sharing the face reach the same bit.
//
// Exact interior test (docs/algorithms.md): F is linear in x, so {F >= t} in the cell is a union of
// x-segments hanging from the four cell edges along x (numbered q = y + 2z). The slice at x
// is the bilinear function with corner values G_q(x) = s[2q] + x (s[2q+1] - s[2q]). Two
// diagonal x-edges e, f (pairs (0,3) and (1,2)) are joined inside the cell iff for some x
// both are black and the slice joins its black diagonal: G_e G_f >= G_g G_h. Joins through
// an adjacent x-edge are already made on the y and z faces (an adjacent pair overlaps in x
// exactly when the face between them joins them), and joins at x = 0 or 1 are the x faces'
// decisions. What remains is the interior maximum of the quadratic
//   Q(x) = G_e G_f - G_g G_h,
// which exists when Q is concave (leading coefficient < 0) at x* = -b / 2a inside (0, 1).
// White is the same with strict inequalities (white is the open set {F < t}).
#pragma once

#include "cases/cube.hpp"
#include "cases/triangulation.hpp"

namespace saddle::topology {

// Face f must be ambiguous. True when its black diagonal is joined.
inline bool face_joins_black(const double* s, int f) {
  const auto& c = cube::kFaceTable[static_cast<std::size_t>(f)].corners;
  const double a = s[c[0]], b = s[c[1]], cc = s[c[2]], d = s[c[3]];
  const double ac = a * cc, bd = b * d;
  return a >= 0.0 ? ac >= bd : bd >= ac;
}

// Decisions of all ambiguous faces of `info`, packed as Tables::entry expects.
inline unsigned packed_face_decisions(const double* s, const cases::CaseInfo& info) {
  unsigned packed = 0, bit = 0;
  for (int f = 0; f < 6; ++f)
    if ((info.ambiguous >> f) & 1u) packed |= static_cast<unsigned>(face_joins_black(s, f)) << bit++;
  return packed;
}

// InteriorBit mask for the cell.
inline unsigned interior_connections(const double* s) {
  unsigned bits = 0;
  constexpr int pairs[2][4] = {{0, 3, 1, 2}, {1, 2, 0, 3}};
  for (int d = 0; d < 2; ++d) {
    const int e = pairs[d][0], f = pairs[d][1], g = pairs[d][2], h = pairs[d][3];
    const double ae = s[2 * e], af = s[2 * f], ag = s[2 * g], ah = s[2 * h];
    const double de = s[2 * e + 1] - ae, df = s[2 * f + 1] - af, dg = s[2 * g + 1] - ag, dh = s[2 * h + 1] - ah;
    const double qa = de * df - dg * dh;
    if (!(qa < 0.0)) continue;  // Q convex or linear: its maximum is at an end of the range
    const double qb = ae * df + af * de - ag * dh - ah * dg;
    const double x = -qb / (2.0 * qa);
    if (!(x > 0.0 && x < 1.0)) continue;
    const double ge = ae + x * de, gf = af + x * df, gg = ag + x * dg, gh = ah + x * dh;
    const double ef = ge * gf, gh2 = gg * gh;
    if (ge >= 0.0 && gf >= 0.0 && ef >= gh2) bits |= cases::kBlackDiag03 << d;
    if (ge < 0.0 && gf < 0.0 && ef > gh2) bits |= cases::kWhiteDiag03 << d;
  }
  return bits;
}

}  // namespace saddle::topology

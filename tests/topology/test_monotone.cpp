// Trimonotonic weights (topology/monotone.hpp) and the claim of docs/algorithms.md,
// "Trimonotonic interpolants": the asymptotic decider's answer is the same for the
// reparametrised face function B(w(x), w(y)) as for the bilinear B, checked here by flooding
// the black region of a fine sampling of the reparametrised face.
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "cases/cube.hpp"
#include "topology/decide.hpp"
#include "topology/monotone.hpp"

namespace saddle::topology {
namespace {

TEST(MonotoneWeight, SmoothstepIsAStrictlyIncreasingBijectionOfTheUnitInterval) {
  EXPECT_EQ(weight(Weight::smoothstep, 0.0), 0.0);
  EXPECT_EQ(weight(Weight::smoothstep, 1.0), 1.0);
  EXPECT_EQ(weight(Weight::smoothstep, 0.5), 0.5);
  double previous = -1.0;
  for (int i = 0; i <= 1000; ++i) {
    const double u = i / 1000.0;
    const double w = weight(Weight::smoothstep, u);
    EXPECT_GT(w, previous);
    previous = w;
    EXPECT_NEAR(weight_derivative(Weight::smoothstep, u), 6 * u * (1 - u), 1e-15);
  }
}

TEST(MonotoneWeight, InverseRecoversTheArgument) {
  for (Weight kind : {Weight::linear, Weight::smoothstep})
    for (int i = 0; i <= 10000; ++i) {
      const double u = i / 10000.0;
      EXPECT_NEAR(weight_inverse(kind, weight(kind, u)), u, 1e-9) << u;
      EXPECT_NEAR(weight(kind, weight_inverse(kind, u)), u, 1e-15) << u;
    }
  EXPECT_EQ(weight_inverse(Weight::smoothstep, -0.5), 0.0);
  EXPECT_EQ(weight_inverse(Weight::smoothstep, 1.5), 1.0);
}

// Whether the black corners a (0,0) and c (1,1) of a face with values (a, b, c, d) at
// (0,0), (1,0), (1,1), (0,1) are joined by black ({G >= 0}) on an n x n sampling of
// G(x, y) = B(w(x), w(y)) (8-connected on the samples, which a fine sampling of a connected
// region away from its saddle keeps).
bool joined_on_samples(double a, double b, double c, double d, Weight kind, int n) {
  std::vector<std::uint8_t> black(static_cast<std::size_t>(n * n)), seen(black.size(), 0);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = weight(kind, i / double(n - 1)), y = weight(kind, j / double(n - 1));
      const double g = a * (1 - x) * (1 - y) + b * x * (1 - y) + c * x * y + d * (1 - x) * y;
      black[static_cast<std::size_t>(i + n * j)] = g >= 0;
    }
  std::vector<int> stack{0};
  seen[0] = 1;
  while (!stack.empty()) {
    const int p = stack.back();
    stack.pop_back();
    if (p == n * n - 1) return true;
    const int i = p % n, j = p / n;
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const int x = i + di, y = j + dj;
        if (x < 0 || y < 0 || x >= n || y >= n) continue;
        const auto q = static_cast<std::size_t>(x + n * y);
        if (black[q] && !seen[q]) {
          seen[q] = 1;
          stack.push_back(static_cast<int>(q));
        }
      }
  }
  return false;
}

TEST(MonotoneWeight, AsymptoticDeciderAnswersForTheSmoothstepFace) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.05, 1.0);
  int tested = 0, joined = 0;
  for (int trial = 0; trial < 400; ++trial) {
    // Ambiguous face: a, c black (> 0), b, d white (< 0), away from the tie AC = BD.
    const double a = u(rng), c = u(rng), b = -u(rng), d = -u(rng);
    if (std::abs(a * c - b * d) < 0.05 * std::max(a * c, b * d)) continue;
    // Face 0 of the cube is x = 0, corners in the order the decider takes them: put the
    // face's values there (the other corners do not matter to face_joins_black).
    const auto& corners = cube::kFaceTable[0].corners;
    double s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    s[corners[0]] = a;
    s[corners[1]] = b;
    s[corners[2]] = c;
    s[corners[3]] = d;
    const bool decided = face_joins_black(s, 0);
    EXPECT_EQ(joined_on_samples(a, b, c, d, Weight::linear, 161), decided) << a << " " << b << " " << c << " " << d;
    EXPECT_EQ(joined_on_samples(a, b, c, d, Weight::smoothstep, 161), decided) << a << " " << b << " " << c << " " << d;
    ++tested;
    joined += decided;
  }
  EXPECT_GT(tested, 200);
  EXPECT_GT(joined, 30);
  EXPECT_LT(joined, tested - 30);
}

}  // namespace
}  // namespace saddle::topology

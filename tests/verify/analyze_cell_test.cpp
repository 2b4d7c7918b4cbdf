// analyze_cell: the test vectors of tests/data/cases, the tie convention, symmetry, and a brute-force
// cross-check on a million random cells.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "saddle/verify.hpp"
#include "verify/brute_force.hpp"
#include "verify/cell_cases.hpp"
#include "sanitized.hpp"

namespace saddle::test {
namespace {

using Values = std::array<double, 8>;

bool same_partition(const std::array<std::uint8_t, 8>& a, const std::array<int, 8>& b) {
  for (std::size_t p = 0; p < 8; ++p)
    for (std::size_t q = 0; q < p; ++q)
      if ((a[p] == a[q]) != (b[p] == b[q])) return false;
  return true;
}
// Every join of b is a join of a.
bool joins_contain(const std::array<std::uint8_t, 8>& a, const std::array<int, 8>& b) {
  for (std::size_t p = 0; p < 8; ++p)
    for (std::size_t q = 0; q < p; ++q)
      if (b[p] == b[q] && a[p] != a[q]) return false;
  return true;
}
bool same_topology(const CellTopology& a, const CellTopology& b) {
  return a.components == b.components && a.loops == b.loops && a.euler == b.euler &&
         a.corner_region == b.corner_region;
}
std::string describe(const Values& v, double iso) {
  std::string s;
  for (double x : v) s += std::to_string(x) + " ";
  return s + "iso " + std::to_string(iso);
}

TEST(AnalyzeCell, MatchesEveryCellInCellsTxt) {
  const auto cases = read_cell_cases(SADDLE_TEST_DATA "/cases/cells.txt");
  ASSERT_EQ(cases.size(), kCellsTxtRecords);
  int checked = 0;
  for (const CellCase& c : cases) {
    ASSERT_TRUE(c.truth.has_value()) << c.name;
    const CellTopology t = analyze_cell(c.values, c.iso);
    EXPECT_EQ(t.components, (*c.truth)[0]) << c.name;
    EXPECT_EQ(t.loops, (*c.truth)[1]) << c.name;
    EXPECT_EQ(t.euler, (*c.truth)[2]) << c.name;
    EXPECT_EQ(t.euler, 2 * t.components - t.loops) << c.name;
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(cases.size()));
}

TEST(AnalyzeCell, CellsOfOneColourHaveNoSurface) {
  const CellTopology white = analyze_cell({-1, -2, -3, -4, -5, -6, -7, -8}, 0.0);
  EXPECT_EQ(white.components, 0);
  EXPECT_EQ(white.loops, 0);
  EXPECT_EQ(white.corner_region, (std::array<std::uint8_t, 8>{}));
  // Ties are black: a cell whose corners all equal the threshold has no surface either.
  const CellTopology tied = analyze_cell({3, 3, 3, 3, 3, 3, 3, 3}, 3.0);
  EXPECT_EQ(tied.components, 0);
  EXPECT_EQ(tied.loops, 0);
}

TEST(AnalyzeCell, SingleCornerAndLabelsInOrderOfFirstAppearance) {
  const CellTopology t = analyze_cell({-1, -1, -1, -1, -1, -1, -1, 1}, 0.0);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.loops, 1);
  EXPECT_EQ(t.euler, 1);
  EXPECT_EQ(t.corner_region, (std::array<std::uint8_t, 8>{0, 0, 0, 0, 0, 0, 0, 1}));
}

// The tie convention says: decide as if the threshold were lowered by an infinitesimal. So each
// degenerate cell must get the answer of a generic threshold just below it.
TEST(AnalyzeCell, DegenerateCellsGetTheAnswerOfASlightlyLowerThreshold) {
  const auto cases = read_cell_cases(SADDLE_TEST_DATA "/cases/degenerate.txt");
  ASSERT_EQ(cases.size(), kDegenerateTxtRecords);
  int cgal_agrees = 0, cgal_asserts = 0;
  for (const CellCase& c : cases) {
    const CellTopology t = analyze_cell(c.values, c.iso);
    const double range = *std::max_element(c.values.begin(), c.values.end()) -
                         *std::min_element(c.values.begin(), c.values.end());
    for (double delta : {1e-7, 1e-10}) {
      const CellTopology lowered = analyze_cell(c.values, c.iso - delta * range);
      EXPECT_TRUE(same_topology(t, lowered)) << c.name << " differs from iso - " << delta << " * range";
    }
    EXPECT_EQ(t.euler, 2 * t.components - t.loops) << c.name;
    std::string labels;
    for (auto l : t.corner_region) labels += std::to_string(l);
    std::string expected = "-";
    if (c.truth) {
      ++cgal_asserts;
      const bool agree = (*c.truth)[0] == t.components && (*c.truth)[1] == t.loops && (*c.truth)[2] == t.euler;
      cgal_agrees += agree;
      expected = std::to_string((*c.truth)[0]) + "/" + std::to_string((*c.truth)[1]) + "/" +
                 std::to_string((*c.truth)[2]) + (agree ? " (same)" : " (other convention)");
    }
    std::printf("  %-40s C=%d L=%d chi=%d regions %s   file C/L/chi: %s\n", c.name.c_str(), t.components, t.loops,
                t.euler, labels.c_str(), expected.c_str());
  }
  std::printf("  %d of %d stated expectations agree with the t- convention\n", cgal_agrees, cgal_asserts);
  // Two documented answers, worked by hand:
  // CGAL PLANE SIMPLE: the face x = 0 is exactly at the threshold, everything else above, so
  // every corner is black and the surface {F = t-} lies outside the cell.
  const CellTopology plane = analyze_cell({0.0, 0.7, 0.0, 0.71, 0.0, 0.5, 0.0, 0.92}, 0.0);
  EXPECT_EQ(plane.components, 0);
  EXPECT_EQ(plane.loops, 0);
  // CGAL PLANE CROSS: F = -xyz-like checkerboard with every face saddle exactly at t: every
  // face joins its black diagonal, so the four black corners form one region and the four
  // white corners are four separate regions: C = 1 + 4 - 1 = 4, L = 4.
  const CellTopology cross = analyze_cell({1, -1, -1, 1, -1, 1, 1, -1}, 0.0);
  EXPECT_EQ(cross.components, 4);
  EXPECT_EQ(cross.loops, 4);
  EXPECT_EQ(cross.euler, 4);
}

TEST(AnalyzeCell, IntegerTiesGetTheAnswerOfASlightlyLowerThreshold) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> value(-3, 3);
  int with_ties = 0;
  for (int n = 0; n < 200000; ++n) {
    Values v{};
    bool tie = false;
    for (double& x : v) {
      x = value(rng);
      tie = tie || x == 0.0;
    }
    with_ties += tie;
    const CellTopology t = analyze_cell(v, 0.0);
    const CellTopology lowered = analyze_cell(v, -1e-9);
    ASSERT_TRUE(same_topology(t, lowered)) << describe(v, 0.0);
  }
  EXPECT_GT(with_ties, 100000);
}

// The x-line method treats x specially; the answer must not depend on how the cell is turned or
// mirrored (48 symmetries), nor on swapping the colours (values and threshold negated, which for
// tie-free data describes the same surface).
TEST(AnalyzeCell, InvariantUnderCubeSymmetriesAndComplement) {
  std::array<std::array<int, 3>, 6> perms{{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  for (int n = 0; n < 30000; ++n) {
    Values v{};
    for (double& x : v) x = value(rng);
    const CellTopology t = analyze_cell(v, 0.0);
    for (const auto& perm : perms)
      for (int flips = 0; flips < 8; ++flips) {
        Values w{};
        std::array<int, 8> image{};
        for (int c = 0; c < 8; ++c) {
          int d = 0;
          for (int a = 0; a < 3; ++a) {
            int bit = (c >> perm[static_cast<std::size_t>(a)]) & 1;
            if ((flips >> a) & 1) bit ^= 1;
            d |= bit << a;
          }
          image[static_cast<std::size_t>(c)] = d;
          w[static_cast<std::size_t>(d)] = v[static_cast<std::size_t>(c)];
        }
        const CellTopology s = analyze_cell(w, 0.0);
        ASSERT_EQ(s.components, t.components) << describe(v, 0.0);
        ASSERT_EQ(s.loops, t.loops) << describe(v, 0.0);
        for (int p = 0; p < 8; ++p)
          for (int q = 0; q < p; ++q)
            ASSERT_EQ(t.corner_region[static_cast<std::size_t>(p)] == t.corner_region[static_cast<std::size_t>(q)],
                      s.corner_region[static_cast<std::size_t>(image[static_cast<std::size_t>(p)])] ==
                          s.corner_region[static_cast<std::size_t>(image[static_cast<std::size_t>(q)])])
                << describe(v, 0.0);
      }
    Values neg{};
    for (std::size_t c = 0; c < 8; ++c) neg[c] = -v[c];
    const CellTopology complement = analyze_cell(neg, 0.0);
    ASSERT_EQ(complement.components, t.components) << describe(v, 0.0);
    ASSERT_EQ(complement.loops, t.loops) << describe(v, 0.0);
    ASSERT_EQ(complement.corner_region, t.corner_region) << describe(v, 0.0);
  }
}

// A case index with an ambiguous face or two diagonally opposite corners of one colour: the
// configurations whose topology needs more than the corner colours.
bool interesting_case(int index) {
  const int black = __builtin_popcount(static_cast<unsigned>(index));
  if (black == 2 || black == 6) {
    const int odd = black == 2 ? index : (~index & 255);
    for (int c = 0; c < 8; ++c)
      if (odd == ((1 << c) | (1 << (7 - c)))) return true;
  }
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      auto bit = [&](int a, int b) { return (index >> ((side << axis) | (a << u) | (b << w))) & 1; };
      if (bit(0, 0) == bit(1, 1) && bit(1, 0) == bit(0, 1) && bit(0, 0) != bit(1, 0)) return true;
    }
  }
  return false;
}

TEST(AnalyzeCell, AgreesWithBruteForceFloodFill) {
  long cells = sanitized_share(1000000, 10);
  if (const char* env = std::getenv("SADDLE_CROSSCHECK_CELLS")) cells = std::atol(env);
  std::vector<int> interesting;
  for (int i = 1; i < 255; ++i)
    if (interesting_case(i)) interesting.push_back(i);

  // A third of the cells i.i.d. uniform in [-1, 1]; a third with magnitudes uniform in
  // [1e-3, 1] and the signs of a random interesting case (ambiguous configurations well
  // represented); a third with two diagonally opposite corners of one colour (MC case 4 and its
  // complement), where tunnels are common.
  struct Tally {
    long checked = 0, disagreements = 0, violations = 0, refined = 0, tunnels = 0;
    double worst_margin = 0.0;  // largest margin among disagreements
    std::vector<std::string> examples;
  };
  const unsigned workers = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  std::vector<Tally> tallies(workers);
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w) {
    pool.emplace_back([&, w] {
      Tally& tally = tallies[w];
      std::mt19937_64 rng(1000 + w);
      std::uniform_real_distribution<double> uniform(-1.0, 1.0), magnitude(1e-3, 1.0);
      std::uniform_int_distribution<std::size_t> pick(0, interesting.size() - 1);
      for (long n = w; n < cells; n += static_cast<long>(workers)) {
        Values v{};
        if (n % 3 == 0) {
          for (double& x : v) x = uniform(rng);
        } else {
          int index = interesting[pick(rng)];
          if (n % 3 == 2) {
            const int corner = static_cast<int>(pick(rng) % 8);
            index = (1 << corner) | (1 << (7 - corner));
            if (pick(rng) % 2) index = ~index & 255;
          }
          for (int c = 0; c < 8; ++c) v[static_cast<std::size_t>(c)] = ((index >> c) & 1 ? 1.0 : -1.0) * magnitude(rng);
        }
        const CellTopology t = analyze_cell(v, 0.0);
        tally.tunnels += t.loops > t.components;
        ++tally.checked;
        bool agreed = false;
        for (int res = 8; res <= 128; res *= 2) {
          const BruteForce b = brute_force(v, 0.0, res);
          if (!joins_contain(t.corner_region, b.cell_label) || b.surface_regions - 1 < t.loops) {
            ++tally.violations;
            if (tally.examples.size() < 5) tally.examples.push_back("VIOLATION " + describe(v, 0.0));
            agreed = true;  // counted as a violation, not as a disagreement
            break;
          }
          if (same_partition(t.corner_region, b.cell_label) && b.surface_regions - 1 == t.loops) {
            agreed = true;
            break;
          }
          ++tally.refined;
        }
        if (!agreed) {
          ++tally.disagreements;
          const double margin = cell_margin(v, 0.0);
          tally.worst_margin = std::max(tally.worst_margin, margin);
          if (tally.examples.size() < 5) {
            char text[32];
            std::snprintf(text, sizeof text, "margin %.2e: ", margin);
            tally.examples.push_back(text + describe(v, 0.0));
          }
        }
      }
    });
  }
  for (std::thread& t : pool) t.join();
  Tally total;
  for (const Tally& t : tallies) {
    total.checked += t.checked;
    total.disagreements += t.disagreements;
    total.violations += t.violations;
    total.refined += t.refined;
    total.tunnels += t.tunnels;
    total.worst_margin = std::max(total.worst_margin, t.worst_margin);
    total.examples.insert(total.examples.end(), t.examples.begin(), t.examples.end());
  }
  std::printf("  %ld cells (%ld with tunnels); brute force refined %ld times (8^3 .. 128^3);\n"
              "  %ld disagreements at 128^3 (rate %.2e), largest margin among them %.2e; %ld violations\n",
              total.checked, total.tunnels, total.refined, total.disagreements,
              static_cast<double>(total.disagreements) / static_cast<double>(std::max(total.checked, 1L)),
              total.worst_margin, total.violations);
  for (const std::string& e : total.examples) std::printf("    %s\n", e.c_str());
  // The flood fill only ever finds real joins: analyze_cell must see every one of them.
  EXPECT_EQ(total.violations, 0);
  // What the flood fill cannot confirm at 128^3 must be near-degenerate (features thinner than
  // the grid), and rare.
  EXPECT_LT(total.worst_margin, 1e-3);
  EXPECT_LT(static_cast<double>(total.disagreements), 1e-3 * static_cast<double>(total.checked) + 1);
}

}  // namespace
}  // namespace saddle::test

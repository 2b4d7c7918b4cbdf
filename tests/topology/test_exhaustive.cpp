// Exhaustive check of `saddle` against an independent oracle: for every one of the 256
// colourings, many random value sets (and near-degenerate ones, with a face saddle or an
// interior critical value within 1e-6 relative of the threshold), the single-cell mesh must
// have the true number of components, boundary loops and Euler characteristic, and the
// extractor's corner partition must equal the true one. The oracle is verify's exact
// analysis (src/verify), which shares no tables or decision code with the extractor.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <random>

#include "cases/triangulation.hpp"
#include "extract/mesh_topology.hpp"
#include "saddle/extract.hpp"
#include "saddle/verify.hpp"
#include "topology/critical_values.hpp"
#include "topology/decide.hpp"
#include "sanitized.hpp"

namespace saddle {
namespace {

using test::kSanitizedBuild;
using test::sanitized_share;

// Same partition up to relabelling.
bool same_partition(const std::array<std::uint8_t, 8>& a, const std::array<std::uint8_t, 8>& b) {
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      if ((a[static_cast<std::size_t>(i)] == a[static_cast<std::size_t>(j)]) != (b[static_cast<std::size_t>(i)] == b[static_cast<std::size_t>(j)])) return false;
  return true;
}

struct Tally {
  std::uint64_t cells = 0, topology_wrong = 0, partition_wrong = 0, mesh_invalid = 0;
};

void check_cell(const std::array<double, 8>& v, double iso, Tally& tally, std::map<unsigned, int>& failures_by_case,
                std::string* first_failure, Method method = Method::saddle) {
  Volume vol({2, 2, 2}, ScalarType::f64);
  double s[8];
  unsigned c = 0;
  for (int n = 0; n < 8; ++n) {
    vol.set_value(static_cast<std::uint64_t>(n), v[static_cast<std::size_t>(n)]);
    s[n] = v[static_cast<std::size_t>(n)] - iso;
    c |= static_cast<unsigned>(s[n] >= 0) << n;
  }
  ExtractOptions o;
  o.threads = 1;
  o.method = method;
  const Mesh m = extract(vol, iso, o);
  const auto got = testing::measure(m);
  const CellTopology truth = analyze_cell(v, iso);
  ++tally.cells;
  const bool topo_ok = got.components == truth.components && got.boundary_loops == truth.loops && got.euler == truth.euler;
  const bool valid = got.non_manifold_edges == 0 && got.misoriented_edges == 0 && got.degenerate_triangles == 0;
  // The extractor's own corner partition (the configuration it meshed).
  const auto& tables = cases::Tables::get();
  const auto& info = tables.info(c);
  unsigned faces = 0;
  for (int f = 0; f < 6; ++f)
    if ((info.ambiguous >> f) & 1u) faces |= static_cast<unsigned>(topology::face_joins_black(s, f)) << f;
  const unsigned interior = info.needs_interior ? topology::interior_connections(s) : 0u;
  auto a = cases::analyse(c, faces, interior);
  if (!a.valid) a = cases::analyse(c, faces, 0);
  // mc and greedy mesh the configuration their fixed decisions give.
  if (method == Method::mc) a = cases::analyse(c, __builtin_popcount(c) > 4 ? 0x3Fu : 0u, 0);
  if (method == Method::greedy) a = cases::analyse(c, 0u, 0);
  const bool part_ok = same_partition(a.corner_region, truth.corner_region);
  if (!topo_ok) ++tally.topology_wrong;
  if (!part_ok) ++tally.partition_wrong;
  if (!valid) ++tally.mesh_invalid;
  if (!topo_ok || !part_ok || !valid) {
    ++failures_by_case[c];
    if (first_failure && first_failure->empty())
      *first_failure = fmt::format("case {} values {} iso {}: mesh C={} L={} chi={}, truth C={} L={} chi={}", c,
                                   fmt::join(v, " "), iso, got.components, got.boundary_loops, got.euler,
                                   truth.components, truth.loops, truth.euler);
  }
}

TEST(Exhaustive, AllColouringsManyRandomValuesMatchTheOracle) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Tally tally;
  std::map<unsigned, int> failures;
  std::string first;
  constexpr int kPerColouring = 1000;
  for (unsigned c = 0; c < 256; ++c)
    for (int r = 0; r < kPerColouring; ++r) {
      std::array<double, 8> v;
      for (int n = 0; n < 8; ++n) {
        const double x = u(rng);
        // Black corners in (0, 1], white in [-1, 0): t = 0 keeps the colouring. A quarter of
        // the draws use a lopsided scale to reach the rarer subcases.
        const double scale = (r % 4 == 0 && (n & 1)) ? 0.05 : 1.0;
        v[static_cast<std::size_t>(n)] = ((c >> n) & 1u) ? scale * (1.0 - x) + 1e-9 : -scale * (x + 1e-9);
      }
      check_cell(v, 0.0, tally, failures, &first);
    }
  RecordProperty("cells", std::to_string(tally.cells));
  std::cout << fmt::format("exhaustive: {} cells, topology wrong {}, partition wrong {}, invalid meshes {}\n", tally.cells,
                           tally.topology_wrong, tally.partition_wrong, tally.mesh_invalid);
  EXPECT_EQ(tally.topology_wrong, 0u) << first;
  EXPECT_EQ(tally.partition_wrong, 0u) << first;
  EXPECT_EQ(tally.mesh_invalid, 0u) << first;
}

// Threshold placed within 1e-6 (relative to the value range) of a face saddle or of an
// interior critical value: the hardest cells for any decision procedure.
TEST(Exhaustive, NearDegenerateCellsMatchTheOracle) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Tally tally;
  std::map<unsigned, int> failures;
  std::string first;
  int made = 0;
  while (made < 100000) {
    std::array<double, 8> v;
    for (auto& x : v) x = u(rng);
    const std::vector<double> crit = testing::critical_values(v);
    if (crit.empty()) continue;
    const double target = crit[static_cast<std::size_t>(rng() % crit.size())];
    const double iso = target + (rng() % 2 ? 1e-6 : -1e-6) * 2.0;  // range of values is 2
    check_cell(v, iso, tally, failures, &first);
    ++made;
  }
  std::cout << fmt::format("near-degenerate: {} cells, topology wrong {}, partition wrong {}, invalid meshes {}\n",
                           tally.cells, tally.topology_wrong, tally.partition_wrong, tally.mesh_invalid);
  EXPECT_EQ(tally.mesh_invalid, 0u) << first;
  // Two independent floating-point procedures agree even at 1e-6 of the range; they can
  // only part within rounding (~1e-12) of a topology change.
  EXPECT_EQ(tally.topology_wrong, 0u) << first;
  EXPECT_EQ(tally.partition_wrong, 0u) << first;
}

// The paper's baselines through the same oracle: their single-cell meshes are valid
// surfaces, but wrong wherever an ambiguous face or the interior decides otherwise. The
// counts are printed for the record (docs/algorithms.md quotes them).
TEST(Exhaustive, BaselinesAreValidButWrongOnAmbiguousCells) {
  for (Method method : {Method::mc, Method::greedy}) {
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Tally tally;
    std::map<unsigned, int> failures;
    for (unsigned c = 0; c < 256; ++c)
      for (long r = 0; r < sanitized_share(1000, 4); ++r) {
        std::array<double, 8> v;
        for (int n = 0; n < 8; ++n) {
          const double x = u(rng);
          const double scale = (r % 4 == 0 && (n & 1)) ? 0.05 : 1.0;
          v[static_cast<std::size_t>(n)] = ((c >> n) & 1u) ? scale * (1.0 - x) + 1e-9 : -scale * (x + 1e-9);
        }
        check_cell(v, 0.0, tally, failures, nullptr, method);
      }
    std::cout << fmt::format("{}: {} cells, topology wrong {}, partition wrong {}, colourings affected {}\n",
                             method_name(method), tally.cells, tally.topology_wrong, tally.partition_wrong, failures.size());
    EXPECT_EQ(tally.mesh_invalid, 0u);
    EXPECT_GT(tally.topology_wrong, 0u);
  }
}

}  // namespace
}  // namespace saddle

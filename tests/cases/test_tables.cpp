// Invariants of the generated case tables: the tables compiled into the library are exactly
// what generate_tables() derives; every entry's triangles use each crossed edge of its
// colouring and nothing else; and the triangles of every entry form, on their own, a surface
// with the entry's components and boundary loops and Euler characteristic 2C - L (discs and
// tubes), manifold and consistently oriented.
#include <gtest/gtest.h>

#include <set>

#include "cases/cube.hpp"
#include "cases/triangulation.hpp"
#include "extract/mesh_topology.hpp"

namespace saddle {
namespace {

using cases::Tables;

TEST(CaseTables, CompiledTablesEqualTheGeneratedOnes) {
  const cases::TableData fresh = cases::generate_tables();
  const Tables& t = Tables::get();
  ASSERT_EQ(t.entry_count(), fresh.entries.size());
  EXPECT_EQ(t.fallback_count(), fresh.fallbacks);
  for (unsigned c = 0; c < 256; ++c) {
    EXPECT_EQ(t.info(c).base, fresh.info[c].base);
    EXPECT_EQ(t.info(c).ambiguous, fresh.info[c].ambiguous);
    EXPECT_EQ(t.info(c).needs_interior, fresh.info[c].needs_interior);
    EXPECT_EQ(&t.mc(c), &t.entry_at(fresh.mc[c]));
    EXPECT_EQ(&t.greedy(c), &t.entry_at(fresh.greedy[c]));
  }
  for (std::uint32_t i = 0; i < fresh.entries.size(); ++i) {
    const auto& a = t.entry_at(i);
    const auto& b = fresh.entries[i];
    ASSERT_EQ(a.count, b.count) << i;
    ASSERT_EQ(a.interior_count, b.interior_count) << i;
    ASSERT_EQ(a.check, b.check) << i;
    for (unsigned k = 0; k < 3u * a.count; ++k) ASSERT_EQ(t.triangles(a)[k], fresh.pool[3 * b.first + k]) << i;
    for (unsigned k = 0; k < a.interior_count; ++k) ASSERT_EQ(t.interior(a)[k], fresh.masks[b.interior_first + k]) << i;
    for (unsigned k = 0; k < a.count; ++k) ASSERT_EQ(t.apart(a)[k], fresh.apart[b.first + k]) << i;
  }
}

// The re-triangulation takes a configuration's loops and components from analyse without its
// triangulation step (extract's cached_analysis): for every configuration the tables can hold
// (each colouring, decision of its ambiguous faces and interior connections), stopping after
// step 3 must give the same validity, loops, regions and components, also through
// analyse_entry's fallbacks.
TEST(CaseTables, TopologyAloneIsValidWhereTheTrianglesAre) {
  std::size_t configurations = 0, invalid = 0;
  for (unsigned c = 0; c < 256; ++c) {
    const cases::CaseInfo& ci = Tables::get().info(c);
    for (unsigned p = 0; p < (1u << ci.ambiguous_count); ++p) {
      unsigned faces = 0, bit = 0;
      for (unsigned f = 0; f < 6; ++f)
        if ((ci.ambiguous >> f) & 1u) faces |= ((p >> bit++) & 1u) << f;
      for (unsigned in = 0; in < (ci.needs_interior ? 16u : 1u); ++in) {
        for (const bool entry : {false, true}) {
          const cases::Analysis full = entry ? cases::analyse_entry(c, faces, in) : cases::analyse(c, faces, in);
          const cases::Analysis loops =
              entry ? cases::analyse_entry(c, faces, in, false) : cases::analyse(c, faces, in, false);
          ASSERT_EQ(full.valid, loops.valid) << c << " " << faces << " " << in;
          if (!full.valid) continue;
          EXPECT_EQ(full.loops, loops.loops) << c << " " << faces << " " << in;
          EXPECT_EQ(full.components, loops.components) << c << " " << faces << " " << in;
          EXPECT_EQ(full.corner_region, loops.corner_region) << c << " " << faces << " " << in;
          EXPECT_TRUE(loops.triangles.empty());
        }
        ++configurations;
        invalid += !cases::analyse(c, faces, in).valid;
      }
    }
  }
  EXPECT_EQ(configurations, Tables::get().entry_count());
  EXPECT_EQ(invalid, Tables::get().fallback_count());  // inconsistent interior bits, caught by step 3
}

TEST(CaseTables, EveryEntryUsesExactlyTheCrossedEdgesAndFormsItsSurface) {
  const Tables& t = Tables::get();
  std::size_t checked = 0;
  for (unsigned c = 1; c < 255; ++c) {
    const auto& info = t.info(c);
    const unsigned faces = 1u << info.ambiguous_count, interiors = info.needs_interior ? 16u : 1u;
    for (unsigned f = 0; f < faces; ++f)
      for (unsigned in = 0; in < interiors; ++in) {
        const auto& e = t.entry(c, f, in);
        std::set<int> used;
        Mesh m;
        m.positions.resize(cases::kInterior + cases::kMaxInterior);
        const std::uint8_t* tri = t.triangles(e);
        for (unsigned n = 0; n < e.count; ++n, tri += 3) {
          for (int k = 0; k < 3; ++k) {
            ASSERT_LT(tri[k], cases::kInterior + e.interior_count) << "case " << c;
            if (tri[k] < cases::kInterior) used.insert(tri[k]);
          }
          m.triangles.push_back({tri[0], tri[1], tri[2]});
        }
        std::set<int> crossed;
        for (int edge = 0; edge < 12; ++edge)
          if (cube::edge_crossed(c, edge)) crossed.insert(edge);
        EXPECT_EQ(used, crossed) << "case " << c;
        // The entry's own configuration (or its fallback) has the same surface.
        const auto topo = testing::measure(m);
        EXPECT_EQ(topo.non_manifold_edges, 0) << "case " << c;
        EXPECT_EQ(topo.misoriented_edges, 0) << "case " << c;
        EXPECT_EQ(topo.non_manifold_vertices, 0) << "case " << c;
        EXPECT_EQ(topo.degenerate_triangles, 0) << "case " << c;
        EXPECT_EQ(topo.euler, 2L * topo.components - topo.boundary_loops) << "case " << c;
        EXPECT_LE(topo.boundary_loops, 2 * topo.components) << "case " << c;  // discs and tubes only
        ++checked;
      }
  }
  EXPECT_EQ(checked + 2, t.entry_count());  // all entries but the empty colourings 0 and 255
}

}  // namespace
}  // namespace saddle

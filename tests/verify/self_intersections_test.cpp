// verify's self_intersections check: hand-made pairs of triangles for every way two triangles can
// meet (a common vertex, a common edge, coplanar or not), a mesh whose crossing triangles belong
// to two closed surfaces, the committed mesh of the cell of issue 9 (today's extractor makes 4
// crossing pairs there), and meshes that must have none.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

const std::filesystem::path kDir = std::filesystem::path(SADDLE_TEST_DATA) / "verify" / "self_intersections";

const VerifyCheck& self_check(const VerifyReport& r) {
  const VerifyCheck* c = r.find("self_intersections");
  if (c == nullptr) throw std::runtime_error("no self_intersections check in the report");
  return *c;
}

// A volume the hand-made meshes are checked against: only self_intersections matters for them.
Volume blank_volume() {
  return make_volume({4, 4, 4}, [](std::int64_t, std::int64_t, std::int64_t) { return 0.0; });
}

using P = std::array<float, 3>;

// Intersecting pairs of the mesh made of triangles (p0 p1 p2) and (q0 q1 q2), where equal points
// are one vertex; every rotation of either triangle's corners, both orientations and both orders
// of the two triangles must give the same answer.
std::uint64_t pairs_of_two(const std::array<P, 3>& p, const std::array<P, 3>& q) {
  std::uint64_t answer = ~std::uint64_t{0};
  for (int order = 0; order < 2; ++order)
    for (int rot_a = 0; rot_a < 3; ++rot_a)
      for (int rot_b = 0; rot_b < 3; ++rot_b)
        for (int flip = 0; flip < 4; ++flip) {
          Mesh m;
          auto vertex = [&](const P& x) {
            for (std::size_t i = 0; i < m.positions.size(); ++i)
              if (m.positions[i][0] == x[0] && m.positions[i][1] == x[1] && m.positions[i][2] == x[2])
                return static_cast<std::uint32_t>(i);
            m.positions.push_back({x[0], x[1], x[2]});
            return static_cast<std::uint32_t>(m.positions.size() - 1);
          };
          auto add = [&](const std::array<P, 3>& t, int rot, bool reversed) {
            Triangle tri{vertex(t[static_cast<std::size_t>(rot % 3)]), vertex(t[static_cast<std::size_t>((rot + 1) % 3)]),
                         vertex(t[static_cast<std::size_t>((rot + 2) % 3)])};
            if (reversed) std::swap(tri[1], tri[2]);
            m.triangles.push_back(tri);
          };
          if (order == 0) {
            add(p, rot_a, flip & 1);
            add(q, rot_b, flip & 2);
          } else {
            add(q, rot_b, flip & 2);
            add(p, rot_a, flip & 1);
          }
          const std::uint64_t n = self_check(verify_mesh(blank_volume(), 0.5, m)).failed;
          if (answer == ~std::uint64_t{0}) answer = n;
          EXPECT_EQ(n, answer) << "order " << order << " rotations " << rot_a << " " << rot_b << " flip " << flip;
        }
  return answer;
}

TEST(SelfIntersections, CommonEdgeMeetsOnlyAlongItUnlessTheTrianglesFoldOntoEachOther) {
  const P o{1, 1, 1}, x{2, 1, 1}, y{1, 2, 1};
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, x, P{1.5f, 0, 1}}), 0u) << "coplanar, opposite sides";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, x, P{1.5f, 1, 2}}), 0u) << "not coplanar";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, x, P{1.5f, 0.5f, 1.5f}}), 0u) << "not coplanar, acute dihedral";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, x, P{1.25f, 1.25f, 1}}), 1u) << "coplanar, folded inside";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, x, P{3, 3, 1}}), 1u) << "coplanar, folded, apex beyond";
}

TEST(SelfIntersections, CommonVertexMeetsOnlyThereUnlessTheTrianglesCross) {
  const P o{2, 2, 2}, x{3, 2, 2}, y{2, 3, 2};
  // Not coplanar.
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{1.5f, 1.5f, 3}, P{1.5f, 1.5f, 1}}), 0u) << "apart";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2.25f, 2.25f, 3}, P{2.25f, 2.25f, 1}}), 1u) << "crossing";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2.25f, 2.25f, 3}, P{2.25f, 2.25f, 2}}), 1u) << "vertex on the other's face";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2.5f, 2, 2}, P{2.5f, 2, 3}}), 1u) << "edge along the other's edge";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{3, 2, 3}, P{2, 3, 3}}), 0u) << "only the vertex, above";
  // Coplanar: the angular sectors at the common vertex.
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{1, 2, 2}, P{1, 1, 2}}), 0u) << "sectors apart";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{1, 2, 2}, P{2, 1, 2}}), 0u) << "sectors apart, touching nothing";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{3, 2.5f, 2}, P{1.5f, 3, 2}}), 1u) << "sectors overlap";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2.25f, 2.25f, 2}, P{2.5f, 2.25f, 2}}), 1u) << "one inside the other";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2.5f, 2, 2}, P{2.5f, 1, 2}}), 1u)
      << "an edge along part of the other's edge (a T-junction)";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{4, 2, 2}, P{3, 1, 2}}), 1u) << "an edge along and beyond the other's edge";
  EXPECT_EQ(pairs_of_two({o, x, y}, {o, P{2, 1, 2}, P{3, 1, 2}}), 0u) << "coplanar, sharing only the corner";
}

TEST(SelfIntersections, DisjointVertexSetsUseTheFullTestCoplanarOrNot) {
  const P a{1, 1, 1}, b{3, 1, 1}, c{1, 3, 1};
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{1.5f, 1.5f, 1}, P{3, 3, 1}, P{1.5f, 3, 1}}), 1u) << "coplanar overlap";
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{1.25f, 1.25f, 1}, P{1.5f, 1.25f, 1}, P{1.25f, 1.5f, 1}}), 1u)
      << "coplanar, one inside the other";
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{3, 3, 1}, P{3.5f, 3, 1}, P{3, 3.5f, 1}}), 0u) << "coplanar, apart";
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{2, 2, 1}, P{3, 3, 1}, P{2, 3, 1}}), 1u)
      << "coplanar, a vertex on the other's edge";
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{1.5f, 1.5f, 0}, P{1.5f, 1.5f, 2}, P{2, 1.5f, 1}}), 1u) << "piercing";
  EXPECT_EQ(pairs_of_two({a, b, c}, {P{1.5f, 1.5f, 1.5f}, P{2.5f, 1.5f, 1.5f}, P{1.5f, 2.5f, 1.5f}}), 0u)
      << "parallel planes";
}

TEST(SelfIntersections, FindsTheThreeFacesOfOneTetrahedronThroughAFaceOfAnother) {
  // Tetrahedron A = {x, y, z >= 1, x + y + z <= 6}; B's apex pokes up through A's bottom face
  // z = 1, into A's interior: B's three side faces cross that face, nothing else meets.
  Mesh m;
  m.positions = {{1, 1, 1}, {3, 1, 1}, {1, 3, 1}, {1, 1, 3},
                 {1.5f, 1.5f, 1.2f}, {1.2f, 1.2f, 0.2f}, {2.2f, 1.2f, 0.2f}, {1.2f, 2.2f, 0.2f}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3},   // A, outward
                 {5, 6, 7}, {4, 6, 5}, {4, 7, 6}, {4, 5, 7}};  // B
  const VerifyReport r = verify_mesh(blank_volume(), 0.5, m);
  const VerifyCheck& c = self_check(r);
  EXPECT_FALSE(c.passed);
  EXPECT_EQ(c.failed, 3u);
  ASSERT_EQ(r.intersecting_pair_count, 3u);
  ASSERT_EQ(r.intersecting_pairs.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.intersecting_pairs[i].triangles, (std::array<std::uint64_t, 2>{0, 5 + i}));
    EXPECT_EQ(r.intersecting_pairs[i].vertices[0], (std::array<std::uint32_t, 3>{0, 2, 1}));
  }
  EXPECT_NE(c.summary.find("3 intersecting triangle pairs"), std::string::npos) << c.summary;
  EXPECT_NE(c.summary.find("(overlapping boxes on a uniform grid)"), std::string::npos) << c.summary;
  EXPECT_NE(c.summary.find("first: triangles 0 and 5 (vertices 0 2 1 / 4 6 5) in no single cell"), std::string::npos)
      << c.summary;
  EXPECT_FALSE(r.passed());
}

// Two cells sharing the face x = 1: each has one triangle from an interior vertex to a chord of
// that face, and the two chords cross in the middle of the face. Every vertex is on a grid edge
// or inside its cell, so the candidates are found per cell; the crossing is across the face.
TEST(SelfIntersections, FindsChordsThatCrossOnACommonCellFace) {
  const Volume v = make_volume({3, 2, 2}, [](std::int64_t, std::int64_t, std::int64_t) { return 0.0; });
  Mesh m;
  m.positions = {{1, 0, 0.5f}, {1, 1, 0.5f}, {0.5f, 0.5f, 0.5f},   // cell (0,0,0): chord along y
                 {1, 0.5f, 0}, {1, 0.5f, 1}, {1.5f, 0.5f, 0.5f}};  // cell (1,0,0): chord along z
  m.triangles = {{0, 1, 2}, {3, 4, 5}};
  const VerifyReport r = verify_mesh(v, 0.5, m);
  const VerifyCheck& c = self_check(r);
  EXPECT_EQ(c.failed, 1u);
  EXPECT_NE(c.summary.find("(within a cell and across a cell face)"), std::string::npos) << c.summary;
  EXPECT_NE(c.summary.find("in cell (0,0,0) and cell (1,0,0)"), std::string::npos) << c.summary;
  // Chords that share an end and do not cross meet only there.
  m.positions[4] = {1, 0, 0.5f};  // = vertex 0: chord (1,0.5,0)-(1,0,0.5) in cell (1,0,0)
  m.triangles = {{0, 1, 2}, {3, 0, 5}};
  EXPECT_EQ(self_check(verify_mesh(v, 0.5, m)).failed, 0u) << verify_mesh(v, 0.5, m).text();
}

// The cell of issue 9 (corner c = x + 2y + 4z, t = 0.5) and the mesh saddle made of it at the
// commit named in tests/data/verify/self_intersections/README.md.
Volume issue9_volume() {
  VolumeLayout layout;
  layout.dims = Index3{2, 2, 2};
  layout.type = ScalarType::f64;
  layout.endian = Endian::little;
  return read_volume(kDir / "issue9_cell.f64", layout);
}

TEST(SelfIntersections, ReportsTheFourCrossingPairsOfTheIssue9CellMesh) {
  const Volume v = issue9_volume();
  const Mesh m = read_mesh(kDir / "issue9_cell.saddle.ply");
  ASSERT_EQ(m.triangle_count(), 14u);
  ASSERT_EQ(m.vertex_count(), 11u);
  const VerifyReport r = verify_mesh(v, 0.5, m);
  const VerifyCheck& c = self_check(r);
  EXPECT_EQ(c.failed, 4u);
  EXPECT_EQ(r.intersecting_pair_count, 4u);
  // Everything else about this mesh is right: only an embedding test sees the defect.
  for (const VerifyCheck& other : r.checks)
    if (other.name != "self_intersections") {
      EXPECT_TRUE(other.passed) << other.name << ": " << other.summary;
    }
  EXPECT_EQ(c.summary,
            "4 intersecting triangle pairs in 1 cells; 71 candidate pairs tested exactly (within a cell and "
            "across a cell face); first: triangles 0 and 2 (vertices 7 3 8 / 5 7 9) in cell (0,0,0)");
  ASSERT_EQ(r.offending_cells.size(), 1u);
  EXPECT_EQ(r.offending_cells[0].check, "self_intersections");
  EXPECT_EQ(r.offending_cells[0].problem, "4 intersecting triangle pairs, first triangles 0 and 2");
  EXPECT_EQ(r.offending_cells[0].case_index, 106);

  const nlohmann::json j = nlohmann::json::parse(r.json());
  EXPECT_FALSE(j["passed"].get<bool>());
  EXPECT_EQ(j["intersecting_pair_count"], 4);
  ASSERT_EQ(j["intersecting_pairs"].size(), 4u);
  EXPECT_EQ(j["intersecting_pairs"][0]["triangles"], nlohmann::json::array({0, 2}));
  EXPECT_EQ(j["intersecting_pairs"][0]["vertices"], nlohmann::json::parse("[[7,3,8],[5,7,9]]"));
  EXPECT_EQ(j["intersecting_pairs"][0]["cells"], nlohmann::json::parse("[[0,0,0],[0,0,0]]"));
}

// Appending a triangle far outside the volume makes the check use its uniform grid over the whole
// mesh instead of the per-cell candidates; both must find the same pairs.
VerifyReport with_uniform_grid(const Volume& v, double iso, Mesh m, const VerifyOptions& options) {
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back({-50, -50, -50});
  m.positions.push_back({-40, -50, -50});
  m.positions.push_back({-50, -40, -50});
  m.triangles.push_back({base, base + 1, base + 2});
  return verify_mesh(v, iso, m, options);
}

TEST(SelfIntersections, PerCellCandidatesAndTheUniformGridAgree) {
  VerifyOptions options;
  options.max_listed_cells = 1u << 20;
  options.check_geometry = false;
  {
    const Volume v = issue9_volume();
    const Mesh m = read_mesh(kDir / "issue9_cell.saddle.ply");
    const VerifyReport grid = with_uniform_grid(v, 0.5, m, options);
    EXPECT_NE(self_check(grid).summary.find("uniform grid"), std::string::npos);
    EXPECT_EQ(grid.intersecting_pair_count, 4u);
  }
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Volume noise = make_volume({12, 12, 12}, [&](std::int64_t, std::int64_t, std::int64_t) { return u(rng); });
  const Mesh m = extract(noise, 0.5);
  const VerifyReport cell = verify_mesh(noise, 0.5, m, options);
  const VerifyReport grid = with_uniform_grid(noise, 0.5, m, options);
  EXPECT_NE(self_check(cell).summary.find("within a cell"), std::string::npos);
  EXPECT_NE(self_check(grid).summary.find("uniform grid"), std::string::npos);
  EXPECT_EQ(cell.intersecting_pair_count, grid.intersecting_pair_count);
  ASSERT_EQ(cell.intersecting_pairs.size(), grid.intersecting_pairs.size());
  for (std::size_t i = 0; i < cell.intersecting_pairs.size(); ++i)
    EXPECT_EQ(cell.intersecting_pairs[i].triangles, grid.intersecting_pairs[i].triangles);
  // The same report for any thread count.
  VerifyOptions one = options, four = options;
  one.threads = 1;
  four.threads = 4;
  EXPECT_EQ(self_check(verify_mesh(noise, 0.5, m, one)).summary, self_check(verify_mesh(noise, 0.5, m, four)).summary);
}

TEST(SelfIntersections, AnExtractedSphereHasNone) {
  const Volume v = make_volume({24, 24, 24}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
    const double x = static_cast<double>(i) - 11.3, y = static_cast<double>(j) - 11.6, z = static_cast<double>(k) - 11.9;
    return std::sqrt(x * x + y * y + z * z);
  });
  const Mesh m = extract(v, 8.5);
  ASSERT_GT(m.triangle_count(), 1000u);
  const VerifyReport r = verify_mesh(v, 8.5, m);
  EXPECT_TRUE(r.passed()) << r.text();
  const VerifyCheck& c = self_check(r);
  EXPECT_EQ(c.failed, 0u);
  EXPECT_GT(c.tested, 0u);
  EXPECT_NE(c.summary.find("0 intersecting triangle pairs in 0 cells"), std::string::npos) << c.summary;
  EXPECT_EQ(r.intersecting_pair_count, 0u);
  EXPECT_TRUE(r.intersecting_pairs.empty());
}

// In world coordinates the per-cell candidates serve whenever the mapping back to indices is
// exact (here: power-of-two spacings, an origin on a coarse binary grid); otherwise the uniform
// grid does. Either way the extracted sphere has no intersecting pair.
TEST(SelfIntersections, WorldCoordinatesUseTheCellsWhenTheMappingIsExact) {
  for (const bool exact : {true, false}) {
    Volume v = make_volume({16, 16, 16}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
      const double x = static_cast<double>(i) - 7.3, y = static_cast<double>(j) - 7.6, z = static_cast<double>(k) - 7.9;
      return std::sqrt(x * x + y * y + z * z);
    });
    v.set_spacing(exact ? Vec3d{2.0, 0.5, 4.0} : Vec3d{0.3, 0.7, 1.1});
    v.set_origin(exact ? Vec3d{-8.0, 16.0, 0.25} : Vec3d{0.1, -0.2, 0.3});
    const VerifyReport r = verify_mesh(v, 5.5, extract(v, 5.5));
    const VerifyCheck& c = self_check(r);
    EXPECT_EQ(c.failed, 0u) << c.summary;
    EXPECT_NE(c.summary.find(exact ? "(within a cell and across a cell face)" : "(overlapping boxes on a uniform grid)"),
              std::string::npos)
        << c.summary;
  }
}

TEST(SelfIntersections, CanBeSkipped) {
  VerifyOptions options;
  options.check_self_intersections = false;
  const VerifyReport r = verify_mesh(issue9_volume(), 0.5, read_mesh(kDir / "issue9_cell.saddle.ply"), options);
  EXPECT_EQ(r.find("self_intersections"), nullptr);
  EXPECT_TRUE(r.passed()) << r.text();
}

class SelfIntersectionsCli : public CliTest {};

TEST_F(SelfIntersectionsCli, VerifyFailsOnTheIssue9CellMeshUnlessTheCheckIsSkipped) {
  const std::vector<std::string> base{"verify", (kDir / "issue9_cell.f64").string(), (kDir / "issue9_cell.saddle.ply").string(),
                                      "--dims", "2", "2", "2", "--type", "float64", "--iso", "0.5"};
  const CliResult failing = run(base);
  EXPECT_EQ(failing.status, 1) << failing.err;
  EXPECT_NE(failing.out.find("FAIL self_intersections   4 intersecting triangle pairs in 1 cells"), std::string::npos)
      << failing.out;
  EXPECT_NE(failing.out.find("verdict: FAIL (1 of 14 checks failed: self_intersections)"), std::string::npos)
      << failing.out;
  std::vector<std::string> skipped = base;
  skipped.push_back("--skip-self-intersections");
  const CliResult passing = run(skipped);
  EXPECT_EQ(passing.status, 0) << passing.out << passing.err;
  EXPECT_EQ(passing.out.find("self_intersections"), std::string::npos) << passing.out;
}

}  // namespace
}  // namespace saddle::test

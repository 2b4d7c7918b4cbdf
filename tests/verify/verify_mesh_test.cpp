// verify_mesh on hand-made meshes: correct ones pass, and each kind of breakage is caught by the
// check meant to catch it.
#include <algorithm>
#include <cstdio>
#include <random>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "saddle/error.hpp"
#include "saddle/verify.hpp"
#include "verify/test_mesher.hpp"

namespace saddle::test {
namespace {

// Cells from tests/data/cases/cells.txt (gaspar test cells, corner order n = x + 2y + 4z, iso 0).
constexpr std::array<double, 8> kCase411{-0.995557963848114, -0.8890990614891052, -0.3234198987483978,
                                         0.21714627742767334, 0.80345219373703, -0.9603051543235779,
                                         -0.7308149933815002, -0.8049104809761047};
constexpr std::array<double, 8> kCase412{0.2417159527540207, 0.06375282257795334, -0.9110357761383057,
                                         0.2808224856853485, 0.18783502280712128, -0.6208123564720154,
                                         0.6072545647621155, 0.1335485577583313};
constexpr std::array<double, 8> kCase32{0.2334783673286438, 0.1304589807987213, 0.27774786949157715,
                                        -0.13188882172107697, 0.5567839741706848, 0.8361064791679382,
                                        -0.8398696184158325, 0.146814227104187};

std::set<std::string> failed_checks(const VerifyReport& r) {
  std::set<std::string> names;
  for (const VerifyCheck& c : r.checks)
    if (!c.passed) names.insert(c.name);
  return names;
}
std::string failures(const VerifyReport& r) { return r.text(); }

// One black sample in the middle of a 3^3 grid: an octahedron, one triangle in each of 8 cells.
Volume octahedron_volume() {
  return make_volume({3, 3, 3}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
    return i == 1 && j == 1 && k == 1 ? 1.0 : -0.5;
  });
}

// A tunnel cell (MC33 4.1.2, negated so that its two black corners 2 and 5 make the tube) at
// cell (1,1,1) of a white 4^3 grid.
std::array<double, 8> negated(const std::array<double, 8>& v) {
  std::array<double, 8> w{};
  for (std::size_t n = 0; n < 8; ++n) w[n] = -v[n];
  return w;
}

bool listed(const VerifyReport& r, const Cell& c, const std::string& check) {
  for (const OffendingCell& o : r.offending_cells)
    if (o.cell == Index3{c[0], c[1], c[2]} && o.check == check) return true;
  return false;
}

TEST(Verify, CorrectOctahedronPasses) {
  const Volume v = octahedron_volume();
  const Mesh m = mesh_by_rule(v, 0.0);
  ASSERT_EQ(m.vertex_count(), 6u);
  ASSERT_EQ(m.triangle_count(), 8u);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  EXPECT_TRUE(r.passed()) << failures(r);
  EXPECT_EQ(r.crossed_cells, 8u);
  EXPECT_EQ(r.crossed_edges, 6u);
  EXPECT_EQ(r.offending_cell_count, 0u);
  ASSERT_NE(r.find("normals"), nullptr);
  EXPECT_NE(r.find("normals")->summary.find("100.00% of the triangle area has normals toward decreasing"),
            std::string::npos)
      << r.find("normals")->summary;
}

TEST(Verify, ChecksAreReportedInTheDocumentedOrder) {
  const Volume v = octahedron_volume();
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0));
  std::vector<std::string> names;
  for (const VerifyCheck& c : r.checks) names.push_back(c.name);
  EXPECT_EQ(names, (std::vector<std::string>{"welded", "degenerate_triangles", "duplicate_triangles",
                                             "manifold_edges", "manifold_vertices", "holes", "orientation",
                                             "normals", "triangles_per_cell", "crossings", "partition",
                                             "topology", "geometry", "self_intersections"}));
  VerifyOptions no_geometry;
  no_geometry.check_geometry = false;
  EXPECT_EQ(verify_mesh(v, 0.0, mesh_by_rule(v, 0.0), no_geometry).find("geometry"), nullptr);
}

TEST(Verify, CatchesAHole) {
  const Volume v = octahedron_volume();
  Mesh m = mesh_by_rule(v, 0.0);
  m.triangles.erase(m.triangles.begin() + 3);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  const auto failed = failed_checks(r);
  EXPECT_TRUE(failed.count("holes")) << failures(r);
  EXPECT_TRUE(failed.count("topology")) << failures(r);
  EXPECT_TRUE(failed.count("partition")) << failures(r);
  EXPECT_EQ(r.find("holes")->failed, 3u);
  EXPECT_EQ(r.find("topology")->failed, 1u) << "exactly the cell that lost its triangle";
  EXPECT_FALSE(failed.count("crossings")) << failures(r);
}

TEST(Verify, CatchesAFlippedTriangle) {
  const Volume v = octahedron_volume();
  Mesh m = mesh_by_rule(v, 0.0);
  std::swap(m.triangles[5][0], m.triangles[5][1]);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  const auto failed = failed_checks(r);
  EXPECT_TRUE(failed.count("orientation")) << failures(r);
  EXPECT_EQ(r.find("orientation")->failed, 3u);
  // One of eight triangles points the wrong way: the normals check may notice too, nothing else.
  EXPECT_TRUE(failed.size() == 1 || (failed.size() == 2 && failed.count("normals"))) << failures(r);
}

TEST(Verify, CatchesAnInvertedMeshAsNormalsUnlessAsked) {
  const Volume v = octahedron_volume();
  Mesh m = mesh_by_rule(v, 0.0);
  for (Triangle& t : m.triangles) std::swap(t[0], t[1]);
  EXPECT_EQ(failed_checks(verify_mesh(v, 0.0, m)), (std::set<std::string>{"normals"}));
  VerifyOptions flipped;
  flipped.normals = NormalDirection::toward_increasing;
  EXPECT_TRUE(verify_mesh(v, 0.0, m, flipped).passed());
  VerifyOptions either;
  either.normals = NormalDirection::either;
  EXPECT_TRUE(verify_mesh(v, 0.0, m, either).passed());
}

TEST(Verify, CatchesATriangleSoupButStillChecksTopologyAfterWelding) {
  const Volume v = octahedron_volume();
  const Mesh welded = mesh_by_rule(v, 0.0);
  Mesh soup;
  for (const Triangle& t : welded.triangles) {
    const auto base = static_cast<std::uint32_t>(soup.positions.size());
    for (std::uint32_t i : t) soup.positions.push_back(welded.positions[i]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  const VerifyReport r = verify_mesh(v, 0.0, soup);
  EXPECT_EQ(failed_checks(r), (std::set<std::string>{"welded"})) << failures(r);
  EXPECT_EQ(r.find("welded")->failed, 24u - 6u);
  EXPECT_EQ(r.welded_vertices, 6u);
}

TEST(Verify, CatchesDuplicateFaces) {
  const Volume v = octahedron_volume();
  Mesh m = mesh_by_rule(v, 0.0);
  m.triangles.push_back(m.triangles[2]);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  const auto failed = failed_checks(r);
  EXPECT_TRUE(failed.count("duplicate_triangles")) << failures(r);
  EXPECT_EQ(r.find("duplicate_triangles")->failed, 1u);
  EXPECT_TRUE(failed.count("manifold_edges")) << failures(r);
  EXPECT_TRUE(failed.count("topology")) << failures(r);
}

TEST(Verify, CatchesAVertexMovedOffItsEdge) {
  const Volume v = octahedron_volume();
  // Off the edge but on a cell face; then off every face, into a cell.
  for (const std::array<float, 2>& shift : {std::array<float, 2>{0.2f, 0.0f}, std::array<float, 2>{0.2f, 0.15f}}) {
    Mesh m = mesh_by_rule(v, 0.0);
    // Vertex 0 lies on an edge along some axis; move it across the two other axes.
    int along = 0;
    for (int a = 0; a < 3; ++a)
      if (m.positions[0][static_cast<std::size_t>(a)] != std::round(m.positions[0][static_cast<std::size_t>(a)])) along = a;
    m.positions[0][static_cast<std::size_t>((along + 1) % 3)] += shift[0];
    m.positions[0][static_cast<std::size_t>((along + 2) % 3)] += shift[1];
    const VerifyReport r = verify_mesh(v, 0.0, m);
    EXPECT_TRUE(failed_checks(r).count("crossings")) << failures(r);
    EXPECT_FALSE(r.passed());
  }
}

TEST(Verify, CatchesAMissingTunnel) {
  const Volume v = embed_cell({4, 4, 4}, {1, 1, 1}, negated(kCase412), -1.0);
  ASSERT_EQ(analyze_cell(negated(kCase412), 0.0).loops, 2);
  ASSERT_EQ(analyze_cell(negated(kCase412), 0.0).components, 1);
  MesherOptions tube;
  tube.tube_cells = {{1, 1, 1}};
  const VerifyReport good = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0, tube));
  EXPECT_TRUE(good.passed()) << failures(good);

  // The same cell meshed as 4.1.1: two separate caps instead of the tube.
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0));
  EXPECT_EQ(failed_checks(r), (std::set<std::string>{"topology", "partition"})) << failures(r);
  EXPECT_EQ(r.find("topology")->failed, 1u);
  EXPECT_TRUE(listed(r, {1, 1, 1}, "topology")) << failures(r);
  EXPECT_TRUE(listed(r, {1, 1, 1}, "partition")) << failures(r);
  const OffendingCell& o = r.offending_cells.front();
  EXPECT_EQ(o.case_index, (1 << 2) | (1 << 5));
  EXPECT_EQ(o.values, negated(kCase412));
  EXPECT_NE(o.problem.find("mesh C=2 L=2 chi=2, true C=1 L=2 chi=0"), std::string::npos) << o.problem;
  // Criterion (b) globally: the two black samples are one region of {F >= t}, the mesh cuts it.
  EXPECT_NE(r.find("partition")->summary.find("splits"), std::string::npos) << r.find("partition")->summary;
}

TEST(Verify, CatchesASpuriousTunnel) {
  const Volume v = embed_cell({4, 4, 4}, {1, 1, 1}, kCase411, -1.0);
  ASSERT_EQ(analyze_cell(kCase411, 0.0).components, 2);
  EXPECT_TRUE(verify_mesh(v, 0.0, mesh_by_rule(v, 0.0)).passed());
  MesherOptions tube;
  tube.tube_cells = {{1, 1, 1}};
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0, tube));
  const auto failed = failed_checks(r);
  EXPECT_TRUE(failed.count("topology") && failed.count("partition")) << failures(r);
  EXPECT_FALSE(failed.count("holes") || failed.count("manifold_edges") || failed.count("crossings")) << failures(r);
  EXPECT_EQ(r.find("topology")->failed, 1u);
  EXPECT_TRUE(listed(r, {1, 1, 1}, "topology")) << failures(r);
  EXPECT_NE(r.offending_cells.front().problem.find("mesh C=1 L=2 chi=0, true C=2 L=2 chi=2"), std::string::npos)
      << r.offending_cells.front().problem;
}

TEST(Verify, CatchesA32FaceMeshedAs31) {
  // MC33 3.2: the two white corners 3 and 6 are joined across the face y = 1 of cell (1,1,1);
  // padded with black so that only they are white. Flip that face's decision in both cells.
  const Volume v = embed_cell({4, 4, 4}, {1, 1, 1}, kCase32, 1.0);
  EXPECT_TRUE(verify_mesh(v, 0.0, mesh_by_rule(v, 0.0)).passed());
  MesherOptions wrong;
  wrong.flipped_faces = {{1, 2, 1, 1}};
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0, wrong));
  // Watertight and manifold still: only the topology and criterion (b) can see it.
  EXPECT_EQ(failed_checks(r), (std::set<std::string>{"topology", "partition"})) << failures(r);
  EXPECT_EQ(r.find("topology")->failed, 2u);
  EXPECT_TRUE(listed(r, {1, 1, 1}, "topology")) << failures(r);
  EXPECT_TRUE(listed(r, {1, 2, 1}, "topology")) << failures(r);
}

TEST(Verify, AcceptsInteriorVertices) {
  const Volume v = embed_cell({4, 4, 4}, {1, 1, 1}, kCase32, 1.0);
  MesherOptions centroid;
  centroid.centroid_cells = {{1, 1, 1}, {1, 2, 1}, {0, 1, 1}};
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0, centroid));
  EXPECT_TRUE(r.passed()) << failures(r);
  EXPECT_NE(r.find("crossings")->summary.find("interior vertices"), std::string::npos);
}

// A black sample barely above the threshold, far from the origin: its six crossings lie within
// about one float32 unit in the last place of the grid point, and each must still be matched to
// its own edge (found with VTK's meshes of 128^3 noise).
TEST(Verify, VerticesHuggingAGridPointMatchTheirOwnEdges) {
  const Volume v = make_volume({104, 3, 3}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
    return i == 101 && j == 1 && k == 1 ? 1e-5 : -1.0;
  });
  const Mesh m = mesh_by_rule(v, 0.0);
  ASSERT_EQ(m.vertex_count(), 6u);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  EXPECT_TRUE(r.passed()) << r.text();
}

TEST(Verify, WrongThresholdFails) {
  const Volume v = octahedron_volume();
  const Mesh m = mesh_by_rule(v, 0.0);
  // Same colours: the mesh is still within one cell of {F = 0.5} and topologically right.
  EXPECT_TRUE(verify_mesh(v, 0.5, m).passed());
  // Every sample black: the mesh sits on uncrossed edges and separates nothing real.
  const VerifyReport r = verify_mesh(v, -0.6, m);
  EXPECT_FALSE(r.passed());
  EXPECT_TRUE(failed_checks(r).count("crossings")) << failures(r);
  EXPECT_TRUE(failed_checks(r).count("topology")) << failures(r);
}

TEST(Verify, GeometryCatchesAFarVertex) {
  // A 6^3 volume with one black sample near a corner, plus a detached triangle far from it.
  const Volume v = make_volume({6, 6, 6}, [](std::int64_t i, std::int64_t j, std::int64_t k) {
    return i == 1 && j == 1 && k == 1 ? 1.0 : -1.0;
  });
  Mesh m = mesh_by_rule(v, 0.0);
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back({4.2f, 4.3f, 4.4f});
  m.positions.push_back({4.6f, 4.3f, 4.4f});
  m.positions.push_back({4.2f, 4.7f, 4.4f});
  m.triangles.push_back({base, base + 1, base + 2});
  const VerifyReport r = verify_mesh(v, 0.0, m);
  EXPECT_TRUE(failed_checks(r).count("geometry")) << failures(r);
  EXPECT_EQ(r.find("geometry")->failed, 4u) << "three vertices and a centroid";
  VerifyOptions skip;
  skip.check_geometry = false;
  EXPECT_FALSE(failed_checks(verify_mesh(v, 0.0, m, skip)).count("geometry"));
}

TEST(Verify, WorldCoordinatesUseOriginAndSpacing) {
  Volume v = octahedron_volume();
  v.set_spacing({0.5, 2.0, 1.25});
  v.set_origin({10.0, -3.0, 5.0});
  const Mesh index_mesh = mesh_by_rule(octahedron_volume(), 0.0);
  Mesh world = index_mesh;
  for (Vec3f& p : world.positions) {
    p[0] = static_cast<float>(10.0 + 0.5 * p[0]);
    p[1] = static_cast<float>(-3.0 + 2.0 * p[1]);
    p[2] = static_cast<float>(5.0 + 1.25 * p[2]);
  }
  EXPECT_TRUE(verify_mesh(v, 0.0, world).passed()) << verify_mesh(v, 0.0, world).text();
  VerifyOptions index;
  index.index_coords = true;
  EXPECT_TRUE(verify_mesh(v, 0.0, index_mesh, index).passed());
  EXPECT_FALSE(verify_mesh(v, 0.0, index_mesh).passed()) << "index positions read as world coordinates";
}

// White noise meshed cell by cell with discs, and with tubes where analyze_cell finds one
// tunnel: passes; with discs only, exactly the tunnel cells are flagged.
TEST(Verify, NoiseMeshedByRulePassesAndTunnelCellsAreFlagged) {
  int volumes_with_tunnels = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> value(-1.0, 1.0);
    const Volume v = make_volume({7, 6, 5}, [&](std::int64_t, std::int64_t, std::int64_t) { return value(rng); });
    MesherOptions tubes;
    bool other_tunnels = false;
    for (std::int64_t k = 0; k < 4; ++k)
      for (std::int64_t j = 0; j < 5; ++j)
        for (std::int64_t i = 0; i < 6; ++i) {
          std::array<double, 8> c{};
          for (int n = 0; n < 8; ++n) c[static_cast<std::size_t>(n)] = v.value(i + (n & 1), j + ((n >> 1) & 1), k + ((n >> 2) & 1));
          const CellTopology t = analyze_cell(c, 0.0);
          if (t.components == 1 && t.loops == 2) tubes.tube_cells.insert({i, j, k});
          else if (t.loops != t.components) other_tunnels = true;
        }
    if (other_tunnels) continue;  // a 13.5.2 cell: the rule mesher cannot tell which loops make the tube
    VerifyOptions roomy;  // the rule mesher's tubes take up to 3(k + m) triangles
    roomy.max_triangles_per_cell = 32;
    const VerifyReport good = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0, tubes), roomy);
    EXPECT_TRUE(good.passed()) << "seed " << seed << "\n" << good.text();
    if (tubes.tube_cells.empty()) continue;
    ++volumes_with_tunnels;
    const VerifyReport discs = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0));
    EXPECT_EQ(discs.find("topology")->failed, tubes.tube_cells.size()) << "seed " << seed;
    for (const OffendingCell& o : discs.offending_cells)
      EXPECT_TRUE(tubes.tube_cells.count({o.cell[0], o.cell[1], o.cell[2]})) << o.problem;
  }
  EXPECT_GE(volumes_with_tunnels, 1);
}

TEST(Verify, ReportIsTheSameForEveryThreadCount) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  const Volume v = make_volume({20, 18, 17}, [&](std::int64_t, std::int64_t, std::int64_t) { return value(rng); });
  const Mesh m = mesh_by_rule(v, 0.0);
  auto without_time = [](const VerifyReport& r) {
    nlohmann::json j = nlohmann::json::parse(r.json());
    j.erase("seconds");
    return j.dump();
  };
  VerifyOptions one, three;
  one.threads = 1;
  three.threads = 3;
  EXPECT_EQ(without_time(verify_mesh(v, 0.0, m, one)), without_time(verify_mesh(v, 0.0, m, three)));
}

TEST(Verify, TextAndJsonReports) {
  const Volume v = embed_cell({4, 4, 4}, {1, 1, 1}, negated(kCase412), -1.0);
  const VerifyReport r = verify_mesh(v, 0.0, mesh_by_rule(v, 0.0));
  const std::string text = r.text();
  EXPECT_NE(text.find("FAIL topology"), std::string::npos) << text;
  EXPECT_NE(text.find("PASS welded"), std::string::npos) << text;
  EXPECT_NE(text.find("cell (1,1,1) case 36"), std::string::npos) << text;
  EXPECT_NE(text.find("verdict: FAIL (2 of 14 checks failed: partition, topology)"), std::string::npos) << text;
  const nlohmann::json j = nlohmann::json::parse(r.json());
  EXPECT_FALSE(j["passed"].get<bool>());
  EXPECT_EQ(j["checks"].size(), 14u);
  EXPECT_EQ(j["offending_cells"][0]["cell"], nlohmann::json::array({1, 1, 1}));
  EXPECT_EQ(j["offending_cells"][0]["case_index"], 36);
  EXPECT_EQ(j["offending_cells"][0]["values"].size(), 8u);
  EXPECT_EQ(j["offending_cell_count"], 2);
}

TEST(Verify, RejectsBadRequests) {
  const Volume v = octahedron_volume();
  const Mesh m = mesh_by_rule(v, 0.0);
  auto code_of = [&](auto&& call) {
    try {
      call();
    } catch (const Error& e) {
      return static_cast<int>(e.code());
    }
    return 0;
  };
  EXPECT_EQ(code_of([&] { verify_mesh(v, std::nan(""), m); }), static_cast<int>(ErrorCode::usage));
  VerifyOptions bad;
  bad.edge_tolerance = -1.0;
  EXPECT_EQ(code_of([&] { verify_mesh(v, 0.0, m, bad); }), static_cast<int>(ErrorCode::usage));
  bad = {};
  bad.threads = -2;
  EXPECT_EQ(code_of([&] { verify_mesh(v, 0.0, m, bad); }), static_cast<int>(ErrorCode::usage));
  Mesh broken = m;
  broken.triangles.push_back({0, 1, 99});
  EXPECT_EQ(code_of([&] { verify_mesh(v, 0.0, broken); }), static_cast<int>(ErrorCode::bad_input));
  Mesh nan_mesh = m;
  nan_mesh.positions[0][1] = std::nanf("");
  EXPECT_EQ(code_of([&] { verify_mesh(v, 0.0, nan_mesh); }), static_cast<int>(ErrorCode::bad_input));
  Volume nan_volume = octahedron_volume();
  nan_volume.set_value(4, std::nan(""));
  EXPECT_EQ(code_of([&] { verify_mesh(nan_volume, 0.0, m); }), static_cast<int>(ErrorCode::bad_input));
}

TEST(Verify, EmptyMeshOfAnUncrossedVolumePasses) {
  const Volume v = make_volume({3, 4, 5}, [](std::int64_t, std::int64_t, std::int64_t) { return 2.0; });
  const VerifyReport r = verify_mesh(v, 1.0, Mesh{});
  EXPECT_TRUE(r.passed()) << r.text();
  const VerifyReport missing = verify_mesh(octahedron_volume(), 0.0, Mesh{});
  EXPECT_TRUE(failed_checks(missing).count("crossings"));
  EXPECT_TRUE(failed_checks(missing).count("topology"));
}

}  // namespace
}  // namespace saddle::test

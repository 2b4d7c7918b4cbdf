// verify on other programs' meshes (VTK's vtkMarchingCubes and vtkFlyingEdges3D, scikit-image's
// marching_cubes "lorensen" and "lewiner"), read from the committed fixtures that
// tests/verify/peers/make_peer_meshes.py wrote (CI has neither VTK's Python bindings nor
// scikit-image). Asserted is what the peers are known to do (docs/algorithms.md): plain marching
// cubes has no interior test (and no face test), so it misses every tunnel; Lewiner's MC33 table
// (scikit-image's default) finds the 4.1.2 tunnel here but misses those of 6.1.2, 7.4.2, 12.1.2
// and 13.5.2, and decides one face of the 10.1.2 cell the other way.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "saddle/io.hpp"
#include "saddle/verify.hpp"

namespace saddle::test {
namespace {

const std::filesystem::path kDir = std::filesystem::path(SADDLE_TEST_DATA) / "verify" / "peers";

struct Fixture {
  std::string name, config;
  Volume volume;
  double iso = 0.0;
  std::map<std::string, Mesh> meshes;
};

const nlohmann::json& index_json() {
  static const nlohmann::json j = [] {
    std::ifstream in(kDir / "peers.json");
    if (!in) throw std::runtime_error("missing test fixture " + (kDir / "peers.json").string());
    return nlohmann::json::parse(in);
  }();
  return j;
}

Fixture load(const std::string& name) {
  for (const nlohmann::json& f : index_json()["fixtures"]) {
    if (f["name"] != name) continue;
    Fixture fx;
    fx.name = name;
    fx.config = f.value("config", "");
    VolumeLayout layout;
    layout.dims = Index3{f["dims"][0].get<std::int64_t>(), f["dims"][1].get<std::int64_t>(), f["dims"][2].get<std::int64_t>()};
    layout.type = ScalarType::f64;
    layout.endian = Endian::little;
    fx.volume = read_volume(kDir / f["volume"].get<std::string>(), layout);
    fx.iso = f["iso"].get<double>();
    for (const auto& [peer, m] : f["meshes"].items()) fx.meshes[peer] = read_mesh(kDir / m["file"].get<std::string>());
    return fx;
  }
  ADD_FAILURE() << "no fixture " << name;
  return {};
}

std::set<std::string> failed_checks(const VerifyReport& r) {
  std::set<std::string> names;
  for (const VerifyCheck& c : r.checks)
    if (!c.passed) names.insert(c.name);
  return names;
}
std::set<Index3> cells_flagged(const VerifyReport& r, const std::string& check) {
  std::set<Index3> cells;
  for (const OffendingCell& o : r.offending_cells)
    if (o.check == check) cells.insert(o.cell);
  return cells;
}

const std::vector<std::string> kPeers{"vtk_mc", "vtk_flying_edges", "skimage_lorensen", "skimage_lewiner"};

TEST(PeerMeshes, FixturesAreSmall) {
  std::uintmax_t bytes = 0;
  for (const auto& e : std::filesystem::directory_iterator(kDir)) bytes += e.file_size();
  EXPECT_LT(bytes, 2u << 20);
}

TEST(PeerMeshes, SpheresPass) {
  const Fixture fx = load("sphere");
  for (const std::string& peer : kPeers) {
    const VerifyReport r = verify_mesh(fx.volume, fx.iso, fx.meshes.at(peer));
    EXPECT_TRUE(r.passed()) << peer << "\n" << r.text();
    std::printf("  sphere %-18s %s", peer.c_str(), r.text().substr(r.text().rfind("verdict")).c_str());
  }
  // The same mesh as a triangle soup: unwelded, and otherwise right once welded.
  const VerifyReport soup = verify_mesh(fx.volume, fx.iso, fx.meshes.at("vtk_mc_soup"));
  EXPECT_EQ(failed_checks(soup), (std::set<std::string>{"welded"})) << soup.text();
  EXPECT_EQ(soup.welded_vertices, fx.meshes.at("vtk_mc").vertex_count());
}

std::array<double, 8> cell_values(const Volume& v, const Index3& c) {
  std::array<double, 8> out{};
  for (int n = 0; n < 8; ++n) out[static_cast<std::size_t>(n)] = v.value(c[0] + (n & 1), c[1] + ((n >> 1) & 1), c[2] + ((n >> 2) & 1));
  return out;
}

// The cells across the ambiguous faces of cell c: a peer that resolves such a face wrongly
// (consistently on both sides, so the mesh stays watertight) gets both cells wrong.
std::set<Index3> ambiguous_face_neighbours(const Volume& v, double iso, const Index3& c) {
  std::set<Index3> out;
  const std::array<double, 8> values = cell_values(v, c);
  for (int axis = 0; axis < 3; ++axis) {
    const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      auto black = [&](int p, int q) { return values[static_cast<std::size_t>((side << axis) | (p << u) | (q << w))] >= iso; };
      if (black(0, 0) == black(1, 1) && black(1, 0) == black(0, 1) && black(0, 0) != black(1, 0)) {
        Index3 n = c;
        n[static_cast<std::size_t>(axis)] += side == 0 ? -1 : 1;
        out.insert(n);
      }
    }
  }
  return out;
}

TEST(PeerMeshes, AmbiguousCellsAreFlaggedWhereThePeerGetsThemWrong) {
  const std::set<std::string> plain_mc{"vtk_mc", "vtk_flying_edges", "skimage_lorensen"};
  std::set<std::string> all = plain_mc;
  all.insert("skimage_lewiner");
  // Which peers mesh the tunnel cell (1,1,1) with the wrong topology.
  const std::vector<std::pair<std::string, std::set<std::string>>> expectations{
      {"mc33_4_1_1", {}},        // no tunnel: every peer is right
      {"mc33_4_1_2", plain_mc},  // Lewiner's interior test finds this tunnel
      {"mc33_6_1_2", all},
      {"mc33_7_4_2", all},
      {"mc33_10_1_2", all},      // Lewiner decides one ambiguous face the other way
      {"mc33_12_1_2", all},
      {"mc33_13_5_2", all},
  };
  const Index3 cell{1, 1, 1};
  for (const auto& [name, wrong_peers] : expectations) {
    const Fixture fx = load(name);
    const CellTopology truth = analyze_cell(cell_values(fx.volume, cell), fx.iso);
    if (fx.config != "4.1.1") {
      EXPECT_EQ(truth.loops - truth.components, 1) << name << ": one tunnel";
    }
    std::set<Index3> allowed = ambiguous_face_neighbours(fx.volume, fx.iso, cell);
    allowed.insert(cell);
    for (const std::string& peer : kPeers) {
      const VerifyReport r = verify_mesh(fx.volume, fx.iso, fx.meshes.at(peer));
      const auto topology_cells = cells_flagged(r, "topology");
      std::printf("  %-12s %-18s %s\n", name.c_str(), peer.c_str(), r.find("topology")->summary.c_str());
      // Watertight, manifold and within one cell either way: only the topology and partition
      // checks can see a missing tunnel.
      for (const char* clean : {"welded", "holes", "manifold_edges", "manifold_vertices", "orientation", "normals",
                                "crossings", "geometry"})
        EXPECT_FALSE(failed_checks(r).count(clean)) << name << " " << peer << "\n" << r.text();
      if (wrong_peers.count(peer)) {
        EXPECT_TRUE(topology_cells.count(cell)) << name << " " << peer << "\n" << r.text();
        for (const Index3& c : topology_cells)
          EXPECT_TRUE(allowed.count(c)) << name << " " << peer << ": unexpected cell " << c[0] << c[1] << c[2] << "\n"
                                        << r.text();
      } else {
        EXPECT_TRUE(r.passed()) << name << " " << peer << "\n" << r.text();
      }
    }
  }
}

// An 11 x 10 x 9 white-noise volume. Plain marching cubes gets about a fifth of the crossed
// cells wrong and, globally, splits regions of {F >= t}; Lewiner's MC33 table gets all but a
// handful of cells right (it invents tunnels in some 4.1.1 cells and misses some) and keeps the
// global partition. Every cell flagged must be one whose topology the corner colours alone do not
// decide.
TEST(PeerMeshes, NoiseFlagsOnlyAmbiguousCells) {
  const Fixture fx = load("noise");
  std::map<std::string, std::uint64_t> wrong_cells;
  for (const std::string& peer : kPeers) {
    VerifyOptions o;
    o.max_listed_cells = 100000;
    const VerifyReport r = verify_mesh(fx.volume, fx.iso, fx.meshes.at(peer), o);
    std::printf("  noise %-18s %s\n  noise %-18s %s\n", peer.c_str(), r.find("topology")->summary.c_str(),
                peer.c_str(), r.find("partition")->summary.c_str());
    EXPECT_EQ(failed_checks(r), (std::set<std::string>{"topology", "partition"})) << peer << "\n" << r.text();
    wrong_cells[peer] = r.find("topology")->failed;
    const bool global_ok = r.find("partition")->summary.find("splits") == std::string::npos;
    EXPECT_EQ(global_ok, peer == "skimage_lewiner") << peer << ": " << r.find("partition")->summary;
    for (const OffendingCell& c : r.offending_cells) {
      const int b = c.case_index;
      bool ambiguous = __builtin_popcount(static_cast<unsigned>(b)) == 2 || __builtin_popcount(static_cast<unsigned>(b)) == 6;
      for (int axis = 0; axis < 3 && !ambiguous; ++axis) {
        const int u = axis == 0 ? 1 : 0, w = axis == 2 ? 1 : 2;
        for (int side = 0; side < 2; ++side) {
          auto bit = [&](int p, int q) { return (b >> ((side << axis) | (p << u) | (q << w))) & 1; };
          ambiguous = ambiguous || (bit(0, 0) == bit(1, 1) && bit(1, 0) == bit(0, 1) && bit(0, 0) != bit(1, 0));
        }
      }
      EXPECT_TRUE(ambiguous) << peer << ": cell (" << c.cell[0] << "," << c.cell[1] << "," << c.cell[2] << ") case " << b
                             << " " << c.problem;
    }
  }
  EXPECT_GT(wrong_cells["vtk_mc"], 100u);
  EXPECT_EQ(wrong_cells["vtk_mc"], wrong_cells["vtk_flying_edges"]);
  EXPECT_EQ(wrong_cells["vtk_mc"], wrong_cells["skimage_lorensen"]);
  EXPECT_LT(wrong_cells["skimage_lewiner"], 20u);
  EXPECT_GT(wrong_cells["skimage_lewiner"], 0u);
}

}  // namespace
}  // namespace saddle::test

// Whole volumes certified by `verify` (an independent module): for `saddle`, every check —
// welded, manifold, watertight inside the box, oriented from black to white, one vertex per
// crossed edge, criterion (b) (the partition of all samples), per-cell components / loops /
// Euler characteristic, and criterion (a) — passes on synthetic and on every real volume in
// tests/data/real at several thresholds (integer thresholds on integer data: ties everywhere).
// `greedy` is crack-free but may get topology wrong; `mc` cracks on ambiguous faces.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"
#include "sanitized.hpp"
#include "volumes.hpp"

namespace saddle {
namespace {

using test::kSanitizedBuild;

std::string failed_checks(const VerifyReport& r) {
  std::string s;
  for (const auto& c : r.checks)
    if (!c.passed) s += c.name + " (" + c.summary + "); ";
  if (!r.offending_cells.empty()) {
    const auto& c = r.offending_cells.front();
    s += fmt::format("first cell ({},{},{}) case {}: {} values {}", c.cell[0], c.cell[1], c.cell[2], c.case_index,
                     c.problem, fmt::join(c.values, " "));
  }
  return s;
}

void expect_certified(const Volume& v, double iso, const std::string& what) {
  ExtractStats st;
  const Mesh m = extract(v, iso, {}, &st);
  const VerifyReport r = verify_mesh(v, iso, m, VerifyOptions{});
  EXPECT_TRUE(r.passed()) << what << ": " << failed_checks(r);
  EXPECT_EQ(r.crossed_cells, st.crossed_cells) << what;
}

TEST(Certified, SyntheticVolumes) {
  expect_certified(testing::white_noise(64, 21), 0.0, "white noise 64");
  // Under a sanitizer the 64³ noise takes the same paths as the 128³ one, in an eighth of the time.
  if (!kSanitizedBuild) expect_certified(testing::white_noise(128, 22), 0.1, "white noise 128");
  expect_certified(testing::smoothed_noise(64, 23), 0.0, "smoothed noise 64");
  expect_certified(testing::gyroid(80, 5.0), 0.3, "gyroid 80");
  expect_certified(testing::sphere(50, 18.2), 0.0, "sphere 50");
  expect_certified(testing::marschner_lobb(41), 0.5, "marschner-lobb 41");
  Volume torus = testing::torus_anisotropic();
  expect_certified(torus, 0.0, "torus anisotropic");
  std::mt19937 rng(3);
  const Volume ties = testing::make_volume({40, 36, 30}, ScalarType::u8, [&](auto, auto, auto) { return double(rng() % 4); });
  for (double iso : {1.0, 2.0, 3.0}) expect_certified(ties, iso, fmt::format("uint8 ties iso {}", iso));
}

struct RealVolume {
  const char* path;
  VolumeLayout layout;
};

TEST(Certified, EveryRealVolumeAtSeveralThresholds) {
  VolumeLayout bucky;
  bucky.dims = Index3{32, 32, 32};
  bucky.type = ScalarType::u8;
  const RealVolume volumes[] = {
      {"bucky/Bucky.raw", bucky},
      {"nucleon/nucleon.nrrd", {}},
      {"headsq/quarter.nhdr", {}},
      {"HeadMRVolume/HeadMRVolume.mhd", {}},
      {"frogtissue/frogtissue.mhd", {}},
      {"ironProt/ironProt.vtk", {}},
      {"carotid/carotid.vtk", {}},
      {"hydrogen/hydrogen.vti", {}},
      {"avg152T1/avg152T1_RL_nifti.nii.gz", {}},
  };
  for (const auto& rv : volumes) {
    const Volume v = read_volume(std::string(SADDLE_TEST_DATA "/real/") + rv.path, rv.layout);
    const VolumeStats s = compute_stats(v, 0);
    // Under a sanitizer the middle threshold of each volume.
    for (double f : kSanitizedBuild ? std::vector<double>{0.5} : std::vector<double>{0.2, 0.5, 0.8}) {
      double iso = s.min + f * (s.max - s.min);
      if (!is_floating(v.type())) iso = std::round(iso);  // integer data at integer thresholds
      expect_certified(v, iso, fmt::format("{} iso {}", rv.path, iso));
    }
  }
}

// Per-method record on the synthetic volumes: cells whose topology verify finds wrong, and
// whether the mesh has cracks. saddle is checked above; mc and greedy are measured here
// (their numbers are quoted in docs/algorithms.md) and must at least be manifold.
TEST(Certified, BaselinesMeasuredOnSyntheticVolumes) {
  struct Named {
    std::string name;
    Volume v;
    double iso;
  };
  std::vector<Named> vols;
  vols.push_back({"white noise 64", testing::white_noise(64, 21), 0.0});
  vols.push_back({"smoothed noise 64", testing::smoothed_noise(64, 23), 0.0});
  vols.push_back({"gyroid 80", testing::gyroid(80, 5.0), 0.3});
  vols.push_back({"sphere 50", testing::sphere(50, 18.2), 0.0});
  std::mt19937 rng(3);
  vols.push_back({"uint8 ties", testing::make_volume({40, 36, 30}, ScalarType::u8, [&](auto, auto, auto) { return double(rng() % 4); }), 2.0});
  for (const auto& n : vols)
    for (Method m : {Method::saddle, Method::greedy, Method::mc}) {
      ExtractOptions o;
      o.method = m;
      const VerifyReport r = verify_mesh(n.v, n.iso, extract(n.v, n.iso, o), VerifyOptions{});
      const VerifyCheck* topo = r.find("topology");
      const VerifyCheck* holes = r.find("holes");
      std::cout << fmt::format("{:18} {:7} topology wrong in {} of {} cells, holes {}, verdict {}\n", n.name,
                               method_name(m), topo->failed, topo->tested, holes->failed, r.passed() ? "pass" : "fail");
      EXPECT_TRUE(r.find("manifold_edges")->passed) << n.name << " " << method_name(m);
      if (m != Method::mc) {
        EXPECT_TRUE(holes->passed) << n.name << " " << method_name(m);
      }
      if (m == Method::saddle) {
        EXPECT_TRUE(r.passed()) << n.name;
      }
    }
}

TEST(Certified, GreedyIsCrackFreeButMayMissTopology) {
  const Volume v = testing::white_noise(40, 31);
  ExtractOptions o;
  o.method = Method::greedy;
  const Mesh m = extract(v, 0.0, o);
  const VerifyReport r = verify_mesh(v, 0.0, m);
  ASSERT_NE(r.find("holes"), nullptr);
  EXPECT_TRUE(r.find("holes")->passed);
  EXPECT_TRUE(r.find("manifold_edges")->passed);
  EXPECT_TRUE(r.find("orientation")->passed);
  // Joining white everywhere is wrong wherever the asymptotic decider joins black.
  EXPECT_FALSE(r.find("topology")->passed);
}

TEST(Certified, ClassicMarchingCubesIsFlaggedWhereItCracks) {
  const Volume v = testing::white_noise(40, 32);
  ExtractOptions o;
  o.method = Method::mc;
  const VerifyReport r = verify_mesh(v, 0.0, extract(v, 0.0, o));
  EXPECT_FALSE(r.find("holes")->passed);
  EXPECT_FALSE(r.passed());
}

}  // namespace
}  // namespace saddle

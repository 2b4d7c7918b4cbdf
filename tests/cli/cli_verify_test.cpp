// saddle verify: passes our own meshes, catches a broken one, and reports bad input.
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};
// Half-way between integer samples, so that no corner equals the threshold: these tests are
// about the program's plumbing, the tie conventions are tested in tests/extract and tests/verify.
const std::string kIso = "127.5";

// Removes one triangle whose corners all lie well inside the 32^3 box, so that the hole cannot
// be mistaken for the surface's own boundary at the box faces.
std::string delete_one_interior_triangle(const std::string& ply) {
  std::vector<std::string> text = lines(ply);
  std::size_t header_end = 0, vertex_count = 0, face_count = 0, face_line = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    std::istringstream words(text[i]);
    std::string keyword, element;
    words >> keyword;
    if (keyword == "element") {
      std::size_t count = 0;
      words >> element >> count;
      if (element == "vertex") vertex_count = count;
      if (element == "face") {
        face_count = count;
        face_line = i;
      }
    }
    if (text[i] == "end_header") {
      header_end = i;
      break;
    }
  }
  EXPECT_GT(face_count, 0u);
  auto interior = [&](std::size_t vertex) {
    std::istringstream words(text[header_end + 1 + vertex]);
    double x = 0, y = 0, z = 0;
    words >> x >> y >> z;
    for (double c : {x, y, z}) {
      if (c <= 1.0 || c >= 30.0) return false;
    }
    return true;
  };
  const std::size_t first_face = header_end + 1 + vertex_count;
  for (std::size_t f = first_face; f < first_face + face_count; ++f) {
    std::istringstream words(text[f]);
    std::size_t n = 0, a = 0, b = 0, c = 0;
    words >> n >> a >> b >> c;
    if (n == 3 && interior(a) && interior(b) && interior(c)) {
      text.erase(text.begin() + static_cast<std::ptrdiff_t>(f));
      text[face_line] = "element face " + std::to_string(face_count - 1);
      std::string out;
      for (const std::string& line : text) out += line + "\n";
      return out;
    }
  }
  ADD_FAILURE() << "no interior triangle found";
  return ply;
}

class CliVerify : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    const CliResult r = run(concat(
        {"extract", kBucky, "--iso", kIso, "--ascii", "-o", "good.ply", "--quiet"}, kBuckyLayout));
    ASSERT_EQ(r.status, 0) << r.err;
  }
  CliResult verify(const std::string& mesh, std::vector<std::string> extra = {}) const {
    return run(concat(concat({"verify", kBucky, "--iso", kIso, mesh}, kBuckyLayout), extra));
  }
};

TEST_F(CliVerify, OurOwnMeshPassesAndTheJsonReportSaysSo) {
  const CliResult r = verify("good.ply", {"--json", "report.json"});
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  EXPECT_FALSE(r.out.empty()) << "the report is printed";
  const nlohmann::json report = nlohmann::json::parse(read_file(path("report.json")));
  EXPECT_TRUE(report.is_object()) << report.dump();
  for (const std::string& name : files()) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << "temporary file left: " << name;
  }
}

TEST_F(CliVerify, MeshWithADeletedTriangleFails) {
  write_file(path("broken.ply"), delete_one_interior_triangle(read_file(path("good.ply"))));
  ASSERT_EQ(read_ply_header(path("broken.ply")).faces + 1, read_ply_header(path("good.ply")).faces);
  const CliResult r = verify("broken.ply", {"--json", "report.json"});
  EXPECT_EQ(r.status, 1) << r.out << r.err;
  EXPECT_FALSE(r.out.empty()) << "the report says what failed";
  EXPECT_TRUE(nlohmann::json::parse(read_file(path("report.json"))).is_object());
}

TEST_F(CliVerify, WrongThresholdFailsTheGeometryCheck) {
  const CliResult r = run(concat({"verify", kBucky, "--iso", "40.5", "good.ply"}, kBuckyLayout));
  EXPECT_EQ(r.status, 1) << r.out << r.err;
}

TEST_F(CliVerify, NormalsOptionSaysWhichWayTheMeshMustFace) {
  EXPECT_EQ(verify("good.ply", {"--normals", "increasing"}).status, 1);
  EXPECT_EQ(verify("good.ply", {"--normals", "either"}).status, 0);
}

TEST_F(CliVerify, FlippedExtractionPassesWhenFlippedNormalsAreExpected) {
  const CliResult r = run(concat(
      {"extract", kBucky, "--iso", kIso, "--flip", "-o", "flipped.ply", "--quiet"}, kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(verify("flipped.ply", {"--normals", "increasing"}).status, 0);
  EXPECT_EQ(verify("flipped.ply").status, 1) << "the default expects normals toward decreasing";
}

TEST_F(CliVerify, ExtractVerifyFlagChecksEachMeshAfterWritingIt) {
  CliResult r = run(
      concat({"extract", kBucky, "--iso", kIso, "--iso", "64.5", "--verify", "-o", "v_{iso}.ply"},
             kBuckyLayout));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(lines(r.err).size(), 2u) << r.err;
  EXPECT_NE(r.err.find("verified"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(path("v_64.5.ply")));

  // Classic marching cubes leaves cracks at ambiguous faces, which bucky has: the check fails,
  // the status says so, and the mesh is still written for inspection.
  r = run(concat(
      {"extract", kBucky, "--iso", kIso, "--method", "mc", "--verify", "--quiet", "-o", "mc.ply"},
      kBuckyLayout));
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("verify failed for iso 127.5"), std::string::npos) << r.err;
  EXPECT_GT(read_ply_header(path("mc.ply")).faces, 0u);
}

TEST_F(CliVerify, MissingMeshOrVolumeIsBadInput) {
  CliResult r = verify("absent.ply");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("absent.ply"), std::string::npos) << r.err;
  EXPECT_EQ(lines(r.err).size(), 1u) << r.err;

  r = run({"verify", "absent.nrrd", "--iso", "1", "good.ply"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("absent.nrrd"), std::string::npos) << r.err;
}

TEST_F(CliVerify, MissingThresholdOrMeshIsAUsageError) {
  EXPECT_EQ(run(concat({"verify", kBucky, "good.ply"}, kBuckyLayout)).status, 1);
  EXPECT_EQ(run(concat({"verify", kBucky, "--iso", "128"}, kBuckyLayout)).status, 1);
  EXPECT_EQ(verify("good.ply", {"--tolerance", "-1"}).status, 1);
}

TEST_F(CliVerify, UnwritableReportIsAnOutputFailure) {
  const CliResult r = verify("good.ply", {"--json", "no-such-dir/report.json"});
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("no-such-dir"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace saddle::test

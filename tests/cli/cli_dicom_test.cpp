// saddle with DICOM input: `info` lists the series and the rescale (text and JSON), `extract`
// builds the largest series with a note and another with --series, a tilted series needs
// --accept-tilt, and every refusal is one line on stderr with exit status 2.
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "io/dicom_writer.hpp"
#include "saddle/io.hpp"

namespace saddle::test {
namespace {

class CliDicom : public CliTest {
 protected:
  // Two series of the real HeadMRVolume in one directory: 42 slices (UID ...100) and 10.
  void write_two_series() {
    const Volume head = read_volume(SADDLE_TEST_DATA "/real/HeadMRVolume/HeadMRVolume.mhd");
    SeriesSpec a;
    a.uid = "1.2.3.100";
    a.description = "full head";
    a.intercept = "-1024";
    a.pixel_spacing = {0.8, 0.6};
    a.slice_spacing = 1.25;
    a.name = [](int k) { return fmt::format("a{:02d}.dcm", k); };
    write_series(head, path("scan"), a);
    SeriesSpec b = a;
    b.uid = "1.2.3.200";
    b.description = "top";
    b.name = [](int k) { return fmt::format("b{:02d}.dcm", k); };
    for (int k = 10; k < 42; ++k) b.skip.push_back(k);
    write_series(head, path("scan"), b);
  }
};

TEST_F(CliDicom, InfoListsTheSeriesAndTheRescale) {
  write_two_series();
  const CliResult r = run({"info", "scan"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("format:      dicom, Explicit VR Little Endian encoding\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dims:        48 x 62 x 42"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("type:        int16\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("series:      2 (the volume is the one marked *)\n"
                       "  * 1.2.3.100  CT  \"full head\"  42 images, 48 x 62 x 42\n"
                       "    1.2.3.200  CT  \"top\"  10 images, 48 x 62 x 10\n"
                       "rescale:     value = 1 * stored + -1024 (stored int16, applied)\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("space:       LPS (DICOM patient coordinates)\n"), std::string::npos) << r.out;
}

TEST_F(CliDicom, InfoJsonDescribesSeriesAndRescale) {
  write_two_series();
  const CliResult r = run({"info", "--json", "scan", "--series", "1.2.3.200"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "dicom");
  EXPECT_EQ(j["dims"], (std::vector<int>{48, 62, 10}));
  EXPECT_EQ(j["spacing"][0], 0.6);
  EXPECT_EQ(j["spacing"][1], 0.8);
  EXPECT_NEAR(j["spacing"][2].get<double>(), 1.25, 1e-12);
  EXPECT_EQ(j["dicom"]["chosen"], "1.2.3.200");
  ASSERT_EQ(j["dicom"]["series"].size(), 2u);
  EXPECT_EQ(j["dicom"]["series"][0]["uid"], "1.2.3.100");
  EXPECT_EQ(j["dicom"]["series"][0]["modality"], "CT");
  EXPECT_EQ(j["dicom"]["series"][0]["description"], "full head");
  EXPECT_EQ(j["dicom"]["series"][0]["images"], 42);
  EXPECT_EQ(j["dicom"]["series"][1]["dims"], (std::vector<int>{48, 62, 10}));
  EXPECT_EQ(j["dicom"]["rescale"]["applied"], true);
  EXPECT_EQ(j["dicom"]["rescale"]["slope"], (std::vector<double>{1, 1}));
  EXPECT_EQ(j["dicom"]["rescale"]["intercept"], (std::vector<double>{-1024, -1024}));
  EXPECT_EQ(j["dicom"]["stored_type"], "int16");
  EXPECT_EQ(j["min"], -1024);
}

TEST_F(CliDicom, ExtractBuildsTheLargestSeriesWithANote) {
  write_two_series();
  const CliResult r = run({"extract", "scan", "--iso", "-964", "-o", "head.ply", "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");  // --quiet
  const CliResult loud = run({"extract", "scan", "--iso", "-964", "-o", "head2.ply"});
  ASSERT_EQ(loud.status, 0) << loud.err;
  EXPECT_NE(loud.err.find("saddle: note: scan: 2 series; built 1.2.3.100 (pick another with --series UID, listed "
                          "by 'saddle info')\n"),
            std::string::npos)
      << loud.err;
  EXPECT_GT(read_ply_header(path("head.ply")).vertices, 1000u);
  const CliResult other = run({"extract", "scan", "--series", "1.2.3.200", "--iso", "-964", "-o", "top.ply", "--quiet"});
  ASSERT_EQ(other.status, 0) << other.err;
  EXPECT_LT(read_ply_header(path("top.ply")).vertices, read_ply_header(path("head.ply")).vertices);
}

TEST_F(CliDicom, TiltIsOneErrorLineUnlessAccepted) {
  const Volume head = read_volume(SADDLE_TEST_DATA "/real/HeadMRVolume/HeadMRVolume.mhd");
  SeriesSpec spec;
  spec.position = [](int k) { return std::array<double, 3>{0, 0.5 * k, 1.0 * k}; };
  spec.name = [](int k) { return fmt::format("t{:02d}.dcm", k); };
  write_series(head, path("tilt"), spec);
  const CliResult refused = run({"extract", "tilt", "--iso", "60", "-o", "t.ply"});
  EXPECT_EQ(refused.status, 2);
  EXPECT_EQ(refused.err,
            "saddle: error: tilt: gantry tilt: the slices from t00.dcm to t41.dcm step 0.5 mm sideways per 1 mm "
            "along the slice normal (26.5651 degrees) (hint: give --accept-tilt to build the volume with a sheared "
            "direction matrix (world coordinates stay exact))\n");
  EXPECT_EQ(files(), (std::vector<std::string>{"tilt"}));
  const CliResult accepted = run({"extract", "tilt", "--accept-tilt", "--iso", "60", "-o", "t.ply", "--quiet"});
  EXPECT_EQ(accepted.status, 0) << accepted.err;
}

TEST_F(CliDicom, ARealMultiFrameFileIsAnInput) {
  const CliResult r = run({"info", "--json", SADDLE_TEST_DATA "/dicom/rtdose.dcm"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["dims"], (std::vector<int>{10, 10, 15}));
  EXPECT_EQ(j["type"], "float32");
  EXPECT_EQ(j["dicom"]["series"][0]["modality"], "RTDOSE");
  const CliResult e = run({"extract", SADDLE_TEST_DATA "/dicom/rtdose.dcm", "--iso", "1", "-o", "dose.ply", "--quiet"});
  EXPECT_EQ(e.status, 0) << e.err;
}

TEST_F(CliDicom, ACorruptFileIsExitTwoWithOneLine) {
  const CliResult r = run({"info", SADDLE_TEST_DATA "/dicom/DICOMDIR-nooffset"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "saddle: error: " SADDLE_TEST_DATA "/dicom/DICOMDIR-nooffset: DICOMDIR-nooffset: GDCM crashed "
                   "reading it (an assertion failed): the file is corrupt\n");
  EXPECT_EQ(r.out, "");
}

}  // namespace
}  // namespace saddle::test

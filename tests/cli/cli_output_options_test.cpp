// saddle extract: the options that shape the output file are either honoured or refused
// (never dropped), the help says what the options do, --iso takes several values, the
// documented flags for signed distance fields give outward normals, and the progress bar
// covers reading, extraction, writing and verification on a terminal.
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"
#include "saddle/io.hpp"

namespace saddle::test {
namespace {

namespace fs = std::filesystem;

const std::string kBucky = SADDLE_TEST_DATA "/real/bucky/Bucky.raw";
const std::vector<std::string> kBuckyLayout{"--dims", "32", "32", "32", "--type", "uint8"};

using CliOutputOptions = CliTest;

// One row per (format, option): the line on stderr when refused, empty when honoured.
struct Combination {
  const char* file;
  const char* option;
  const char* refusal;
};
const Combination kCombinations[] = {
    {"m.ply", "--normals", ""},
    {"m.ply", "--values", ""},
    {"m.ply", "--ascii", ""},
    {"m.obj", "--normals", ""},
    {"m.obj", "--values",
     "saddle: error: --values: .obj files cannot store per-vertex values (hint: write .ply, .vtp or .glb, or drop --values)"},
    {"m.obj", "--ascii", ""},
    {"m.stl", "--normals",
     "saddle: error: --normals: .stl files cannot store per-vertex normals (hint: write .ply, .obj, .vtp or .glb, or drop "
     "--normals)"},
    {"m.stl", "--values",
     "saddle: error: --values: .stl files cannot store per-vertex values (hint: write .ply, .vtp or .glb, or drop --values)"},
    {"m.stl", "--ascii",
     "saddle: error: --ascii: .stl files are written in binary only (hint: write .ply with --ascii, or .obj or .off "
     "(always text), or drop --ascii)"},
    {"m.off", "--normals",
     "saddle: error: --normals: .off files cannot store per-vertex normals (hint: write .ply, .obj, .vtp or .glb, or drop "
     "--normals)"},
    {"m.off", "--values",
     "saddle: error: --values: .off files cannot store per-vertex values (hint: write .ply, .vtp or .glb, or drop --values)"},
    {"m.off", "--ascii", ""},
};

TEST_F(CliOutputOptions, EveryFormatOptionCombinationIsHonouredOrRefusedWithExitOne) {
  for (const Combination& c : kCombinations) {
    SCOPED_TRACE(std::string(c.file) + " " + c.option);
    const CliResult r = run({"extract", "-o", c.file, c.option, "-q"});
    if (*c.refusal) {
      EXPECT_EQ(r.status, 1);
      EXPECT_EQ(r.err, std::string(c.refusal) + "\n");
      EXPECT_TRUE(files().empty()) << "a refused request writes nothing";
      continue;
    }
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");
    const Mesh mesh = read_mesh(path(c.file));
    ASSERT_GT(mesh.triangle_count(), 0u);
    const std::string option = c.option;
    if (option == "--normals") {
      EXPECT_EQ(mesh.normals.size(), mesh.vertex_count());
    }
    if (option == "--values") {
      const PlyHeader header = read_ply_header(path(c.file));
      EXPECT_NE(std::find(header.vertex_properties.begin(), header.vertex_properties.end(), "value"),
                header.vertex_properties.end());
    }
    if (option == "--ascii") {
      const std::string bytes = read_file(path(c.file));
      EXPECT_EQ(std::count_if(bytes.begin(), bytes.end(),
                              [](char ch) { return (ch < 32 && ch != '\n' && ch != '\r') || ch > 126; }),
                0)
          << "not a text file";
    }
    fs::remove(path(c.file));
  }
}

TEST_F(CliOutputOptions, RefusalComesBeforeTheVolumeIsRead) {
  // A missing input would be exit 2; the format check fails first, with nothing read.
  const CliResult r = run({"extract", "missing.nrrd", "--iso", "1", "-o", "m.stl", "--normals"});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--normals"), std::string::npos) << r.err;
}

TEST_F(CliOutputOptions, AsciiObjIsTheSameFileAsPlainObj) {
  ASSERT_EQ(run({"extract", "-o", "a.obj", "--ascii", "-q"}).status, 0);
  ASSERT_EQ(run({"extract", "-o", "b.obj", "-q"}).status, 0);
  EXPECT_EQ(read_file(path("a.obj")), read_file(path("b.obj")));
}

TEST_F(CliOutputOptions, IsoTakesSeveralValuesAfterOneFlag) {
  const CliResult r = run(concat({"extract", kBucky, "--iso", "64", "128.5", "-o", "s.ply", "-q"}, kBuckyLayout));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(files(), (std::vector<std::string>{"s-iso128.5.ply", "s-iso64.ply"}));
  const std::string one = read_file(path("s-iso64.ply"));
  fs::remove(path("s-iso64.ply"));
  fs::remove(path("s-iso128.5.ply"));
  // The same files as with the flag repeated.
  ASSERT_EQ(run(concat({"extract", kBucky, "--iso", "64", "--iso", "128.5", "-o", "s.ply", "-q"}, kBuckyLayout)).status,
            0);
  EXPECT_EQ(read_file(path("s-iso64.ply")), one);
}

TEST_F(CliOutputOptions, IsoValuesMayComeBeforeTheInput) {
  ASSERT_EQ(run(concat({"extract", "--iso", "64", "128.5", kBucky, "-q"}, kBuckyLayout)).status, 0);
  EXPECT_EQ(files(), (std::vector<std::string>{"isosurface-iso128.5.ply", "isosurface-iso64.ply"}));
  ASSERT_EQ(run(concat({"extract", "--iso", "64", kBucky, "-q", "-o", "one.ply"}, kBuckyLayout)).status, 0);
  EXPECT_TRUE(fs::exists(path("one.ply")));
}

TEST_F(CliOutputOptions, IsoValueThatIsNotANumberIsAUsageError) {
  const CliResult r = run(concat({"extract", kBucky, "--iso", "64", "abc"}, kBuckyLayout));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.err, "saddle: error: --iso: 'abc' is not a number (hint: see 'saddle extract --help')\n");
  EXPECT_TRUE(files().empty());
}

TEST_F(CliOutputOptions, IsoValuesMayBeNegative) {
  const CliResult r = run({"extract", "--iso", "-0.25", "0.25", "-o", "d_{iso}.ply", "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(files(), (std::vector<std::string>{"d_-0.25.ply", "d_0.25.ply"}));
}

TEST_F(CliOutputOptions, HelpSaysWhatIsoQuietAndValuesDo) {
  const CliResult r = run({"extract", "--help"});
  ASSERT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("--iso 100 150 or --iso 100 --iso 150"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("No progress bar, summary line or warnings"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("interpolated value"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("sample values"), std::string::npos) << r.out;
}

TEST_F(CliOutputOptions, QuietHidesWarnings) {
  // An empty surface warns without -q and says nothing with it.
  const auto args = concat({"extract", kBucky, "--iso", "1000", "-o", "e.ply"}, kBuckyLayout);
  EXPECT_NE(run(args).err.find("warning: no surface at iso 1000"), std::string::npos);
  const CliResult quiet = run(concat(args, {"-q"}));
  EXPECT_EQ(quiet.status, 0);
  EXPECT_EQ(quiet.err, "");
}

// README: "a signed distance field (negative inside): --iso 0 --flip" gives outward normals.
TEST_F(CliOutputOptions, SignedDistanceFieldWithIsoZeroAndFlipFacesOutward) {
  constexpr int n = 24;
  constexpr double centre = 11.5, radius = 7.2;
  std::string bytes;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const auto f = static_cast<float>(
            std::sqrt((x - centre) * (x - centre) + (y - centre) * (y - centre) + (z - centre) * (z - centre)) -
            radius);
        bytes.append(reinterpret_cast<const char*>(&f), sizeof f);
      }
  write_file(path("sdf.raw"), bytes);
  const CliResult r = run({"extract", "sdf.raw", "--dims", "24", "24", "24", "--type", "float32", "--iso", "0",
                           "--flip", "--normals", "-o", "s.ply", "--verify", "-q"});
  ASSERT_EQ(r.status, 0) << r.err;
  const Mesh mesh = read_mesh(path("s.ply"));
  ASSERT_GT(mesh.triangle_count(), 500u);
  std::size_t inward_normals = 0, inward_triangles = 0;
  for (std::size_t i = 0; i < mesh.vertex_count(); ++i) {
    double dot = 0;
    for (std::size_t a = 0; a < 3; ++a) dot += mesh.normals[i][a] * (mesh.positions[i][a] - centre);
    inward_normals += dot <= 0;
  }
  for (const Triangle& t : mesh.triangles) {
    const Vec3f &p = mesh.positions[t[0]], &q = mesh.positions[t[1]], &s = mesh.positions[t[2]];
    const double u[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v[3] = {s[0] - p[0], s[1] - p[1], s[2] - p[2]};
    const double nrm[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double dot = 0;
    for (std::size_t a = 0; a < 3; ++a) dot += nrm[a] * ((p[a] + q[a] + s[a]) / 3.0 - centre);
    inward_triangles += dot <= 0;
  }
  EXPECT_EQ(inward_normals, 0u);
  EXPECT_EQ(inward_triangles, 0u);
}

using CliProgress = CliTest;

TEST_F(CliProgress, ExtractDrawsABarForEveryPhaseOnATerminal) {
  const PtyResult r = run_on_pty(concat({"extract", kBucky, "--iso", "128", "-o", "b.ply", "--verify"}, kBuckyLayout),
                                 dir_);
  ASSERT_EQ(r.status, 0) << r.terminal;
  // The reading label ends in the input path (cut at the front if the line is too short).
  for (const char* phase : {"/Bucky.raw [", "\rsaddle: iso 128: extracting [", "\rsaddle: iso 128: writing [",
                            "\rsaddle: iso 128: verifying ["})
    EXPECT_NE(r.terminal.find(phase), std::string::npos) << phase << " in " << r.terminal;
  // Every bar is erased again, and the summary line starts clean.
  EXPECT_NE(r.terminal.find("\r\033[Ksaddle: "), std::string::npos) << r.terminal;
  EXPECT_NE(r.terminal.find("verified -> b.ply"), std::string::npos) << r.terminal;
}

TEST_F(CliProgress, VerifyDrawsReadingAndVerifyingBarsOnATerminal) {
  ASSERT_EQ(run(concat({"extract", kBucky, "--iso", "128", "-o", "b.ply", "-q"}, kBuckyLayout)).status, 0);
  const PtyResult r = run_on_pty(concat({"verify", kBucky, "b.ply", "--iso", "128"}, kBuckyLayout), dir_);
  ASSERT_EQ(r.status, 0) << r.terminal;
  EXPECT_NE(r.terminal.find("\rsaddle: reading "), std::string::npos) << r.terminal;
  EXPECT_NE(r.terminal.find("\rsaddle: verifying ["), std::string::npos) << r.terminal;
}

TEST_F(CliProgress, QuietOrNotATerminalDrawsNothing) {
  const PtyResult quiet =
      run_on_pty(concat({"extract", kBucky, "--iso", "128", "-o", "b.ply", "--verify", "-q"}, kBuckyLayout), dir_);
  ASSERT_EQ(quiet.status, 0) << quiet.terminal;
  EXPECT_EQ(quiet.terminal, "");
  ::setenv("SADDLE_PROGRESS_DELAY", "0", 1);
  const CliResult piped = run(concat({"extract", kBucky, "--iso", "128", "-o", "c.ply", "--verify"}, kBuckyLayout));
  ::unsetenv("SADDLE_PROGRESS_DELAY");
  ASSERT_EQ(piped.status, 0) << piped.err;
  EXPECT_EQ(piped.err.find('\r'), std::string::npos) << piped.err;
  EXPECT_EQ(piped.err.find('\033'), std::string::npos) << piped.err;
}

}  // namespace
}  // namespace saddle::test

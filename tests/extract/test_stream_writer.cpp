// The streaming mesh writer (src/io/mesh_stream.hpp): the first section goes into the output
// at a guessed offset and is moved when the guess was wrong; the others are spooled and copied
// after it. Whatever the guess, the bytes are write_mesh's; a write that fails anywhere (in the
// writing thread, or in the final copy) leaves no output and no spool.
#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "extract/view_slab_source.hpp"
#include "extract/scratch_dir.hpp"
#include "extract/volumes.hpp"
#include "io/mesh_stream.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace {

namespace fs = std::filesystem;

using test::bytes_of;
using test::make_scratch_dir;

class StreamWriter : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = make_scratch_dir("saddle-stream-writer-");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  fs::path dir_;
};

// RLIMIT_FSIZE makes write(2) fail with EFBIG past the limit: a full disk's code path, for root
// too.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    previous_signal_ = std::signal(SIGXFSZ, SIG_IGN);
    ::getrlimit(RLIMIT_FSIZE, &previous_);
    rlimit limited = previous_;
    limited.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &limited);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &previous_);
    std::signal(SIGXFSZ, previous_signal_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit previous_{};
  void (*previous_signal_)(int);
};

struct Format {
  const char* name;
  MeshFormat format;
  bool ascii;
};
constexpr Format kFormats[] = {{"ply", MeshFormat::ply, false},
                               {"ascii.ply", MeshFormat::ply, true},
                               {"stl", MeshFormat::stl, false},
                               {"obj", MeshFormat::obj, false},
                               {"off", MeshFormat::off, false}};

// The mesh in parts as the extraction hands them over: part p holds vertices [cut[p],
// cut[p + 1]) and the triangles whose first vertex is smallest there, with the positions from
// cut[p] on (the later ones ride along, as the next layer's do for STL). Its triangles are
// reordered by part, so `mesh` is returned in the order the parts give.
struct Parts {
  Mesh mesh;
  std::vector<Mesh> chunks;
  std::vector<std::size_t> cuts;
};
Parts split(const Mesh& whole, const std::vector<std::size_t>& cuts) {
  Parts p;
  p.mesh = whole;
  p.cuts = cuts;
  const auto part_of = [&](const Triangle& t) {
    const std::uint32_t v = std::min({t[0], t[1], t[2]});
    return static_cast<std::size_t>(std::upper_bound(cuts.begin(), cuts.end(), v) - cuts.begin()) - 1;
  };
  std::stable_sort(p.mesh.triangles.begin(), p.mesh.triangles.end(),
                   [&](const Triangle& a, const Triangle& b) { return part_of(a) < part_of(b); });
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    Mesh c;
    for (std::size_t v = cuts[i]; v < whole.positions.size(); ++v) {
      c.positions.push_back(whole.positions[v]);
      if (whole.has_normals()) c.normals.push_back(whole.normals[v]);
    }
    for (const Triangle& t : p.mesh.triangles)
      if (part_of(t) == i) c.triangles.push_back(t);
    p.chunks.push_back(std::move(c));
  }
  return p;
}

TEST_F(StreamWriter, AWrongHeaderGuessMovesTheFirstSectionAndKeepsTheBytes) {
  ExtractOptions o;
  o.normals = true;
  const Mesh whole = extract(testing::gyroid(40, 2.0), 0.0, o);
  const std::size_t nv = whole.vertex_count();
  ASSERT_GT(nv, 2000u);
  // A first part of a twentieth: taken for the whole mesh (done 1) its counts have a digit
  // fewer; taken for a millionth of it, several more.
  const Parts parts = split(whole, {0, nv / 20, nv / 2, nv});
  struct Guess {
    const char* what;
    double first_done;
    bool moves;
  };
  for (const Guess& g : {Guess{"too small", 1.0, true}, Guess{"too large", 1e-6, true}, Guess{"right", 0.05, false}})
    for (const Format& f : kFormats) {
      SCOPED_TRACE(std::string(f.name) + ", a guess " + g.what);
      // Normals where the format stores them, as the CLI writes them.
      const bool normals = f.format != MeshFormat::stl && f.format != MeshFormat::off;
      Mesh reference = parts.mesh;
      if (!normals) reference.normals.clear();
      MeshWriteOptions w;
      w.format = f.format;
      w.ascii = f.ascii;
      write_mesh(reference, dir_ / (std::string("reference.") + f.name), w);
      const fs::path out = dir_ / (std::string("streamed.") + f.name);
      {
        io::WriteQueue queue;
        io::MeshStreamWriter writer(queue, out, f.format, f.ascii, normals, false);
        for (std::size_t i = 0; i < parts.chunks.size(); ++i) {
          Mesh chunk = parts.chunks[i];
          if (!normals) chunk.normals.clear();
          const double done = i == 0 ? g.first_done : static_cast<double>(parts.cuts[i + 1]) / static_cast<double>(nv);
          writer.add(chunk, parts.cuts[i], parts.cuts[i + 1] - parts.cuts[i], done);
        }
        writer.commit();
        EXPECT_EQ(writer.vertices(), nv);
        EXPECT_EQ(writer.triangles(), whole.triangle_count());
        EXPECT_EQ(writer.bytes_written(), fs::file_size(out));
        // STL's header has one length: its facets never move.
        if (f.format == MeshFormat::stl) {
          EXPECT_FALSE(writer.moved_first_section());
        } else if (g.moves) {
          EXPECT_TRUE(writer.moved_first_section());
        }
      }
      EXPECT_TRUE(bytes_of(out) == bytes_of(dir_ / (std::string("reference.") + f.name)));
      fs::remove(out);
      fs::remove(dir_ / (std::string("reference.") + f.name));
      EXPECT_TRUE(files().empty()) << files().front();
    }
}

// Beside the output's temporary file, one spool per later section: none for STL.
TEST_F(StreamWriter, OnlyTheSectionsAfterTheFirstAreSpooled) {
  struct Case {
    const char* file;
    MeshFormat format;
    bool normals;
    std::size_t files;
  };
  for (const Case& c : {Case{"m.ply", MeshFormat::ply, true, 2}, Case{"m.stl", MeshFormat::stl, false, 1},
                        Case{"m.obj", MeshFormat::obj, true, 3}, Case{"n.obj", MeshFormat::obj, false, 2},
                        Case{"m.off", MeshFormat::off, false, 2}}) {
    SCOPED_TRACE(c.file);
    {
      io::WriteQueue queue;
      io::MeshStreamWriter writer(queue, dir_ / c.file, c.format, false, c.normals, false);
      EXPECT_EQ(files().size(), c.files);
      for (const std::string& f : files()) EXPECT_EQ(f.rfind(std::string(".") + c.file + ".tmp-", 0), 0u) << f;
    }
    EXPECT_TRUE(files().empty()) << "an uncommitted writer removes its files";
  }
}

TEST_F(StreamWriter, AnEmptySurfaceIsAHeaderAlone) {
  const Volume volume = testing::gyroid(16, 1.0);
  for (const Format& f : kFormats) {
    SCOPED_TRACE(f.name);
    StreamTarget t;
    t.iso = 1e6;  // above every sample
    t.path = dir_ / (std::string("empty.") + f.name);
    t.write.format = f.format;
    t.write.ascii = f.ascii;
    testing::VolumeSlabSource source(volume);
    StreamOptions so;
    so.slab_layers = 3;
    (void)extract_stream(source, {t}, {}, so);
    const fs::path reference = dir_ / (std::string("reference.") + f.name);
    write_mesh(Mesh{}, reference, t.write);
    EXPECT_TRUE(bytes_of(t.path) == bytes_of(reference));
  }
}

// Streams the gyroid into `path` under a file size limit; returns the error's problem, or ""
// when it did not fail.
std::string stream_under_limit(const Volume& volume, const fs::path& path, rlim_t limit) {
  StreamTarget t;
  t.path = path;
  testing::VolumeSlabSource source(volume);
  StreamOptions so;
  so.slab_layers = 4;
  const FileSizeLimit cap(limit);
  try {
    (void)extract_stream(source, {t}, {}, so);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.context(), path.string());
    return e.problem();
  }
  return "";
}

TEST_F(StreamWriter, AFullDiskWhileStreamingOrCopyingLeavesNoOutputAndNoSpool) {
  const Volume volume = testing::gyroid(96, 4.0);
  const fs::path out = dir_ / "out.ply";
  // The sizes of the file's parts, from a run without a limit.
  testing::VolumeSlabSource probe(volume);
  StreamTarget t;
  t.path = out;
  const StreamStats st = extract_stream(probe, {t});
  const std::uint64_t size = fs::file_size(out), faces = st.triangles[0] * 13, vertices = st.vertices[0] * 12;
  ASSERT_GT(faces, 4 * (std::uint64_t{1} << 20)) << "a few blocks of faces";
  fs::remove(out);
  // Past the first block: the writing thread fails, the extraction stops at the next part.
  std::string problem = stream_under_limit(volume, out, 1 << 20);
  EXPECT_NE(problem.find("writing failed after"), std::string::npos) << problem;
  EXPECT_NE(problem.find("File too large"), std::string::npos) << problem;
  EXPECT_TRUE(files().empty()) << files().front();
  // The vertices and the spooled faces each fit, the whole file does not: the copy of the faces
  // after the vertices fails at commit.
  const std::uint64_t between = std::max(faces, vertices + 4096) + 4096;
  ASSERT_LT(between, size);
  problem = stream_under_limit(volume, out, between);
  EXPECT_NE(problem.find("File too large"), std::string::npos) << problem;
  EXPECT_TRUE(files().empty()) << files().front();
}

TEST_F(StreamWriter, AFailedWriteOfOneSurfaceRemovesEveryOutput) {
  const Volume volume = testing::gyroid(96, 4.0);
  std::vector<StreamTarget> targets(3);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    targets[i].iso = -0.5 + 0.5 * static_cast<double>(i);
    targets[i].path = dir_ / (std::to_string(i) + ".ply");
  }
  targets[2].path = dir_ / "2.stl";  // the largest file: 50 bytes a facet
  testing::VolumeSlabSource source(volume);
  StreamOptions so;
  so.slab_layers = 5;
  const FileSizeLimit cap(2 << 20);
  try {
    (void)extract_stream(source, targets, {}, so);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_NE(e.problem().find("File too large"), std::string::npos) << e.problem();
  }
  EXPECT_TRUE(files().empty()) << files().front();
}

}  // namespace
}  // namespace saddle

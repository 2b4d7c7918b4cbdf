// The streaming mesh writer's held sections (src/io/mesh_stream.hpp): the sections after the
// first (faces, OBJ normals) are held in memory up to the queue's hold limit and written once
// at their offset when the writer completes; the rest goes to a spool and is copied after them.
// Whatever the limit, the bytes are write_mesh's, the held blocks never pass the limit, and a
// write that fails while the held bytes are written leaves no output and no spool.
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "extract/scratch_dir.hpp"
#include "extract/volumes.hpp"
#include "io/mesh_stream.hpp"
#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle {
namespace {

namespace fs = std::filesystem;

constexpr std::uint64_t kBlock = io::WriteQueue::kBlockBytes;

using test::bytes_of;
using test::make_scratch_dir;

class StreamHold : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ExtractOptions o;
    o.normals = true;
    whole_ = new Mesh(extract(testing::gyroid(96, 4.0), 0.0, o));
  }
  static void TearDownTestSuite() {
    delete whole_;
    whole_ = nullptr;
  }
  void SetUp() override {
    dir_ = make_scratch_dir("saddle-stream-hold-");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> files() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

  // The mesh as four parts, vertices [cut[p], cut[p + 1]) and the triangles whose smallest
  // vertex is there, in that order (the order `reference` is written in).
  struct Parts {
    Mesh reference;
    std::vector<Mesh> chunks;
    std::vector<std::size_t> cuts;
  };
  static Parts parts(bool normals) {
    const Mesh& whole = *whole_;
    const std::size_t nv = whole.vertex_count();
    Parts p;
    p.cuts = {0, nv / 7, nv / 3, nv / 2, nv};
    p.reference = whole;
    if (!normals) p.reference.normals.clear();
    const auto part_of = [&](const Triangle& t) {
      const std::uint32_t v = std::min({t[0], t[1], t[2]});
      return static_cast<std::size_t>(std::upper_bound(p.cuts.begin(), p.cuts.end(), v) - p.cuts.begin()) - 1;
    };
    std::stable_sort(p.reference.triangles.begin(), p.reference.triangles.end(),
                     [&](const Triangle& a, const Triangle& b) { return part_of(a) < part_of(b); });
    for (std::size_t i = 0; i + 1 < p.cuts.size(); ++i) {
      Mesh c;
      for (std::size_t v = p.cuts[i]; v < nv; ++v) {
        c.positions.push_back(whole.positions[v]);
        if (normals) c.normals.push_back(whole.normals[v]);
      }
      for (const Triangle& t : p.reference.triangles)
        if (part_of(t) == i) c.triangles.push_back(t);
      p.chunks.push_back(std::move(c));
    }
    return p;
  }
  static void add_parts(io::MeshStreamWriter& writer, const Parts& p) {
    const double nv = static_cast<double>(p.cuts.back());
    for (std::size_t i = 0; i < p.chunks.size(); ++i)
      writer.add(p.chunks[i], p.cuts[i], p.cuts[i + 1] - p.cuts[i], static_cast<double>(p.cuts[i + 1]) / nv);
  }

  static Mesh* whole_;
  fs::path dir_;
};
Mesh* StreamHold::whole_ = nullptr;

struct Format {
  const char* name;
  MeshFormat format;
  bool ascii;
  bool normals;
};
constexpr Format kFormats[] = {{"ply", MeshFormat::ply, false, true},
                               {"ascii.ply", MeshFormat::ply, true, false},
                               {"stl", MeshFormat::stl, false, false},
                               {"obj", MeshFormat::obj, false, true},
                               {"off", MeshFormat::off, false, false}};

// The bytes of the sections after the first: the file less its header and first section.
std::uint64_t later_sections(const io::MeshStreamWriter& w, const fs::path& file, const Format& f) {
  if (f.format == MeshFormat::stl) return 0;
  (void)w;
  const std::string bytes = bytes_of(file);
  // Where the first face record starts: after the header and every vertex (and, for OBJ, the
  // first "vn" or "f" line).
  std::size_t at = 0;
  if (f.format == MeshFormat::obj) {
    at = bytes.find(f.normals ? "\nvn " : "\nf ") + 1;
  } else {
    std::size_t line = bytes.find(f.format == MeshFormat::ply ? "end_header\n" : "\n") +
                       (f.format == MeshFormat::ply ? 11 : 1);
    if (f.format == MeshFormat::off) line = bytes.find('\n', line) + 1;  // "OFF\n", then the counts
    if (f.ascii || f.format == MeshFormat::off) {
      for (std::size_t v = 0; v < w.vertices(); ++v) line = bytes.find('\n', line) + 1;
    } else {
      line += w.vertices() * (f.normals ? 24 : 12);
    }
    at = line;
  }
  return bytes.size() - at;
}

TEST_F(StreamHold, EveryHoldLimitGivesWriteMeshsBytesAndHoldsNoMoreThanTheLimit) {
  for (const Format& f : kFormats) {
    const Parts p = parts(f.normals);
    MeshWriteOptions w;
    w.format = f.format;
    w.ascii = f.ascii;
    const fs::path reference = dir_ / (std::string("reference.") + f.name);
    write_mesh(p.reference, reference, w);
    // Nothing held (every later byte spooled), two blocks (the rest spooled), room for all.
    for (const std::uint64_t limit : {std::uint64_t{0}, 2 * kBlock, std::uint64_t{1} << 40}) {
      SCOPED_TRACE(std::string(f.name) + ", hold limit " + std::to_string(limit));
      const fs::path out = dir_ / (std::string("streamed.") + f.name);
      {
        io::WriteQueue queue;
        queue.set_hold_limit(limit);
        io::MeshStreamWriter writer(queue, out, f.format, f.ascii, f.normals, false);
        add_parts(writer, p);
        writer.commit();
        EXPECT_LE(queue.held_peak(), limit);
        const std::uint64_t later = later_sections(writer, out, f);
        EXPECT_EQ(writer.held_bytes() + writer.spooled_bytes(), later);
        if (f.format == MeshFormat::stl) {
          EXPECT_EQ(writer.held_bytes(), 0u) << "STL has no later section";
        } else if (limit == 0) {
          EXPECT_EQ(writer.held_bytes(), 0u);
        } else if (limit == 2 * kBlock) {
          ASSERT_GT(later, 3 * kBlock) << "more faces than the limit holds";
          EXPECT_GT(writer.held_bytes(), 0u);
          EXPECT_LE(writer.held_bytes(), 2 * kBlock);
          EXPECT_GT(writer.spooled_bytes(), later - 2 * kBlock - 1);
        } else {
          EXPECT_EQ(writer.spooled_bytes(), 0u) << "written once";
          EXPECT_GT(writer.held_bytes(), 0u);
        }
      }
      EXPECT_TRUE(bytes_of(out) == bytes_of(reference));
      fs::remove(out);
      EXPECT_EQ(files(), std::vector<std::string>{reference.filename().string()}) << "no spool is left";
    }
    fs::remove(reference);
  }
}

TEST_F(StreamHold, AnOutputThatTakesAppendedBytesOnlyGetsTheSameBytes) {
  // A descriptor the writer borrows (standard output's case) cannot be written at offsets:
  // every section is held or spooled, then appended after the header.
  for (const Format& f : kFormats) {
    const Parts p = parts(f.normals);
    MeshWriteOptions w;
    w.format = f.format;
    w.ascii = f.ascii;
    const fs::path reference = dir_ / (std::string("reference.") + f.name);
    write_mesh(p.reference, reference, w);
    for (const std::uint64_t limit : {3 * kBlock, std::uint64_t{1} << 40}) {
      SCOPED_TRACE(std::string(f.name) + ", hold limit " + std::to_string(limit));
      const fs::path out = dir_ / (std::string("appended.") + f.name);
      const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      ASSERT_GE(fd, 0);
      {
        io::WriteQueue queue;
        queue.set_hold_limit(limit);
        io::MeshStreamWriter writer(queue, out, f.format, f.ascii, f.normals, false, fd);
        add_parts(writer, p);
        writer.commit();
        EXPECT_LE(queue.held_peak(), limit);
        EXPECT_GT(writer.held_bytes(), 0u);
        if (limit > 3 * kBlock) {
          EXPECT_EQ(writer.spooled_bytes(), 0u);
        } else {
          EXPECT_GT(writer.spooled_bytes(), 0u);
        }
        EXPECT_EQ(writer.bytes_written(), fs::file_size(out));
      }
      ::close(fd);
      EXPECT_TRUE(bytes_of(out) == bytes_of(reference));
      fs::remove(out);
    }
    fs::remove(reference);
  }
}

TEST_F(StreamHold, TheHoldCheckIsAskedPerArenaAndARefusalSpoolsTheRest) {
  // The resident-memory check of the plan: asked for each arena of held blocks before it is
  // made; refused, the section spools from there on and never asks again.
  const Format f = kFormats[0];
  const Parts p = parts(f.normals);
  const fs::path reference = dir_ / "reference.ply";
  write_mesh(p.reference, reference);
  for (const bool accept : {true, false}) {
    SCOPED_TRACE(accept ? "accepted" : "refused");
    const fs::path out = dir_ / "streamed.ply";
    {
      io::WriteQueue queue;
      queue.set_hold_limit(std::uint64_t{1} << 40);
      int asked = 0;
      queue.set_hold_check([&](std::uint64_t bytes) {
        EXPECT_EQ(bytes, io::WriteQueue::kHeldArenaBytes);
        ++asked;
        return accept;
      });
      io::MeshStreamWriter writer(queue, out, f.format, false, f.normals, false);
      add_parts(writer, p);
      writer.commit();
      EXPECT_EQ(asked, 1) << "one arena holds these faces; a refused section does not ask again";
      EXPECT_EQ(writer.held_bytes() > 0, accept);
      EXPECT_EQ(writer.spooled_bytes() > 0, !accept);
      EXPECT_EQ(writer.held_bytes() + writer.spooled_bytes(), 13 * p.reference.triangle_count());
    }
    EXPECT_TRUE(bytes_of(out) == bytes_of(reference));
    fs::remove(out);
  }
}

TEST_F(StreamHold, AHeldWriteThatFailsLeavesNoOutputAndNoSpool) {
  // RLIMIT_FSIZE makes write(2) fail with EFBIG past the limit (a full disk's code path, for
  // root too): the vertices fit, the held faces written after them do not.
  const Parts p = parts(false);
  const fs::path out = dir_ / "out.ply";
  const std::uint64_t vertices = p.cuts.back() * 12;
  io::WriteQueue queue;
  queue.set_hold_limit(std::uint64_t{1} << 40);
  auto writer = std::make_unique<io::MeshStreamWriter>(queue, out, MeshFormat::ply, false, false, false);
  add_parts(*writer, p);
  void (*previous_signal)(int) = std::signal(SIGXFSZ, SIG_IGN);
  rlimit previous{};
  ::getrlimit(RLIMIT_FSIZE, &previous);
  rlimit limited = previous;
  limited.rlim_cur = vertices + 2 * kBlock;
  ::setrlimit(RLIMIT_FSIZE, &limited);
  try {
    writer->commit();
    ADD_FAILURE() << "the held faces were written past the file size limit";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.context(), out.string());
    EXPECT_NE(e.problem().find("File too large"), std::string::npos) << e.problem();
  }
  ::setrlimit(RLIMIT_FSIZE, &previous);
  std::signal(SIGXFSZ, previous_signal);
  writer.reset();
  EXPECT_TRUE(files().empty()) << files().front();
}

TEST(StreamHoldPlan, SlabsTakeAQuarterOfTheRoomAndTheHeldFacesMostOfTheRest) {
  // 1000 x 1000 cells a layer, uint8: 1 MB of samples and at most 8 MB of records a layer.
  VolumeView geometry;
  geometry.type = ScalarType::u8;
  geometry.dims = {1000, 1000, 2000};
  ExtractOptions options;
  options.threads = 2;
  StreamOptions so;
  so.memory_limit = std::uint64_t{2} << 30;
  const StreamPlan plan = plan_stream(geometry, 1, options, so);
  const std::uint64_t layer = 1000u * 1000u, records = 8 * layer;
  EXPECT_GE(plan.slab_layers, 16) << "at least 8 layers a thread";
  EXPECT_LE(static_cast<std::uint64_t>(plan.slab_layers) * (layer + records), so.memory_limit / 4);
  EXPECT_GT(plan.hold_bytes, so.memory_limit / 3);
  EXPECT_LE(plan.estimated_peak, so.memory_limit);
  EXPECT_GE(plan.estimated_peak, plan.hold_bytes + plan.output_bytes + plan.slab_bytes);
  // At the smallest limit that works, one layer a slab and nothing held: the minimum is the
  // same with or without held faces.
  so.memory_limit = plan.minimum_limit + (std::uint64_t{1} << 20);
  const StreamPlan tight = plan_stream(geometry, 1, options, so);
  EXPECT_LE(tight.slab_layers, 2);
  EXPECT_EQ(tight.hold_bytes, 0u);
  EXPECT_LE(tight.estimated_peak, so.memory_limit);
  // Without a limit nothing is held: every later section is spooled.
  EXPECT_EQ(plan_stream(geometry, 1, options, StreamOptions{}).hold_bytes, 0u);
}

}  // namespace
}  // namespace saddle

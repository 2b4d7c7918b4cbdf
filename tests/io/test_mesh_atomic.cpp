// The atomic-output guarantee (src/io/atomic_file.hpp): a write either replaces the target
// with the complete new file or throws Error(output) and leaves the directory exactly as it
// was: no partial target, no temporary file, an existing target byte for byte unchanged.
#include <sys/resource.h>
#include <sys/stat.h>

#include <csignal>
#include <thread>

#include "io/atomic_file.hpp"
#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

Mesh big_mesh(std::size_t triangles) {
  Mesh m;
  for (std::size_t i = 0; i < triangles + 2; ++i) {
    m.positions.push_back({static_cast<float>(i), 1, 2});
  }
  for (std::uint32_t t = 0; t < triangles; ++t) m.triangles.push_back({t, t + 1, t + 2});
  return m;
}

template <class F>
Error expect_output_error(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output) << e.what();
    return e;
  }
  ADD_FAILURE() << "expected Error(output)";
  return Error(ErrorCode::internal, "", "");
}

TEST(AtomicWrite, SuccessLeavesOnlyTheTarget) {
  ScratchDir dir;
  write_mesh(cube_mesh(), dir / "cube.ply");
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"cube.ply"}));
  EXPECT_EQ(read_mesh(dir / "cube.ply").triangles, cube_triangles());
}

TEST(AtomicWrite, NewFileGetsOrdinaryPermissions) {
  ScratchDir dir;
  const mode_t old = ::umask(022);
  write_mesh(cube_mesh(), dir / "cube.obj");
  ::umask(old);
  struct stat info {};
  ASSERT_EQ(::stat((dir / "cube.obj").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0644u);
}

TEST(AtomicWrite, ReplacedFileKeepsItsPermissions) {
  ScratchDir dir;
  write_bytes(dir / "private.ply", "old");
  fs::permissions(dir / "private.ply", fs::perms::owner_read | fs::perms::owner_write);
  write_mesh(cube_mesh(), dir / "private.ply");
  EXPECT_EQ(fs::status(dir / "private.ply").permissions(),
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(read_mesh(dir / "private.ply").triangles, cube_triangles());
}

TEST(AtomicWrite, MissingDirectoryIsAnOutputErrorAndCreatesNothing) {
  ScratchDir dir;
  const fs::path target = dir / "no" / "such" / "dir" / "m.ply";
  const Error e = expect_output_error([&] { write_mesh(cube_mesh(), target); });
  EXPECT_EQ(e.context(), target.string());
  EXPECT_NE(e.problem().find("No such file or directory"), std::string::npos) << e.problem();
  EXPECT_FALSE(e.hint().empty());
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicWrite, ParentThatIsAFileIsAnOutputError) {
  ScratchDir dir;
  write_bytes(dir / "file", "x");
  const Error e = expect_output_error([&] { write_mesh(cube_mesh(), dir / "file" / "m.stl"); });
  EXPECT_NE(e.problem().find("Not a directory"), std::string::npos) << e.problem();
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"file"}));
}

TEST(AtomicWrite, UnwritableDirectoryIsAnOutputError) {
  // /proc accepts no new files, even from root (for whom permission bits mean nothing).
  const Error e = expect_output_error([] { write_mesh(cube_mesh(), "/proc/saddle-test.ply"); });
  EXPECT_NE(e.problem().find("temporary file"), std::string::npos) << e.problem();
  EXPECT_FALSE(fs::exists("/proc/saddle-test.ply"));
}

TEST(AtomicWrite, DirectoryWithoutWritePermissionIsAnOutputError) {
  if (::geteuid() == 0) GTEST_SKIP() << "root may write into any directory";
  ScratchDir dir;
  fs::create_directory(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  const Error e = expect_output_error([&] { write_mesh(cube_mesh(), dir / "ro" / "m.ply"); });
  EXPECT_NE(e.problem().find("Permission denied"), std::string::npos) << e.problem();
  fs::permissions(dir / "ro", fs::perms::owner_all);
  EXPECT_TRUE(fs::is_empty(dir / "ro"));
}

// RLIMIT_FSIZE makes write(2) fail with EFBIG past the limit: the same code path as a full disk,
// reachable without one, for root too.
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

 private:
  rlimit previous_{};
  void (*previous_signal_)(int);
};

TEST(AtomicWrite, FailedWriteLeavesTheExistingTargetUntouched) {
  ScratchDir dir;
  for (const char* name : {"m.ply", "m.obj", "m.stl", "m.off"}) {
    SCOPED_TRACE(name);
    const std::string original = "the previous contents, which must survive\n";
    write_bytes(dir / name, original);
    const Mesh mesh = big_mesh(200000);  // megabytes in every format
    {
      const FileSizeLimit limit(64 * 1024);
      const Error e = expect_output_error([&] { write_mesh(mesh, dir / name); });
      EXPECT_NE(e.problem().find("writing failed after"), std::string::npos) << e.problem();
      EXPECT_NE(e.problem().find("too large"), std::string::npos) << e.problem();  // EFBIG
    }
    EXPECT_EQ(read_bytes(dir / name), original);
  }
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"m.ply", "m.obj", "m.stl", "m.off"}));
}

TEST(AtomicWrite, FailedWriteOfANewFileLeavesNoFile) {
  ScratchDir dir;
  {
    const FileSizeLimit limit(10000);
    MeshWriteOptions ascii;
    ascii.ascii = true;
    expect_output_error([&] { write_mesh(big_mesh(5000), dir / "new.ply", ascii); });
  }
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicWrite, FullDeviceIsAnOutputError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  MeshWriteOptions options;
  options.format = MeshFormat::ply;
  const Error e = expect_output_error([&] { write_mesh(big_mesh(100000), "/dev/full", options); });
  EXPECT_EQ(e.context(), "/dev/full");
  EXPECT_NE(e.problem().find("No space left on device"), std::string::npos) << e.problem();
  EXPECT_TRUE(fs::is_character_file("/dev/full")) << "the device must not be replaced";
}

TEST(AtomicWrite, DevicesAreWrittenInPlaceNotReplaced) {
  MeshWriteOptions options;
  options.format = MeshFormat::stl;
  write_mesh(cube_mesh(), "/dev/null", options);
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST(AtomicWrite, TargetThatIsADirectoryIsAnOutputError) {
  ScratchDir dir;
  fs::create_directory(dir / "m.ply");
  const Error e = expect_output_error([&] { write_mesh(cube_mesh(), dir / "m.ply"); });
  EXPECT_NE(e.problem().find("directory"), std::string::npos) << e.problem();
  EXPECT_TRUE(fs::is_directory(dir / "m.ply"));
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"m.ply"}));
}

TEST(AtomicWrite, FailedRenameRemovesTheTemporaryFile) {
  ScratchDir dir;
  const fs::path target = dir / "report.json";
  const Error e = expect_output_error([&] {
    io::write_file_atomically(target, [&](io::AtomicFile& out) {
      out.write(std::string_view("{}\n"));
      fs::create_directory(target);  // appears between the check and the rename
      fs::create_directory(target / "occupied");
    });
  });
  EXPECT_NE(e.problem().find("cannot rename"), std::string::npos) << e.problem();
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"report.json"}));
  EXPECT_TRUE(fs::is_directory(target));
}

TEST(AtomicWrite, ExceptionFromTheProducerPropagatesAndRemovesTheTemporaryFile) {
  ScratchDir dir;
  write_bytes(dir / "out.txt", "old");
  EXPECT_THROW(io::write_file_atomically(dir / "out.txt",
                                         [](io::AtomicFile& out) {
                                           out.write(std::string_view("partial"));
                                           throw std::runtime_error("producer failed");
                                         }),
               std::runtime_error);
  EXPECT_EQ(read_bytes(dir / "out.txt"), "old");
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"out.txt"}));
}

TEST(AtomicWrite, WholeContentsOverload) {
  ScratchDir dir;
  io::write_file_atomically(dir / "a.json", std::string_view("{\"ok\": true}\n"));
  EXPECT_EQ(read_bytes(dir / "a.json"), "{\"ok\": true}\n");
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"a.json"}));
}

TEST(AtomicWrite, LargeAndSmallWritesKeepTheirOrder) {
  ScratchDir dir;
  std::string expected;
  io::write_file_atomically(dir / "mix.bin", [&](io::AtomicFile& out) {
    for (int i = 0; i < 50; ++i) {
      const std::string piece(i % 7 == 0 ? 3 << 20 : 1000 + i, static_cast<char>('a' + i % 26));
      out.write(piece);
      expected += piece;
    }
    EXPECT_EQ(out.bytes_written(), expected.size());
  });
  EXPECT_EQ(read_bytes(dir / "mix.bin"), expected);
}

// Every write call goes through a 256 KiB buffer of the calling thread (atomic_file.cpp):
// writes of any length, appended or at offsets, from two threads at once into two files, give
// exactly their bytes.
TEST(AtomicWrite, WritesLongerThanTheBounceBufferKeepEveryByte) {
  ScratchDir dir;
  const auto pattern = [](std::size_t n, unsigned seed) {
    std::string s(n, '\0');
    for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 2654435761u + seed) >> 13);
    return s;
  };
  const auto write_one = [&](const fs::path& path, unsigned seed, std::string& expected) {
    io::write_file_atomically(path, [&](io::AtomicFile& out) {
      const std::string head = pattern((5 << 20) + 4097, seed);
      out.write(head);  // appended, 20 pieces and a short one
      const std::string placed = pattern((1 << 18) * 3 + 1, seed + 1);
      out.write_at(placed.data(), placed.size(), 1000);  // over the head, at an unaligned offset
      const std::string tail = pattern(777, seed + 2);
      out.write(tail);
      expected = head;
      expected.replace(1000, placed.size(), placed);
      expected += tail;
      EXPECT_EQ(out.bytes_written(), head.size() + placed.size() + tail.size());
    });
  };
  std::string a, b;
  std::thread other([&] { write_one(dir / "b.bin", 7, b); });
  write_one(dir / "a.bin", 3, a);
  other.join();
  EXPECT_EQ(read_bytes(dir / "a.bin"), a);
  EXPECT_EQ(read_bytes(dir / "b.bin"), b);
}

TEST(AtomicWrite, SymbolicLinkIsFollowedAndKept) {
  ScratchDir dir;
  fs::create_directory(dir / "real");
  write_bytes(dir / "real" / "mesh.off", "old");
  fs::create_symlink(dir / "real" / "mesh.off", dir / "latest.off");
  write_mesh(cube_mesh(), dir / "latest.off");
  EXPECT_TRUE(fs::is_symlink(dir / "latest.off"));
  EXPECT_EQ(read_mesh(dir / "real" / "mesh.off").triangles, cube_triangles());
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"latest.off", "real"}));
  EXPECT_EQ(fs::directory_iterator(dir / "real")->path().filename(), "mesh.off");
}

TEST(AtomicWrite, ConcurrentWritersOfOneTargetNeverMixTheirBytes) {
  ScratchDir dir;
  const fs::path target = dir / "shared.txt";
  std::vector<std::string> contents;
  for (int i = 0; i < 8; ++i) {
    contents.push_back(std::string(300000 + i, static_cast<char>('A' + i)));
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      for (int k = 0; k < 5; ++k) io::write_file_atomically(target, contents[i]);
    });
  }
  for (auto& t : threads) t.join();
  const std::string result = read_bytes(target);
  EXPECT_NE(std::find(contents.begin(), contents.end(), result), contents.end());
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"shared.txt"}));
}

TEST(AtomicWrite, EmptyFileNameIsAnOutputError) {
  const Error e = expect_output_error([] { io::write_file_atomically("somewhere/", "x"); });
  EXPECT_NE(e.problem().find("names no file"), std::string::npos) << e.problem();
}

}  // namespace
}  // namespace saddle::test

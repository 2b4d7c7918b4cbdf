// Where outputs go (resolve_output), what the signal-time cleanup removes
// (remove_unfinished_outputs), writing to an open descriptor, and the list of files a volume
// read opened (VolumeInfo::files), which the CLI uses to refuse outputs over inputs.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <thread>

#include "io/atomic_file.hpp"
#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

TEST(OutputDestination, RegularFileIsItself) {
  ScratchDir dir;
  write_bytes(dir / "m.ply", "x");
  const OutputDestination d = resolve_output(dir / "m.ply");
  EXPECT_EQ(d.file, dir / "m.ply");
  EXPECT_TRUE(d.exists);
  EXPECT_FALSE(d.in_place);
}

TEST(OutputDestination, MissingFileIsToBeCreated) {
  ScratchDir dir;
  const OutputDestination d = resolve_output(dir / "new.ply");
  EXPECT_EQ(d.file, dir / "new.ply");
  EXPECT_FALSE(d.exists);
  EXPECT_FALSE(d.in_place);
}

TEST(OutputDestination, ChainOfLinksEndsAtTheTarget) {
  ScratchDir dir;
  fs::create_directory(dir / "real");
  write_bytes(dir / "real" / "m.ply", "x");
  fs::create_symlink("real/m.ply", dir / "one");
  fs::create_symlink(dir / "one", dir / "two");
  const OutputDestination d = resolve_output(dir / "two");
  EXPECT_EQ(d.file, dir / "real" / "m.ply");
  EXPECT_TRUE(d.exists);
  EXPECT_FALSE(d.in_place);
}

TEST(OutputDestination, DanglingLinkNamesTheFileToCreate) {
  ScratchDir dir;
  fs::create_symlink("later.ply", dir / "link.ply");
  const OutputDestination d = resolve_output(dir / "link.ply");
  EXPECT_EQ(d.file, dir / "later.ply");
  EXPECT_FALSE(d.exists);
}

TEST(OutputDestination, LinkLoopIsAnOutputError) {
  ScratchDir dir;
  fs::create_symlink("b", dir / "a");
  fs::create_symlink("a", dir / "b");
  try {
    resolve_output(dir / "a");
    ADD_FAILURE() << "no error for a link loop";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.problem(), "more than 40 symbolic links to follow (a link loop?)");
  }
  EXPECT_THROW(write_mesh(cube_mesh(), dir / "a", {MeshFormat::ply, false, {}}), Error);
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"a", "b"}));
}

TEST(OutputDestination, DevicesAndLinksToThemAreWrittenInPlace) {
  ScratchDir dir;
  fs::create_symlink("/dev/null", dir / "null");
  for (const fs::path& p : {fs::path("/dev/null"), dir / "null"}) {
    const OutputDestination d = resolve_output(p);
    EXPECT_TRUE(d.in_place) << p;
    EXPECT_EQ(d.file, "/dev/null") << p;
  }
}

TEST(OutputDestination, ProcMagicLinksAreWrittenInPlaceUnderTheirOwnName) {
  // /dev/stdout -> /proc/self/fd/1 -> whatever the shell opened: never resolved further, or a
  // rename would replace the shell's file (or, as root, the /dev/stdout link itself).
  ScratchDir dir;
  const int fd = ::open((dir / "shell.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::write(fd, "shell:", 6), 6);
  const fs::path by_fd = "/proc/self/fd/" + std::to_string(fd);
  const OutputDestination d = resolve_output(by_fd);
  EXPECT_TRUE(d.in_place);
  EXPECT_EQ(d.file, by_fd);
  write_text_file(by_fd, "through the descriptor\n");
  ::close(fd);
  EXPECT_EQ(read_bytes(dir / "shell.txt"), "shell:through the descriptor\n");
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"shell.txt"}));
  if (fs::is_symlink("/dev/stdout")) {
    EXPECT_TRUE(resolve_output("/dev/stdout").in_place);
  }
}

TEST(OutputDestination, FifoIsWrittenInPlace) {
  ScratchDir dir;
  ASSERT_EQ(::mkfifo((dir / "pipe").c_str(), 0600), 0);
  EXPECT_TRUE(resolve_output(dir / "pipe").in_place);
  std::string received;
  std::thread reader([&] { received = read_bytes(dir / "pipe"); });
  write_text_file(dir / "pipe", "{\"ok\": true}\n");
  reader.join();
  EXPECT_EQ(received, "{\"ok\": true}\n");
  struct stat s {};
  ASSERT_EQ(::lstat((dir / "pipe").c_str(), &s), 0);
  EXPECT_TRUE(S_ISFIFO(s.st_mode));
}

TEST(OutputDestination, TextThroughALinkToDevNullKeepsTheLink) {
  ScratchDir dir;
  fs::create_symlink("/dev/null", dir / "stats.json");
  write_text_file(dir / "stats.json", "{}\n");
  EXPECT_TRUE(fs::is_symlink(dir / "stats.json"));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"stats.json"}));
}

TEST(OutputDestination, TextThroughALinkReplacesTheTargetInItsOwnDirectory) {
  ScratchDir dir;
  fs::create_directory(dir / "a");
  fs::create_directory(dir / "b");
  write_bytes(dir / "b" / "s.json", "old");
  fs::create_symlink("../b/s.json", dir / "a" / "s.json");
  write_text_file(dir / "a" / "s.json", "new");
  EXPECT_TRUE(fs::is_symlink(dir / "a" / "s.json"));
  EXPECT_EQ(read_bytes(dir / "b" / "s.json"), "new");
  EXPECT_EQ(fs::directory_iterator(dir / "b")->path().filename(), "s.json");
}

// ---- signal-time cleanup -------------------------------------------------------------------

TEST(UnfinishedOutputs, CleanupRemovesEveryOpenTemporaryFileAndNothingElse) {
  ScratchDir dir;
  write_bytes(dir / "done.ply", "kept");
  {
    io::AtomicFile first(dir / "a.ply");
    io::AtomicFile second(dir / "b.json");
    first.write(std::string_view("partial"));
    EXPECT_EQ(dir.entries().size(), 3u);
    remove_unfinished_outputs();
    EXPECT_EQ(dir.entries(), (std::set<std::string>{"done.ply"}));
  }
  EXPECT_EQ(dir.entries(), (std::set<std::string>{"done.ply"}));
}

TEST(UnfinishedOutputs, CommittedAndDiscardedFilesAreNoLongerListed) {
  ScratchDir dir;
  io::write_file_atomically(dir / "one.txt", "1");
  { io::AtomicFile dropped(dir / "two.txt"); }
  write_bytes(dir / ".two.txt.tmp-1-1", "not ours: only listed files are removed");
  remove_unfinished_outputs();
  EXPECT_EQ(dir.entries(), (std::set<std::string>{".two.txt.tmp-1-1", "one.txt"}));
  // The slots are reusable: many more files than the registry holds, one after the other.
  for (int i = 0; i < 200; ++i) io::write_file_atomically(dir / "one.txt", std::to_string(i));
  EXPECT_EQ(read_bytes(dir / "one.txt"), "199");
}

// ---- writing to a descriptor -----------------------------------------------------------------

TEST(MeshToDescriptor, WritesTheSameBytesAsAFileAndLeavesTheDescriptorOpen) {
  ScratchDir dir;
  MeshWriteOptions options;
  options.format = MeshFormat::ply;
  write_mesh(cube_mesh(), dir / "file.ply", options);
  const int fd = ::open((dir / "fd.ply").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  write_mesh_to_descriptor(cube_mesh(), fd, "standard output", options);
  EXPECT_EQ(::write(fd, "!", 1), 1) << "the descriptor was closed";
  ::close(fd);
  EXPECT_EQ(read_bytes(dir / "fd.ply"), read_bytes(dir / "file.ply") + "!");
}

TEST(MeshToDescriptor, FormatIsRequired) {
  try {
    write_mesh_to_descriptor(cube_mesh(), STDOUT_FILENO, "standard output", {});
    ADD_FAILURE() << "no error without a format";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::usage);
    EXPECT_EQ(e.context(), "standard output");
  }
}

TEST(MeshToDescriptor, FailedWriteNamesTheDestination) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const int fd = ::open("/dev/full", O_WRONLY);
  ASSERT_GE(fd, 0);
  try {
    write_mesh_to_descriptor(cube_mesh(), fd, "standard output", {MeshFormat::stl, false, {}});
    ADD_FAILURE() << "no error on a full device";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::output);
    EXPECT_EQ(e.context(), "standard output");
  }
  ::close(fd);
}

// ---- the files a volume read opened ----------------------------------------------------------

const std::string kEight("\x00\x01\x02\x03\x04\x05\x06\x07", 8);

std::vector<fs::path> files_read(const fs::path& volume, const VolumeLayout& layout = {}) {
  VolumeInfo info;
  read_volume(volume, layout, &info);
  return info.files;
}

TEST(VolumeFilesRead, RawIsTheFileItself) {
  ScratchDir dir;
  write_bytes(dir / "v.raw", kEight);
  VolumeLayout layout;
  layout.dims = Index3{2, 2, 2};
  layout.type = ScalarType::u8;
  EXPECT_EQ(files_read(dir / "v.raw", layout), std::vector<fs::path>{dir / "v.raw"});
}

TEST(VolumeFilesRead, NrrdDetachedDataFileIsListedOnce) {
  ScratchDir dir;
  write_bytes(dir / "v.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
              "data file: d.bin\n\n");
  write_bytes(dir / "d.bin", kEight);
  EXPECT_EQ(files_read(dir / "v.nhdr"), (std::vector<fs::path>{dir / "v.nhdr", dir / "d.bin"}));
}

TEST(VolumeFilesRead, NrrdNumberedSeriesListsEveryFile) {
  ScratchDir dir;
  write_bytes(dir / "v.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
              "data file: s%02d.bin 1 2 1\n\n");
  write_bytes(dir / "s01.bin", kEight.substr(0, 4));
  write_bytes(dir / "s02.bin", kEight.substr(4));
  EXPECT_EQ(files_read(dir / "v.nhdr"),
            (std::vector<fs::path>{dir / "v.nhdr", dir / "s01.bin", dir / "s02.bin"}));
}

TEST(VolumeFilesRead, NrrdListWithAnAbsoluteNameListsEveryFile) {
  ScratchDir dir;
  fs::create_directory(dir / "elsewhere");
  write_bytes(dir / "v.nhdr",
              "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
              "data file: LIST\na.bin\n" +
                  (dir / "elsewhere" / "b.bin").string() + "\n");
  write_bytes(dir / "a.bin", kEight.substr(0, 4));
  write_bytes(dir / "elsewhere" / "b.bin", kEight.substr(4));
  EXPECT_EQ(files_read(dir / "v.nhdr"),
            (std::vector<fs::path>{dir / "v.nhdr", dir / "a.bin", dir / "elsewhere" / "b.bin"}));
}

TEST(VolumeFilesRead, MetaImageDataFileAndListAreListed) {
  ScratchDir dir;
  write_bytes(dir / "one.mhd",
              "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
              "ElementDataFile = one.raw\n");
  write_bytes(dir / "one.raw", kEight);
  EXPECT_EQ(files_read(dir / "one.mhd"),
            (std::vector<fs::path>{dir / "one.mhd", dir / "one.raw"}));
  write_bytes(dir / "list.mhd",
              "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
              "ElementDataFile = LIST 2D\nl0.raw\nl1.raw\n");
  write_bytes(dir / "l0.raw", kEight.substr(0, 4));
  write_bytes(dir / "l1.raw", kEight.substr(4));
  EXPECT_EQ(files_read(dir / "list.mhd"),
            (std::vector<fs::path>{dir / "list.mhd", dir / "l0.raw", dir / "l1.raw"}));
}

TEST(VolumeFilesRead, AttachedDataIsOnlyTheHeaderFile) {
  ScratchDir dir;
  write_bytes(dir / "v.mha",
              "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
              "ElementDataFile = LOCAL\n" +
                  kEight);
  EXPECT_EQ(files_read(dir / "v.mha"), std::vector<fs::path>{dir / "v.mha"});
}

}  // namespace
}  // namespace saddle::test

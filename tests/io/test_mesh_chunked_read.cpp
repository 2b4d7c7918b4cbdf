// The PLY, OBJ, STL and OFF readers go through the file in chunks (io::ChunkReader), never
// holding it whole. Whatever the chunk size, every fixture — good, malformed and the fuzzers'
// findings — and every prefix of the good ones reads to the same mesh, or fails with the same
// error (code, problem, hint, file), as with one chunk holding the whole file: chunk
// boundaries inside lines, records, lists and numbers change nothing.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "io/mesh_formats.hpp"
#include "saddle/io.hpp"
#include "test_mesh_support.hpp"

namespace saddle::test {
namespace {

template <class T>
void append(std::string& out, const std::vector<T, UninitializedAllocator<T>>& items) {
  out += std::to_string(items.size()) + ":";
  out.append(reinterpret_cast<const char*>(items.data()), items.size() * sizeof(T));
}

// What read_mesh makes of `path`: the mesh's arrays byte for byte, or the error's every field.
std::string outcome(const fs::path& path, std::size_t chunk) {
  const ChunkSize scope(chunk);
  try {
    const Mesh mesh = read_mesh(path);
    std::string out = "mesh ";
    append(out, mesh.positions);
    append(out, mesh.normals);
    append(out, mesh.values);
    append(out, mesh.triangles);
    return out;
  } catch (const Error& e) {
    return "error " + std::to_string(static_cast<int>(e.code())) + " " + e.context() + " | " + e.problem() + " | " +
           e.hint();
  }
}

bool streamed_format(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext != ".vtp" && ext != ".glb";
}

std::vector<fs::path> fixtures() {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(mesh_data(""))) {
    if (e.is_regular_file() && e.path().extension() != ".py" && e.path().extension() != ".md" &&
        streamed_format(e.path()))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

constexpr std::size_t kWhole = std::size_t{1} << 30;  // one chunk holds every fixture

TEST(MeshChunkedRead, EveryFixtureReadsTheSameWithEveryChunkSize) {
  const std::vector<fs::path> files = fixtures();
  ASSERT_GT(files.size(), 100u);
  std::size_t meshes = 0, errors = 0;
  for (const fs::path& file : files) {
    const std::string whole = outcome(file, kWhole);
    (whole.starts_with("mesh") ? meshes : errors) += 1;
    std::vector<std::size_t> sizes{2, 3, 5, 64, 4096, 0};
    if (fs::file_size(file) < 16384) sizes.push_back(1);
    for (std::size_t chunk : sizes) EXPECT_EQ(outcome(file, chunk), whole) << file << ", chunks of " << chunk;
  }
  EXPECT_GT(meshes, 10u);
  EXPECT_GT(errors, 30u);
}

TEST(MeshChunkedRead, EveryPrefixOfTheGoodFixturesReadsTheSameWithSmallChunks) {
  ScratchDir dir;
  std::size_t cut = 0;
  for (const char* name : {"ply/vtk_binary_le.ply", "ply/big_endian_double_quads.ply", "ply/ascii_normals_values.ply",
                           "ply/tristrips.ply", "obj/cube_corner_forms.obj", "stl/binary_cube.stl", "stl/ascii_square.stl",
                           "off/cube_comments.off"}) {
    const fs::path source = mesh_data(name);
    ASSERT_TRUE(fs::exists(source)) << source;
    const std::string bytes = read_bytes(source);
    const fs::path prefix = dir / (std::string("prefix") + source.extension().string());
    for (std::size_t n = 0; n <= bytes.size(); n += std::max<std::size_t>(1, bytes.size() / 97)) {
      write_bytes(prefix, bytes.substr(0, n));
      const std::string whole = outcome(prefix, kWhole);
      EXPECT_EQ(outcome(prefix, 3), whole) << name << " cut at " << n;
      EXPECT_EQ(outcome(prefix, 17), whole) << name << " cut at " << n;
      ++cut;
    }
  }
  EXPECT_GT(cut, 300u);
}

// A line longer than the chunk grows the window to hold it; the mesh is the same.
TEST(MeshChunkedRead, ALineLongerThanTheChunkIsReadWhole) {
  ScratchDir dir;
  const fs::path obj = dir / "long.obj";
  write_bytes(obj, "# " + std::string(10000, 'x') + "\nv 0 0 0\nv 1 0 0\nv 0 1 " + std::string(5000, '0') +
                       "1\nf 1 2 3\n");
  const std::string whole = outcome(obj, kWhole);
  ASSERT_TRUE(whole.starts_with("mesh")) << whole;
  EXPECT_EQ(outcome(obj, 64), whole);
  EXPECT_EQ(outcome(obj, 1), whole);
}

}  // namespace
}  // namespace saddle::test

// libFuzzer target for the mesh readers (LLVMFuzzerTestOneInput, llvm.org/docs/LibFuzzer).
//
// read_mesh takes a path, so each input is written to a file and read back through the public
// API, exactly as the command-line tool would. Every outcome but a mesh or a saddle::Error is a
// bug: a crash, a sanitizer report, another exception type, or a mesh whose indices point
// outside it.
//
// Built once per reader family by defining SADDLE_FUZZ_MESH_EXTENSION (".ply", ".obj", ".stl",
// ".off", ".vtp", ".glb"), so that the fuzzer spends its time inside one parser; without it the
// first byte of the input picks the family, which lets one target cover all of them.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace {

std::string scratch_path(const char* extension) {
  // /dev/shm keeps the per-input file in memory; fall back to the temporary directory.
  const std::filesystem::path folder =
      std::filesystem::is_directory("/dev/shm") ? std::filesystem::path("/dev/shm")
                                                : std::filesystem::temp_directory_path();
  return (folder / ("saddle-fuzz-mesh-" + std::to_string(::getpid()) + extension)).string();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
#ifdef SADDLE_FUZZ_MESH_EXTENSION
  static const std::string path = scratch_path(SADDLE_FUZZ_MESH_EXTENSION);
#else
  static const char* const kExtensions[] = {".ply", ".obj", ".stl", ".off", ".vtp", ".glb", ".bin"};
  if (size == 0) return 0;
  static const std::string paths[] = {scratch_path(kExtensions[0]), scratch_path(kExtensions[1]),
                                      scratch_path(kExtensions[2]), scratch_path(kExtensions[3]),
                                      scratch_path(kExtensions[4]), scratch_path(kExtensions[5]),
                                      scratch_path(kExtensions[6])};
  const std::string& path = paths[data[0] % 7];  // ".bin": recognised by content
  ++data;
  --size;
#endif
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, file) != size) std::abort();
  if (std::fclose(file) != 0) std::abort();

  try {
    const saddle::Mesh mesh = saddle::read_mesh(path);
    const std::size_t vertices = mesh.vertex_count();
    for (const saddle::Triangle& t : mesh.triangles) {
      if (t[0] >= vertices || t[1] >= vertices || t[2] >= vertices) std::abort();
    }
    if (mesh.has_normals() && mesh.normals.size() != vertices) std::abort();
    if (mesh.has_values() && mesh.values.size() != vertices) std::abort();
  } catch (const saddle::Error& e) {
    if (e.code() != saddle::ErrorCode::bad_input && e.code() != saddle::ErrorCode::too_large) {
      std::abort();
    }
  }
  return 0;
}

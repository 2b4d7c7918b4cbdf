// bench_verify — times saddle::verify_mesh on white noise, the worst case for it (every cell
// crossed or nearly, many ambiguous cells, millions of triangles).
//
//   bench_verify [N=128] [threads=0] [mesh.ply]
//
// Builds an N^3 float32 volume of uniform white noise in [-1, 1] (fixed seed), threshold 0.
// Without a mesh argument it meshes the volume with saddle::extract; with one it verifies that
// mesh instead (it must come from the same volume: `bench_verify N 0 --write-volume noise.raw`
// writes it, raw little-endian float32, x fastest, for other programs to mesh). Prints the
// times, rates (triangles per second) and the verify report.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/verify.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

long peak_rss_kib() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmHWM:") {
      long kib = 0;
      status >> kib;
      return kib;
    }
    std::getline(status, key);
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::int64_t n = argc > 1 ? std::atoll(argv[1]) : 128;
    const int threads = argc > 2 ? std::atoi(argv[2]) : 0;
    const std::string third = argc > 3 ? argv[3] : "";
    if (n < 2) {
      std::fprintf(stderr, "usage: bench_verify [N>=2] [threads] [mesh.ply | --write-volume path]\n");
      return 1;
    }
    saddle::Volume volume({n, n, n}, saddle::ScalarType::f32, "white noise");
    std::mt19937_64 rng(20240612);
    std::uniform_real_distribution<float> value(-1.0f, 1.0f);
    float* samples = volume.data<float>();
    for (std::uint64_t i = 0; i < volume.sample_count(); ++i) samples[i] = value(rng);

    if (third == "--write-volume") {
      if (argc < 5) throw saddle::Error(saddle::ErrorCode::usage, "bench_verify", "--write-volume needs a path");
      std::ofstream out(argv[4], std::ios::binary);
      out.write(reinterpret_cast<const char*>(samples), static_cast<std::streamsize>(volume.byte_count()));
      std::printf("wrote %s (%lld^3 float32, little-endian, x fastest)\n", argv[4], static_cast<long long>(n));
      return 0;
    }

    saddle::Mesh mesh;
    const auto t_mesh = std::chrono::steady_clock::now();
    std::string source;
    if (third.empty()) {
      saddle::ExtractOptions options;
      options.threads = threads;
      mesh = saddle::extract(volume, 0.0, options);
      source = "saddle::extract";
    } else {
      mesh = saddle::read_mesh(third);
      source = third;
    }
    const double mesh_seconds = seconds_since(t_mesh);
    std::printf("volume %lld^3 white noise; mesh from %s: %zu vertices, %zu triangles in %.3f s\n",
                static_cast<long long>(n), source.c_str(), mesh.vertex_count(), mesh.triangle_count(), mesh_seconds);

    saddle::VerifyOptions options;
    options.threads = threads;
    options.index_coords = false;  // origin 0, spacing 1: world = index
    const auto t_verify = std::chrono::steady_clock::now();
    const saddle::VerifyReport report = saddle::verify_mesh(volume, 0.0, mesh, options);
    const double verify_seconds = seconds_since(t_verify);
    std::printf("%s", report.text().c_str());
    std::printf("verify: %.3f s, %.2f M triangles/s, %.2f M cells/s, peak RSS %.1f MiB (threads %d)\n", verify_seconds,
                static_cast<double>(mesh.triangle_count()) / verify_seconds / 1e6,
                static_cast<double>((n - 1) * (n - 1) * (n - 1)) / verify_seconds / 1e6,
                static_cast<double>(peak_rss_kib()) / 1024.0, threads);
    return report.passed() ? 0 : 2;
  } catch (const saddle::Error& e) {
    std::fprintf(stderr, "bench_verify: %s\n", e.what());
    return 1;
  }
}

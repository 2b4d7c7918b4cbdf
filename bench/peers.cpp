// saddle_bench: one extraction configuration per invocation, timed in-process, printed as a
// JSON line. The driver (run_bench.py) runs the matrix in fresh processes so that the first
// run of each is a cold run and peak memory belongs to one method.
//
//   saddle_bench --volume gyroid|sphere|marschner-lobb|smoothed-noise|white-noise|FILE
//                [--n 256] [--iso T] --method saddle|greedy|mc|vtk-flying-edges|vtk-marching-cubes
//                [--threads 1] [--repeat 5] [--octree]
//
// Times cover extraction only (the volume is built or read first). Peer filters get the
// samples without a copy.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "bench_volumes.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

#include "vtk_peers.hpp"

namespace {

std::uint64_t peak_rss_bytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}
long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}
std::uint64_t rss_bytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

// Real volumes are converted to float32 so that every method, ours and VTK's, reads the same
// samples in the same type.
saddle::Volume as_float(const saddle::Volume& in) {
  saddle::Volume out(in.dims(), saddle::ScalarType::f32);
  out.set_spacing(in.spacing());
  out.set_origin(in.origin());
  float* p = out.data<float>();
  for (std::uint64_t i = 0; i < in.sample_count(); ++i) p[i] = static_cast<float>(in.value(i));
  return out;
}

saddle::Volume make(const std::string& name, std::int64_t n) {
  saddle::Volume v = saddle::bench::named_volume(name, n);
  return v.type() == saddle::ScalarType::f32 ? std::move(v) : as_float(v);
}

double default_iso(const std::string& name) { return name == "marschner-lobb" ? 0.5 : 0.0; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"saddle_bench: time one isosurface extraction"};
  std::string volume = "gyroid", method = "saddle";
  std::int64_t n = 256;
  std::optional<double> iso;
  int threads = 1, repeat = 5;
  bool octree = false;
  app.add_option("--volume", volume);
  app.add_option("--n", n);
  app.add_option("--iso", iso);
  app.add_option("--method", method);
  app.add_option("--threads", threads);
  app.add_option("--repeat", repeat);
  app.add_flag("--octree", octree, "use an Extractor (octree built once, not timed)");
  CLI11_PARSE(app, argc, argv);

  const saddle::Volume v = make(volume, n);
  const double t = iso.value_or(default_iso(volume));
  const std::uint64_t rss_before = rss_bytes();
  std::vector<double> times;
  std::vector<long> faults;  // minor page faults of each run
  std::uint64_t triangles = 0, vertices = 0;
  double octree_seconds = 0.0;
  std::uint64_t octree_bytes = 0;
  using clock = std::chrono::steady_clock;

  if (method == "saddle" || method == "greedy" || method == "mc") {
    saddle::ExtractOptions o;
    o.method = *saddle::parse_method(method);
    o.threads = threads;
    std::optional<saddle::Extractor> ex;
    if (octree) {
      ex.emplace(v, threads);
      octree_seconds = ex->octree_build_seconds();
      octree_bytes = ex->octree_bytes();
    }
    for (int r = 0; r < repeat; ++r) {
      const long f0 = minor_faults();
      const auto a = clock::now();
      saddle::Mesh m = ex ? ex->extract(t, o) : saddle::extract(v, t, o);
      times.push_back(std::chrono::duration<double>(clock::now() - a).count());
      faults.push_back(minor_faults() - f0);
      triangles = m.triangle_count();
      vertices = m.vertex_count();
    }
  } else {
#ifdef SADDLE_BENCH_HAVE_VTK
    if (v.type() != saddle::ScalarType::f32) {
      std::fprintf(stderr, "saddle_bench: VTK runs take float32 volumes only\n");
      return 2;
    }
    const auto r = run_vtk(method, v.data<float>(), v.dims(), v.spacing(), v.origin(), t, threads, repeat);
    if (r.times.empty()) {
      std::fprintf(stderr, "saddle_bench: unknown method %s\n", method.c_str());
      return 1;
    }
    times = r.times;
    faults = r.faults;
    triangles = r.triangles;
    vertices = r.vertices;
#else
    std::fprintf(stderr, "saddle_bench: built without VTK (install libvtk9-dev and reconfigure)\n");
    return 3;
#endif
  }
  std::vector<double> warm(times.begin() + (times.size() > 1 ? 1 : 0), times.end());
  std::sort(warm.begin(), warm.end());
  const double median = warm[warm.size() / 2];
  std::vector<long> warm_faults(faults.begin() + (faults.size() > 1 ? 1 : 0), faults.end());
  std::sort(warm_faults.begin(), warm_faults.end());
  std::printf("%s\n", fmt::format(R"({{"volume":"{}","n":{},"iso":{},"method":"{}","threads":{},"octree":{},)"
                                  R"("cold_seconds":{:.6f},"median_seconds":{:.6f},"min_seconds":{:.6f},"triangles":{},)"
                                  R"("vertices":{},"peak_rss_bytes":{},"rss_before_bytes":{},"volume_bytes":{},"octree_seconds":{:.6f},)"
                                  R"("octree_bytes":{},"cold_faults":{},"median_faults":{},"retained_bytes":{}}})",
                                  volume, n, t, method, threads, octree, times.front(), median, warm.front(), triangles,
                                  vertices, peak_rss_bytes(), rss_before, v.byte_count(), octree_seconds, octree_bytes, faults.front(),
                                  warm_faults[warm_faults.size() / 2], saddle::retained_working_memory())
                          .c_str());
  return 0;
}

// saddle_bench: one extraction configuration per invocation, timed in-process, printed as a
// JSON line. The driver (run_bench.py, ratio_matrix.py) runs the matrix in fresh processes so
// that the first run of each is a cold run and peak memory belongs to one method.
//
//   saddle_bench --volume gyroid|sphere|marschner-lobb|smoothed-noise|white-noise|FILE
//                [--n 256] [--iso T] --method saddle|greedy|mc|vtk-flying-edges|vtk-marching-cubes
//                [--threads 1] [--repeat 5] [--octree] [--allocator keep|system] [--cache DIR]
//
// Times cover extraction only (the volume is built or read first). Peer filters get the
// samples without a copy. Every run's wall time, CPU time and minor and major page faults
// (getrusage around the one call, the output's freeing not included) are in the JSON.
//
// Run 1 is the cold run: the first call in a fresh process with glibc's default allocator.
// With --allocator keep (the default) glibc is then told to keep freed memory (the mmap and
// trim thresholds at their maximum, as GLIBC_TUNABLES glibc.malloc.mmap_threshold and
// trim_threshold would) and one untimed settle run follows, so that every method's warm runs
// reuse memory already touched instead of faulting in fresh pages for their outputs and
// working storage: the same conditions for saddle and VTK, those of a long-running program
// that sets its allocator so. --allocator system keeps glibc's defaults and no settle run.
#include <dirent.h>
#include <malloc.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <sstream>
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
// One run's cost as getrusage and the clock see it.
struct Sample {
  double wall = 0, cpu = 0;  // seconds; cpu: user + system of every thread of the process
  long minor = 0, major = 0;
};

struct Probe {
  rusage u0{};
  std::chrono::steady_clock::time_point t0;
  Probe() {
    getrusage(RUSAGE_SELF, &u0);
    t0 = std::chrono::steady_clock::now();
  }
  Sample stop() const {
    const auto t1 = std::chrono::steady_clock::now();
    rusage u1{};
    getrusage(RUSAGE_SELF, &u1);
    auto sec = [](const timeval& a) { return static_cast<double>(a.tv_sec) + 1e-6 * static_cast<double>(a.tv_usec); };
    Sample s;
    s.wall = std::chrono::duration<double>(t1 - t0).count();
    s.cpu = sec(u1.ru_utime) + sec(u1.ru_stime) - sec(u0.ru_utime) - sec(u0.ru_stime);
    s.minor = u1.ru_minflt - u0.ru_minflt;
    s.major = u1.ru_majflt - u0.ru_majflt;
    return s;
  }
};

// CPU clock ticks (user + system) of each thread of the process, by thread id: the threads
// whose ticks grew over the timed runs are the threads that worked in them.
std::vector<std::pair<long, long>> thread_ticks() {
  std::vector<std::pair<long, long>> out;
  DIR* d = opendir("/proc/self/task");
  if (!d) return out;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream stat(std::string("/proc/self/task/") + e->d_name + "/stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    const auto paren = text.rfind(')');
    if (paren == std::string::npos) continue;
    std::istringstream fields(text.substr(paren + 2));
    std::string f;
    long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && fields >> f; ++i) {  // field 3 is the state; 14 utime, 15 stime
      if (i == 14) utime = std::stol(f);
      if (i == 15) stime = std::stol(f);
    }
    out.emplace_back(std::stol(e->d_name), utime + stime);
  }
  closedir(d);
  return out;
}

int threads_that_worked(const std::vector<std::pair<long, long>>& before, const std::vector<std::pair<long, long>>& after) {
  int n = 0;
  for (const auto& [tid, ticks] : after) {
    long was = 0;
    for (const auto& [t0, k0] : before)
      if (t0 == tid) was = k0;
    n += ticks > was;
  }
  return n;
}

template <class T>
T median_of(std::vector<T> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? T{} : v[v.size() / 2];
}

// What a long-running program can tell glibc: keep freed memory for the next request instead
// of returning it to the system (which makes the next use fault every page in again).
void keep_freed_memory() {
  (void)mallopt(M_MMAP_THRESHOLD, INT_MAX);
  (void)mallopt(M_TRIM_THRESHOLD, INT_MAX);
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

// A synthetic volume's samples kept in DIR/NAME-N.f32 (raw float32, spacing 1, origin 0, as
// the generators make them): generating a 512³ noise volume takes longer than its runs, and
// every configuration of a matrix runs in a fresh process.
saddle::Volume make_cached(const std::string& name, std::int64_t n, const std::string& dir) {
  const bool synthetic = name == "gyroid" || name == "sphere" || name == "marschner-lobb" || name == "smoothed-noise" ||
                         name == "white-noise";
  if (dir.empty() || !synthetic) return make(name, n);
  const std::string path = fmt::format("{}/{}-{}.f32", dir, name, n);
  saddle::Volume v(saddle::Index3{n, n, n}, saddle::ScalarType::f32);
  std::ifstream in(path, std::ios::binary);
  if (in && in.read(reinterpret_cast<char*>(v.data<float>()), static_cast<std::streamsize>(v.byte_count())) &&
      in.peek() == std::char_traits<char>::eof())
    return v;
  saddle::Volume made = make(name, n);
  const std::string part = path + ".part";
  {
    std::ofstream out(part, std::ios::binary);
    out.write(reinterpret_cast<const char*>(made.data<float>()), static_cast<std::streamsize>(made.byte_count()));
  }
  std::rename(part.c_str(), path.c_str());
  return made;
}

double default_iso(const std::string& name) { return name == "marschner-lobb" ? 0.5 : 0.0; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"saddle_bench: time one isosurface extraction"};
  std::string volume = "gyroid", method = "saddle", allocator = "keep", cache;
  std::int64_t n = 256;
  std::optional<double> iso;
  int threads = 1, repeat = 5;
  bool octree = false;
  app.add_option("--volume", volume);
  app.add_option("--n", n);
  app.add_option("--iso", iso);
  app.add_option("--method", method);
  app.add_option("--threads", threads);
  app.add_option("--repeat", repeat, "timed runs: the cold run and repeat - 1 warm runs")->check(CLI::PositiveNumber);
  app.add_option("--allocator", allocator, "keep: glibc keeps freed memory after the cold run (and one settle run); "
                 "system: glibc's defaults")->check(CLI::IsMember({"keep", "system"}));
  app.add_option("--cache", cache, "folder keeping the synthetic volumes' samples between processes");
  app.add_flag("--octree", octree, "use an Extractor (octree built once, not timed)");
  CLI11_PARSE(app, argc, argv);

  const saddle::Volume v = make_cached(volume, n, cache);
  const double t = iso.value_or(default_iso(volume));
  const std::uint64_t rss_before = rss_bytes();
  std::uint64_t triangles = 0, vertices = 0;
  double octree_seconds = 0.0;
  std::uint64_t octree_bytes = 0;
  std::string vtk_backend;
  int vtk_threads = 0;

  // run_once(): one extraction whose output stays alive until drop_output().
  std::function<void()> run_once, drop_output;
  saddle::ExtractOptions o;
  std::optional<saddle::Extractor> ex;
  std::optional<saddle::Mesh> mesh;
#ifdef SADDLE_BENCH_HAVE_VTK
  std::optional<VtkPeer> peer;
#endif
  if (method == "saddle" || method == "greedy" || method == "mc") {
    o.method = *saddle::parse_method(method);
    o.threads = threads;
    if (octree) {
      ex.emplace(v, threads);
      octree_seconds = ex->octree_build_seconds();
      octree_bytes = ex->octree_bytes();
    }
    run_once = [&] {
      mesh.emplace(ex ? ex->extract(t, o) : saddle::extract(v, t, o));
      triangles = mesh->triangle_count();
      vertices = mesh->vertex_count();
    };
    drop_output = [&] { mesh.reset(); };
  } else {
#ifdef SADDLE_BENCH_HAVE_VTK
    if (!VtkPeer::knows(method)) {
      std::fprintf(stderr, "saddle_bench: unknown method %s\n", method.c_str());
      return 1;
    }
    if (v.type() != saddle::ScalarType::f32) {
      std::fprintf(stderr, "saddle_bench: VTK runs take float32 volumes only\n");
      return 2;
    }
    peer.emplace(v.data<float>(), v.dims(), v.spacing(), v.origin(), threads);
    vtk_backend = VtkPeer::backend();
    vtk_threads = VtkPeer::estimated_threads();
    run_once = [&] {
      peer->run(method, t);
      triangles = peer->triangles();
      vertices = peer->vertices();
    };
    drop_output = [&] { peer->drop(); };
#else
    std::fprintf(stderr, "saddle_bench: built without VTK (install libvtk9-dev and reconfigure)\n");
    return 3;
#endif
  }

  const bool keep = allocator == "keep";
  std::vector<Sample> runs;
  std::optional<Sample> settle;
  const auto ticks_before = thread_ticks();
  for (int r = 0; r < repeat; ++r) {
    if (r == 1 && keep) {
      keep_freed_memory();
      const Probe p;
      run_once();
      settle = p.stop();
      drop_output();
    }
    const Probe p;
    run_once();
    runs.push_back(p.stop());
    drop_output();
  }
  const int worked = threads_that_worked(ticks_before, thread_ticks());
  const int os_threads = static_cast<int>(thread_ticks().size());

  std::vector<Sample> warm(runs.begin() + (runs.size() > 1 ? 1 : 0), runs.end());
  std::vector<double> wall, cpu_share;
  std::vector<long> minor, major;
  for (const Sample& s : warm) {
    wall.push_back(s.wall);
    minor.push_back(s.minor);
    major.push_back(s.major);
    cpu_share.push_back(s.wall > 0 ? s.cpu / s.wall : 0.0);
  }
  std::string per_run;
  for (const Sample& s : runs)
    per_run += fmt::format(R"({}{{"seconds":{:.6f},"cpu_seconds":{:.6f},"minor_faults":{},"major_faults":{}}})",
                           per_run.empty() ? "" : ",", s.wall, s.cpu, s.minor, s.major);
  const std::string settle_json =
      settle ? fmt::format(R"({{"seconds":{:.6f},"cpu_seconds":{:.6f},"minor_faults":{},"major_faults":{}}})", settle->wall,
                           settle->cpu, settle->minor, settle->major)
             : std::string("null");
  std::printf("%s\n",
              fmt::format(R"({{"volume":"{}","n":{},"iso":{},"method":"{}","threads":{},"octree":{},"allocator":"{}",)"
                          R"("cold_seconds":{:.6f},"median_seconds":{:.6f},"min_seconds":{:.6f},"triangles":{},)"
                          R"("vertices":{},"peak_rss_bytes":{},"rss_before_bytes":{},"volume_bytes":{},"octree_seconds":{:.6f},)"
                          R"("octree_bytes":{},"cold_faults":{},"cold_major_faults":{},"median_faults":{},"max_faults":{},)"
                          R"("median_major_faults":{},"cold_cpu_seconds":{:.6f},"median_cpu_share":{:.3f},"max_cpu_share":{:.3f},)"
                          R"("threads_worked":{},"os_threads":{},"vtk_backend":"{}","vtk_threads":{},)"
                          R"("retained_bytes":{},"settle":{},"runs":[{}]}})",
                          volume, n, t, method, threads, octree, allocator, runs.front().wall, median_of(wall),
                          *std::min_element(wall.begin(), wall.end()), triangles, vertices, peak_rss_bytes(), rss_before,
                          v.byte_count(), octree_seconds, octree_bytes, runs.front().minor, runs.front().major,
                          median_of(minor), *std::max_element(minor.begin(), minor.end()), median_of(major),
                          runs.front().cpu, median_of(cpu_share), *std::max_element(cpu_share.begin(), cpu_share.end()),
                          worked, os_threads, vtk_backend, vtk_threads, saddle::retained_working_memory(), settle_json,
                          per_run)
                  .c_str());
  return 0;
}

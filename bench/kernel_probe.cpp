// kernel_probe: the extraction kernel under a profiler, and a byte digest of its meshes.
//
//   kernel_probe --volume gyroid|sphere|marschner-lobb|smoothed-noise|white-noise|FILE [--n 128]
//                [--iso T] [--method saddle] [--normals] [--values] [--threads 1] [--repeat 1]
//       one configuration: prints a JSON line with the crossed and ambiguous cells, the mesh
//       sizes, the median time and ns per triangle, and the mesh's digest. Under
//       `valgrind --tool=callgrind`, the inclusive counts of saddle::pipeline::run are those of
//       the extraction alone (kernel_counts.py).
//   kernel_probe --matrix DATA_DIR
//       one line per configuration of a fixed matrix (synthetic volumes in every sample type,
//       strided and mirrored views, the real volumes of DATA_DIR = tests/data/real; every
//       method with and without normals, values, flip, other frames, closing, smoothing,
//       the smoothstep interpolant, the octree path, array order, 1 and 3 threads): the digest
//       of every mesh array. Two builds whose outputs are equal make the same bytes; a change
//       of the kernel that is meant to be a pure speed-up must leave this output unchanged.
//
// Real volumes keep their own sample type (what the CLI reads), unlike saddle_bench, which
// converts them to float32 for the comparison with VTK.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench_volumes.hpp"
#include "extract/volumes.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace {

using saddle::Volume;

std::uint64_t fnv(const void* data, std::size_t bytes, std::uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

template <class B>
std::uint64_t digest_of(const B& b) {
  return fnv(b.data(), b.size() * sizeof(typename B::value_type));
}

std::string digest(const saddle::Mesh& m) {
  return fmt::format("v {} t {} p {:016x} n {:016x} s {:016x} f {:016x} c {:016x}", m.vertex_count(), m.triangle_count(),
                     digest_of(m.positions), digest_of(m.normals), digest_of(m.values), digest_of(m.triangles),
                     digest_of(m.vertex_component) ^ digest_of(m.triangle_component));
}

Volume convert(const Volume& in, saddle::ScalarType type, double scale, double offset) {
  Volume out(in.dims(), type);
  out.set_spacing(in.spacing());
  out.set_origin(in.origin());
  out.set_direction(in.direction());
  for (std::uint64_t i = 0; i < in.sample_count(); ++i) out.set_value(i, std::round(in.value(i) * scale + offset));
  return out;
}

Volume make(const std::string& name, std::int64_t n) { return saddle::bench::named_volume(name, n); }

double default_iso(const std::string& name) { return name == "marschner-lobb" ? 0.5 : 0.0; }
bool is_synthetic(const std::string& name) {
  return name == "gyroid" || name == "sphere" || name == "marschner-lobb" || name == "smoothed-noise" ||
         name == "white-noise";
}

int probe(const std::string& volume, std::int64_t n, std::optional<double> iso, const std::string& method, bool normals,
          bool values, int threads, int repeat) {
  const Volume v = make(volume, n);
  double t = iso.value_or(default_iso(volume));
  if (!iso && !is_synthetic(volume)) {
    const auto st = saddle::compute_stats(v.view());
    t = 0.5 * (st.min + st.max) + 0.5;
  }
  saddle::ExtractOptions o;
  o.method = *saddle::parse_method(method);
  o.normals = normals;
  o.values = values;
  o.threads = threads;
  std::vector<double> times;
  saddle::ExtractStats st;
  saddle::Mesh m;
  for (int r = 0; r < std::max(repeat, 1); ++r) {
    const auto a = std::chrono::steady_clock::now();
    m = saddle::extract(v, t, o, &st);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(times.begin(), times.end());
  const double median = times[times.size() / 2];
  std::printf("%s\n", fmt::format(R"({{"volume":"{}","n":{},"iso":{},"method":"{}","normals":{},"threads":{},)"
                                  R"("crossed_cells":{},"ambiguous_cells":{},"triangles":{},"vertices":{},)"
                                  R"("median_seconds":{:.6f},"ns_per_triangle":{:.2f},"digest":"{}"}})",
                                  volume, n, t, method, normals, threads, st.crossed_cells, st.ambiguous_cells,
                                  m.triangle_count(), m.vertex_count(), median,
                                  1e9 * median / static_cast<double>(std::max<std::size_t>(m.triangle_count(), 1)),
                                  digest(m))
                          .c_str());
  return 0;
}

struct Case {
  std::string name;
  Volume volume;
  std::vector<double> isos;
};

std::vector<Case> matrix_volumes(const std::filesystem::path& real) {
  using namespace saddle::testing;
  std::vector<Case> cases;
  cases.push_back({"gyroid-37", gyroid(37, 3.0), {0.0, 0.3}});
  cases.push_back({"sphere-33", sphere(33, 12.5), {0.0}});
  cases.push_back({"white-noise-24", white_noise(24), {0.0, 0.5}});
  // Many re-triangulated cells, and the same noise far from the origin with a spacing per axis
  // (coarse float positions: where a certificate of the embedding check must give way to the
  // exact test).
  cases.push_back({"white-noise-40", white_noise(40, 3), {0.0}});
  Volume far = white_noise(40, 3);
  far.set_spacing({0.7, 1.0, 1.3});
  far.set_origin({40000.5, -2048.0, 3000.0});
  cases.push_back({"white-noise-40-far", std::move(far), {0.0}});
  cases.push_back({"smoothed-noise-30", smoothed_noise(30), {0.0}});
  cases.push_back({"marschner-lobb-33", marschner_lobb(33), {0.5}});
  cases.push_back({"torus-anisotropic", torus_anisotropic(), {0.0, 2.5}});
  // Non-cubic dims, so that row and layer bookkeeping cannot hide behind nx == ny == nz.
  cases.push_back({"noise-19x7x11", make_volume({19, 7, 11}, saddle::ScalarType::f32,
                                                [](auto x, auto y, auto z) {
                                                  return std::sin(1.7 * double(x) + 0.3 * double(y * z)) +
                                                         std::cos(0.9 * double(y) - 1.1 * double(z));
                                                }),
                   {0.0, 0.25}});
  // Every sample type, with ties (integral samples equal to the threshold).
  const Volume g = gyroid(29, 2.5);
  cases.push_back({"gyroid-u8", convert(g, saddle::ScalarType::u8, 80, 128), {128, 127.5, 150}});
  cases.push_back({"gyroid-i8", convert(g, saddle::ScalarType::i8, 80, 0), {0, 0.5, -20}});
  cases.push_back({"gyroid-u16", convert(g, saddle::ScalarType::u16, 1000, 2000), {2000, 2100.5}});
  cases.push_back({"gyroid-i16", convert(g, saddle::ScalarType::i16, 1000, 0), {0, -300}});
  cases.push_back({"gyroid-u32", convert(g, saddle::ScalarType::u32, 1000, 5000), {5000}});
  cases.push_back({"gyroid-i32", convert(g, saddle::ScalarType::i32, 1000, 0), {0, 1}});
  cases.push_back({"gyroid-f64", convert(g, saddle::ScalarType::f64, 1, 0), {0.0}});
  cases.push_back({"noise-u8", convert(white_noise(20, 7), saddle::ScalarType::u8, 4, 4), {4, 4.5, 6}});
  // A mirroring, shearing direction matrix with spacing and origin.
  Volume sheared = gyroid(25, 2.0);
  sheared.set_spacing({0.5, 1.25, 2.0});
  sheared.set_origin({3.0, -7.5, 11.0});
  sheared.set_direction({0, 1, 0, 1, 0, 0.2, 0, 0, 1});
  cases.push_back({"gyroid-mirrored", std::move(sheared), {0.0, 0.2}});
  const char* files[] = {"HeadMRVolume/HeadMRVolume.mhd", "avg152T1/avg152T1_RL_nifti.nii.gz", "bucky/Bucky.raw",
                         "carotid/carotid.vtk", "frogtissue/frogtissue.mhd", "headsq/quarter.nhdr",
                         "hydrogen/hydrogen.vti", "ironProt/ironProt.vtk", "nucleon/nucleon.nrrd"};
  for (const char* f : files) {
    Volume v = make((real / f).string(), 0);
    const auto st = saddle::compute_stats(v.view());
    const double lo = st.min, hi = st.max;
    cases.push_back({f, std::move(v), {std::floor(lo + (hi - lo) / 3) + 0.5, std::floor(lo + (hi - lo) / 2)}});
  }
  return cases;
}

void print(const std::string& label, const saddle::Mesh& m) { std::printf("%s: %s\n", label.c_str(), digest(m).c_str()); }

int matrix(const std::filesystem::path& real) {
  using saddle::Method;
  for (const Case& c : matrix_volumes(real)) {
    for (double iso : c.isos) {
      const std::string base = fmt::format("{} @ {}", c.name, iso);
      for (Method method : {Method::mc, Method::greedy, Method::saddle}) {
        const std::string mb = fmt::format("{} {}", base, saddle::method_name(method));
        for (int threads : {1, 3}) {
          saddle::ExtractOptions o;
          o.method = method;
          o.threads = threads;
          print(fmt::format("{} t{}", mb, threads), saddle::extract(c.volume, iso, o));
          o.normals = o.values = true;
          print(fmt::format("{} t{} normals values", mb, threads), saddle::extract(c.volume, iso, o));
          o.flip = true;
          print(fmt::format("{} t{} flip", mb, threads), saddle::extract(c.volume, iso, o));
        }
        saddle::ExtractOptions o;
        o.method = method;
        o.normals = true;
        for (saddle::Frame frame : {saddle::Frame::index, saddle::Frame::axis_aligned}) {
          o.frame = frame;
          print(fmt::format("{} frame {}", mb, static_cast<int>(frame)), saddle::extract(c.volume, iso, o));
        }
        o.frame = saddle::Frame::world;
        {
          saddle::Extractor ex(c.volume, 2);
          print(fmt::format("{} octree", mb), ex.extract(iso, o));
          print(fmt::format("{} octree second", mb), ex.extract(iso + 0.125, o));
        }
        saddle::ArrayOrderOptions ao;
        ao.method = method;
        print(fmt::format("{} array-order", mb), saddle::extract_array_order(c.volume.view(), iso, ao));
        if (method == Method::mc) continue;
        o.closed = true;
        print(fmt::format("{} closed", mb), saddle::extract(c.volume, iso, o));
        o.closed = false;
        o.smooth = 2;
        print(fmt::format("{} smooth", mb), saddle::extract(c.volume, iso, o));
        o.smooth = 0;
        o.interpolant = saddle::Interpolant::smoothstep;
        print(fmt::format("{} smoothstep", mb), saddle::extract(c.volume, iso, o));
      }
      // Views read in place: x reversed, and the axes permuted (z fastest).
      const saddle::VolumeView v = c.volume.view();
      const std::size_t bytes = saddle::scalar_size(v.type);
      const auto [nx, ny, nz] = v.dims;
      saddle::VolumeView reversed = v;
      reversed.data = v.data + static_cast<std::ptrdiff_t>(bytes) * (nx - 1);
      reversed.strides = {-1, nx, nx * ny};
      saddle::VolumeView permuted = v;
      permuted.dims = {nz, ny, nx};
      permuted.strides = {nx * ny, nx, 1};
      saddle::ExtractOptions o;
      o.normals = o.values = true;
      print(fmt::format("{} view reversed", base), saddle::extract(reversed, iso, o));
      print(fmt::format("{} view permuted", base), saddle::extract(permuted, iso, o));
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kernel_probe: the extraction kernel under a profiler, and a byte digest of its meshes"};
  std::string volume = "gyroid", method = "saddle", matrix_dir;
  std::int64_t n = 128;
  std::optional<double> iso;
  int threads = 1, repeat = 1;
  bool normals = false, values = false;
  app.add_option("--volume", volume);
  app.add_option("--n", n);
  app.add_option("--iso", iso);
  app.add_option("--method", method);
  app.add_option("--threads", threads);
  app.add_option("--repeat", repeat);
  app.add_flag("--normals", normals);
  app.add_flag("--values", values);
  app.add_option("--matrix", matrix_dir, "print the digest matrix, with the real volumes of this directory");
  CLI11_PARSE(app, argc, argv);
  if (!matrix_dir.empty()) return matrix(matrix_dir);
  return probe(volume, n, iso, method, normals, values, threads, repeat);
}

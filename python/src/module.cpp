// saddle._saddle — the Python binding (public headers only, docs/architecture.md).
//
// Array axes: a NumPy array of shape (A, B, C) is a volume of nx = C, ny = B, nz = A samples,
// x being the last (in C order the contiguous) axis, so that the bytes of a C-order array are
// exactly the bytes of a raw file of the same samples. The Python layer (saddle/__init__.py)
// converts arguments; this file does the work that needs the library or must run without the
// GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "saddle/error.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh.hpp"
#include "saddle/progress.hpp"
#include "saddle/verify.hpp"
#include "saddle/volume.hpp"

namespace py = pybind11;

namespace saddle::python {
namespace {

// ---------------------------------------------------------------------------------------------
// Samples from NumPy arrays.

std::optional<ScalarType> scalar_type_of_dtype(const py::dtype& dt) {
  const char kind = dt.kind();
  const auto size = dt.itemsize();
  if (kind == 'b' && size == 1) return ScalarType::u8;  // NumPy bools are the bytes 0 and 1
  if (kind == 'u' && size == 1) return ScalarType::u8;
  if (kind == 'u' && size == 2) return ScalarType::u16;
  if (kind == 'u' && size == 4) return ScalarType::u32;
  if (kind == 'i' && size == 1) return ScalarType::i8;
  if (kind == 'i' && size == 2) return ScalarType::i16;
  if (kind == 'i' && size == 4) return ScalarType::i32;
  if (kind == 'f' && size == 4) return ScalarType::f32;
  if (kind == 'f' && size == 8) return ScalarType::f64;
  return std::nullopt;
}

py::dtype dtype_of(ScalarType t) {
  switch (t) {
    case ScalarType::u8: return py::dtype::of<std::uint8_t>();
    case ScalarType::i8: return py::dtype::of<std::int8_t>();
    case ScalarType::u16: return py::dtype::of<std::uint16_t>();
    case ScalarType::i16: return py::dtype::of<std::int16_t>();
    case ScalarType::u32: return py::dtype::of<std::uint32_t>();
    case ScalarType::i32: return py::dtype::of<std::int32_t>();
    case ScalarType::f32: return py::dtype::of<float>();
    case ScalarType::f64: return py::dtype::of<double>();
  }
  return py::dtype::of<float>();
}

template <class F>
decltype(auto) with_sample_type(ScalarType t, F&& f) {
  switch (t) {
    case ScalarType::u8: return f(std::uint8_t{});
    case ScalarType::i8: return f(std::int8_t{});
    case ScalarType::u16: return f(std::uint16_t{});
    case ScalarType::i16: return f(std::int16_t{});
    case ScalarType::u32: return f(std::uint32_t{});
    case ScalarType::i32: return f(std::int32_t{});
    case ScalarType::f32: return f(float{});
    case ScalarType::f64: return f(double{});
  }
  return f(float{});
}

// A 3-D array's samples as the library sees them: base pointer, saddle (x, y, z) dims and
// element strides (x = the array's last axis). The array object is held so that the memory
// stays valid while the GIL is released.
struct Samples {
  py::object owner;
  const std::byte* data = nullptr;
  ScalarType type = ScalarType::f32;
  Index3 dims{0, 0, 0};
  std::array<std::int64_t, 3> strides{0, 0, 0};  // in elements
};

Samples samples_of(const py::array& a) {
  if (a.ndim() != 3)
    throw Error(ErrorCode::usage, "volume", "the array has " + std::to_string(a.ndim()) +
                " dimensions; a volume needs 3");
  const auto type = scalar_type_of_dtype(a.dtype());
  if (!type)
    throw Error(ErrorCode::usage, "volume",
                "unsupported sample type " + std::string(py::str(a.dtype())),
                "use uint8, int8, uint16, int16, uint32, int32, float32, float64 or bool");
  if (a.dtype().byteorder() == '>')  // read from the descriptor: no attribute name to allocate
    throw Error(ErrorCode::usage, "volume", "the samples are big-endian",
                "convert with array.astype(array.dtype.newbyteorder('='))");
  Samples s;
  s.owner = a;
  s.type = *type;
  s.data = static_cast<const std::byte*>(a.data());
  const auto item = static_cast<std::int64_t>(a.itemsize());
  for (int axis = 0; axis < 3; ++axis) {
    const auto byte_stride = static_cast<std::int64_t>(a.strides(2 - axis));
    if (byte_stride % item != 0)
      throw Error(ErrorCode::usage, "volume", "the array's strides are not whole samples",
                  "pass numpy.ascontiguousarray(array)");
    s.dims[static_cast<std::size_t>(axis)] = static_cast<std::int64_t>(a.shape(2 - axis));
    s.strides[static_cast<std::size_t>(axis)] = byte_stride / item;
  }
  return s;
}

// Geometry in saddle's (x, y, z) order.
struct Geometry {
  Vec3d spacing{1, 1, 1};
  Vec3d origin{0, 0, 0};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};
};

// The samples as the library reads them: a view of the array's memory (no copy), valid while
// the Samples (which hold the array) live.
VolumeView view_of_samples(const Samples& s, const Geometry& g) {
  VolumeView v;
  v.data = s.data;
  v.type = s.type;
  v.dims = s.dims;
  v.strides = s.strides;
  v.spacing = g.spacing;
  v.origin = g.origin;
  v.direction = g.direction;
  return v;
}

// ---------------------------------------------------------------------------------------------
// Progress and interruption: the library calls progress on the calling thread, which holds no
// GIL while saddle works; the callback takes it, lets Python run its signal handlers (SIGINT
// raises KeyboardInterrupt there) and the caller's callback, and asks the library to stop when
// either raised. The library then throws Error(cancelled), and the Python exception that
// stopped it is raised in its place.

struct Watch {
  py::object callback;                             // None or a callable taking a float
  std::optional<py::error_already_set> pending;    // what stopped the work (GIL held to touch)
};

Progress progress_of(const std::shared_ptr<Watch>& watch) {
  return [watch](double fraction) -> bool {
    py::gil_scoped_acquire gil;
    if (watch->pending) return false;
    if (PyErr_CheckSignals() != 0) {
      watch->pending.emplace();
      return false;
    }
    if (watch->callback.is_none()) return true;
    try {
      // A callback returning False asks to stop (saddle.Cancelled); anything else goes on.
      return watch->callback(fraction).ptr() != Py_False;
    } catch (py::error_already_set& e) {
      watch->pending.emplace(std::move(e));
      return false;
    }
  };
}

std::shared_ptr<Watch> watch_of(py::object callback) {
  auto w = std::make_shared<Watch>();
  w->callback = std::move(callback);
  return w;
}

// Runs `work` without the GIL; a stop the watch asked for comes back as its Python exception.
// The watch (Python objects) outlives the call and is released by the caller, GIL held.
template <class F>
auto released(const std::shared_ptr<Watch>& watch, F&& work) {
  try {
    py::gil_scoped_release release;
    return work();
  } catch (const Error& e) {
    if (e.code() == ErrorCode::cancelled && watch->pending) throw py::error_already_set(*watch->pending);
    throw;
  }
}

// ---------------------------------------------------------------------------------------------
// Meshes: the Python object owns the C++ Mesh; its arrays are views whose base is that object.

// `normals` and `values`: whether the mesh carries them (asked of the extraction, or given):
// an empty mesh's buffers are empty either way, and its arrays are then (0, 3) and (0,), not None.
struct PyMesh {
  Mesh mesh;
  ExtractStats stats;
  bool normals = false, values = false;
};

// `data` is the buffer's first element cast to its scalar (never `buffer.data()->data()`: an
// empty mesh's buffers are null, and a member call on null is undefined behaviour).
template <class T>
py::array view_of(const py::object& owner, T* data, std::size_t rows, std::size_t cols, const py::dtype& dt) {
  const auto item = static_cast<py::ssize_t>(sizeof(T));
  std::vector<py::ssize_t> shape{static_cast<py::ssize_t>(rows)};
  std::vector<py::ssize_t> strides{item * static_cast<py::ssize_t>(cols)};
  if (cols > 1) {
    shape.push_back(static_cast<py::ssize_t>(cols));
    strides.push_back(item);
  }
  // An empty buffer has no storage; NumPy then allocates zero bytes itself.
  return py::array(dt, shape, strides, rows > 0 ? static_cast<const void*>(data) : nullptr,
                   rows > 0 ? owner : py::object());
}

// The options of solids and moved vertices (docs/cli.md: --closed, --smooth, --interpolant).
struct SolidOptions {
  bool closed = false;
  int smooth = 0;
  std::string interpolant = "trilinear";
};

ExtractOptions extract_options(const std::string& method, bool normals, bool values, bool flip,
                               const std::string& frame, int threads, const std::shared_ptr<Watch>& watch,
                               const SolidOptions& solid = {}) {
  ExtractOptions o;
  o.closed = solid.closed;
  o.smooth = solid.smooth;
  const auto interpolant = parse_interpolant(solid.interpolant);
  if (!interpolant)
    throw Error(ErrorCode::usage, "interpolant", "unknown interpolant '" + solid.interpolant + "'",
                "use trilinear or smoothstep");
  o.interpolant = *interpolant;
  const auto m = parse_method(method);
  if (!m) throw Error(ErrorCode::usage, "method", "unknown method '" + method + "'", "use saddle, greedy or mc");
  o.method = *m;
  o.normals = normals;
  o.values = values;
  o.flip = flip;
  const auto f = parse_frame(frame);
  if (!f) throw Error(ErrorCode::usage, "frame", "unknown frame '" + frame + "'", "use world, axis-aligned or index");
  o.frame = *f;
  if (threads < 0) throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
  o.threads = threads;
  o.progress = progress_of(watch);
  return o;
}

py::object extract_view(const VolumeView& view, double iso, const std::string& method, bool normals, bool values,
                        bool flip, const std::string& frame, int threads, py::object progress,
                        const SolidOptions& solid) {
  const auto watch = watch_of(std::move(progress));
  ExtractOptions o = extract_options(method, normals, values, flip, frame, threads, watch, solid);
  auto result = std::make_unique<PyMesh>();
  result->normals = normals;
  result->values = values;
  released(watch, [&] {
    result->mesh = extract(view, iso, o, &result->stats);
    return 0;
  });
  return py::cast(std::move(result));
}

// ---------------------------------------------------------------------------------------------
// marching_cubes: the mesh in scikit-image's conventions, which extract_array_order writes in
// their final layout (saddle/extract.hpp); the arrays are views of it.

// Smallest and largest finite sample, in one pass (NaN and Inf are left to the library's scan,
// which names the first one). Comparisons ignore NaN; a pass that met an infinity is redone
// skipping them. Only needed for the default level (and to tell a level outside the range from
// an empty surface): a given level is checked by the extraction itself.
template <class T>
void row_range(const T* row, std::int64_t n, T& lo, T& hi) {
  std::int64_t i = 0;
#if defined(__SSE2__)
  // minps/maxps (minpd/maxpd) return their second operand when the first is NaN, so NaN
  // samples are skipped as the comparisons below skip them.
  if constexpr (std::is_same_v<T, float>) {
    __m128 l0 = _mm_set1_ps(lo), l1 = l0, h0 = _mm_set1_ps(hi), h1 = h0;
    for (; i + 8 <= n; i += 8) {
      const __m128 a = _mm_loadu_ps(row + i), b = _mm_loadu_ps(row + i + 4);
      l0 = _mm_min_ps(a, l0);
      l1 = _mm_min_ps(b, l1);
      h0 = _mm_max_ps(a, h0);
      h1 = _mm_max_ps(b, h1);
    }
    alignas(16) float l[4], h[4];
    _mm_store_ps(l, _mm_min_ps(l0, l1));
    _mm_store_ps(h, _mm_max_ps(h0, h1));
    for (int k = 0; k < 4; ++k) lo = l[k] < lo ? l[k] : lo, hi = h[k] > hi ? h[k] : hi;
  } else if constexpr (std::is_same_v<T, double>) {
    __m128d l0 = _mm_set1_pd(lo), l1 = l0, h0 = _mm_set1_pd(hi), h1 = h0;
    for (; i + 4 <= n; i += 4) {
      const __m128d a = _mm_loadu_pd(row + i), b = _mm_loadu_pd(row + i + 2);
      l0 = _mm_min_pd(a, l0);
      l1 = _mm_min_pd(b, l1);
      h0 = _mm_max_pd(a, h0);
      h1 = _mm_max_pd(b, h1);
    }
    alignas(16) double l[2], h[2];
    _mm_store_pd(l, _mm_min_pd(l0, l1));
    _mm_store_pd(h, _mm_max_pd(h0, h1));
    for (int k = 0; k < 2; ++k) lo = l[k] < lo ? l[k] : lo, hi = h[k] > hi ? h[k] : hi;
  }
#endif
  // Integers: a min/max reduction the compiler vectorises.
  for (; i < n; ++i) {
    const T v = row[i];
    lo = v < lo ? v : lo;
    hi = v > hi ? v : hi;
  }
}

template <class T, bool skip_infinite>
std::pair<double, double> sample_range(const Samples& s) {
  T lo = std::numeric_limits<T>::max(), hi = std::numeric_limits<T>::lowest();
  bool any = false;
  for (std::int64_t k = 0; k < s.dims[2]; ++k)
    for (std::int64_t j = 0; j < s.dims[1]; ++j) {
      const T* row = reinterpret_cast<const T*>(s.data) + (j * s.strides[1] + k * s.strides[2]);
      const std::int64_t step = s.strides[0];
      if (step == 1 && !skip_infinite) {
        row_range(row, s.dims[0], lo, hi);
        any = true;
        continue;
      }
      for (std::int64_t i = 0; i < s.dims[0]; ++i) {
        const T v = row[i * step];
        if constexpr (skip_infinite) {
          if (!std::isfinite(v)) continue;
        }
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
        any = true;
      }
    }
  if constexpr (!std::is_floating_point_v<T>) any = true;
  if (!any || lo > hi) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  return {static_cast<double>(lo), static_cast<double>(hi)};
}

template <class T>
std::pair<double, double> finite_range(const Samples& s) {
  auto r = sample_range<T, false>(s);
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(r.first) || !std::isfinite(r.second)) r = sample_range<T, true>(s);
  }
  return r;
}

// Extracts `array` (already subsampled by step) in scikit-image's layout: index coordinates
// times `step`, columns in array-axis order, winding per gradient_direction, scikit-image's
// `values`. `level` defaults to the middle of the range of `full` (the whole array, as
// scikit-image takes it) and must lie in that range; `mask` is the mask subsampled as `array`.
// Returns (mesh, verts, faces, normals, values); the arrays are views of the mesh.
py::tuple marching_cubes_array(const py::array& full, const py::array& array, std::optional<double> level,
                               const std::string& method, int step, bool descent,
                               const std::optional<py::array>& mask, int threads) {
  const Samples whole = samples_of(full);
  const Samples s = samples_of(array);
  std::optional<Samples> m;
  if (mask) m = samples_of(*mask);
  const auto watch = watch_of(py::none());
  ArrayOrderOptions o;
  const auto parsed = parse_method(method);
  if (!parsed) throw Error(ErrorCode::usage, "method", "unknown method '" + method + "'", "use saddle, greedy or mc");
  o.method = *parsed;
  o.scale = step;
  o.descent = descent;
  if (threads < 0) throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
  o.threads = threads;
  o.progress = progress_of(watch);
  auto result = std::make_unique<PyMesh>();
  const auto range_of_whole = [&] {
    return released(watch, [&] {
      return with_sample_type(whole.type, [&](auto tag) { return finite_range<decltype(tag)>(whole); });
    });
  };
  const auto require_in_range = [](double iso, const std::pair<double, double>& range) {
    if (iso < range.first || iso > range.second)
      throw py::value_error("Surface level must be within volume data range.");
  };
  double iso = 0.0;
  if (!level) {
    // No finite sample: any threshold lets the library name the first non-finite one.
    const std::pair<double, double> range = range_of_whole();
    iso = std::isnan(range.first) ? 0.0 : 0.5 * (range.first + range.second);
  } else {
    iso = *level;
    // An infinite level is outside the range (scikit-image's message, not the library's
    // "not a finite threshold"); NaN passes scikit-image's check and the library refuses it.
    if (std::isinf(iso)) require_in_range(iso, range_of_whole());
  }
  released(watch, [&] {
    const VolumeView mask_view = m ? view_of_samples(*m, Geometry{}) : VolumeView{};
    if (m) o.mask = &mask_view;
    result->mesh = extract_array_order(view_of_samples(s, Geometry{}), iso, o, &result->stats);
    if (result->mesh.vertex_count() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
      throw Error(ErrorCode::too_large, "marching_cubes",
                  "the mesh has " + std::to_string(result->mesh.vertex_count()) +
                      " vertices; int32 faces allow 2,147,483,647",
                  "use saddle.extract, whose faces are uint32");
    return 0;
  });
  // A surface has a black (>= level) and a white (< level) sample, so a level that gives one
  // lies in the data range: the range is only read when the surface is empty, to tell
  // scikit-image's two errors apart (the Python layer raises "No surface found").
  if (level && result->mesh.vertex_count() == 0) require_in_range(iso, range_of_whole());
  py::object owner = py::cast(std::move(result));
  Mesh& mesh = owner.cast<PyMesh&>().mesh;
  const std::size_t nv = mesh.vertex_count(), nt = mesh.triangle_count();
  return py::make_tuple(owner, view_of(owner, reinterpret_cast<float*>(mesh.positions.data()), nv, 3, py::dtype::of<float>()),
                        view_of(owner, reinterpret_cast<std::int32_t*>(mesh.triangles.data()), nt, 3,
                                py::dtype::of<std::int32_t>()),
                        view_of(owner, reinterpret_cast<float*>(mesh.normals.data()), nv, 3, py::dtype::of<float>()),
                        view_of(owner, mesh.values.data(), nv, 1, py::dtype::of<float>()));
}

// ---------------------------------------------------------------------------------------------
// Volumes read from files: the array is a view of the C++ Volume, which the Python object owns.

struct PyVolume {
  std::shared_ptr<Volume> volume;
  VolumeInfo info;
};

py::array samples_view(const py::object& owner) {
  const Volume& v = *owner.cast<PyVolume&>().volume;
  const auto item = static_cast<py::ssize_t>(scalar_size(v.type()));
  const Index3& d = v.dims();
  std::vector<py::ssize_t> shape{d[2], d[1], d[0]};
  std::vector<py::ssize_t> strides{item * d[0] * d[1], item * d[0], item};
  return py::array(dtype_of(v.type()), shape, strides, v.bytes(), owner);
}

py::object read_volume_file(const std::string& path, std::optional<Index3> dims, std::optional<std::string> type,
                            std::optional<std::string> endian, std::optional<std::uint64_t> header_skip,
                            std::optional<Vec3d> spacing, std::optional<Vec3d> origin) {
  VolumeLayout layout;
  layout.dims = dims;
  if (type) {
    layout.type = parse_scalar_type(*type);
    if (!layout.type)
      throw Error(ErrorCode::usage, "dtype", "unknown sample type '" + *type + "'",
                  "use uint8, int8, uint16, int16, uint32, int32, float32 or float64");
  }
  if (endian) {
    if (*endian == "little") layout.endian = Endian::little;
    else if (*endian == "big") layout.endian = Endian::big;
    else throw Error(ErrorCode::usage, "endian", "unknown byte order '" + *endian + "'", "use little or big");
  }
  layout.header_skip = header_skip;
  layout.spacing = spacing;
  layout.origin = origin;
  auto result = std::make_unique<PyVolume>();
  // Ctrl-C: the readers report progress but have no stop request (saddle/io.hpp). Every 20 ms
  // of reading the callback takes the GIL so that Python runs its signal handlers, and when one
  // raised (KeyboardInterrupt) it throws Error(cancelled), which unwinds the reader as a read
  // error does (the readers hold their files and buffers in RAII objects; nothing is returned);
  // released() then raises the Python exception.
  // The first check comes 20 ms in, never from the report of 0 that opens the read (the
  // progress scope would not be closed if its constructor threw).
  const auto watch = watch_of(py::none());
  auto next_check = std::chrono::steady_clock::now() + std::chrono::milliseconds(20);
  const std::function<void(double)> interruptible = [&](double) {
    const auto now = std::chrono::steady_clock::now();
    if (now < next_check) return;
    next_check = now + std::chrono::milliseconds(20);
    py::gil_scoped_acquire gil;
    if (!watch->pending && PyErr_CheckSignals() != 0) watch->pending.emplace();
    if (watch->pending) throw Error(ErrorCode::cancelled, path, "cancelled: interrupted while reading");
  };
  released(watch, [&] {
    result->volume = std::make_shared<Volume>(read_volume(path, layout, &result->info, interruptible));
    return 0;
  });
  return py::cast(std::move(result));
}

// ---------------------------------------------------------------------------------------------
// Verification.

NormalDirection parse_normals(const std::string& s) {
  if (s == "decreasing") return NormalDirection::toward_decreasing;
  if (s == "increasing") return NormalDirection::toward_increasing;
  if (s == "either") return NormalDirection::either;
  throw Error(ErrorCode::usage, "normals", "unknown normal direction '" + s + "'",
              "use decreasing, increasing or either");
}

// verts (V, 3) in (x, y, z), faces (F, 3) of any integer type (checked against V).
Mesh mesh_from_arrays(const py::array_t<float, py::array::forcecast>& verts,
                      const py::array_t<std::int64_t, py::array::forcecast>& faces) {
  if (verts.ndim() != 2 || verts.shape(1) != 3)
    throw Error(ErrorCode::usage, "verts", "the vertex array must have shape (V, 3)");
  if (faces.ndim() != 2 || faces.shape(1) != 3)
    throw Error(ErrorCode::usage, "faces", "the face array must have shape (F, 3)");
  Mesh mesh;
  const auto nv = static_cast<std::size_t>(verts.shape(0));
  const auto nt = static_cast<std::size_t>(faces.shape(0));
  mesh.positions.resize(nv);
  mesh.triangles.resize(nt);
  auto pv = verts.unchecked<2>();
  for (std::size_t i = 0; i < nv; ++i)
    for (std::size_t a = 0; a < 3; ++a)
      mesh.positions[i][a] = pv(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(a));
  auto pf = faces.unchecked<2>();
  for (std::size_t t = 0; t < nt; ++t)
    for (std::size_t a = 0; a < 3; ++a) {
      const std::int64_t idx = pf(static_cast<py::ssize_t>(t), static_cast<py::ssize_t>(a));
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= nv)
        throw Error(ErrorCode::usage, "faces",
                    "face " + std::to_string(t) + " refers to vertex " + std::to_string(idx) + " of " +
                        std::to_string(nv));
      mesh.triangles[t][a] = static_cast<std::uint32_t>(idx);
    }
  return mesh;
}

VerifyReport verify_view(const VolumeView& view, double iso, const Mesh& mesh, const std::string& frame,
                         const std::string& normals, bool geometry, bool self_intersections, int threads,
                         py::object progress) {
  VerifyOptions o;
  const auto f = parse_frame(frame);
  if (!f) throw Error(ErrorCode::usage, "frame", "unknown frame '" + frame + "'", "use world, axis-aligned or index");
  o.frame = *f;
  o.normals = parse_normals(normals);
  o.check_geometry = geometry;
  o.check_self_intersections = self_intersections;
  if (threads < 0) throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
  o.threads = threads;
  const auto watch = watch_of(std::move(progress));
  o.progress = progress_of(watch);
  return released(watch, [&] { return verify_mesh(view, iso, mesh, o); });
}

// ---------------------------------------------------------------------------------------------
// Errors: the library's message, one line as the command-line tool prints it without its
// "saddle: error: " prefix; the Python type by the error's code.

// saddle.Cancelled: a progress callback returned False.
PyObject* g_cancelled = nullptr;

void translate(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const Error& e) {
    switch (e.code()) {
      case ErrorCode::usage:
      case ErrorCode::bad_input: PyErr_SetString(PyExc_ValueError, e.what()); return;
      case ErrorCode::output: PyErr_SetString(PyExc_OSError, e.what()); return;
      case ErrorCode::too_large: PyErr_SetString(PyExc_MemoryError, e.what()); return;
      case ErrorCode::internal: PyErr_SetString(PyExc_RuntimeError, e.what()); return;
      case ErrorCode::cancelled: PyErr_SetString(g_cancelled, e.what()); return;
    }
    PyErr_SetString(PyExc_RuntimeError, e.what());
  }
}

Geometry geometry_of(const Vec3d& spacing, const Vec3d& origin, const std::array<double, 9>& direction) {
  Geometry g;
  g.spacing = spacing;
  g.origin = origin;
  g.direction = direction;
  return g;
}

// An Extractor over an array or a read Volume; holds what it reads from.
// Members are destroyed in reverse order: the Extractor before what it reads.
struct PyExtractor {
  py::object keep;                    // the array or the Volume object (keeps the memory alive)
  std::shared_ptr<Volume> volume;     // a read Volume's samples (empty for an array)
  std::unique_ptr<Extractor> extractor;
};

}  // namespace
}  // namespace saddle::python

PYBIND11_MODULE(_saddle, m) {
  using namespace saddle;
  using namespace saddle::python;
  m.doc() = "saddle's C++ core; use the saddle package, which documents every function.";
  g_cancelled = PyErr_NewExceptionWithDoc("saddle.Cancelled", "A progress callback returned False and the work stopped.",
                                          PyExc_RuntimeError, nullptr);
  m.attr("Cancelled") = py::handle(g_cancelled);
  py::register_exception_translator(&translate);

  py::class_<PyMesh>(m, "Mesh", py::module_local())
      .def_property_readonly("vertices", [](py::object self) {
        Mesh& mesh = self.cast<PyMesh&>().mesh;
        return view_of(self, reinterpret_cast<float*>(mesh.positions.data()), mesh.vertex_count(), 3, py::dtype::of<float>());
      })
      .def_property_readonly("faces", [](py::object self) {
        Mesh& mesh = self.cast<PyMesh&>().mesh;
        return view_of(self, reinterpret_cast<std::uint32_t*>(mesh.triangles.data()), mesh.triangle_count(), 3, py::dtype::of<std::uint32_t>());
      })
      .def_property_readonly("normals", [](py::object self) -> py::object {
        Mesh& mesh = self.cast<PyMesh&>().mesh;
        if (!mesh.has_normals() && !self.cast<PyMesh&>().normals) return py::none();
        return view_of(self, reinterpret_cast<float*>(mesh.normals.data()), mesh.vertex_count(), 3, py::dtype::of<float>());
      })
      .def_property_readonly("values", [](py::object self) -> py::object {
        Mesh& mesh = self.cast<PyMesh&>().mesh;
        if (!mesh.has_values() && !self.cast<PyMesh&>().values) return py::none();
        return view_of(self, mesh.values.data(), mesh.vertex_count(), 1, py::dtype::of<float>());
      })
      .def_property_readonly("vertex_count", [](const PyMesh& p) { return p.mesh.vertex_count(); })
      .def_property_readonly("triangle_count", [](const PyMesh& p) { return p.mesh.triangle_count(); })
      .def_property_readonly("stats", [](const PyMesh& p) {
        py::dict d;
        d["crossed_cells"] = p.stats.crossed_cells;
        d["ambiguous_cells"] = p.stats.ambiguous_cells;
        d["interior_vertices"] = p.stats.interior_vertices;
        d["max_triangles_per_cell"] = p.stats.max_triangles_per_cell;
        d["visited_bricks"] = p.stats.visited_bricks;
        d["total_bricks"] = p.stats.total_bricks;
        d["seconds"] = p.stats.seconds;
        return d;
      })
      .def("_write", [](const PyMesh& p, const std::string& path, bool ascii, std::optional<std::string> format) {
        MeshWriteOptions o;
        o.ascii = ascii;
        if (format) {
          o.format = mesh_format_from_path(std::filesystem::path("x." + *format));
          if (!o.format) throw Error(ErrorCode::usage, "format", "unknown mesh format '" + *format + "'",
                                     "use ply, obj, stl or off");
        }
        py::gil_scoped_release release;
        write_mesh(p.mesh, path, o);
      });

  m.def("_mesh_from_arrays", [](const py::array_t<float, py::array::forcecast>& verts,
                                const py::array_t<std::int64_t, py::array::forcecast>& faces,
                                const std::optional<py::array_t<float, py::array::forcecast>>& normals,
                                const std::optional<py::array_t<float, py::array::forcecast>>& values) {
    auto p = std::make_unique<PyMesh>();
    p->mesh = mesh_from_arrays(verts, faces);
    p->normals = normals.has_value();
    p->values = values.has_value();
    const std::size_t nv = p->mesh.vertex_count();
    if (normals) {
      if (normals->ndim() != 2 || static_cast<std::size_t>(normals->shape(0)) != nv || normals->shape(1) != 3)
        throw Error(ErrorCode::usage, "normals", "the normal array must have shape (V, 3) like the vertices");
      p->mesh.normals.resize(nv);
      auto n = normals->unchecked<2>();
      for (std::size_t i = 0; i < nv; ++i)
        for (std::size_t a = 0; a < 3; ++a) p->mesh.normals[i][a] = n(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(a));
    }
    if (values) {
      if (values->ndim() != 1 || static_cast<std::size_t>(values->shape(0)) != nv)
        throw Error(ErrorCode::usage, "values", "the value array must have shape (V,) like the vertices");
      p->mesh.values.resize(nv);
      auto v = values->unchecked<1>();
      for (std::size_t i = 0; i < nv; ++i) p->mesh.values[i] = v(static_cast<py::ssize_t>(i));
    }
    return p;
  });

  m.def("_read_mesh", [](const std::string& path) {
    auto p = std::make_unique<PyMesh>();
    py::gil_scoped_release release;
    p->mesh = read_mesh(path);
    return p;
  });

  py::class_<PyVolume>(m, "Volume", py::module_local())
      .def_property_readonly("samples", [](py::object self) { return samples_view(self); })
      .def_property_readonly("spacing", [](const PyVolume& v) { return v.volume->spacing(); })
      .def_property_readonly("origin", [](const PyVolume& v) { return v.volume->origin(); })
      .def_property_readonly("direction", [](const PyVolume& v) {
        py::array_t<double> d({3, 3});
        std::memcpy(d.mutable_data(), v.volume->direction().data(), 9 * sizeof(double));
        return d;
      })
      .def_property_readonly("dims", [](const PyVolume& v) { return v.volume->dims(); })
      .def_property_readonly("format", [](const PyVolume& v) { return std::string(volume_format_name(v.info.format)); })
      .def_property_readonly("space", [](const PyVolume& v) { return v.info.space; })
      .def_property_readonly("notes", [](const PyVolume& v) { return v.info.notes; });

  m.def("_read_volume", &read_volume_file);

  m.def("_extract_array", [](const py::array& a, double iso, const Vec3d& spacing, const Vec3d& origin,
                             const std::array<double, 9>& direction, const std::string& method, bool normals,
                             bool values, bool flip, const std::string& frame, int threads, py::object progress,
                             bool closed, int smooth, const std::string& interpolant) {
    const Samples s = samples_of(a);  // holds the array while the view is read
    return extract_view(view_of_samples(s, geometry_of(spacing, origin, direction)), iso, method, normals, values,
                        flip, frame, threads, std::move(progress), SolidOptions{closed, smooth, interpolant});
  });
  m.def("_extract_volume", [](const PyVolume& v, double iso, const std::string& method, bool normals, bool values,
                              bool flip, const std::string& frame, int threads, py::object progress, bool closed,
                              int smooth, const std::string& interpolant) {
    return extract_view(v.volume->view(), iso, method, normals, values, flip, frame, threads, std::move(progress),
                        SolidOptions{closed, smooth, interpolant});
  });
  m.def("_marching_cubes", &marching_cubes_array);
  // Working memory kept between calls (saddle/extract.hpp): the extraction workspaces and the
  // store of freed mesh blocks (saddle/mesh.hpp), together. The blocks' bytes are read before
  // they are freed: a call finishing meanwhile may give back a block that is then counted or not.
  m.def("_retained_working_memory", [] { return retained_working_memory() + detail::stored_bytes(); });
  m.def("_release_working_memory", [] {
    const std::uint64_t blocks = detail::stored_bytes();
    detail::release_stored_blocks();
    return release_working_memory() + blocks;
  });

  py::class_<PyExtractor>(m, "_Extractor", py::module_local())
      .def(py::init([](py::object source, const Vec3d& spacing, const Vec3d& origin,
                       const std::array<double, 9>& direction, int threads, py::object progress) {
        if (threads < 0)
          throw Error(ErrorCode::usage, "threads", "the thread count is negative", "pass 0 for all hardware threads");
        auto p = std::make_unique<PyExtractor>();
        p->keep = source;  // the Extractor reads its memory: held as long as the Extractor lives
        const auto watch = watch_of(std::move(progress));
        if (py::isinstance<PyVolume>(source)) {
          p->volume = source.cast<PyVolume&>().volume;
          released(watch, [&] {
            p->extractor = std::make_unique<Extractor>(*p->volume, threads, progress_of(watch));
            return 0;
          });
        } else {
          const Samples s = samples_of(source.cast<py::array>());
          const VolumeView view = view_of_samples(s, geometry_of(spacing, origin, direction));
          released(watch, [&] {
            p->extractor = std::make_unique<Extractor>(view, threads, std::shared_ptr<const void>(), progress_of(watch));
            return 0;
          });
        }
        return p;
      }))
      .def("extract", [](const PyExtractor& p, double iso, const std::string& method, bool normals, bool values,
                         bool flip, const std::string& frame, int threads, py::object progress, bool closed,
                         int smooth, const std::string& interpolant) {
        const auto watch = watch_of(std::move(progress));
        ExtractOptions o = extract_options(method, normals, values, flip, frame, threads, watch,
                                           SolidOptions{closed, smooth, interpolant});
        auto result = std::make_unique<PyMesh>();
        result->normals = normals;
        result->values = values;
        released(watch, [&] {
          result->mesh = p.extractor->extract(iso, o, &result->stats);
          return 0;
        });
        return result;
      })
      .def_property_readonly("source", [](const PyExtractor& p) { return p.keep; })
      .def_property_readonly("octree_bytes", [](const PyExtractor& p) { return p.extractor->octree_bytes(); });

  py::class_<VerifyCheck>(m, "Check", py::module_local())
      .def_readonly("name", &VerifyCheck::name)
      .def_readonly("passed", &VerifyCheck::passed)
      .def_readonly("summary", &VerifyCheck::summary)
      .def_readonly("tested", &VerifyCheck::tested)
      .def_readonly("failed", &VerifyCheck::failed)
      .def("__bool__", [](const VerifyCheck& c) { return c.passed; })
      .def("__repr__", [](const VerifyCheck& c) {
        return "<Check " + c.name + (c.passed ? " PASS" : " FAIL") + ": " + c.summary + ">";
      });

  py::class_<VerifyReport>(m, "Report", py::module_local())
      .def_property_readonly("passed", &VerifyReport::passed)
      .def_readonly("checks", &VerifyReport::checks)
      .def("__getitem__", [](const VerifyReport& r, const std::string& name) {
        const VerifyCheck* c = r.find(name);
        if (!c) throw py::key_error(name);
        return *c;
      })
      .def("__contains__", [](const VerifyReport& r, const std::string& name) { return r.find(name) != nullptr; })
      .def_readonly("offending_cell_count", &VerifyReport::offending_cell_count)
      .def_readonly("intersecting_pair_count", &VerifyReport::intersecting_pair_count)
      .def_readonly("input_vertices", &VerifyReport::input_vertices)
      .def_readonly("input_triangles", &VerifyReport::input_triangles)
      .def_readonly("welded_vertices", &VerifyReport::welded_vertices)
      .def_readonly("crossed_cells", &VerifyReport::crossed_cells)
      .def_readonly("crossed_edges", &VerifyReport::crossed_edges)
      .def_readonly("seconds", &VerifyReport::seconds)
      .def_property_readonly("offending_cells", [](const VerifyReport& r) {
        py::list out;
        for (const OffendingCell& c : r.offending_cells) {
          py::dict d;
          d["cell"] = c.cell;
          d["case_index"] = c.case_index;
          d["values"] = c.values;
          d["check"] = c.check;
          d["problem"] = c.problem;
          out.append(d);
        }
        return out;
      })
      .def("text", &VerifyReport::text)
      .def("json", &VerifyReport::json)
      .def("__bool__", &VerifyReport::passed)
      .def("__str__", &VerifyReport::text)
      .def("__repr__", [](const VerifyReport& r) {
        return std::string("<Report ") + (r.passed() ? "passed" : "failed") + ", " + std::to_string(r.checks.size()) +
               " checks>";
      });

  m.def("_verify", [](const py::array& a, double iso, const PyMesh& mesh, const Vec3d& spacing, const Vec3d& origin,
                      const std::array<double, 9>& direction, const std::string& frame, const std::string& normals,
                      bool geometry, bool self_intersections, int threads, py::object progress) {
    const Samples s = samples_of(a);
    return verify_view(view_of_samples(s, geometry_of(spacing, origin, direction)), iso, mesh.mesh, frame, normals,
                       geometry, self_intersections, threads, std::move(progress));
  });
  m.def("_verify_volume", [](const PyVolume& v, double iso, const PyMesh& mesh, const std::string& frame,
                             const std::string& normals, bool geometry, bool self_intersections, int threads,
                             py::object progress) {
    return verify_view(v.volume->view(), iso, mesh.mesh, frame, normals, geometry, self_intersections, threads,
                       std::move(progress));
  });
  // The samples of NumPy arrays are read where they lie (saddle::VolumeView), never copied.
  m.attr("_reads_in_place") = true;
  m.def("_vertex_limit", [] { return std::numeric_limits<std::int32_t>::max(); });
}

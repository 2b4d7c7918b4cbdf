// Constrained vertex moves: trimonotonic placement and Taubin smoothing (see smooth.hpp).
#include "extract/smooth.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "topology/embedding.hpp"
#include "topology/monotone.hpp"
#include "topology/trilinear.hpp"

namespace saddle::smooth {
namespace {

using P3 = std::array<double, 3>;

// Taubin's λ|μ pair (Taubin 1995): a shrinking step λ > 0 then an inflating one μ < -λ; the
// pass-band frequency k = 1/λ + 1/μ ≈ 0.11 keeps the low frequencies (the shape) and damps
// the staircase's high ones without the shrinking of plain Laplacian smoothing.
constexpr double kLambda = 0.5;
constexpr double kMu = -0.53;

constexpr int kInterior = 3;  // Carrier::axis of an interior vertex
// More triangles than any cell has (verify's bound is 24); the pair test boxes up to 64.
constexpr std::size_t kMaxRun = 64;

// Where one vertex may be: on the edge from `lo` along `axis`, or (axis == kInterior) in the
// cell whose corner 0 is `lo`.
struct Carrier {
  P3 lo{};
  int axis = kInterior;
  std::uint64_t edge_start = 0;  // linear index of the edge's lower sample (edge vertices)
};

// Compressed rows: row r is items[offset[r], offset[r + 1]).
struct Rows {
  std::vector<std::uint64_t> offset;
  std::vector<std::uint32_t> items;
  const std::uint32_t* begin(std::size_t r) const { return items.data() + offset[r]; }
  const std::uint32_t* end(std::size_t r) const { return items.data() + offset[r + 1]; }
};

// Rows from (row, item) pairs, each row sorted and without repeats; built sequentially so the
// order never depends on threads.
Rows make_rows(std::size_t rows, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  Rows r;
  r.offset.assign(rows + 1, 0);
  for (const auto& p : pairs) ++r.offset[p.first + 1];
  for (std::size_t i = 0; i < rows; ++i) r.offset[i + 1] += r.offset[i];
  r.items.resize(pairs.size());
  std::vector<std::uint64_t> next(r.offset.begin(), r.offset.end() - 1);
  for (const auto& p : pairs) r.items[next[p.first]++] = p.second;
  return r;
}

class Mover {
 public:
  Mover(const Volume& volume, double iso, const ExtractOptions& options, const pipeline::Carriers& carriers,
        Mesh& mesh)
      : volume_(volume),
        iso_(iso),
        options_(options),
        mesh_(mesh),
        frame_(frame_transform(volume, options.frame)),
        weight_(options.interpolant == Interpolant::smoothstep ? topology::Weight::smoothstep
                                                               : topology::Weight::linear) {
    const std::size_t nv = mesh.positions.size();
    const auto& d = volume.dims();
    carrier_.resize(nv);
    x_.resize(nv);
    for (std::size_t v = 0; v < nv; ++v) {
      const std::uint64_t code = carriers.vertex[v];
      Carrier& c = carrier_[v];
      std::uint64_t linear = code;
      if (code & pipeline::Carriers::kInteriorBit) {
        linear = code & ~pipeline::Carriers::kInteriorBit;
        c.axis = kInterior;
      } else {
        c.axis = static_cast<int>(code % 3);
        linear = code / 3;
        c.edge_start = linear;
      }
      const auto nx = static_cast<std::uint64_t>(d[0]), ny = static_cast<std::uint64_t>(d[1]);
      c.lo = {static_cast<double>(linear % nx), static_cast<double>(linear / nx % ny),
              static_cast<double>(linear / (nx * ny))};
      x_[v] = carriers.index_position[v];
    }
    for (int a = 0; a < 3; ++a) {
      P3 e{0, 0, 0};
      e[static_cast<std::size_t>(a)] = 1;
      const Vec3d m = frame_.vector({e[0], e[1], e[2]});
      column_[static_cast<std::size_t>(a)] = {m[0], m[1], m[2]};
    }
    for (std::size_t a = 0; a < 3; ++a)
      for (std::size_t b = 0; b < 3; ++b)
        metric_[a][b] = column_[a][0] * column_[b][0] + column_[a][1] * column_[b][1] + column_[a][2] * column_[b][2];
    build_neighbours();
    build_cells(carriers);
    held_.assign(nv, 0);
  }

  // Moves every vertex to the interpolant's surface (a no-op for the trilinear one).
  void place_on_interpolant() {
    if (weight_ == topology::Weight::linear) return;
    propose([&](std::size_t v) {
      const Carrier& c = carrier_[v];
      P3 y = x_[v];
      if (c.axis == kInterior) {
        // The trilinear point p has F(p) = t, so W^-1(p) lies on G = F o W; the pipeline kept p
        // the margin inside the cell in F's coordinates, which W^-1 stretches near the faces,
        // so Newton steps on G (kept the margin inside in G's coordinates) finish the job.
        P3 q{};
        for (std::size_t a = 0; a < 3; ++a) q[a] = topology::weight_inverse(weight_, x_[v][a] - c.lo[a]);
        project_on_interpolant(c, q);
        for (std::size_t a = 0; a < 3; ++a) y[a] = c.lo[a] + q[a];
      } else {
        const auto a = static_cast<std::size_t>(c.axis);
        const double f0 = volume_.value(c.edge_start), f1 = volume_.value(c.edge_start + stride(c.axis));
        y[a] = c.lo[a] + topology::weight_inverse(weight_, (iso_ - f0) / (f1 - f0));
      }
      return clamp_to_carrier(v, y);
    });
  }

  void smooth(int iterations, const std::function<void(double)>& progress) {
    for (int it = 0; it < iterations; ++it) {
      for (const double factor : {kLambda, kMu}) {
        propose([&](std::size_t v) {
          const std::size_t n = static_cast<std::size_t>(neighbours_.offset[v + 1] - neighbours_.offset[v]);
          if (n == 0) return x_[v];
          P3 mean{0, 0, 0};
          for (const std::uint32_t* u = neighbours_.begin(v); u != neighbours_.end(v); ++u)
            for (std::size_t a = 0; a < 3; ++a) mean[a] += x_[*u][a];
          P3 y = x_[v];
          const Carrier& c = carrier_[v];
          P3 step{};
          for (std::size_t a = 0; a < 3; ++a) step[a] = factor * (mean[a] / static_cast<double>(n) - x_[v][a]);
          if (c.axis == kInterior) {
            for (std::size_t a = 0; a < 3; ++a) y[a] += step[a];
          } else {
            // The move's component along the edge in the frame's metric: the nearest point of
            // the edge line to where the frame-space step would go.
            const auto a = static_cast<std::size_t>(c.axis);
            const double along = metric_[a][0] * step[0] + metric_[a][1] * step[1] + metric_[a][2] * step[2];
            y[a] += along / metric_[a][a];
          }
          return clamp_to_carrier(v, y);
        });
      }
      if (progress) progress(static_cast<double>(it + 1) / static_cast<double>(iterations));
    }
  }

  // Normals and values for the moved positions.
  void finish() {
    const std::size_t nv = x_.size();
    if (options_.normals) {
      std::vector<P3> sum(nv, P3{0, 0, 0});
      for (const Triangle& t : mesh_.triangles) {
        P3 p[3];
        for (int n = 0; n < 3; ++n)
          for (std::size_t a = 0; a < 3; ++a) p[n][a] = mesh_.positions[t[static_cast<std::size_t>(n)]][a];
        const P3 u{p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
        const P3 w{p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
        // The cross product's length is twice the area: area weighting comes with it.
        const P3 cr{u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        for (const std::uint32_t v : t)
          for (std::size_t a = 0; a < 3; ++a) sum[v][a] += cr[a];
      }
      mesh_.normals.resize(nv);
      for (std::size_t v = 0; v < nv; ++v) {
        const double len = std::sqrt(sum[v][0] * sum[v][0] + sum[v][1] * sum[v][1] + sum[v][2] * sum[v][2]);
        mesh_.normals[v] = len > 0.0 ? Vec3f{static_cast<float>(sum[v][0] / len), static_cast<float>(sum[v][1] / len),
                                             static_cast<float>(sum[v][2] / len)}
                                     : Vec3f{0.0f, 0.0f, 0.0f};
      }
    }
    if (options_.values) {
      mesh_.values.resize(nv);
      for (std::size_t v = 0; v < nv; ++v) mesh_.values[v] = static_cast<float>(value_at(v));
    }
  }

  std::uint64_t held() const {
    std::uint64_t n = 0;
    for (const std::uint8_t h : held_) n += h;
    return n;
  }

 private:
  std::uint64_t stride(int axis) const {
    const auto& d = volume_.dims();
    return axis == 0 ? 1u : axis == 1 ? static_cast<std::uint64_t>(d[0]) : static_cast<std::uint64_t>(d[0] * d[1]);
  }

  P3 clamp_to_carrier(std::size_t v, P3 y) const {
    const Carrier& c = carrier_[v];
    for (std::size_t a = 0; a < 3; ++a) {
      if (c.axis == kInterior || static_cast<int>(a) == c.axis)
        y[a] = std::clamp(y[a], c.lo[a] + kSmoothMargin, c.lo[a] + 1.0 - kSmoothMargin);
      else
        y[a] = c.lo[a];
    }
    return y;
  }

  Vec3f world(const P3& p) const {
    // The pipeline's own conversion (Kernel::world), so the checked positions are the written ones.
    const Vec3d w = frame_.to_frame({p[0], p[1], p[2]});
    return {static_cast<float>(w[0]), static_cast<float>(w[1]), static_cast<float>(w[2])};
  }

  // Newton steps on G(q) = F(W(q)) - t from cell point q, inside [margin, 1 - margin]^3, until
  // |G| is within rounding of the cell's values.
  void project_on_interpolant(const Carrier& c, P3& q) const {
    double s[8], scale = 0.0;
    for (int n = 0; n < 8; ++n) {
      s[n] = volume_.value(static_cast<std::int64_t>(c.lo[0]) + (n & 1), static_cast<std::int64_t>(c.lo[1]) + ((n >> 1) & 1),
                           static_cast<std::int64_t>(c.lo[2]) + ((n >> 2) & 1)) -
             iso_;
      scale = std::max(scale, std::abs(s[n]));
    }
    const topology::Trilinear f(s);
    for (int it = 0; it < 8; ++it) {
      double w[3], g[3];
      for (std::size_t a = 0; a < 3; ++a) w[a] = topology::weight(weight_, q[a]);
      const double value = f.value_and_gradient(w, g);
      for (std::size_t a = 0; a < 3; ++a) g[a] *= topology::weight_derivative(weight_, q[a]);
      const double gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
      if (!(gg > 0.0) || std::abs(value) <= 1e-12 * scale) break;
      for (std::size_t a = 0; a < 3; ++a) q[a] = std::clamp(q[a] - value * g[a] / gg, kSmoothMargin, 1.0 - kSmoothMargin);
    }
  }

  // The interpolant's value at vertex v: along the edge for an edge vertex, in the cell for an
  // interior one.
  double value_at(std::size_t v) const {
    const Carrier& c = carrier_[v];
    if (c.axis != kInterior) {
      const auto a = static_cast<std::size_t>(c.axis);
      const double f0 = volume_.value(c.edge_start), f1 = volume_.value(c.edge_start + stride(c.axis));
      return f0 + topology::weight(weight_, x_[v][a] - c.lo[a]) * (f1 - f0);
    }
    const auto i = static_cast<std::int64_t>(c.lo[0]), j = static_cast<std::int64_t>(c.lo[1]),
               k = static_cast<std::int64_t>(c.lo[2]);
    P3 w{};
    for (std::size_t a = 0; a < 3; ++a) w[a] = topology::weight(weight_, x_[v][a] - c.lo[a]);
    double f = 0.0;
    for (int n = 0; n < 8; ++n) {
      const int bx = n & 1, by = (n >> 1) & 1, bz = (n >> 2) & 1;
      const double s = volume_.value(i + bx, j + by, k + bz);
      f += s * (bx ? w[0] : 1 - w[0]) * (by ? w[1] : 1 - w[1]) * (bz ? w[2] : 1 - w[2]);
    }
    return f;
  }

  // Neighbours for the umbrella operator: the vertices joined by a mesh edge; a vertex on the
  // mesh boundary (an edge of one triangle, on the volume's box) uses only its neighbours
  // along the boundary, so that boundary curves are smoothed as curves.
  void build_neighbours() {
    const std::size_t nv = x_.size();
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    pairs.reserve(mesh_.triangles.size() * 6);
    for (const Triangle& t : mesh_.triangles)
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t a = t[static_cast<std::size_t>(e)], b = t[static_cast<std::size_t>((e + 1) % 3)];
        pairs.emplace_back(a, b);
        pairs.emplace_back(b, a);
      }
    Rows raw = make_rows(nv, pairs);
    pairs.clear();
    std::vector<std::uint32_t> row;
    for (std::size_t v = 0; v < nv; ++v) {
      row.assign(raw.begin(v), raw.end(v));
      std::sort(row.begin(), row.end());
      bool boundary = false;
      std::vector<std::uint32_t> all, rim;
      for (std::size_t i = 0; i < row.size();) {
        std::size_t j = i;
        while (j < row.size() && row[j] == row[i]) ++j;
        all.push_back(row[i]);
        if (j - i == 1) {  // the edge v-row[i] has one triangle
          boundary = true;
          rim.push_back(row[i]);
        }
        i = j;
      }
      for (const std::uint32_t u : boundary ? rim : all) pairs.emplace_back(static_cast<std::uint32_t>(v), u);
    }
    neighbours_ = make_rows(nv, pairs);
  }

  // Runs of triangles of one cell (the pipeline writes them cell by cell) with two or more
  // triangles: a lone triangle has its three vertices on the edges at one corner and can
  // neither cross nor collapse. Then, per vertex, the runs it belongs to.
  void build_cells(const pipeline::Carriers& carriers) {
    const std::size_t nt = mesh_.triangles.size();
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    for (std::size_t t = 0; t < nt;) {
      std::size_t u = t;
      while (u < nt && carriers.triangle_cell[u] == carriers.triangle_cell[t]) ++u;
      if (u - t >= 2) {
        const auto run = static_cast<std::uint32_t>(run_begin_.size());
        run_begin_.push_back(t);
        run_end_.push_back(u);
        for (std::size_t n = t; n < u; ++n)
          for (const std::uint32_t v : mesh_.triangles[n]) pairs.emplace_back(v, run);
      }
      t = u;
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    vertex_runs_ = make_rows(x_.size(), pairs);
  }

  // True when two triangles of run r cross or one collapses at `positions`.
  bool run_fails(std::size_t r, const Buffer<Vec3f>& positions) const {
    std::uint32_t ids[kMaxRun * 3];
    Vec3f local[kMaxRun * 3];
    topology::LocalTri tris[kMaxRun];
    std::size_t n_ids = 0, n_tris = 0;
    for (std::size_t t = run_begin_[r]; t < run_end_[r] && n_tris < kMaxRun; ++t) {
      topology::LocalTri& lt = tris[n_tris++];
      for (std::size_t c = 0; c < 3; ++c) {
        const std::uint32_t v = mesh_.triangles[t][c];
        std::size_t at = 0;
        while (at < n_ids && ids[at] != v) ++at;
        if (at == n_ids) {
          ids[n_ids] = v;
          local[n_ids++] = positions[v];
        }
        lt[c] = static_cast<std::uint8_t>(at);
      }
    }
    // A collapsed triangle shares an edge with another of its component (every component
    // with two or more triangles is a triangulated disc or annulus), and the pair test reports
    // a collapsed triangle on a common edge.
    return topology::intersecting_pairs(local, tris, n_tris, 1) > 0;
  }

  // One Jacobi move: target(v) from the current positions for every vertex, then the moved
  // cells checked and backed off until none fails; the result becomes current.
  template <class Target>
  void propose(const Target& target) {
    const std::size_t nv = x_.size();
    std::vector<P3> y(nv);
    std::vector<std::uint8_t> moved(nv, 0);
    Buffer<Vec3f> positions;
    positions.resize(nv);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t v = r.begin(); v < r.end(); ++v) {
        y[v] = target(v);
        positions[v] = world(y[v]);
        moved[v] = positions[v] != mesh_.positions[v];
        if (!moved[v]) y[v] = x_[v];
      }
    });
    // Runs to test: those with a moved vertex; later rounds, those touching a vertex just held.
    std::vector<std::uint8_t> test(run_begin_.size(), 0);
    for (std::size_t v = 0; v < nv; ++v)
      if (moved[v])
        for (const std::uint32_t* r = vertex_runs_.begin(v); r != vertex_runs_.end(v); ++r) test[*r] = 1;
    std::vector<std::uint8_t> fails(run_begin_.size(), 0);
    for (;;) {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, test.size(), 256),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t n = r.begin(); n < r.end(); ++n)
                            fails[n] = test[n] && run_fails(n, positions);
                        });
      std::fill(test.begin(), test.end(), std::uint8_t{0});
      bool any = false;
      for (std::size_t r = 0; r < fails.size(); ++r) {
        if (!fails[r]) continue;
        fails[r] = 0;
        for (std::size_t t = run_begin_[r]; t < run_end_[r]; ++t)
          for (const std::uint32_t v : mesh_.triangles[t]) {
            if (!moved[v]) continue;  // a cell failing with none of its vertices moved is not ours to fix
            moved[v] = 0;
            held_[v] = 1;
            y[v] = x_[v];
            positions[v] = mesh_.positions[v];
            for (const std::uint32_t* q = vertex_runs_.begin(v); q != vertex_runs_.end(v); ++q) test[*q] = 1;
            any = true;
          }
      }
      if (!any) break;
    }
    x_.swap(y);
    mesh_.positions.swap(positions);
  }

  const Volume& volume_;
  double iso_;
  const ExtractOptions& options_;
  Mesh& mesh_;
  FrameTransform frame_;
  topology::Weight weight_;
  std::array<P3, 3> column_{};    // the frame images of the index axes
  double metric_[3][3] = {};      // their dot products
  std::vector<Carrier> carrier_;
  std::vector<P3> x_;             // current positions, index coordinates
  Rows neighbours_;
  std::vector<std::size_t> run_begin_, run_end_;
  Rows vertex_runs_;
  std::vector<std::uint8_t> held_;
};

}  // namespace

Result apply(const Volume& volume, double iso, const ExtractOptions& options, const pipeline::Carriers& carriers,
             Mesh& mesh, const std::function<void(double)>& progress) {
  tbb::task_arena arena(pipeline::worker_count(options.threads));
  Result result;
  arena.execute([&] {
    Mover mover(volume, iso, options, carriers, mesh);
    mover.place_on_interpolant();
    mover.smooth(options.smooth, progress);
    mover.finish();
    result.held_vertices = mover.held();
  });
  return result;
}

}  // namespace saddle::smooth

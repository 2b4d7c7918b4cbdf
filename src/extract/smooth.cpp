// Constrained vertex moves: trimonotonic placement and Taubin smoothing (see smooth.hpp).
#include "extract/smooth.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/arenas.hpp"
#include "extract/view_samples.hpp"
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
  std::array<std::int32_t, 3> lo{};
  std::int32_t axis = kInterior;
};

// Compressed rows: row r is items[offset[r], offset[r + 1]).
struct Rows {
  std::vector<std::uint64_t> offset;
  std::vector<std::uint32_t> items;
  const std::uint32_t* begin(std::size_t r) const { return items.data() + offset[r]; }
  const std::uint32_t* end(std::size_t r) const { return items.data() + offset[r + 1]; }
};

class Mover {
 public:
  Mover(const VolumeView& volume, double iso, const ExtractOptions& options, const pipeline::Carriers& carriers,
        Mesh& mesh)
      : volume_(volume),
        iso_(iso),
        options_(options),
        mesh_(mesh),
        frame_(frame_transform(volume, options.frame)),
        weight_(options.interpolant == Interpolant::smoothstep ? topology::Weight::smoothstep
                                                               : topology::Weight::linear) {
    const std::size_t nv = mesh.positions.size();
    const auto& d = volume.dims;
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
        c.axis = static_cast<std::int32_t>(code % 3);
        linear = code / 3;
      }
      const auto nx = static_cast<std::uint64_t>(d[0]), ny = static_cast<std::uint64_t>(d[1]);
      c.lo = {static_cast<std::int32_t>(linear % nx), static_cast<std::int32_t>(linear / nx % ny),
              static_cast<std::int32_t>(linear / (nx * ny))};
      // The written position back in index coordinates (to rounding; the carrier's own
      // coordinates exactly).
      const Vec3f& w = mesh.positions[v];
      const Vec3d q = frame_.to_index({w[0], w[1], w[2]});
      x_[v] = clamp_to_carrier(v, {q[0], q[1], q[2]});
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
        for (std::size_t a = 0; a < 3; ++a) q[a] = topology::weight_inverse(weight_, x_[v][a] - lo(c, a));
        project_on_interpolant(c, q);
        for (std::size_t a = 0; a < 3; ++a) y[a] = lo(c, a) + q[a];
      } else {
        const auto a = static_cast<std::size_t>(c.axis);
        const double f0 = volume_.value(edge_start(c)), f1 = volume_.value(edge_start(c) + stride(c.axis));
        y[a] = lo(c, a) + topology::weight_inverse(weight_, (iso_ - f0) / (f1 - f0));
      }
      return clamp_to_carrier(v, y);
    });
  }

  void smooth(int iterations, const std::function<void(double)>& progress) {
    for (int it = 0; it < iterations; ++it) {
      for (const double factor : {kLambda, kMu}) {
        propose([&](std::size_t v) {
          const std::size_t n = neighbour_count_[v];
          if (n == 0) return x_[v];
          P3 mean{0, 0, 0};
          for (const std::uint32_t* u = neighbours_.begin(v); u != neighbours_.begin(v) + n; ++u)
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

  static double lo(const Carrier& c, std::size_t a) { return static_cast<double>(c.lo[a]); }
  std::uint64_t edge_start(const Carrier& c) const {
    const auto& d = volume_.dims();
    return static_cast<std::uint64_t>(c.lo[0] + d[0] * (c.lo[1] + d[1] * std::int64_t{c.lo[2]}));
  }

  P3 clamp_to_carrier(std::size_t v, P3 y) const {
    const Carrier& c = carrier_[v];
    for (std::size_t a = 0; a < 3; ++a) {
      if (c.axis == kInterior || static_cast<int>(a) == c.axis)
        y[a] = std::clamp(y[a], lo(c, a) + kSmoothMargin, lo(c, a) + 1.0 - kSmoothMargin);
      else
        y[a] = lo(c, a);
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
      s[n] = volume_.value(std::int64_t{c.lo[0]} + (n & 1), std::int64_t{c.lo[1]} + ((n >> 1) & 1),
                           std::int64_t{c.lo[2]} + ((n >> 2) & 1)) -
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
      const double f0 = volume_.value(edge_start(c)), f1 = volume_.value(edge_start(c) + stride(c.axis));
      return f0 + topology::weight(weight_, x_[v][a] - lo(c, a)) * (f1 - f0);
    }
    const auto i = std::int64_t{c.lo[0]}, j = std::int64_t{c.lo[1]},
               k = std::int64_t{c.lo[2]};
    P3 w{};
    for (std::size_t a = 0; a < 3; ++a) w[a] = topology::weight(weight_, x_[v][a] - lo(c, a));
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
    Rows raw;
    raw.offset.assign(nv + 1, 0);
    for (const Triangle& t : mesh_.triangles)
      for (const std::uint32_t v : t) raw.offset[v + 1] += 2;
    for (std::size_t v = 0; v < nv; ++v) raw.offset[v + 1] += raw.offset[v];
    raw.items.resize(raw.offset[nv]);
    {
      std::vector<std::uint64_t> next(raw.offset.begin(), raw.offset.end() - 1);
      for (const Triangle& t : mesh_.triangles)
        for (std::size_t e = 0; e < 3; ++e) {
          const std::uint32_t a = t[e], b = t[(e + 1) % 3];
          raw.items[next[a]++] = b;
          raw.items[next[b]++] = a;
        }
    }
    // Per vertex: its neighbours sorted, each once; a neighbour seen once is across an edge
    // of one triangle. Kept in place at the front of the vertex's raw row.
    std::vector<std::uint8_t> kept(nv);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t v = r.begin(); v < r.end(); ++v) {
        std::uint32_t* row = raw.items.data() + raw.offset[v];
        const std::size_t n = static_cast<std::size_t>(raw.offset[v + 1] - raw.offset[v]);
        std::sort(row, row + n);
        std::size_t rim = 0;
        for (std::size_t i = 0; i < n;) {
          std::size_t j = i;
          while (j < n && row[j] == row[i]) ++j;
          if (j - i == 1) ++rim;
          i = j;
        }
        const bool boundary = rim > 0;
        std::size_t out = 0;
        for (std::size_t i = 0; i < n;) {
          std::size_t j = i;
          while (j < n && row[j] == row[i]) ++j;
          if (!boundary || j - i == 1) row[out++] = row[i];
          i = j;
        }
        // At most 4 cells of at most 24 triangles meet at a vertex: far below 255.
        kept[v] = static_cast<std::uint8_t>(std::min<std::size_t>(out, 255));
      }
    });
    neighbours_ = std::move(raw);
    neighbour_count_ = std::move(kept);
  }

  // Runs of triangles of one cell (the pipeline writes them cell by cell) with two or more
  // triangles: a lone triangle has its three vertices on the edges at one corner and can
  // neither cross nor collapse.
  void build_cells(const pipeline::Carriers& carriers) {
    const std::size_t nt = mesh_.triangles.size();
    for (std::size_t t = 0; t < nt;) {
      std::size_t u = t;
      while (u < nt && u - t < kMaxRun && carriers.triangle_cell[u] == carriers.triangle_cell[t]) ++u;
      if (u - t >= 2) {
        run_begin_.push_back(t);
        run_count_.push_back(static_cast<std::uint8_t>(u - t));
      }
      t = u;
    }
  }

  // True when a vertex of run r has state `s`.
  bool run_has(std::size_t r, std::uint8_t s) const {
    for (std::size_t t = run_begin_[r]; t < run_begin_[r] + run_count_[r]; ++t)
      for (const std::uint32_t v : mesh_.triangles[t])
        if (moved_[v] == s) return true;
    return false;
  }

  // True when two triangles of run r cross or one collapses at `positions`.
  bool run_fails(std::size_t r, const Buffer<Vec3f>& positions) const {
    std::uint32_t ids[kMaxRun * 3];
    Vec3f local[kMaxRun * 3];
    topology::LocalTri tris[kMaxRun];
    std::size_t n_ids = 0, n_tris = 0;
    for (std::size_t t = run_begin_[r]; t < run_begin_[r] + run_count_[r]; ++t) {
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
    // Scratch kept across steps (every element is written below before it is read).
    std::vector<P3>& y = next_;
    std::vector<std::uint8_t>& moved = moved_;
    Buffer<Vec3f>& positions = next_positions_;
    y.resize(nv);
    moved.resize(nv);
    positions.resize(nv);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t v = r.begin(); v < r.end(); ++v) {
        y[v] = target(v);
        positions[v] = world(y[v]);
        moved[v] = positions[v] != mesh_.positions[v] ? kMoved : kStill;
        if (moved[v] == kStill) y[v] = x_[v];
      }
    });
    // Rounds: test the runs with a moved vertex (first round) or a vertex held in the round
    // before (kJustHeld); hold every moved vertex of a failing run.
    std::vector<std::uint8_t> fails(run_begin_.size(), 0);
    std::vector<std::uint32_t> just_held;
    std::uint8_t wanted = kMoved;
    for (;;) {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fails.size(), 256),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t n = r.begin(); n < r.end(); ++n)
                            fails[n] = run_has(n, wanted) && run_fails(n, positions);
                        });
      for (const std::uint32_t v : just_held) moved[v] = kStill;
      just_held.clear();
      for (std::size_t r = 0; r < fails.size(); ++r) {
        if (!fails[r]) continue;
        for (std::size_t t = run_begin_[r]; t < run_begin_[r] + run_count_[r]; ++t)
          for (const std::uint32_t v : mesh_.triangles[t]) {
            if (moved[v] != kMoved) continue;  // a cell failing with none of its vertices moved is not ours to fix
            moved[v] = kJustHeld;
            held_[v] = 1;
            y[v] = x_[v];
            positions[v] = mesh_.positions[v];
            just_held.push_back(v);
          }
      }
      if (just_held.empty()) break;
      wanted = kJustHeld;
    }
    x_.swap(y);
    mesh_.positions.swap(positions);
  }

  extract_detail::ViewSamples volume_;
  double iso_;
  const ExtractOptions& options_;
  Mesh& mesh_;
  FrameTransform frame_;
  topology::Weight weight_;
  std::array<P3, 3> column_{};    // the frame images of the index axes
  double metric_[3][3] = {};      // their dot products
  std::vector<Carrier> carrier_;
  std::vector<P3> x_;             // current positions, index coordinates
  Rows neighbours_;                        // row v begins with its neighbours ...
  std::vector<std::uint8_t> neighbour_count_;  // ... this many of them
  std::vector<std::uint64_t> run_begin_;  // first triangle of each run
  std::vector<std::uint8_t> run_count_;   // its triangles
  static constexpr std::uint8_t kStill = 0, kMoved = 1, kJustHeld = 2;
  std::vector<std::uint8_t> held_;
  std::vector<P3> next_;
  std::vector<std::uint8_t> moved_;
  Buffer<Vec3f> next_positions_;
};

}  // namespace

Result apply(const VolumeView& volume, double iso, const ExtractOptions& options, const pipeline::Carriers& carriers,
             Mesh& mesh, const std::function<void(double)>& progress) {
  ArenaLease arena(pipeline::worker_count(options.threads));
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

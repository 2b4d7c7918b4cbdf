// Mesh hygiene: the combinatorial checks docs/algorithms.md promises beyond the paper (welded, no
// degenerate or duplicate triangles, manifold, watertight inside the box, consistently
// oriented, normals from black toward white).
//
// Edges are gathered per lowest vertex (a CSR of the 3T directed triangle edges), so that each
// undirected edge is found with its use count and directions in O(T) plus small sorts. Vertex
// fans: the link of a vertex (for each incident triangle, the edge opposite the vertex) is a
// graph on its neighbours; the vertex is manifold iff that graph is connected (one fan).
// Normals are compared with the trilinear gradient at each triangle's centroid, weighted by
// area, so slivers and near-saddle triangles cannot dominate the fraction.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

std::array<double, 3> sub(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
std::array<double, 3> cross(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Compressed rows: for each row r, entries [offset[r], offset[r+1]).
struct Rows {
  std::vector<std::uint64_t> offset;
  std::vector<std::uint32_t> entry;
};

}  // namespace

VerifyCheck make_check(std::string name, std::uint64_t tested, std::uint64_t failed, std::string summary) {
  VerifyCheck c;
  c.name = std::move(name);
  c.tested = tested;
  c.failed = failed;
  c.passed = failed == 0;
  c.summary = std::move(summary);
  return c;
}

std::string group_digits(std::uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i != 0 && (digits.size() - i) % 3 == 0) out.push_back(',');
    out.push_back(digits[i]);
  }
  return out;
}

void ExactSum::add(double x) {
  if (!(x > 0.0)) return;
  int e = 0;
  const double m = std::frexp(x, &e);  // x = m 2^e, 0.5 <= m < 1
  const auto mantissa = static_cast<std::uint64_t>(std::ldexp(m, 53));
  e -= 53;
  auto it = std::lower_bound(bins_.begin(), bins_.end(), e,
                             [](const std::pair<int, Bin>& b, int exponent) { return b.first < exponent; });
  if (it == bins_.end() || it->first != e) it = bins_.insert(it, {e, 0});
  it->second += mantissa;
}

void ExactSum::add(const ExactSum& other) {
  for (const auto& [e, sum] : other.bins_) {
    auto it = std::lower_bound(bins_.begin(), bins_.end(), e,
                               [](const std::pair<int, Bin>& b, int exponent) { return b.first < exponent; });
    if (it == bins_.end() || it->first != e) it = bins_.insert(it, {e, 0});
    it->second += sum;
  }
}

double ExactSum::value() const {
  double total = 0.0;
  for (const auto& [e, sum] : bins_) total += std::ldexp(static_cast<double>(sum), e);
  return total;
}

void HygieneTally::add(const HygieneTally& o) {
  weld.duplicate_vertices += o.weld.duplicate_vertices;
  weld.unreferenced += o.weld.unreferenced;
  weld.repeated_index_input += o.weld.repeated_index_input;
  weld.collapsed_by_weld += o.weld.collapsed_by_weld;
  welded_vertices += o.welded_vertices;
  triangles += o.triangles;
  zero += o.zero;
  toward_decreasing.add(o.toward_decreasing);
  toward_increasing.add(o.toward_increasing);
  edges += o.edges;
  boundary += o.boundary;
  holes += o.holes;
  nonmanifold += o.nonmanifold;
  interior += o.interior;
  misoriented += o.misoriented;
  nonmanifold_vertices += o.nonmanifold_vertices;
  used_vertices += o.used_vertices;
  duplicates += o.duplicates;
}

void check_hygiene(const SampleGrid& grid, const VolumeView& volume, const WorkMesh& mesh,
                   const WeldResult& weld, const VerifyOptions& options, int threads,
                   VerifyReport& report) {
  report_hygiene(tally_hygiene(grid, volume, mesh, weld, options, threads), options, report);
}

HygieneTally tally_hygiene(const SampleGrid& grid, const VolumeView& volume, const WorkMesh& mesh,
                           const WeldResult& weld, const VerifyOptions& options, int threads) {
  const std::size_t nv = mesh.info.size();
  const std::size_t nt = mesh.triangles.size();
  HygieneTally tally;
  tally.weld = weld;
  for (std::size_t v = 0; v < nv; ++v) tally.welded_vertices += mesh.owns_vertex(v);
  for (std::size_t t = 0; t < nt; ++t) tally.triangles += mesh.owns_triangle(t);

  // degenerate_triangles (zero area measured in world coordinates)
  const FrameTransform frame = frame_transform(volume, mesh_frame(options));
  constexpr std::size_t grain = 1 << 15;
  const std::size_t chunks = chunk_count(nt, grain);
  std::vector<std::uint64_t> zero_area(chunks, 0);
  std::vector<ExactSum> agree_area(chunks), oppose_area(chunks);
  parallel_chunks(nt, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    for (std::size_t t = begin; t < end; ++t) {
      if (!mesh.owns_triangle(t)) continue;
      const Triangle& tri = mesh.triangles[t];
      // Edge vectors in the mesh's frame: index differences through the frame's linear map.
      auto world_edge = [&](std::uint32_t to) { return frame.vector(sub(mesh.index_pos[to], mesh.index_pos[tri[0]])); };
      const auto n = cross(world_edge(tri[1]), world_edge(tri[2]));
      const double twice_area = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (twice_area == 0.0) {
        ++zero_area[chunk];
        continue;
      }
      std::array<double, 3> centroid{};
      for (std::size_t a = 0; a < 3; ++a)
        centroid[a] = (mesh.index_pos[tri[0]][a] + mesh.index_pos[tri[1]][a] + mesh.index_pos[tri[2]][a]) / 3.0;
      const auto g = grid.gradient(centroid);
      // The gradient in the frame is a covector: divided by the spacing, turned by R^-T.
      const Vec3d w = frame.covector(g);
      const double dot = n[0] * w[0] + n[1] * w[1] + n[2] * w[2];
      if (dot < 0.0) agree_area[chunk].add(twice_area);
      else if (dot > 0.0) oppose_area[chunk].add(twice_area);
    }
  });
  for (std::size_t c = 0; c < chunks; ++c) {
    tally.zero += zero_area[c];
    tally.toward_decreasing.add(agree_area[c]);
    tally.toward_increasing.add(oppose_area[c]);
  }

  // Edges, gathered by their lower vertex: entry = (other vertex << 1) | (lower vertex first).
  Rows by_lower;
  by_lower.offset.assign(nv + 1, 0);
  for (const Triangle& tri : mesh.triangles)
    for (std::size_t k = 0; k < 3; ++k) ++by_lower.offset[std::min(tri[k], tri[(k + 1) % 3]) + 1];
  for (std::size_t v = 0; v < nv; ++v) by_lower.offset[v + 1] += by_lower.offset[v];
  by_lower.entry.resize(3 * nt);
  {
    std::vector<std::uint64_t> fill(by_lower.offset.begin(), by_lower.offset.end() - 1);
    for (const Triangle& tri : mesh.triangles)
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
        const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
        by_lower.entry[fill[lo]++] = (hi << 1) | (a == lo ? 1u : 0u);
      }
  }
  // Vertex ids fit in 31 bits for the packing above; Error(too_large) is thrown earlier
  // otherwise (verify_mesh).
  const double tol = options.edge_tolerance;
  auto on_box_face = [&](std::uint32_t a, std::uint32_t b) {
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const double hi = static_cast<double>(grid.dims()[axis] - 1);
      const double pa = mesh.index_pos[a][axis], pb = mesh.index_pos[b][axis];
      if (std::abs(pa) <= tol && std::abs(pb) <= tol) return true;
      if (std::abs(pa - hi) <= tol && std::abs(pb - hi) <= tol) return true;
    }
    return false;
  };
  constexpr std::size_t vgrain = 1 << 14;
  const std::size_t vchunks = chunk_count(nv, vgrain);
  struct EdgeCounts {
    std::uint64_t edges = 0, boundary = 0, holes = 0, nonmanifold = 0, interior = 0, misoriented = 0;
  };
  std::vector<EdgeCounts> edge_counts(vchunks);
  parallel_chunks(nv, vgrain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    EdgeCounts& c = edge_counts[chunk];
    for (std::size_t v = begin; v < end; ++v) {
      if (!mesh.owns_vertex(v)) continue;
      auto first = by_lower.entry.begin() + static_cast<std::ptrdiff_t>(by_lower.offset[v]);
      auto last = by_lower.entry.begin() + static_cast<std::ptrdiff_t>(by_lower.offset[v + 1]);
      std::sort(first, last);
      for (auto it = first; it != last;) {
        auto jt = it;
        std::uint32_t forward = 0;
        while (jt != last && (*jt >> 1) == (*it >> 1)) forward += *jt++ & 1u;
        const auto uses = static_cast<std::uint64_t>(jt - it);
        ++c.edges;
        if (uses == 1) {
          ++c.boundary;
          if (!on_box_face(static_cast<std::uint32_t>(v), *it >> 1)) ++c.holes;
        } else if (uses == 2) {
          ++c.interior;
          if (forward != 1) ++c.misoriented;
        } else {
          ++c.nonmanifold;
        }
        it = jt;
      }
    }
  });
  for (const EdgeCounts& c : edge_counts) {
    tally.edges += c.edges;
    tally.boundary += c.boundary;
    tally.holes += c.holes;
    tally.nonmanifold += c.nonmanifold;
    tally.interior += c.interior;
    tally.misoriented += c.misoriented;
  }
  by_lower = Rows{};


  // Vertex fans.
  Rows incident;
  incident.offset.assign(nv + 1, 0);
  for (const Triangle& tri : mesh.triangles)
    for (std::uint32_t v : tri) ++incident.offset[v + 1];
  for (std::size_t v = 0; v < nv; ++v) incident.offset[v + 1] += incident.offset[v];
  incident.entry.resize(3 * nt);
  {
    std::vector<std::uint64_t> fill(incident.offset.begin(), incident.offset.end() - 1);
    for (std::size_t t = 0; t < nt; ++t)
      for (std::uint32_t v : mesh.triangles[t]) incident.entry[fill[v]++] = static_cast<std::uint32_t>(t);
  }
  // Fans, and duplicate triangles: two triangles on the same three vertices are both in the
  // incident list of their lowest vertex.
  std::vector<std::uint64_t> multi_fan(vchunks, 0), used_count(vchunks, 0), duplicate_count(vchunks, 0);
  parallel_chunks(nv, vgrain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> neighbours;
    std::vector<std::array<std::uint32_t, 2>> link, lowest_here;
    DisjointSets sets;
    for (std::size_t v = begin; v < end; ++v) {
      const std::uint64_t b = incident.offset[v], e = incident.offset[v + 1];
      if (b == e || !mesh.owns_vertex(v)) continue;
      ++used_count[chunk];
      neighbours.clear();
      link.clear();
      lowest_here.clear();
      for (std::uint64_t i = b; i < e; ++i) {
        const Triangle& tri = mesh.triangles[incident.entry[i]];
        if (std::min({tri[0], tri[1], tri[2]}) == v) {
          std::array<std::uint32_t, 3> sorted = tri;
          sort_small(sorted.data(), 3);
          lowest_here.push_back({sorted[1], sorted[2]});
        }
        std::array<std::uint32_t, 2> opposite{};
        std::size_t k = 0;
        for (std::uint32_t w : tri)
          if (w != v) opposite[k++] = w;
        link.push_back(opposite);
        neighbours.push_back(opposite[0]);
        neighbours.push_back(opposite[1]);
      }
      std::sort(neighbours.begin(), neighbours.end());
      neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
      sets.reset(neighbours.size());
      auto index_of = [&](std::uint32_t w) {
        return static_cast<std::uint32_t>(std::lower_bound(neighbours.begin(), neighbours.end(), w) - neighbours.begin());
      };
      for (const auto& l : link) sets.join(index_of(l[0]), index_of(l[1]));
      std::size_t fans = 0;
      for (std::size_t i = 0; i < neighbours.size(); ++i) fans += sets.find(static_cast<std::uint32_t>(i)) == i;
      if (fans > 1) ++multi_fan[chunk];
      std::sort(lowest_here.begin(), lowest_here.end());
      for (std::size_t i = 1; i < lowest_here.size(); ++i) duplicate_count[chunk] += lowest_here[i] == lowest_here[i - 1];
    }
  });
  for (std::size_t c = 0; c < vchunks; ++c) {
    tally.nonmanifold_vertices += multi_fan[c];
    tally.used_vertices += used_count[c];
    tally.duplicates += duplicate_count[c];
  }
  return tally;
}

void report_hygiene(const HygieneTally& tally, const VerifyOptions& options, VerifyReport& report) {
  const WeldResult& weld = tally.weld;
  report.checks.push_back(make_check(
      "welded", report.input_vertices, weld.duplicate_vertices,
      fmt::format("{} duplicate vertex positions among {} vertices ({} distinct){}",
                  group_digits(weld.duplicate_vertices), group_digits(report.input_vertices),
                  group_digits(tally.welded_vertices),
                  weld.unreferenced ? fmt::format("; {} vertices unused by any triangle",
                                                  group_digits(weld.unreferenced))
                                    : std::string())));
  const std::uint64_t zero = tally.zero;
  const std::uint64_t degenerate = weld.repeated_index_input + weld.collapsed_by_weld + zero;
  report.checks.push_back(make_check(
      "degenerate_triangles", report.input_triangles, degenerate,
      fmt::format("{} triangles with a repeated vertex index, {} collapsed by welding, {} of zero area",
                  group_digits(weld.repeated_index_input), group_digits(weld.collapsed_by_weld),
                  group_digits(zero))));
  const std::uint64_t nt = tally.triangles, duplicates = tally.duplicates;
  const std::uint64_t nonmanifold_vertices = tally.nonmanifold_vertices, used_vertices = tally.used_vertices;
  const HygieneTally& total = tally;
  const double toward_decreasing = tally.toward_decreasing.value(), toward_increasing = tally.toward_increasing.value();

  report.checks.push_back(make_check(
      "duplicate_triangles", nt, duplicates,
      fmt::format("{} triangles repeat another triangle's three vertices", group_digits(duplicates))));
  report.checks.push_back(make_check(
      "manifold_edges", total.edges, total.nonmanifold,
      fmt::format("{} of {} edges have more than two triangles", group_digits(total.nonmanifold),
                  group_digits(total.edges))));
  report.checks.push_back(make_check(
      "manifold_vertices", used_vertices, nonmanifold_vertices,
      fmt::format("{} of {} vertices have more than one fan of triangles",
                  group_digits(nonmanifold_vertices), group_digits(used_vertices))));

  report.checks.push_back(make_check(
      "holes", total.boundary, total.holes,
      fmt::format("{} of {} boundary edges (one triangle) lie inside the box, not on its faces",
                  group_digits(total.holes), group_digits(total.boundary))));
  report.checks.push_back(make_check(
      "orientation", total.interior, total.misoriented,
      fmt::format("{} of {} two-triangle edges are used twice in the same direction",
                  group_digits(total.misoriented), group_digits(total.interior))));

  // normals
  const double weighted = toward_decreasing + toward_increasing;
  const double frac_decreasing = weighted > 0.0 ? toward_decreasing / weighted : 1.0;
  const double frac_increasing = weighted > 0.0 ? toward_increasing / weighted : 1.0;
  VerifyCheck normals;
  normals.name = "normals";
  normals.tested = nt - zero;
  std::string expectation;
  switch (options.normals) {
    case NormalDirection::toward_decreasing:
      normals.passed = frac_decreasing >= options.normal_agreement;
      expectation = fmt::format("expected toward decreasing values, needs >= {:.0f}%", 100.0 * options.normal_agreement);
      break;
    case NormalDirection::toward_increasing:
      normals.passed = frac_increasing >= options.normal_agreement;
      expectation = fmt::format("expected toward increasing values, needs >= {:.0f}%", 100.0 * options.normal_agreement);
      break;
    case NormalDirection::either:
      normals.passed = true;
      expectation = "either direction accepted";
      break;
  }
  normals.failed = normals.passed ? 0 : 1;
  normals.summary = fmt::format(
      "{:.2f}% of the triangle area has normals toward decreasing values (from black to white), "
      "{:.2f}% toward increasing ({})",
      100.0 * frac_decreasing, 100.0 * frac_increasing, expectation);
  report.checks.push_back(std::move(normals));
}

}  // namespace saddle::verify_detail

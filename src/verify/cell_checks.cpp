// Criterion (b) and per-cell topology: the mesh piece in every cell against the exact answer.
//
// Per cell (every crossed cell and every cell holding a triangle): the truth is analyze_cell()
// (cell_topology.cpp), the mesh side analyze_piece() (cell_pieces.cpp). "topology" compares
// (components, boundary loops, Euler characteristic); "partition" compares which corners are
// joined inside the cell.
//
// Globally (the paper's criterion (b) as stated, over ALL sample points): every region of the
// cell cut by {F = t} contains a corner (F is harmonic, and bilinear on faces, so no region
// avoids the corners), so the components of {F >= t} and {F < t} among the sample points are
// the union-find closure of the per-cell corner partitions. The mesh side is the same closure
// of the mesh's per-cell partitions; a cell whose piece is not well formed (a hole, a boundary
// along a cell edge) is taken as separating nothing. The two global partitions are compared by
// mapping each region of one to the region of the other that holds the same sample points.
#include <algorithm>
#include <tuple>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "verify/internal.hpp"

namespace saddle::verify_detail {
namespace {

// The 8 canonical labels (each < 8) packed in 3 bits apiece; all-joined = 0.
std::uint32_t pack(const std::array<std::uint8_t, 8>& labels) {
  std::uint32_t code = 0;
  for (std::size_t n = 0; n < 8; ++n) code |= static_cast<std::uint32_t>(labels[n]) << (3 * n);
  return code;
}
std::uint8_t unpack(std::uint32_t code, std::size_t n) { return static_cast<std::uint8_t>((code >> (3 * n)) & 7u); }

std::string labels_text(std::uint32_t code) {
  std::string s;
  for (std::size_t n = 0; n < 8; ++n) s.push_back(static_cast<char>('0' + unpack(code, n)));
  return s;
}

struct CellRecord {
  std::uint64_t cell;
  std::uint32_t truth;  // packed corner partition
  std::uint32_t mesh;
};

struct ChunkResult {
  std::uint64_t crossed = 0, analyzed = 0, topology_failed = 0, partition_failed = 0;
  std::uint64_t malformed = 0, touching = 0;
  std::int64_t true_c = 0, true_l = 0, true_chi = 0, mesh_c = 0, mesh_l = 0, mesh_chi = 0;
  std::vector<CellRecord> records;
  std::vector<OffendingCell> offending;
  std::uint64_t offending_total = 0;
  std::uint64_t global_chunk = 0;  // the chunk's place among the whole volume's chunks
};

}  // namespace

// The regions of the sample points under the truth's per-cell corner partitions (a cell with
// no code joins all its corners), counted a z-layer of cells at a time. The union-find holds
// the two point layers of the current cell layer; once a cell layer is joined, a region with no
// point in the upper layer can never grow again and is counted; the upper layer's connectivity
// carries over as the next lower layer (each set keeps its smallest slot as the root). Every
// region lies in one colour class, so any of its points tells black from white.
LayerRegions::LayerRegions(const Index3& dims)
    : dims_(dims),
      sets_(2 * static_cast<std::size_t>(dims[0] * dims[1])),
      upper_of_(static_cast<std::size_t>(dims[0] * dims[1])),
      carried_(static_cast<std::size_t>(dims[0] * dims[1])) {}

void LayerRegions::add(const SampleGrid& grid, const std::vector<std::pair<std::uint64_t, std::uint32_t>>& codes,
                       std::int64_t k0, std::int64_t k1) {
  const Index3& d = dims_;
  const auto layer = static_cast<std::size_t>(d[0] * d[1]);
  const auto nx = static_cast<std::size_t>(d[0]);
  constexpr std::uint32_t kNoSlot = ~0u;
  std::size_t rc = 0;
  std::uint64_t cell = grid.cell_index(0, 0, k0);
  for (std::int64_t k = k0; k < k1; ++k) {
    for (std::int64_t j = 0; j + 1 < d[1]; ++j)
      for (std::int64_t i = 0; i + 1 < d[0]; ++i, ++cell) {
        poll_progress(cell);
        std::uint32_t code = 0;
        if (rc < codes.size() && codes[rc].first == cell) code = codes[rc++].second;
        std::array<std::uint32_t, 8> first{};
        first.fill(kNoSlot);
        for (std::size_t n = 0; n < 8; ++n) {
          const std::uint8_t label = unpack(code, n);
          const auto slot = static_cast<std::uint32_t>(static_cast<std::size_t>(i) + (n & 1) +
                                                       nx * (static_cast<std::size_t>(j) + ((n >> 1) & 1)) +
                                                       layer * ((n >> 2) & 1));
          if (first[label] == kNoSlot) first[label] = slot;
          else sets_.join(first[label], slot);
        }
      }
    // Close the regions confined to the lower layer; carry the upper layer down.
    std::fill(upper_of_.begin(), upper_of_.end(), kNoSlot);
    for (std::size_t s = layer; s < 2 * layer; ++s) {
      const std::uint32_t r = sets_.find(static_cast<std::uint32_t>(s));
      if (r < layer && upper_of_[r] == kNoSlot) upper_of_[r] = static_cast<std::uint32_t>(s);
    }
    const bool last = k + 2 == d[2];
    // After the last cell layer every region is complete; before it, only those without an
    // upper point are.
    for (std::size_t s = 0; s < (last ? 2 * layer : layer); ++s)
      if (sets_.find(static_cast<std::uint32_t>(s)) == s && (last || upper_of_[s] == kNoSlot)) {
        const std::size_t p = s % layer;
        ++regions;
        black += grid.black(grid.point_index(static_cast<std::int64_t>(p % nx), static_cast<std::int64_t>(p / nx),
                                             k + static_cast<std::int64_t>(s / layer)));
      }
    if (last) break;
    for (std::size_t s = layer; s < 2 * layer; ++s) {
      const std::uint32_t r = sets_.find(static_cast<std::uint32_t>(s));
      carried_[s - layer] = (r >= layer ? r : upper_of_[r]) - static_cast<std::uint32_t>(layer);
    }
    sets_.reset(2 * layer);
    for (std::size_t s = 0; s < layer; ++s) sets_.join(static_cast<std::uint32_t>(s), carried_[s]);
  }
}

std::string agreeing_regions_text(const LayerRegions& regions) {
  return fmt::format("; globally {} true regions ({} of {{F >= t}}, {} of {{F < t}}) vs {} mesh regions",
                     group_digits(regions.regions), group_digits(regions.black),
                     group_digits(regions.regions - regions.black), group_digits(regions.regions));
}

// PartitionCompare (internal.hpp). Region ids index t_ / m_ and their union-finds for the
// current layer; after each layer the regions still needed are renumbered from 0, so that what
// is held follows what is open and unsettled, not the volume.
namespace {

constexpr std::uint32_t kNone = ~0u;
constexpr std::uint8_t kClosed = 0, kOpen = 1, kPending = 2;

std::uint32_t find_region(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// Joins two regions; the joined region's first point is the earlier one, with its anchor.
void join_regions(std::vector<std::uint32_t>& parent, std::vector<PartitionCompare::Region>& regions,
                  std::uint32_t a, std::uint32_t b) {
  a = find_region(parent, a);
  b = find_region(parent, b);
  if (a == b) return;
  const PartitionCompare::Region joined = regions[a].first < regions[b].first ? regions[a] : regions[b];
  const std::uint32_t root = std::min(a, b);
  parent[std::max(a, b)] = root;
  regions[root] = joined;
}

}  // namespace

PartitionCompare::PartitionCompare(const Index3& dims)
    : dims_(dims),
      slots_t_(2 * static_cast<std::size_t>(dims[0] * dims[1])),
      slots_m_(2 * static_cast<std::size_t>(dims[0] * dims[1])),
      lower_t_(static_cast<std::size_t>(dims[0] * dims[1])),
      lower_m_(static_cast<std::size_t>(dims[0] * dims[1])),
      root_t_(2 * static_cast<std::size_t>(dims[0] * dims[1])),
      root_m_(2 * static_cast<std::size_t>(dims[0] * dims[1])) {}

void PartitionCompare::add(const SampleGrid& grid, const Codes& truth, const Codes& mesh, std::int64_t k0,
                           std::int64_t k1) {
  std::size_t rt = 0, rm = 0;
  for (std::int64_t k = k0; k < k1; ++k) layer(grid, truth, rt, mesh, rm, k);
}

void PartitionCompare::layer(const SampleGrid& grid, const Codes& truth, std::size_t& rt, const Codes& mesh,
                             std::size_t& rm, std::int64_t k) {
  const Index3& d = dims_;
  const auto layer_size = static_cast<std::size_t>(d[0] * d[1]);
  const auto nx = static_cast<std::size_t>(d[0]);
  const bool last = k + 2 == d[2];
  auto point_of = [&](std::size_t slot, std::int64_t layer_k) {
    return grid.point_index(static_cast<std::int64_t>(slot % nx), static_cast<std::int64_t>(slot / nx), layer_k);
  };
  if (!started_) {
    // The first point layer: every point its own region in both, anchored to each other.
    started_ = true;
    t_.resize(layer_size);
    m_.resize(layer_size);
    parent_t_.resize(layer_size);
    parent_m_.resize(layer_size);
    pairs_.resize(layer_size);
    for (std::size_t s = 0; s < layer_size; ++s) {
      const std::uint64_t p = point_of(s, k);
      const auto black = static_cast<std::uint8_t>(grid.black(p));
      t_[s] = {p, static_cast<std::uint32_t>(s), kOpen, black};
      m_[s] = {p, static_cast<std::uint32_t>(s), kOpen, black};
      parent_t_[s] = parent_m_[s] = static_cast<std::uint32_t>(s);
      lower_t_[s] = lower_m_[s] = static_cast<std::uint32_t>(s);
      pairs_[s] = {static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(s), 0, 0, 1};
    }
    points_ += layer_size;
  }

  // The cell layer's corner partitions, joined among the two point layers' slots.
  slots_t_.reset(2 * layer_size);
  slots_m_.reset(2 * layer_size);
  auto apply = [&](DisjointSets& sets, std::uint32_t code, std::size_t i, std::size_t j) {
    std::array<std::uint32_t, 8> first{};
    first.fill(kNone);
    for (std::size_t n = 0; n < 8; ++n) {
      const std::uint8_t label = unpack(code, n);
      const auto slot = static_cast<std::uint32_t>(i + (n & 1) + nx * (j + ((n >> 1) & 1)) + layer_size * ((n >> 2) & 1));
      if (first[label] == kNone) first[label] = slot;
      else sets.join(first[label], slot);
    }
  };
  std::uint64_t cell = grid.cell_index(0, 0, k);
  for (std::int64_t j = 0; j + 1 < d[1]; ++j)
    for (std::int64_t i = 0; i + 1 < d[0]; ++i, ++cell) {
      poll_progress(cell);
      std::uint32_t tc = 0, mc = 0;
      if (rt < truth.size() && truth[rt].first == cell) tc = truth[rt++].second;
      if (rm < mesh.size() && mesh[rm].first == cell) mc = mesh[rm++].second;
      apply(slots_t_, tc, static_cast<std::size_t>(i), static_cast<std::size_t>(j));
      apply(slots_m_, mc, static_cast<std::size_t>(i), static_cast<std::size_t>(j));
    }

  // The lower layer's regions that one slot set holds are one region now.
  auto join_lower = [&](DisjointSets& sets, std::vector<std::uint32_t>& root, const std::vector<std::uint32_t>& lower,
                        std::vector<std::uint32_t>& parent, std::vector<Region>& regions) {
    std::fill(root.begin(), root.end(), kNone);
    for (std::size_t s = 0; s < layer_size; ++s) {
      const std::uint32_t r = sets.find(static_cast<std::uint32_t>(s));
      if (root[r] == kNone) root[r] = lower[s];
      else join_regions(parent, regions, root[r], lower[s]);
    }
    for (std::size_t s = 0; s < layer_size; ++s) regions[find_region(parent, lower[s])].state = kPending;
  };
  join_lower(slots_t_, root_t_, lower_t_, parent_t_, t_);
  join_lower(slots_m_, root_m_, lower_m_, parent_m_, m_);

  // The upper layer's points, in index order: each joins its slot set's region or starts one.
  std::vector<Pair> counted;
  counted.reserve(layer_size);
  auto region_of = [&](DisjointSets& sets, std::vector<std::uint32_t>& root, std::vector<std::uint32_t>& parent,
                       std::vector<Region>& regions, std::size_t s, std::uint64_t p, bool& started) {
    const std::uint32_t r = sets.find(static_cast<std::uint32_t>(layer_size + s));
    started = root[r] == kNone;
    if (started) {
      root[r] = static_cast<std::uint32_t>(regions.size());
      regions.push_back({p, kNone, kOpen, static_cast<std::uint8_t>(grid.black(p))});
      parent.push_back(root[r]);
      return root[r];
    }
    const std::uint32_t id = find_region(parent, root[r]);
    regions[id].state = kOpen;
    return id;
  };
  for (std::size_t s = 0; s < layer_size; ++s) {
    const std::uint64_t p = point_of(s, k + 1);
    bool new_t = false, new_m = false;
    const std::uint32_t t = region_of(slots_t_, root_t_, parent_t_, t_, s, p, new_t);
    const std::uint32_t m = region_of(slots_m_, root_m_, parent_m_, m_, s, p, new_m);
    if (new_t) t_[t].anchor = m;
    if (new_m) m_[m].anchor = t;
    lower_t_[s] = t;
    lower_m_[s] = m;
    if (!counted.empty() && counted.back().t == t && counted.back().m == m) ++counted.back().count;
    else counted.push_back({t, m, 0, 0, 1});
  }
  points_ += layer_size;
  pairs_.insert(pairs_.end(), counted.begin(), counted.end());

  // The regions that met no upper point are complete (after the last layer, all are).
  auto close = [&](std::vector<Region>& regions, std::uint64_t& count, std::uint64_t* black) {
    for (Region& r : regions)
      if (r.state == kPending || (last && r.state == kOpen)) {
        r.state = kClosed;
        ++count;
        if (black) *black += r.black;
      }
  };
  // Only roots carry a state that changes; a joined-away id keeps a stale one that is never read.
  for (std::uint32_t id = 0; id < t_.size(); ++id)
    if (parent_t_[id] != id) t_[id].state = kClosed;
  for (std::uint32_t id = 0; id < m_.size(); ++id)
    if (parent_m_[id] != id) m_[id].state = kClosed;
  close(t_, true_regions_, &black_);
  close(m_, mesh_regions_, nullptr);
  settle(last);
}

void PartitionCompare::settle(bool last) {
  // Each pair under its regions' roots; pairs of one key and one settlement are one.
  for (Pair& p : pairs_) {
    p.t = find_region(parent_t_, p.t);
    p.m = find_region(parent_m_, p.m);
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const Pair& a, const Pair& b) {
    return std::tie(a.t, a.m, a.split_settled, a.merged_settled) < std::tie(b.t, b.m, b.split_settled, b.merged_settled);
  });
  // The anchors of the open regions: a closed region is the final anchor of nothing else.
  std::vector<std::uint8_t> anchor_of_open_t(m_.size(), 0), anchor_of_open_m(t_.size(), 0);
  for (std::uint32_t id = 0; id < t_.size(); ++id)
    if (parent_t_[id] == id && t_[id].state == kOpen) anchor_of_open_t[find_region(parent_m_, t_[id].anchor)] = 1;
  for (std::uint32_t id = 0; id < m_.size(); ++id)
    if (parent_m_[id] == id && m_[id].state == kOpen) anchor_of_open_m[find_region(parent_t_, m_[id].anchor)] = 1;
  // Whether a point of the pair (t, m) agrees on t's side: m is, for good, the region of t's
  // first point (1), or for good is not (0); -1 while that can still change.
  auto decide = [](std::uint32_t t, std::uint32_t m, std::vector<Region>& ts, std::vector<Region>& ms,
                   std::vector<std::uint32_t>& parent_ms, const std::vector<std::uint8_t>& anchor_of_open) -> int {
    if (ts[t].state == kClosed) {
      const std::uint32_t a = find_region(parent_ms, ts[t].anchor);
      if (a == m) return 1;
      if (ms[a].state == kClosed || ms[m].state == kClosed) return 0;
      return -1;
    }
    if (ms[m].state == kClosed && !anchor_of_open[m]) return 0;
    return -1;
  };
  std::vector<Pair> kept;
  for (std::size_t i = 0; i < pairs_.size();) {
    Pair p = pairs_[i++];
    while (i < pairs_.size() && pairs_[i].t == p.t && pairs_[i].m == p.m &&
           pairs_[i].split_settled == p.split_settled && pairs_[i].merged_settled == p.merged_settled)
      p.count += pairs_[i++].count;
    if (!p.split_settled) {
      const int agree = decide(p.t, p.m, t_, m_, parent_m_, anchor_of_open_t);
      if (agree >= 0) {
        p.split_settled = 1;
        if (agree == 1) split_agree_ += p.count;
      }
    }
    if (!p.merged_settled) {
      const int agree = decide(p.m, p.t, m_, t_, parent_t_, anchor_of_open_m);
      if (agree >= 0) {
        p.merged_settled = 1;
        if (agree == 1) merged_agree_ += p.count;
      }
    }
    if (!(p.split_settled && p.merged_settled)) kept.push_back(p);
  }
  pairs_ = std::move(kept);
  if (last) {
    split_ = points_ - split_agree_;
    merged_ = points_ - merged_agree_;
    pairs_.clear();
    t_.clear();
    m_.clear();
    parent_t_.clear();
    parent_m_.clear();
    return;
  }

  // Renumber what is still needed: the open regions, the pairs' regions and their anchors.
  std::vector<std::uint32_t> new_t(t_.size(), kNone), new_m(m_.size(), kNone);
  std::vector<Region> nt, nm;
  auto keep = [](std::vector<std::uint32_t>& ids, std::vector<Region>& out, const std::vector<Region>& regions,
                 std::uint32_t id) {
    if (ids[id] == kNone) {
      ids[id] = static_cast<std::uint32_t>(out.size());
      out.push_back(regions[id]);
    }
  };
  for (std::uint32_t id = 0; id < t_.size(); ++id)
    if (parent_t_[id] == id && t_[id].state == kOpen) keep(new_t, nt, t_, id);
  for (std::uint32_t id = 0; id < m_.size(); ++id)
    if (parent_m_[id] == id && m_[id].state == kOpen) keep(new_m, nm, m_, id);
  for (const Pair& p : pairs_) {
    keep(new_t, nt, t_, p.t);
    keep(new_m, nm, m_, p.m);
  }
  // The regions with a live anchor: those kept so far (a region kept only as an anchor needs none).
  const std::size_t with_anchor_t = nt.size(), with_anchor_m = nm.size();
  std::vector<std::uint32_t> old_t(with_anchor_t), old_m(with_anchor_m);
  for (std::uint32_t id = 0; id < t_.size(); ++id)
    if (new_t[id] != kNone) old_t[new_t[id]] = id;
  for (std::uint32_t id = 0; id < m_.size(); ++id)
    if (new_m[id] != kNone) old_m[new_m[id]] = id;
  for (std::size_t i = 0; i < with_anchor_t; ++i) keep(new_m, nm, m_, find_region(parent_m_, t_[old_t[i]].anchor));
  for (std::size_t i = 0; i < with_anchor_m; ++i) keep(new_t, nt, t_, find_region(parent_t_, m_[old_m[i]].anchor));
  for (std::size_t i = 0; i < with_anchor_t; ++i) nt[i].anchor = new_m[find_region(parent_m_, t_[old_t[i]].anchor)];
  for (std::size_t i = 0; i < with_anchor_m; ++i) nm[i].anchor = new_t[find_region(parent_t_, m_[old_m[i]].anchor)];
  for (std::size_t i = with_anchor_t; i < nt.size(); ++i) nt[i].anchor = kNone;
  for (std::size_t i = with_anchor_m; i < nm.size(); ++i) nm[i].anchor = kNone;
  for (Pair& p : pairs_) {
    p.t = new_t[p.t];
    p.m = new_m[p.m];
  }
  for (std::uint32_t& id : lower_t_) id = new_t[find_region(parent_t_, id)];
  for (std::uint32_t& id : lower_m_) id = new_m[find_region(parent_m_, id)];
  t_ = std::move(nt);
  m_ = std::move(nm);
  parent_t_.resize(t_.size());
  parent_m_.resize(m_.size());
  for (std::uint32_t id = 0; id < t_.size(); ++id) parent_t_[id] = id;
  for (std::uint32_t id = 0; id < m_.size(); ++id) parent_m_[id] = id;
}

std::uint64_t PartitionCompare::bytes() const noexcept {
  return 4 * (slots_t_.size() + slots_m_.size() + lower_t_.size() + lower_m_.size() + root_t_.size() + root_m_.size()) +
         (sizeof(Region) + 4) * (t_.capacity() + m_.capacity()) + sizeof(Pair) * pairs_.capacity();
}

std::string PartitionCompare::text() const {
  return global_regions_text(true_regions_, black_, mesh_regions_, split_, merged_);
}

std::string global_regions_text(std::uint64_t true_regions, std::uint64_t black, std::uint64_t mesh_regions,
                                std::uint64_t split, std::uint64_t merged) {
  const bool ok = split == 0 && merged == 0;
  return fmt::format("; globally {} true regions ({} of {{F >= t}}, {} of {{F < t}}) vs {} mesh regions{}",
                     group_digits(true_regions), group_digits(black), group_digits(true_regions - black),
                     group_digits(mesh_regions),
                     ok ? std::string()
                        : fmt::format(", {} sample points in a region the mesh splits, {} in one it merges",
                                      group_digits(split), group_digits(merged)));
}

void CellTally::add(CellTally&& o, std::size_t cap) {
  crossed += o.crossed;
  analyzed += o.analyzed;
  topology_failed += o.topology_failed;
  partition_failed += o.partition_failed;
  malformed += o.malformed;
  touching += o.touching;
  true_c += o.true_c;
  true_l += o.true_l;
  true_chi += o.true_chi;
  mesh_c += o.mesh_c;
  mesh_l += o.mesh_l;
  mesh_chi += o.mesh_chi;
  for (OffendingCell& c : o.topology_cells)
    if (topology_cells.size() < cap) topology_cells.push_back(std::move(c));
  for (OffendingCell& c : o.partition_cells)
    if (partition_cells.size() < cap) partition_cells.push_back(std::move(c));
  // A chunk that the previous slab began lists no more than the whole volume's chunk would.
  for (auto& [chunk, c] : o.listed) {
    if (chunk != chunk_) {
      chunk_ = chunk;
      chunk_listed_ = 0;
    }
    if (chunk_listed_ >= cap) continue;
    ++chunk_listed_;
    auto& list = c.check == "topology" ? topology_cells : partition_cells;
    if (list.size() < cap) list.push_back(std::move(c));
  }
  partitions_agree = partitions_agree && o.partitions_agree;
}

void CellSizeTally::add(const CellSizeTally& o) {
  if (o.max_per_cell > max_per_cell) {
    max_per_cell = o.max_per_cell;
    max_cell = o.max_cell;
  }
  assigned += o.assigned;
  spanning += o.spanning;
  on_cell_boundary += o.on_cell_boundary;
}

CellSizeTally tally_cell_sizes(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                               std::int64_t k0, std::int64_t k1) {
  CellSizeTally tally;
  tally.on_cell_boundary = cells.on_cell_boundary;
  for (std::uint32_t t : cells.triangles_by_cell) tally.assigned += mesh.owns_triangle(t);
  for (std::uint32_t t : cells.spanning) tally.spanning += mesh.owns_triangle(t);
  const std::uint64_t first = grid.cell_index(0, 0, k0), last = grid.cell_index(0, 0, k1);
  auto it = std::lower_bound(cells.cells.begin(), cells.cells.end(), first);
  while (it != cells.cells.end() && *it < last) {
    auto jt = it;
    while (jt != cells.cells.end() && *jt == *it) ++jt;
    if (static_cast<std::uint64_t>(jt - it) > tally.max_per_cell) {
      tally.max_per_cell = static_cast<std::uint32_t>(jt - it);
      tally.max_cell = *it;
    }
    it = jt;
  }
  return tally;
}

void check_cell_sizes(const SampleGrid& grid, const CellAssignment& cells, const VerifyOptions& options,
                      VerifyReport& report) {
  CellSizeTally tally;
  tally.max_per_cell = cells.max_per_cell;
  tally.max_cell = cells.max_cell;
  tally.assigned = cells.triangles_by_cell.size();
  tally.spanning = cells.spanning.size();
  tally.on_cell_boundary = cells.on_cell_boundary;
  report_cell_sizes(grid, tally, options, report);
}

void report_cell_sizes(const SampleGrid& grid, const CellSizeTally& cells, const VerifyOptions& options,
                       VerifyReport& report) {
  VerifyCheck check;
  check.name = "triangles_per_cell";
  check.tested = report.crossed_cells;
  const bool over = cells.max_per_cell > static_cast<std::uint32_t>(std::max(options.max_triangles_per_cell, 0));
  check.failed = over ? 1 : 0;
  check.passed = !over;
  const Index3 c = grid.cell_of_index(cells.max_cell);
  const double ratio = report.crossed_cells ? static_cast<double>(cells.assigned) /
                                                  static_cast<double>(report.crossed_cells)
                                            : 0.0;
  check.summary = fmt::format(
      "at most {} triangles in one cell{} (limit {}); {} triangles over {} crossed cells ({:.2f} "
      "per cell); {} triangles span several cells, {} lie on a cell face",
      cells.max_per_cell, cells.max_per_cell ? fmt::format(" ({},{},{})", c[0], c[1], c[2]) : std::string(),
      options.max_triangles_per_cell, group_digits(cells.assigned),
      group_digits(report.crossed_cells), ratio, group_digits(cells.spanning),
      group_digits(cells.on_cell_boundary));
  report.checks.push_back(std::move(check));
}

namespace {

// The per-cell comparison over cell layers [k0, k1), a chunk of cells per slot.
std::vector<ChunkResult> compare_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                                       const VerifyOptions& options, int threads, std::int64_t k0, std::int64_t k1) {
  const std::uint64_t first_cell = grid.cell_index(0, 0, k0);
  const std::uint64_t cell_count = grid.cell_index(0, 0, k1) - first_cell;
  constexpr std::size_t grain = 1 << 14;
  // Chunks lie where the whole volume's lie (each lists its first offending cells), so that a
  // slab's chunks are parts of the whole's and their lists can be cut to the whole's.
  const std::uint64_t lead = first_cell % grain;
  const std::size_t chunks = chunk_count(cell_count + lead, grain);
  std::vector<ChunkResult> results(chunks);
  const std::size_t list_cap = options.max_listed_cells;

  parallel_chunks(cell_count + lead, grain, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    ChunkResult& r = results[chunk];
    r.global_chunk = (first_cell - lead) / grain + chunk;
    begin = std::max<std::size_t>(begin, lead) + first_cell - lead;
    end += first_cell - lead;
    PieceScratch scratch;
    auto it = std::lower_bound(cells.cells.begin(), cells.cells.end(), static_cast<std::uint64_t>(begin));
    for (std::uint64_t cell = begin; cell < end; ++cell) {
      const auto first = static_cast<std::size_t>(it - cells.cells.begin());
      while (it != cells.cells.end() && *it == cell) ++it;
      const std::size_t count = static_cast<std::size_t>(it - cells.cells.begin()) - first;
      const Index3 c = grid.cell_of_index(cell);
      const std::array<double, 8> values = grid.cell_values(c);
      const int case_index = SampleGrid::case_index(values, grid.iso());
      const bool crossed = case_index != 0 && case_index != 255;
      if (!crossed && count == 0) continue;
      r.crossed += crossed;
      ++r.analyzed;

      CellTopology truth;  // an uncrossed cell: no surface, all corners joined
      if (crossed) truth = analyze_cell(values, grid.iso());
      const PieceTopology piece =
          analyze_piece(c, cells.triangles_by_cell.data() + first, count, mesh, scratch);
      r.malformed += !piece.well_formed;
      r.touching += piece.touches_grid_point;
      r.true_c += truth.components;
      r.true_l += truth.loops;
      r.true_chi += truth.euler;
      r.mesh_c += piece.components;
      r.mesh_l += piece.loops;
      r.mesh_chi += piece.euler;

      const std::uint32_t truth_code = pack(truth.corner_region);
      const std::uint32_t mesh_code = piece.well_formed ? pack(piece.corner_region) : 0u;
      r.records.push_back({cell, truth_code, mesh_code});

      const bool topology_ok = piece.components == truth.components && piece.loops == truth.loops &&
                               piece.euler == truth.euler;
      const bool partition_ok = truth_code == mesh_code;
      auto flag = [&](const char* check, std::string problem) {
        ++r.offending_total;
        if (r.offending.size() >= list_cap) return;
        OffendingCell o;
        o.cell = c;
        o.case_index = case_index;
        o.values = values;
        o.check = check;
        o.problem = std::move(problem);
        r.offending.push_back(std::move(o));
      };
      if (!topology_ok) {
        ++r.topology_failed;
        flag("topology", fmt::format("mesh C={} L={} chi={}, true C={} L={} chi={}{}", piece.components,
                                     piece.loops, piece.euler, truth.components, truth.loops, truth.euler,
                                     piece.well_formed ? std::string() : "; " + piece.problem));
      }
      if (!partition_ok) {
        ++r.partition_failed;
        flag("partition",
             fmt::format("corner regions: mesh {}, true {}{}", piece.well_formed ? labels_text(mesh_code) : "none",
                         labels_text(truth_code), piece.well_formed ? std::string() : "; " + piece.problem));
      }
    }
  });

  return results;
}

CellTally tally_of(std::vector<ChunkResult>& results, std::size_t cap, bool keep_codes, bool keep_mesh_codes) {
  CellTally total;
  for (ChunkResult& r : results) {
    total.crossed += r.crossed;
    total.analyzed += r.analyzed;
    total.topology_failed += r.topology_failed;
    total.partition_failed += r.partition_failed;
    total.malformed += r.malformed;
    total.touching += r.touching;
    total.true_c += r.true_c;
    total.true_l += r.true_l;
    total.true_chi += r.true_chi;
    total.mesh_c += r.mesh_c;
    total.mesh_l += r.mesh_l;
    total.mesh_chi += r.mesh_chi;
    for (OffendingCell& o : r.offending) {
      if (keep_codes) {
        total.listed.emplace_back(r.global_chunk, std::move(o));
        continue;
      }
      auto& list = o.check == "topology" ? total.topology_cells : total.partition_cells;
      if (list.size() < cap) list.push_back(std::move(o));
    }
    for (const CellRecord& rec : r.records) {
      total.partitions_agree = total.partitions_agree && rec.truth == rec.mesh;
      if (keep_codes && rec.truth != 0) total.codes.emplace_back(rec.cell, rec.truth);
      if (keep_mesh_codes && rec.mesh != 0) total.mesh_codes.emplace_back(rec.cell, rec.mesh);
    }
  }
  return total;
}

}  // namespace

CellTally tally_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                      const VerifyOptions& options, int threads, std::int64_t k0, std::int64_t k1, bool mesh_codes) {
  std::vector<ChunkResult> results = compare_cells(grid, mesh, cells, options, threads, k0, k1);
  return tally_of(results, options.max_listed_cells, true, mesh_codes);
}

void check_cells(const SampleGrid& grid, const WorkMesh& mesh, const CellAssignment& cells,
                 const VerifyOptions& options, int threads, VerifyReport& report) {
  const Index3& d = grid.dims();
  std::vector<ChunkResult> results = compare_cells(grid, mesh, cells, options, threads, 0, d[2] - 1);
  const std::uint64_t cell_count = grid.cell_count();
  CellTally total = tally_of(results, options.max_listed_cells, false, false);

  // Global partition of the sample points.
  const std::uint64_t points = static_cast<std::uint64_t>(d[0]) * static_cast<std::uint64_t>(d[1]) *
                               static_cast<std::uint64_t>(d[2]);
  constexpr std::uint64_t kGlobalLimit = kGlobalPartitionLimit;
  std::string global;
  bool global_ok = true;
  if (points < kGlobalLimit && total.partitions_agree && !always_full_partition_union_find()) {
    // Every cell joins the mesh's corners as the truth does, so the two global partitions are
    // one: count its regions a layer at a time (two point layers in memory, not 16 bytes per
    // sample point; at 1024^3 that is the difference between 12 MB and 17 GB).
    std::vector<std::pair<std::uint64_t, std::uint32_t>> codes;
    for (const ChunkResult& r : results)
      for (const CellRecord& rec : r.records)
        if (rec.truth != 0) codes.emplace_back(rec.cell, rec.truth);
    LayerRegions regions(d);
    regions.add(grid, codes, 0, d[2] - 1);
    global = agreeing_regions_text(regions);
  } else if (points < kGlobalLimit && options.memory_limit != 0 &&
             verify_memory_estimate(d, mesh.info.size(), mesh.triangles.size()) + 16 * points > options.memory_limit) {
    // The two union-finds over every sample point do not fit the limit: the same numbers a cell
    // layer at a time (as the streamed checks compare them).
    PartitionCompare::Codes truth, mesh_codes;
    for (const ChunkResult& r : results)
      for (const CellRecord& rec : r.records) {
        if (rec.truth != 0) truth.emplace_back(rec.cell, rec.truth);
        if (rec.mesh != 0) mesh_codes.emplace_back(rec.cell, rec.mesh);
      }
    PartitionCompare compared(d);
    compared.add(grid, truth, mesh_codes, 0, d[2] - 1);
    global = compared.text();
    global_ok = compared.agree();
  } else if (points < kGlobalLimit) {
    DisjointSets truth_sets(points), mesh_sets(points);
    auto corner_point = [&](const Index3& c, std::size_t n) {
      return static_cast<std::uint32_t>(grid.point_index(c[0] + static_cast<std::int64_t>(n & 1),
                                                         c[1] + static_cast<std::int64_t>((n >> 1) & 1),
                                                         c[2] + static_cast<std::int64_t>((n >> 2) & 1)));
    };
    auto apply = [&](DisjointSets& sets, const Index3& c, std::uint32_t code) {
      std::array<std::uint32_t, 8> first{};
      first.fill(~0u);
      for (std::size_t n = 0; n < 8; ++n) {
        const std::uint8_t label = unpack(code, n);
        const std::uint32_t p = corner_point(c, n);
        if (first[label] == ~0u) first[label] = p;
        else sets.join(first[label], p);
      }
    };
    std::size_t ri = 0, rc = 0;
    std::vector<const CellRecord*> ordered;
    for (std::uint64_t cell = 0; cell < cell_count; ++cell) {
      poll_progress(cell);
      const Index3 c = grid.cell_of_index(cell);
      // Records are in cell order within and across chunks.
      while (ri < results.size() && rc >= results[ri].records.size()) {
        ++ri;
        rc = 0;
      }
      if (ri < results.size() && results[ri].records[rc].cell == cell) {
        const CellRecord& rec = results[ri].records[rc++];
        apply(truth_sets, c, rec.truth);
        apply(mesh_sets, c, rec.mesh);
      } else {
        apply(truth_sets, c, 0u);
        apply(mesh_sets, c, 0u);
      }
    }
    // Map regions both ways; count sample points whose region maps inconsistently.
    std::vector<std::uint32_t> truth_to_mesh(points, ~0u), mesh_to_truth(points, ~0u);
    std::uint64_t split = 0, merged = 0, true_regions = 0, mesh_regions = 0, black_regions = 0;
    for (std::uint64_t p = 0; p < points; ++p) {
      poll_progress(p);
      const std::uint32_t t = truth_sets.find(static_cast<std::uint32_t>(p));
      const std::uint32_t m = mesh_sets.find(static_cast<std::uint32_t>(p));
      if (t == p) {
        ++true_regions;
        black_regions += grid.black(p);
      }
      if (m == p) ++mesh_regions;
      if (truth_to_mesh[t] == ~0u) truth_to_mesh[t] = m;
      else if (truth_to_mesh[t] != m) ++split;
      if (mesh_to_truth[m] == ~0u) mesh_to_truth[m] = t;
      else if (mesh_to_truth[m] != t) ++merged;
    }
    global_ok = split == 0 && merged == 0;
    global = global_regions_text(true_regions, black_regions, mesh_regions, split, merged);
  } else {
    global = kGlobalPartitionSkipped;
  }
  report_cells(std::move(total), global, global_ok, options, report);
}

void report_cells(CellTally&& total, const std::string& global, bool global_ok, const VerifyOptions& options,
                  VerifyReport& report) {
  const std::size_t list_cap = options.max_listed_cells;
  report.crossed_cells = total.crossed;
  VerifyCheck partition;
  partition.name = "partition";
  partition.tested = total.analyzed;
  partition.failed = total.partition_failed + (global_ok ? 0 : 1);
  partition.passed = partition.failed == 0;
  partition.summary = fmt::format("{} of {} cells join corners differently from {{F = t}} ({} pieces not well "
                                  "formed, {} through a sample point){}",
                                  group_digits(total.partition_failed), group_digits(total.analyzed),
                                  group_digits(total.malformed), group_digits(total.touching), global);
  report.checks.push_back(std::move(partition));

  VerifyCheck topology;
  topology.name = "topology";
  topology.tested = total.analyzed;
  topology.failed = total.topology_failed;
  topology.passed = topology.failed == 0;
  topology.summary = fmt::format(
      "{} of {} cells differ in components/loops/Euler characteristic; summed over cells mesh C={} L={} "
      "chi={}, true C={} L={} chi={}",
      group_digits(total.topology_failed), group_digits(total.analyzed), total.mesh_c, total.mesh_l,
      total.mesh_chi, total.true_c, total.true_l, total.true_chi);
  report.checks.push_back(std::move(topology));

  report.offending_cell_count += total.topology_failed + total.partition_failed;
  for (auto* list : {&total.topology_cells, &total.partition_cells})
    for (OffendingCell& o : *list)
      if (report.offending_cells.size() < list_cap) report.offending_cells.push_back(std::move(o));
}

}  // namespace saddle::verify_detail

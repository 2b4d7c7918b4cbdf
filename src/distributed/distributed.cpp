// The distributed run (saddle/distributed.hpp): MPI session and agreement, the min-max
// pre-pass, the cut, the count and fill passes over a rank's slab, and the MPI-IO writer.
#include "saddle/distributed.hpp"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <thread>
#include <type_traits>

#include <fmt/format.h>

#include "core/dispatch.hpp"
#include "distributed/split.hpp"
#include "extract/pipeline.hpp"
#include "io/atomic_file.hpp"
#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"
#include "saddle/error.hpp"

namespace saddle::distributed {

namespace fs = std::filesystem;

// The collectives of a run, each counting the payload this rank passes. They are called only
// between agreed steps, so that every rank reaches each of them.
struct Collectives {
  static void allreduce(Session& s, void* data, int count, MPI_Datatype type, MPI_Op op, std::uint64_t bytes) {
    MPI_Allreduce(MPI_IN_PLACE, data, count, type, op, MPI_COMM_WORLD);
    s.communicated_ += bytes;
  }
  static void exscan(Session& s, const std::uint64_t* in, std::uint64_t* out, int count) {
    MPI_Exscan(in, out, count, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    if (s.rank_ == 0) std::fill(out, out + count, 0);  // MPI leaves rank 0's result undefined
    s.communicated_ += sizeof(std::uint64_t) * static_cast<std::uint64_t>(count);
  }
  // `text` from rank `root` to every rank.
  static void broadcast(Session& s, std::string& text, int root) {
    std::uint64_t size = text.size();
    MPI_Bcast(&size, 1, MPI_UINT64_T, root, MPI_COMM_WORLD);
    text.resize(size);
    for (std::uint64_t at = 0; at < size;) {
      const int n = static_cast<int>(std::min<std::uint64_t>(size - at, 1u << 30));
      MPI_Bcast(text.data() + at, n, MPI_CHAR, root, MPI_COMM_WORLD);
      at += static_cast<std::uint64_t>(n);
    }
    s.communicated_ += sizeof size + (s.rank_ == root ? size : 0);
  }
  static void allgatherv(Session& s, const std::uint64_t* mine, int count, std::uint64_t* all,
                         const std::vector<int>& counts) {
    std::vector<int> displacements(counts.size(), 0);
    for (std::size_t r = 1; r < counts.size(); ++r) displacements[r] = displacements[r - 1] + counts[r - 1];
    MPI_Allgatherv(mine, count, MPI_UINT64_T, all, counts.data(), displacements.data(), MPI_UINT64_T, MPI_COMM_WORLD);
    s.communicated_ += sizeof(std::uint64_t) * static_cast<std::uint64_t>(count);
  }
  static void allgather(Session& s, const double* mine, int count, double* all) {
    MPI_Allgather(mine, count, MPI_DOUBLE, all, count, MPI_DOUBLE, MPI_COMM_WORLD);
    s.communicated_ += sizeof(double) * static_cast<std::uint64_t>(count);
  }
};

bool launched() noexcept {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(name) != nullptr) return true;
  return false;
}

Session::Session() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm node;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &local_size_);
  MPI_Comm_free(&node);
}

Session::~Session() { MPI_Finalize(); }

namespace {

void put_text(std::string& out, const std::string& text) {
  const std::uint64_t n = text.size();
  out.append(reinterpret_cast<const char*>(&n), sizeof n);
  out += text;
}

std::string take_text(const std::string& in, std::size_t& at) {
  std::uint64_t n = 0;
  std::memcpy(&n, in.data() + at, sizeof n);
  at += sizeof n;
  std::string text = in.substr(at, n);
  at += n;
  return text;
}

}  // namespace

void Session::agree(const std::function<void()>& step) {
  std::optional<Error> failure;
  try {
    step();
  } catch (const Error& e) {
    failure = e;
  } catch (const std::bad_alloc&) {
    // Worded without "out of memory": the program appends the size of its own last failed
    // allocation to such messages, which would differ from rank to rank.
    failure = Error(ErrorCode::too_large, "extract", fmt::format("memory ran out on rank {} of {}", rank_, size_),
                    "use more ranks (or nodes), or give --memory-limit so that each rank reads its slab in parts");
  } catch (const std::exception& e) {
    failure = Error(ErrorCode::internal, "extract", fmt::format("rank {} of {}: {}", rank_, size_, e.what()),
                    "this is a bug in saddle; please report it with the command line");
  }
  int first = failure ? rank_ : size_;
  Collectives::allreduce(*this, &first, 1, MPI_INT, MPI_MIN, sizeof first);
  if (first == size_) return;
  std::string packed;
  if (rank_ == first) {
    const auto code = static_cast<std::int32_t>(failure->code());
    packed.append(reinterpret_cast<const char*>(&code), sizeof code);
    put_text(packed, failure->context());
    put_text(packed, failure->problem());
    put_text(packed, failure->hint());
  }
  Collectives::broadcast(*this, packed, first);
  std::int32_t code = 0;
  std::memcpy(&code, packed.data(), sizeof code);
  std::size_t at = sizeof code;
  std::string context = take_text(packed, at);
  std::string problem = take_text(packed, at);
  std::string hint = take_text(packed, at);
  throw Error(static_cast<ErrorCode>(code), std::move(context), std::move(problem), std::move(hint));
}

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Layers of samples the pre-pass holds at once.
constexpr std::uint64_t kPrepassBytes = std::uint64_t{32} << 20;
// The largest piece one MPI call moves (its counts are int).
constexpr std::uint64_t kMaxPiece = std::uint64_t{1} << 30;
// Records encoded per write.
constexpr std::size_t kRecordsPerWrite = std::size_t{1} << 16;

// The NaN/Inf scan of extract(), over point layers [k0, k1) at `data`: the first bad sample
// in index order, with the in-memory path's message.
template <class T>
void require_finite_layers(const T* p, const VolumeView& g, std::int64_t k0, std::int64_t k1) {
  if constexpr (std::is_floating_point_v<T>) {
    const auto nx = static_cast<std::uint64_t>(g.dims[0]), ny = static_cast<std::uint64_t>(g.dims[1]);
    const std::uint64_t n = static_cast<std::uint64_t>(k1 - k0) * nx * ny;
    for (std::uint64_t i = 0; i < n; ++i) {
      if (std::isfinite(p[i])) continue;
      const std::uint64_t at = static_cast<std::uint64_t>(k0) * nx * ny + i;
      throw Error(ErrorCode::bad_input, "volume",
                  fmt::format("sample {} at index (i={}, j={}, k={}) is {}; isosurfaces need finite samples", at,
                              at % nx, (at / nx) % ny, at / (nx * ny), std::isnan(p[i]) ? "NaN" : "infinite"),
                  "replace non-finite values (e.g. with the background value) before extracting");
    }
  }
}

// The pre-pass over cell layers [k0, k1): for each, the cells crossed by each threshold (a
// corner >= iso and a corner < iso: the extractor's colour rule), summed over thresholds.
// Reads point layers [k0, k1 + 1), each once, a few megabytes at a time.
std::vector<std::uint64_t> crossed_cells(SlabSource& source, std::int64_t k0, std::int64_t k1,
                                         const std::vector<double>& isos, std::uint64_t& bytes_read) {
  std::vector<std::uint64_t> crossed(static_cast<std::size_t>(std::max<std::int64_t>(0, k1 - k0)), 0);
  if (k1 <= k0) return crossed;
  const VolumeView& g = source.geometry();
  const std::int64_t nx = g.dims[0], ny = g.dims[1];
  const auto points = static_cast<std::size_t>(nx * ny);
  const std::uint64_t layer_bytes = points * scalar_size(g.type);
  const std::int64_t chunk = std::max<std::int64_t>(2, static_cast<std::int64_t>(kPrepassBytes / layer_bytes));
  dispatch_scalar(g.type, [&](auto tag) {
    using T = typename decltype(tag)::type;
    std::vector<T> samples(points * static_cast<std::size_t>(std::min<std::int64_t>(chunk, k1 + 1 - k0)));
    std::vector<T> lo(points), hi(points);
    std::int64_t z0 = k0;  // point layer at samples[0]
    std::int64_t held = 0;  // layers in `samples`
    for (std::int64_t k = k0; k < k1; ++k) {
      // Layers k and k + 1 in the buffer: read on, keeping layer k at the front when full.
      if (k + 1 >= z0 + held) {
        if (held > 0) {
          std::memmove(samples.data(), samples.data() + static_cast<std::size_t>(k - z0) * points, points * sizeof(T));
          held = 1;
          z0 = k;
        }
        const std::int64_t capacity = static_cast<std::int64_t>(samples.size() / points);
        const std::int64_t from = z0 + held, to = std::min(k1 + 1, z0 + capacity);
        source.read(from, to, reinterpret_cast<std::byte*>(samples.data() + static_cast<std::size_t>(held) * points));
        bytes_read += static_cast<std::uint64_t>(to - from) * layer_bytes;
        require_finite_layers(samples.data() + static_cast<std::size_t>(held) * points, g, from, to);
        held = to - z0;
      }
      const T* a = samples.data() + static_cast<std::size_t>(k - z0) * points;
      const T* b = a + points;
      for (std::size_t i = 0; i < points; ++i) {
        lo[i] = std::min(a[i], b[i]);
        hi[i] = std::max(a[i], b[i]);
      }
      std::uint64_t count = 0;
      for (std::int64_t j = 0; j + 1 < ny; ++j) {
        const T* l0 = lo.data() + j * nx;
        const T* l1 = l0 + nx;
        const T* h0 = hi.data() + j * nx;
        const T* h1 = h0 + nx;
        for (std::int64_t i = 0; i + 1 < nx; ++i) {
          const double cell_lo = static_cast<double>(std::min(std::min(l0[i], l0[i + 1]), std::min(l1[i], l1[i + 1])));
          const double cell_hi = static_cast<double>(std::max(std::max(h0[i], h0[i + 1]), std::max(h1[i], h1[i + 1])));
          for (double iso : isos) count += static_cast<std::uint64_t>(cell_hi >= iso && cell_lo < iso);
        }
      }
      crossed[static_cast<std::size_t>(k - k0)] = count;
    }
  });
  return crossed;
}

// The samples of a rank's slab for run_slabs: layers shared with the previous request are
// kept (moved down), so that a slab read whole serves the count pass and every fill pass.
class RankFeed final : public pipeline::SlabFeed {
 public:
  using Emit = std::function<void(const Mesh&, std::uint64_t, std::size_t)>;
  using BeginPart = std::function<void(std::size_t, std::int64_t)>;
  RankFeed(SlabSource& source, std::uint64_t layer_bytes, std::int64_t capacity_layers, RankStats& stats)
      : source_(source), layer_bytes_(layer_bytes), stats_(stats) {
    buffer_.reset(new std::byte[layer_bytes * static_cast<std::uint64_t>(std::max<std::int64_t>(1, capacity_layers))]);
  }

  void set_emit(Emit emit) { emit_ = std::move(emit); }
  void set_begin_part(BeginPart begin) { begin_ = std::move(begin); }

  // Point layers [z0, z1) when the buffer holds them all, else nullptr; the buffer is left as
  // it is.
  const std::byte* held(std::int64_t z0, std::int64_t z1) const noexcept {
    return z0 >= z0_ && z1 <= z1_ ? buffer_.get() + static_cast<std::uint64_t>(z0 - z0_) * layer_bytes_ : nullptr;
  }

  const std::byte* layers(std::int64_t z0, std::int64_t z1) override {
    std::int64_t first_new = z0;
    if (z1_ > z0 && z0 >= z0_) {
      std::memmove(buffer_.get(), buffer_.get() + static_cast<std::uint64_t>(z0 - z0_) * layer_bytes_,
                   static_cast<std::uint64_t>(z1_ - z0) * layer_bytes_);
      first_new = std::min(z1_, z1);
    }
    if (first_new < z1) {
      const auto start = Clock::now();
      source_.read(first_new, z1, buffer_.get() + static_cast<std::uint64_t>(first_new - z0) * layer_bytes_);
      stats_.read_seconds += since(start);
      stats_.bytes_read += static_cast<std::uint64_t>(z1 - first_new) * layer_bytes_;
      ++stats_.slabs;
    }
    z0_ = z0;
    z1_ = std::max(z1, first_new);
    return buffer_.get();
  }

  void emit(std::size_t, const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices) override {
    if (emit_) emit_(chunk, first_vertex, vertices);
  }

  void begin_part(std::size_t, std::size_t part, std::int64_t first_layer) override {
    if (begin_) begin_(part, first_layer);
  }

 private:
  SlabSource& source_;
  std::uint64_t layer_bytes_;
  RankStats& stats_;
  Emit emit_;
  BeginPart begin_;
  std::unique_ptr<std::byte[]> buffer_;
  std::int64_t z0_ = 0, z1_ = 0;  // layers in the buffer
};

// A split's part ends inside a rank's slab: the shared vertices that its last cell layer keeps
// (those its triangles use) are known only once that layer is filled, and every rank writing
// the part needs their count for the header and the face offsets. So that layer alone is
// filled ahead, through this feed: its samples come from the slab's buffer when that holds
// them, else are read.
class LayerFeed final : public pipeline::SlabFeed {
 public:
  LayerFeed(const RankFeed& slab, SlabSource& source, std::uint64_t layer_bytes, RankStats& stats)
      : slab_(slab), source_(source), layer_bytes_(layer_bytes), stats_(stats) {}

  const std::byte* layers(std::int64_t z0, std::int64_t z1) override {
    if (const std::byte* held = slab_.held(z0, z1)) return held;
    buffer_.resize(static_cast<std::size_t>(static_cast<std::uint64_t>(z1 - z0) * layer_bytes_));
    const auto start = Clock::now();
    source_.read(z0, z1, buffer_.data());
    stats_.read_seconds += since(start);
    stats_.bytes_read += static_cast<std::uint64_t>(z1 - z0) * layer_bytes_;
    ++stats_.slabs;
    return buffer_.data();
  }

  void emit(std::size_t, const Mesh&, std::uint64_t, std::size_t vertices) override { vertices_ = vertices; }

  // The vertices the last emit held: the layer's own and the shared ones it keeps.
  std::uint64_t vertices() const noexcept { return vertices_; }

 private:
  const RankFeed& slab_;
  SlabSource& source_;
  std::uint64_t layer_bytes_;
  RankStats& stats_;
  std::vector<std::byte> buffer_;
  std::uint64_t vertices_ = 0;
};

std::string mpi_error_text(int code) {
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  return std::string(text, static_cast<std::size_t>(length));
}

constexpr const char* kOutputHint =
    "check that the output's directory is writable and has room, and that every rank sees it (a shared file system)";

// One output file opened by one rank (MPI_COMM_SELF: opening and closing involve no other
// rank, so a rank that fails cannot leave the others waiting), written at explicit offsets.
class RankFile {
 public:
  RankFile(const fs::path& temporary, const fs::path& target, int rank) : target_(target), rank_(rank) {
    const int rc = MPI_File_open(MPI_COMM_SELF, temporary.c_str(), MPI_MODE_WRONLY, MPI_INFO_NULL, &file_);
    if (rc != MPI_SUCCESS) {
      file_ = MPI_FILE_NULL;
      throw Error(ErrorCode::output, target_.string(),
                  fmt::format("rank {} cannot open the temporary file '{}': {}", rank_, temporary.string(), mpi_error_text(rc)),
                  kOutputHint);
    }
    MPI_File_set_errhandler(file_, MPI_ERRORS_RETURN);
  }
  ~RankFile() {
    if (file_ != MPI_FILE_NULL) MPI_File_close(&file_);
  }
  RankFile(const RankFile&) = delete;
  RankFile& operator=(const RankFile&) = delete;

  void write(std::uint64_t offset, const void* data, std::uint64_t size) {
    const auto* bytes = static_cast<const char*>(data);
    for (std::uint64_t done = 0; done < size;) {
      const int n = static_cast<int>(std::min(size - done, kMaxPiece));
      MPI_Status status;
      const int rc = MPI_File_write_at(file_, static_cast<MPI_Offset>(offset + done), bytes + done, n, MPI_BYTE, &status);
      int written = 0;
      if (rc == MPI_SUCCESS) MPI_Get_count(&status, MPI_BYTE, &written);
      if (rc != MPI_SUCCESS || written != n)
        throw Error(ErrorCode::output, target_.string(),
                    fmt::format("rank {} could not write {} bytes at offset {}: {}", rank_, n, offset + done,
                                rc != MPI_SUCCESS ? mpi_error_text(rc) : fmt::format("only {} were written", written)),
                    kOutputHint);
      done += static_cast<std::uint64_t>(n);
    }
    written_ += size;
  }

  void close() {
    const int rc = MPI_File_close(&file_);
    file_ = MPI_FILE_NULL;
    if (rc != MPI_SUCCESS)
      throw Error(ErrorCode::output, target_.string(),
                  fmt::format("rank {} could not close the file: {}", rank_, mpi_error_text(rc)), kOutputHint);
  }

  std::uint64_t written() const noexcept { return written_; }

 private:
  fs::path target_;
  int rank_;
  MPI_File file_ = MPI_FILE_NULL;
  std::uint64_t written_ = 0;
};

// Where one surface's records go in its file.
struct Layout {
  std::string header;                 // rank 0 writes it at offset 0
  std::uint64_t vertex_record = 0;    // PLY
  std::uint64_t face_record = 0;      // PLY face or STL facet
  std::uint64_t vertices_at = 0;      // offset of vertex 0 (PLY)
  std::uint64_t faces_at = 0;         // offset of face 0
};

Layout file_layout(const Target& t, const ExtractOptions& options, std::uint64_t vertices, std::uint64_t triangles) {
  Layout l;
  if (t.format == MeshFormat::ply) {
    const io::encode::PlyLayout ply{options.normals, options.values, false};
    fmt::memory_buffer header;
    io::encode::ply_header(header, ply, vertices, triangles, false, io::writer_banner());
    l.header.assign(header.data(), header.size());
    l.vertex_record = ply.vertex_record();
    l.face_record = ply.face_record();
    l.vertices_at = l.header.size();
    l.faces_at = l.vertices_at + vertices * l.vertex_record;
  } else {
    if (triangles > std::numeric_limits<std::uint32_t>::max())
      throw Error(ErrorCode::too_large, t.path.string(),
                  fmt::format("binary STL holds at most {} triangles, the mesh has {}",
                              std::numeric_limits<std::uint32_t>::max(), triangles),
                  "write PLY instead");
    l.header.resize(io::encode::kStlHeaderSize);
    io::encode::stl_header(l.header.data(), io::writer_banner(), static_cast<std::uint32_t>(triangles));
    l.face_record = io::encode::kStlFacetSize;
    l.faces_at = l.header.size();
  }
  return l;
}

// Encodes records [first, last) with `encode(from, to, dst)` in batches and writes them from
// `offset` on.
template <class Encode>
void write_records(RankFile& file, std::uint64_t offset, std::uint64_t record, std::size_t first, std::size_t last,
                   std::vector<char>& buffer, double& seconds, Encode&& encode) {
  for (std::size_t at = first; at < last; at += kRecordsPerWrite) {
    const std::size_t to = std::min(last, at + kRecordsPerWrite);
    buffer.resize((to - at) * record);
    encode(at, to, buffer.data());
    const auto start = Clock::now();
    file.write(offset + (at - first) * record, buffer.data(), buffer.size());
    seconds += since(start);
  }
}

void require_distributable(const std::vector<Target>& targets, const ExtractOptions& options) {
  if (options.closed)
    throw Error(ErrorCode::usage, "--closed", "closing the surface on the box needs the whole mesh at once, so it cannot be distributed",
                "run without mpirun, or drop --closed");
  if (options.smooth != 0)
    throw Error(ErrorCode::usage, "--smooth", "smoothing moves vertices across slabs, so it cannot be distributed",
                "run without mpirun, or drop --smooth");
  if (options.interpolant != Interpolant::trilinear)
    throw Error(ErrorCode::usage, "--interpolant",
                "vertices placed on another interpolant are moved after extraction, which cannot be distributed",
                "run without mpirun, or drop --interpolant");
  for (const Target& t : targets)
    if (t.format != MeshFormat::ply && t.format != MeshFormat::stl)
      throw Error(ErrorCode::usage, t.path.string(),
                  "a distributed run writes binary PLY or STL only: every rank writes its records at byte offsets known "
                  "from the counts, which text and compressed formats do not have",
                  "write .ply or .stl, or run without mpirun");
}

}  // namespace

Stats extract(Session& session, const fs::path& input, const VolumeLayout& layout, const std::vector<Target>& targets,
              const ExtractOptions& options_in, const Options& run) {
  const auto start = Clock::now();
  const int rank = session.rank(), ranks = session.size();
  RankStats mine;
  ExtractOptions options = options_in;
  options.progress = {};
  if (options.threads <= 0)
    options.threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / session.local_size());
  mine.threads = options.threads;
  std::vector<double> isos;
  for (const Target& t : targets) isos.push_back(t.iso);
  const std::size_t surfaces = targets.size();
  const bool split = run.split_vertices > 0;

  // 1. Open the volume and scan this rank's equal share of the layers.
  std::unique_ptr<SlabSource> source;
  StreamPlan stream_plan;
  std::vector<std::int64_t> shares;
  std::vector<std::uint64_t> share_crossed;
  session.agree([&] {
    require_distributable(targets, options);
    if (run.split_vertices > pipeline::vertex_index_limit())
      throw Error(ErrorCode::usage, "--split-vertices",
                  fmt::format("a part may hold at most {} vertices (32-bit indices), not {}",
                              pipeline::grouped(pipeline::vertex_index_limit()), run.split_vertices));
    for (double iso : isos)
      if (!std::isfinite(iso)) throw Error(ErrorCode::usage, "threshold", fmt::format("{} is not a finite threshold", iso));
    source = open_slab_source(input, layout);
    if (run.check_input) run.check_input(source->info());
    const VolumeView& g = source->geometry();
    if (g.dims[0] < 2 || g.dims[1] < 2 || g.dims[2] < 2)
      throw Error(ErrorCode::bad_input, "volume",
                  fmt::format("the volume has {} x {} x {} samples; extraction needs at least 2 along each axis", g.dims[0],
                              g.dims[1], g.dims[2]));
    if (run.memory_limit > 0) {
      StreamOptions so;
      so.memory_limit = run.memory_limit;
      stream_plan = plan_stream(g, surfaces, options, so, source->working_bytes());
    }
    shares = equal_shares(g.dims[2] - 1, ranks);
    const auto t0 = Clock::now();
    share_crossed = crossed_cells(*source, shares[static_cast<std::size_t>(rank)], shares[static_cast<std::size_t>(rank) + 1],
                                  isos, mine.bytes_read);
    mine.prepass_seconds = since(t0);
  });
  const VolumeView geometry = source->geometry();
  const std::int64_t layers = geometry.dims[2] - 1;

  // 2. Gather the per-layer counts and cut the layers into slabs of equal work.
  std::vector<int> counts(static_cast<std::size_t>(ranks));
  for (int r = 0; r < ranks; ++r)
    counts[static_cast<std::size_t>(r)] =
        static_cast<int>(shares[static_cast<std::size_t>(r) + 1] - shares[static_cast<std::size_t>(r)]);
  std::vector<std::uint64_t> crossed(static_cast<std::size_t>(layers));
  Collectives::allgatherv(session, share_crossed.data(), counts[static_cast<std::size_t>(rank)], crossed.data(), counts);
  const std::vector<double> work =
      layer_work(crossed, static_cast<std::uint64_t>((geometry.dims[0] - 1) * (geometry.dims[1] - 1)));
  const std::vector<std::int64_t> bounds = split_layers(work, ranks);
  mine.first_layer = bounds[static_cast<std::size_t>(rank)];
  mine.end_layer = bounds[static_cast<std::size_t>(rank) + 1];
  for (std::int64_t k = mine.first_layer; k < mine.end_layer; ++k) mine.estimated_work += work[static_cast<std::size_t>(k)];

  // 3. Count the slab; the bases are the exclusive prefix sums of the counts.
  pipeline::SlabPlan plan;
  plan.first_layer = mine.first_layer;
  plan.end_layer = mine.end_layer;
  // STL writes the positions of the next layer's vertices with a slab's last facets; a part's
  // end keeps the next layer's shared vertices.
  plan.write_top = split || std::any_of(targets.begin(), targets.end(), [](const Target& t) { return t.format == MeshFormat::stl; });
  plan.part_vertices = run.split_vertices;
  // As one process does: every part is cut for STL's triangle count too.
  plan.part_triangles = split ? pipeline::stl_triangle_limit() : 0;
  plan.slab_layers = run.memory_limit > 0 ? stream_plan.slab_layers : std::max<std::int64_t>(1, mine.end_layer - mine.first_layer);
  plan.output_bytes = stream_plan.output_bytes;
  const std::uint64_t layer_bytes =
      static_cast<std::uint64_t>(geometry.dims[0] * geometry.dims[1]) * scalar_size(geometry.type);
  std::unique_ptr<RankFeed> feed;
  std::vector<ExtractStats> surface_stats;
  std::vector<pipeline::SlabTotals> totals;
  // Each rank's own time in the passes (waiting for the others at an agreement excluded).
  double pass_seconds = 0.0;
  session.agree([&] {
    const auto t0 = Clock::now();
    const std::int64_t capacity = std::min<std::int64_t>(
        geometry.dims[2], std::min(plan.slab_layers, std::max<std::int64_t>(1, mine.end_layer - mine.first_layer)) +
                              pipeline::SlabPlan::ghost_below(options) +
                              pipeline::SlabPlan::ghost_above(options, plan.write_top) + 1);
    feed = std::make_unique<RankFeed>(*source, layer_bytes, capacity, mine);
    pipeline::SlabPlan count = plan;
    count.count_only = true;
    surface_stats = pipeline::run_slabs(geometry, isos, options, count, *feed, {}, &totals);
    pass_seconds += since(t0);
  });
  std::vector<std::uint64_t> local(2 * surfaces), base(2 * surfaces), total(2 * surfaces);
  for (std::size_t s = 0; s < surfaces; ++s) {
    local[2 * s] = totals[s].vertices;
    local[2 * s + 1] = totals[s].triangles;
  }
  Collectives::exscan(session, local.data(), base.data(), static_cast<int>(local.size()));
  total = local;
  Collectives::allreduce(session, total.data(), static_cast<int>(total.size()), MPI_UINT64_T, MPI_SUM,
                         sizeof(std::uint64_t) * total.size());

  // 3a. A split (docs/scaling.md, "How a run goes"): every layer's counts on every rank, so
  // that each cuts every surface where one process would (pipeline::cut_parts); then the shared
  // vertices each part's last layer keeps, found by the rank holding that layer.
  std::vector<std::vector<std::int64_t>> cuts(surfaces);             // per surface, its parts' first layers
  std::vector<std::vector<std::uint64_t>> vbase(surfaces), tbase(surfaces);  // per surface and layer, from 0
  std::vector<std::size_t> part_at(surfaces + 1, 0);  // surface s's parts are parts [part_at[s], part_at[s + 1])
  std::vector<std::uint64_t> kept;                    // per part: the shared vertices it ends with
  if (split) {
    const auto per_layer = static_cast<int>(3 * surfaces);
    std::vector<int> slab_counts(static_cast<std::size_t>(ranks));
    for (int r = 0; r < ranks; ++r)
      slab_counts[static_cast<std::size_t>(r)] =
          static_cast<int>(bounds[static_cast<std::size_t>(r) + 1] - bounds[static_cast<std::size_t>(r)]) * per_layer;
    std::vector<std::uint64_t> slab_tallies;
    for (std::int64_t k = mine.first_layer; k < mine.end_layer; ++k)
      for (std::size_t s = 0; s < surfaces; ++s) {
        const pipeline::LayerTally& t = totals[s].layers[static_cast<std::size_t>(k - mine.first_layer)];
        slab_tallies.insert(slab_tallies.end(), {t.vertices, t.edge_vertices, t.triangles});
      }
    std::vector<std::uint64_t> all(static_cast<std::size_t>(layers) * static_cast<std::size_t>(per_layer));
    Collectives::allgatherv(session, slab_tallies.data(), slab_counts[static_cast<std::size_t>(rank)], all.data(),
                            slab_counts);
    std::vector<std::vector<pipeline::LayerTally>> tallies(surfaces,
                                                           std::vector<pipeline::LayerTally>(static_cast<std::size_t>(layers)));
    for (std::size_t k = 0; k < static_cast<std::size_t>(layers); ++k)
      for (std::size_t s = 0; s < surfaces; ++s) {
        const std::uint64_t* t = all.data() + (k * surfaces + s) * 3;
        tallies[s][k] = {t[0], t[1], t[2]};
      }
    for (std::size_t s = 0; s < surfaces; ++s) {
      vbase[s].assign(static_cast<std::size_t>(layers) + 1, 0);
      tbase[s].assign(static_cast<std::size_t>(layers) + 1, 0);
      for (std::size_t k = 0; k < static_cast<std::size_t>(layers); ++k) {
        vbase[s][k + 1] = vbase[s][k] + tallies[s][k].vertices;
        tbase[s][k + 1] = tbase[s][k] + tallies[s][k].triangles;
      }
    }
    session.agree([&] {
      const auto t0 = Clock::now();
      for (std::size_t s = 0; s < surfaces; ++s) {
        cuts[s] = pipeline::cut_parts(plan, tallies[s], isos[s]);
        part_at[s + 1] = part_at[s] + cuts[s].size();
      }
      kept.assign(part_at.back(), 0);
      LayerFeed layer_feed(*feed, *source, layer_bytes, mine);
      for (std::size_t s = 0; s < surfaces; ++s)
        for (std::size_t j = 0; j + 1 < cuts[s].size(); ++j) {
          const std::int64_t k = cuts[s][j + 1] - 1;  // part j's last layer
          if (k < mine.first_layer || k >= mine.end_layer) continue;
          pipeline::SlabPlan last = plan;
          last.first_layer = k;
          last.end_layer = k + 1;
          last.slab_layers = 1;
          last.first_vertex = vbase[s][static_cast<std::size_t>(k)];
          last.first_triangle = tbase[s][static_cast<std::size_t>(k)];
          last.part_firsts = cuts[s];
          last.part_first_vertex = vbase[s][static_cast<std::size_t>(cuts[s][j])];
          last.part_first_triangle = tbase[s][static_cast<std::size_t>(cuts[s][j])];
          pipeline::run_slabs(geometry, {isos[s]}, options, last, layer_feed);
          kept[part_at[s] + j] = layer_feed.vertices() - tallies[s][static_cast<std::size_t>(k)].vertices;
        }
      pass_seconds += since(t0);
    });
    Collectives::allreduce(session, kept.data(), static_cast<int>(kept.size()), MPI_UINT64_T, MPI_SUM,
                           sizeof(std::uint64_t) * kept.size());
  }
  // A part's place in the lists of every part: part j of surface s.
  const auto part_index = [&](std::size_t s, std::size_t j) { return part_at[s] + j; };
  const auto part_end = [&](std::size_t s, std::size_t j) { return j + 1 < cuts[s].size() ? cuts[s][j + 1] : layers; };
  std::vector<std::uint64_t> part_vertices(part_at.back()), part_triangles(part_at.back());
  for (std::size_t s = 0; s < surfaces && split; ++s)
    for (std::size_t j = 0; j < cuts[s].size(); ++j) {
      const auto f = static_cast<std::size_t>(cuts[s][j]), e = static_cast<std::size_t>(part_end(s, j));
      part_vertices[part_index(s, j)] = vbase[s][e] - vbase[s][f] + kept[part_index(s, j)];
      part_triangles[part_index(s, j)] = tbase[s][e] - tbase[s][f];
    }

  // 4. Rank 0 creates the temporary files (a split: of every part), named beside the outputs,
  // and tells every rank.
  std::vector<std::unique_ptr<io::AtomicFile>> files;
  std::vector<Layout> layouts(split ? part_at.back() : surfaces);
  std::string temporaries;
  session.agree([&] {
    for (std::size_t s = 0; s < surfaces; ++s) {
      if (split) {
        for (std::size_t j = 0; j < cuts[s].size(); ++j) {
          const Target part{isos[s], part_path(targets[s].path, j), targets[s].format};
          layouts[part_index(s, j)] =
              file_layout(part, options, part_vertices[part_index(s, j)], part_triangles[part_index(s, j)]);
        }
        continue;
      }
      if (total[2 * s] > pipeline::vertex_index_limit())
        throw Error(ErrorCode::too_large, "extract",
                    fmt::format("the mesh at iso {} would have {} vertices, more than the {} that 32-bit "
                                "indices number",
                                isos[s], total[2 * s], pipeline::grouped(pipeline::vertex_index_limit())),
                    "extract a sub-volume or a coarser sampling, or write it as parts (saddle extract "
                    "--split-vertices)");
      layouts[s] = file_layout(targets[s], options, total[2 * s], total[2 * s + 1]);
    }
    if (rank != 0) return;
    for (std::size_t s = 0; s < surfaces; ++s)
      for (std::size_t j = 0; j < (split ? cuts[s].size() : 1); ++j) {
        files.push_back(std::make_unique<io::AtomicFile>(split ? part_path(targets[s].path, j) : targets[s].path));
        temporaries += fs::absolute(files.back()->temporary()).string();
        temporaries.push_back('\0');
      }
  });
  Collectives::broadcast(session, temporaries, 0);

  // 5. Fill the slab, a surface at a time (each with its own bases), writing as it goes; a
  // split writes each part's records at their offsets in that part's file, the header by the
  // rank holding the part's first layer.
  std::vector<std::uint64_t> written(surfaces, 0), part_written(part_at.back(), 0);
  session.agree([&] {
    const auto pass_start = Clock::now();
    std::vector<fs::path> paths;
    for (std::size_t at = 0; at < temporaries.size();) {
      const std::size_t end = temporaries.find('\0', at);
      paths.emplace_back(temporaries.substr(at, end - at));
      at = end + 1;
    }
    std::vector<char> buffer;
    for (std::size_t s = 0; s < surfaces; ++s) {
      std::unique_ptr<RankFile> file;  // the file being written, and where its records go
      const Layout* l = nullptr;
      std::size_t written_to = 0;      // its entry in part_written
      const auto finish = [&] {
        if (!file) return;
        const auto t0 = Clock::now();
        file->close();
        mine.write_seconds += since(t0);
        written[s] += file->written();
        if (split) part_written[written_to] += file->written();
        mine.bytes_written += file->written();
        file.reset();
      };
      const auto open_file = [&](std::size_t index, const fs::path& target, bool header) {
        file = std::make_unique<RankFile>(paths[index], target, rank);
        l = &layouts[index];
        written_to = index;
        if (header) {
          const auto t0 = Clock::now();
          file->write(0, l->header.data(), l->header.size());
          mine.write_seconds += since(t0);
        }
      };
      std::uint64_t next_triangle = base[2 * s + 1];
      if (!split) open_file(s, targets[s].path, rank == 0);
      const bool stl = targets[s].format == MeshFormat::stl;
      const io::encode::PlyLayout ply{options.normals, options.values, false};
      feed->set_begin_part([&](std::size_t j, std::int64_t part_first) {
        finish();
        open_file(part_index(s, j), part_path(targets[s].path, j), part_first >= mine.first_layer);
        // Triangles of the part below this slab's first layer, numbered before this rank's.
        const auto from = static_cast<std::size_t>(std::max(part_first, mine.first_layer));
        next_triangle = tbase[s][from] - tbase[s][static_cast<std::size_t>(part_first)];
      });
      feed->set_emit([&](const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices) {
        const std::size_t triangles = chunk.triangles.size();
        if (stl) {
          write_records(*file, l->faces_at + next_triangle * l->face_record, l->face_record, 0, triangles, buffer,
                        mine.write_seconds, [&](std::size_t f0, std::size_t f1, char* dst) {
                          io::encode::stl_binary_facets(chunk.positions.data(), first_vertex, chunk.triangles.data(), f0,
                                                        f1, dst);
                        });
        } else {
          write_records(*file, l->vertices_at + first_vertex * l->vertex_record, l->vertex_record, 0, vertices, buffer,
                        mine.write_seconds, [&](std::size_t v0, std::size_t v1, char* dst) {
                          io::encode::ply_binary_vertices(chunk, ply, v0, v1, dst);
                        });
          write_records(*file, l->faces_at + next_triangle * l->face_record, l->face_record, 0, triangles, buffer,
                        mine.write_seconds, [&](std::size_t f0, std::size_t f1, char* dst) {
                          io::encode::ply_binary_faces(chunk, ply, f0, f1, dst);
                        });
        }
        next_triangle += triangles;
      });
      pipeline::SlabPlan fill = plan;
      fill.first_vertex = base[2 * s];
      fill.first_triangle = base[2 * s + 1];
      if (split) {
        // The part holding this slab's first layer, and where it begins in the unsplit mesh.
        const std::size_t j =
            static_cast<std::size_t>(std::upper_bound(cuts[s].begin(), cuts[s].end(), mine.first_layer) - cuts[s].begin()) - 1;
        fill.part_firsts = cuts[s];
        fill.part_first_vertex = vbase[s][static_cast<std::size_t>(cuts[s][j])];
        fill.part_first_triangle = tbase[s][static_cast<std::size_t>(cuts[s][j])];
      }
      pipeline::run_slabs(geometry, {isos[s]}, options, fill, *feed);
      feed->set_emit({});
      feed->set_begin_part({});
      finish();
    }
    pass_seconds += since(pass_start);
  });
  mine.extract_seconds = std::max(0.0, pass_seconds - mine.read_seconds - mine.write_seconds);

  // 6. Every part is written: rank 0 renames the files into place.
  session.agree([&] {
    for (auto& f : files) f->commit();
  });

  // Statistics, gathered on every rank.
  Stats stats;
  std::vector<std::uint64_t> sums(3 * surfaces);
  std::vector<std::uint32_t> most(surfaces);
  for (std::size_t s = 0; s < surfaces; ++s) {
    sums[3 * s] = surface_stats[s].crossed_cells;
    sums[3 * s + 1] = surface_stats[s].ambiguous_cells;
    sums[3 * s + 2] = surface_stats[s].interior_vertices;
    most[s] = surface_stats[s].max_triangles_per_cell;
  }
  Collectives::allreduce(session, sums.data(), static_cast<int>(sums.size()), MPI_UINT64_T, MPI_SUM,
                         sizeof(std::uint64_t) * sums.size());
  Collectives::allreduce(session, most.data(), static_cast<int>(most.size()), MPI_UINT32_T, MPI_MAX,
                         sizeof(std::uint32_t) * most.size());
  std::vector<std::uint64_t> bytes = written;
  Collectives::allreduce(session, bytes.data(), static_cast<int>(bytes.size()), MPI_UINT64_T, MPI_SUM,
                         sizeof(std::uint64_t) * bytes.size());
  if (split)
    Collectives::allreduce(session, part_written.data(), static_cast<int>(part_written.size()), MPI_UINT64_T, MPI_SUM,
                           sizeof(std::uint64_t) * part_written.size());
  mine.seconds = since(start);
  mine.bytes_communicated = session.bytes_communicated();
  constexpr int kFields = 15;
  const std::array<double, kFields> packed{
      static_cast<double>(mine.first_layer),   static_cast<double>(mine.end_layer),  mine.estimated_work,
      static_cast<double>(mine.threads),       static_cast<double>(mine.slabs),      static_cast<double>(mine.bytes_read),
      static_cast<double>(mine.bytes_written), static_cast<double>(mine.bytes_communicated),
      mine.prepass_seconds,                    mine.read_seconds,                    mine.extract_seconds,
      mine.write_seconds,                      mine.seconds,                         0.0,
      0.0};
  std::vector<double> all(static_cast<std::size_t>(kFields * ranks));
  Collectives::allgather(session, packed.data(), kFields, all.data());
  double slowest = 0.0, sum = 0.0;
  for (int r = 0; r < ranks; ++r) {
    const double* f = all.data() + static_cast<std::size_t>(r) * kFields;
    RankStats s;
    s.first_layer = static_cast<std::int64_t>(f[0]);
    s.end_layer = static_cast<std::int64_t>(f[1]);
    s.estimated_work = f[2];
    s.threads = static_cast<int>(f[3]);
    s.slabs = static_cast<std::int64_t>(f[4]);
    s.bytes_read = static_cast<std::uint64_t>(f[5]);
    s.bytes_written = static_cast<std::uint64_t>(f[6]);
    s.bytes_communicated = static_cast<std::uint64_t>(f[7]);
    s.prepass_seconds = f[8];
    s.read_seconds = f[9];
    s.extract_seconds = f[10];
    s.write_seconds = f[11];
    s.seconds = f[12];
    slowest = std::max(slowest, s.slab_seconds());
    sum += s.slab_seconds();
    stats.ranks.push_back(s);
  }
  stats.imbalance = sum > 0 ? slowest / (sum / ranks) : 1.0;
  for (std::size_t s = 0; s < surfaces; ++s) {
    ExtractStats e;
    e.crossed_cells = sums[3 * s];
    e.ambiguous_cells = sums[3 * s + 1];
    e.interior_vertices = sums[3 * s + 2];
    e.max_triangles_per_cell = most[s];
    e.seconds = mine.seconds;
    stats.surfaces.push_back(e);
    stats.triangles.push_back(total[2 * s + 1]);
    stats.bytes_written.push_back(bytes[s]);
    if (!split) {
      stats.vertices.push_back(total[2 * s]);
      continue;
    }
    // The parts count the vertices on their cuts once each.
    std::vector<StreamPart> parts;
    std::uint64_t vertices = 0;
    for (std::size_t j = 0; j < cuts[s].size(); ++j) {
      StreamPart p;
      p.path = part_path(targets[s].path, j);
      p.vertices = part_vertices[part_index(s, j)];
      p.triangles = part_triangles[part_index(s, j)];
      p.bytes_written = part_written[part_index(s, j)];
      p.first_layer = cuts[s][j];
      p.end_layer = part_end(s, j);
      vertices += p.vertices;
      parts.push_back(std::move(p));
    }
    stats.vertices.push_back(vertices);
    stats.parts.push_back(std::move(parts));
  }
  stats.seconds = stats.ranks.front().seconds;
  return stats;
}

}  // namespace saddle::distributed

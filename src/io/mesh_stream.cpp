// saddle — the streaming mesh writer (mesh_stream.hpp): the first section at its offset in the
// output, the others held in memory (what the budget does not hold spooled) and written after
// it at complete(); the write calls on a thread of their own.
#include "io/mesh_stream.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>
#include <utility>

#include "io/mesh_encode.hpp"
#include "io/mesh_formats.hpp"
#include "saddle/error.hpp"

namespace saddle::io {

namespace fs = std::filesystem;

// ---- WriteQueue ----------------------------------------------------------------------------

WriteQueue::WriteQueue() {
  try {
    thread_ = std::thread([this] { run(); });
  } catch (const std::system_error&) {
    // No thread (an address-space limit, say): every block is written as it is submitted.
  }
}

WriteQueue::~WriteQueue() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WriteQueue::reserve(std::size_t n) {
  const std::lock_guard<std::mutex> lock(mutex_);
  capacity_ += n;
}

void WriteQueue::rethrow_locked() {
  if (error_) std::rethrow_exception(error_);
}

WriteQueue::Block* WriteQueue::acquire() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    rethrow_locked();
    if (!free_.empty()) {
      Block* b = free_.back();
      free_.pop_back();
      return b;
    }
    if (blocks_.size() < capacity_) {
      auto b = std::make_unique<Block>();
      b->owned.reset(new char[kBlockBytes]);
      b->data = b->owned.get();
      blocks_.push_back(std::move(b));
      return blocks_.back().get();
    }
    const auto start = std::chrono::steady_clock::now();
    changed_.wait(lock);
    waited_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
}

void WriteQueue::release(Block* block) noexcept {
  block->size = 0;
  block->file = nullptr;
  block->offset = -1;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(block);
  }
  changed_.notify_all();
}

WriteQueue::Block* WriteQueue::acquire_held() {
  if (!held_free_.empty()) {
    Block* b = held_free_.back();
    held_free_.pop_back();
    return b;
  }
  // Every held block ever made stays (given back, it waits in held_free_), so their number
  // bounds the memory.
  if ((held_.size() + 1) * kBlockBytes > hold_limit_) return nullptr;
  if (arena_blocks_ == 0) {
    // Blocks are cut from arenas that advise huge pages: a page fault per 2 MiB of faces
    // rather than per 4 KiB (fresh memory is the held path's own cost: the spool wrote into
    // the same few warm blocks).
    const std::uint64_t room = hold_limit_ - held_.size() * kBlockBytes;
    const std::uint64_t bytes = std::min<std::uint64_t>(kHeldArenaBytes, room / kBlockBytes * kBlockBytes);
    if (hold_check_ && !hold_check_(bytes)) return nullptr;
    arenas_.emplace_back(new char[bytes]);
    detail::advise_huge_pages(arenas_.back().get(), bytes);
    arena_next_ = arenas_.back().get();
    arena_blocks_ = bytes / kBlockBytes;
  }
  auto b = std::make_unique<Block>();
  b->data = arena_next_;
  arena_next_ += kBlockBytes;
  --arena_blocks_;
  held_.push_back(std::move(b));
  held_peak_ = std::max<std::uint64_t>(held_peak_, held_.size() * kBlockBytes);
  return held_.back().get();
}

void WriteQueue::release_held(Block* block) noexcept {
  block->size = 0;
  block->file = nullptr;
  block->offset = -1;
  held_free_.push_back(block);
}

void WriteQueue::write(Block& block) {
  if (block.offset >= 0) {
    block.file->write_at(block.data, block.size, static_cast<std::uint64_t>(block.offset));
  } else {
    block.file->write(block.data, block.size);
  }
}

void WriteQueue::submit(Block* block) {
  if (block->size == 0) {
    release(block);
    return;
  }
  if (!thread_.joinable()) {
    try {
      write(*block);
    } catch (...) {
      release(block);
      throw;
    }
    release(block);
    return;
  }
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (error_) {
      block->size = 0;
      free_.push_back(block);
      rethrow_locked();
    }
    pending_.push_back(block);
  }
  changed_.notify_all();
}

void WriteQueue::drain() {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto start = std::chrono::steady_clock::now();
  changed_.wait(lock, [&] { return pending_.empty() && !writing_; });
  waited_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  rethrow_locked();
}

void WriteQueue::wait_idle() noexcept {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return pending_.empty() && !writing_; });
}

void WriteQueue::run() noexcept {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return stop_ || !pending_.empty(); });
    if (pending_.empty()) return;  // stopping, nothing left
    Block* block = pending_.front();
    pending_.pop_front();
    writing_ = true;
    // After an error nothing more is written: the run is failing, and the failed file has
    // removed its temporary file already.
    const bool write_it = !error_;
    lock.unlock();
    std::exception_ptr failure;
    if (write_it) {
      try {
        write(*block);
      } catch (...) {
        failure = std::current_exception();
      }
    }
    lock.lock();
    if (failure && !error_) error_ = failure;
    block->size = 0;
    block->file = nullptr;
    block->offset = -1;
    free_.push_back(block);
    writing_ = false;
    changed_.notify_all();
  }
}

// ---- MeshStreamWriter ----------------------------------------------------------------------

namespace {

constexpr std::size_t kCopyBuffer = std::size_t{1} << 20;

// Sections in file order after the header.
std::size_t section_count(MeshFormat format, bool normals) {
  switch (format) {
    case MeshFormat::ply: return 2;                 // vertices, faces
    case MeshFormat::obj: return normals ? 3 : 2;   // v, vn, f
    case MeshFormat::off: return 2;                 // vertices, faces
    case MeshFormat::stl: return 1;                 // facets
    case MeshFormat::vtp: case MeshFormat::glb: break;
  }
  return 0;
}

// Appends the bytes of `spool` (flushed) to `out`, for an output that takes appended bytes only.
void append_spool(AtomicFile& spool, AtomicFile& out) {
  spool.flush();
  const int fd = ::open(spool.temporary().c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    throw Error(ErrorCode::output, out.target().string(),
                fmt::format("cannot read back the spool '{}': {}", spool.temporary().string(), std::strerror(e)));
  }
  std::unique_ptr<char[]> buffer(new char[kCopyBuffer]);
  for (;;) {
    const ssize_t n = ::read(fd, buffer.get(), kCopyBuffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw Error(ErrorCode::output, out.target().string(),
                  fmt::format("cannot read back the spool '{}': {}", spool.temporary().string(), std::strerror(e)));
    }
    if (n == 0) break;
    try {
      out.write(buffer.get(), static_cast<std::size_t>(n));
    } catch (...) {
      ::close(fd);
      throw;
    }
  }
  ::close(fd);
}

}  // namespace

std::uint64_t MeshStreamWriter::buffer_bytes() noexcept {
  // A block per section being filled (three at most), a batch of text records, and the
  // AtomicFile buffers that get touched: the output's (moving or copying through a buffer)
  // and the last, short block of each spool.
  return 3 * WriteQueue::kBlockBytes + (std::uint64_t{1} << 20) + kCopyBuffer + 3 * (WriteQueue::kBlockBytes / 2);
}

std::uint64_t MeshStreamWriter::shared_buffer_bytes() noexcept {
  // The blocks in flight, and append_spool's buffer (one output at a time).
  return WriteQueue::kQueuedBlocks * WriteQueue::kBlockBytes + kCopyBuffer;
}

MeshStreamWriter::MeshStreamWriter(WriteQueue& queue, const fs::path& target, MeshFormat format, bool ascii,
                                   bool normals, bool values, int fd)
    : queue_(queue), target_(target), format_(format), ascii_(ascii && format == MeshFormat::ply),
      normals_(normals), values_(values), fd_(fd), text_(std::make_unique<fmt::memory_buffer>()) {
  const std::size_t sections = section_count(format, normals);
  if (sections == 0)
    throw Error(ErrorCode::usage, target.string(), "VTP and GLB files cannot be written while the mesh is made in slabs",
                "write .ply, .stl, .obj or .off, or extract in memory");
  out_ = fd >= 0 ? std::make_unique<AtomicFile>(fd, target.string()) : std::make_unique<AtomicFile>(target);
  // Beside the output, so that the spools share its file system (and copy_file_range stays in
  // it); a device or descriptor output has no directory of its own to use.
  fs::path spool_target = target;
  if (!out_->positional()) spool_target = fs::temp_directory_path() / "saddle-mesh-spool";
  sections_.resize(sections);
  for (std::size_t s = 0; s < sections; ++s) {
    if (s == 0 && out_->positional()) {
      sections_[s].file = out_.get();
      sections_[s].placed = true;
      continue;
    }
    spools_.push_back(std::make_unique<AtomicFile>(spool_target));
    sections_[s].file = spools_.back().get();
  }
  // STL's header has one length whatever the count.
  if (format == MeshFormat::stl) {
    base_ = encode::kStlHeaderSize;
    based_ = true;
  }
  queue_.reserve(sections);
}

MeshStreamWriter::~MeshStreamWriter() {
  // The queue's thread may still be writing this writer's blocks into its files.
  release_blocks();
  queue_.wait_idle();
}  // uncommitted files remove themselves

void MeshStreamWriter::release_blocks() noexcept {
  for (Section& s : sections_) {
    if (s.block) {
      if (s.block_held) {
        queue_.release_held(s.block);
      } else {
        queue_.release(s.block);
      }
    }
    s.block = nullptr;
    s.block_held = false;
    for (WriteQueue::Block* b : s.held) queue_.release_held(b);
    s.held.clear();
  }
}

std::string MeshStreamWriter::header(std::uint64_t vertices, std::uint64_t triangles) {
  OutputBuffer out(*out_);  // never flushed: only its text is used
  switch (format_) {
    case MeshFormat::ply: write_ply_header(out, vertices, triangles, normals_, values_, false, ascii_); break;
    case MeshFormat::obj: write_obj_header(out, vertices, triangles); break;
    case MeshFormat::off: write_off_header(out, vertices, triangles); break;
    case MeshFormat::stl: write_stl_header(out, triangles, *out_); break;
    case MeshFormat::vtp: case MeshFormat::glb: break;
  }
  return std::string(out.text().data(), out.text().size());
}

void MeshStreamWriter::place_first_section(std::uint64_t vertices, std::uint64_t triangles) {
  base_ = header(vertices, triangles).size();
  based_ = true;
}

char* MeshStreamWriter::claim(Section& s, std::size_t n) {
  if (s.block && s.block->size + n > WriteQueue::kBlockBytes) finish(s);
  if (!s.block && !s.placed && !s.spilling) {
    s.block = queue_.acquire_held();
    s.block_held = s.block != nullptr;
    s.spilling = s.block == nullptr;
  }
  if (!s.block) {
    s.block = queue_.acquire();
    s.block->file = s.file;
    s.block->offset = s.placed ? static_cast<std::int64_t>(base_ + s.bytes) : -1;
  }
  char* at = s.block->data + s.block->size;
  s.block->size += n;
  s.bytes += n;
  return at;
}

void MeshStreamWriter::append(Section& s, const char* data, std::size_t n) {
  while (n > 0) {
    const std::size_t room = s.block ? WriteQueue::kBlockBytes - s.block->size : WriteQueue::kBlockBytes;
    const std::size_t take = std::min(n, room == 0 ? WriteQueue::kBlockBytes : room);
    std::memcpy(claim(s, take), data, take);
    data += take;
    n -= take;
  }
}

void MeshStreamWriter::append_text(Section& s) {
  append(s, text_->data(), text_->size());
  text_->clear();
}

void MeshStreamWriter::finish(Section& s) {
  if (!s.block) return;
  WriteQueue::Block* block = s.block;
  s.block = nullptr;
  if (s.block_held) {
    s.block_held = false;
    s.held_bytes += block->size;
    s.held.push_back(block);
    return;
  }
  queue_.submit(block);
}

void MeshStreamWriter::write_held(Section& s, std::uint64_t at) {
  // Given back one by one as they are written: a failure leaves the rest to release_blocks().
  while (!s.held.empty()) {
    WriteQueue::Block* b = s.held.front();
    if (out_->positional()) {
      out_->write_at(b->data, b->size, at);
    } else {
      out_->write(b->data, b->size);
    }
    at += b->size;
    s.held.erase(s.held.begin());
    queue_.release_held(b);
  }
  held_bytes_ += s.held_bytes;
}

void MeshStreamWriter::add(const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices, double done) {
  const std::size_t triangles = chunk.triangles.size();
  if (!based_ && (vertices > 0 || triangles > 0)) {
    const double share = std::clamp(done, 1e-12, 1.0);
    const auto extrapolate = [&](std::uint64_t count) {
      const double e = std::round(static_cast<double>(count) / share);
      return e >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(e);
    };
    place_first_section(extrapolate(vertices_ + vertices), extrapolate(triangles_ + triangles));
  }
  constexpr std::size_t kBatch = kTextRecordsPerBatch;
  switch (format_) {
    case MeshFormat::ply: {
      const encode::PlyLayout layout{normals_, values_, false};
      if (ascii_) {
        for (std::size_t v = 0; v < vertices; v += kBatch) {
          encode::ply_ascii_vertices(*text_, chunk, layout, v, std::min(vertices, v + kBatch));
          append_text(sections_[0]);
        }
        for (std::size_t f = 0; f < triangles; f += kBatch) {
          encode::ply_ascii_faces(*text_, chunk, layout, f, std::min(triangles, f + kBatch));
          append_text(sections_[1]);
        }
        break;
      }
      const std::size_t vr = layout.vertex_record(), fr = layout.face_record();
      for (std::size_t v = 0; v < vertices;) {
        const std::size_t n = std::min(vertices - v, WriteQueue::kBlockBytes / vr);
        encode::ply_binary_vertices(chunk, layout, v, v + n, claim(sections_[0], n * vr));
        v += n;
      }
      for (std::size_t f = 0; f < triangles;) {
        const std::size_t n = std::min(triangles - f, WriteQueue::kBlockBytes / fr);
        encode::ply_binary_faces(chunk, layout, f, f + n, claim(sections_[1], n * fr));
        f += n;
      }
      break;
    }
    case MeshFormat::obj: {
      for (std::size_t v = 0; v < vertices; v += kBatch) {
        encode::obj_vertices(*text_, chunk.positions.data(), false, v, std::min(vertices, v + kBatch));
        append_text(sections_[0]);
      }
      if (normals_)
        for (std::size_t v = 0; v < vertices; v += kBatch) {
          encode::obj_vertices(*text_, chunk.normals.data(), true, v, std::min(vertices, v + kBatch));
          append_text(sections_[1]);
        }
      for (std::size_t f = 0; f < triangles; f += kBatch) {
        encode::obj_faces(*text_, chunk.triangles.data(), normals_, f, std::min(triangles, f + kBatch));
        append_text(sections_.back());
      }
      break;
    }
    case MeshFormat::off: {
      for (std::size_t v = 0; v < vertices; v += kBatch) {
        encode::off_vertices(*text_, chunk.positions.data(), v, std::min(vertices, v + kBatch));
        append_text(sections_[0]);
      }
      for (std::size_t f = 0; f < triangles; f += kBatch) {
        encode::off_faces(*text_, chunk.triangles.data(), f, std::min(triangles, f + kBatch));
        append_text(sections_[1]);
      }
      break;
    }
    case MeshFormat::stl: {
      for (std::size_t f = 0; f < triangles;) {
        const std::size_t n = std::min(triangles - f, WriteQueue::kBlockBytes / encode::kStlFacetSize);
        encode::stl_binary_facets(chunk.positions.data(), first_vertex, chunk.triangles.data(), f, f + n,
                                  claim(sections_[0], n * encode::kStlFacetSize));
        f += n;
      }
      break;
    }
    case MeshFormat::vtp: case MeshFormat::glb: break;
  }
  vertices_ += vertices;
  triangles_ += triangles;
}

void MeshStreamWriter::commit() {
  complete();
  out_->commit();
  spools_.clear();
}

void MeshStreamWriter::complete() {
  if (completed_) return;
  completed_ = true;
  for (Section& s : sections_) finish(s);
  queue_.drain();
  const std::string head = header(vertices_, triangles_);
  if (!out_->positional()) {
    out_->write(head);
    for (std::size_t s = 0; s < sections_.size(); ++s) {
      write_held(sections_[s], 0);
      AtomicFile& spool = *spools_[s];
      append_spool(spool, *out_);
      spooled_bytes_ += sections_[s].bytes - sections_[s].held_bytes;
    }
    bytes_ = out_->bytes_written();
  } else {
    const std::uint64_t first = sections_[0].bytes;
    if (!based_) {
      base_ = head.size();  // nothing was written at a guessed offset
    } else if (base_ != head.size()) {
      out_->move_range(base_, head.size(), first);
      if (base_ > head.size()) out_->truncate(head.size() + first);  // the old tail goes
      moved_ = true;
    }
    out_->write_at(head.data(), head.size(), 0);
    // The held bytes after the (moved) first section, then each spool's tail behind them.
    std::uint64_t at = head.size() + first;
    for (std::size_t s = 1; s < sections_.size(); ++s) {
      Section& section = sections_[s];
      write_held(section, at);
      at += section.held_bytes;
      const std::uint64_t spooled = section.bytes - section.held_bytes;
      if (spooled > 0) {
        AtomicFile& spool = *spools_[s - 1];
        spool.flush();
        out_->copy_from(spool.temporary(), spooled, at);
        at += spooled;
      }
      spooled_bytes_ += spooled;
    }
    bytes_ = at;
  }
  out_->flush();
}

}  // namespace saddle::io

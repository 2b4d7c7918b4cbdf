// saddle — writing a mesh file while the mesh is being made (private to src/io; used by the
// out-of-core extraction, extract/stream.cpp).
//
// Every format saddle streams (binary or ASCII PLY, OBJ, OFF, binary STL) puts counts in its
// header and all vertices before any face, while an extraction in slabs makes vertices and
// faces together. The first section (PLY, OFF and OBJ vertices, STL facets) goes straight into
// the output's temporary file (an AtomicFile) at its final offset: that is the header's length,
// which only the counts' digits change, so the writer guesses it from the counts extrapolated
// from the first part, and moves the section once at complete() if the guess was wrong. The
// other sections (faces; OBJ normals) cannot be placed before the last part: their offset is
// the header's length plus every vertex's record. They are held in memory, in blocks taken
// from the queue's hold budget (the room the memory plan leaves, shared by every writer of
// the pass), and written once at their final offset at complete(); what does not fit the
// budget goes on, in order, to a spool, a temporary file beside the output (the same file
// system, registered for removal like every AtomicFile), copied after the held bytes inside
// the kernel (copy_file_range). Those bytes alone are written twice. An output that cannot be
// written at offsets (standard output, a device, a FIFO) gets every section held or spooled
// and then appended. Placing the faces at a guess instead cannot work: moving file blocks
// (FALLOC_FL_COLLAPSE_RANGE) keeps each byte's offset within its block, and the faces' final
// offset modulo the block size depends on the exact vertex count.
//
// Encoding is done by the caller's thread into blocks of a WriteQueue, whose own thread makes
// the write calls, so that the kernel copies one part into the page cache while the next is
// extracted. The bytes are those write_mesh writes for the whole mesh (same encoders,
// mesh_encode.hpp).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "io/atomic_file.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh.hpp"

namespace saddle::io {

// Blocks of bytes written by one background thread, in the order they are submitted. A write
// error ends the writing: the first Error is rethrown by the next acquire(), submit() or
// drain() of the producer, and the file it names has already removed its temporary file.
// Without a thread (one cannot be created) every block is written at submit().
class WriteQueue {
 public:
  static constexpr std::size_t kBlockBytes = std::size_t{1} << 20;
  // Blocks in flight besides the ones sections hold while they fill them.
  static constexpr std::size_t kQueuedBlocks = 4;

  struct Block {
    std::unique_ptr<char[]> owned;  // a queue block's memory (a held block's is an arena's)
    char* data = nullptr;
    std::size_t size = 0;           // bytes used
    AtomicFile* file = nullptr;     // where they go
    std::int64_t offset = -1;       // at this offset, or appended (-1)
  };

  WriteQueue();
  ~WriteQueue();  // waits for the blocks in flight (errors ignored)
  WriteQueue(const WriteQueue&) = delete;
  WriteQueue& operator=(const WriteQueue&) = delete;

  // Room for `n` more blocks held by filling sections (one each), so that none waits forever.
  void reserve(std::size_t n);
  // An empty block; waits while every block is in flight.
  Block* acquire();
  // Hands a filled block over to be written (an empty one is just returned to the pool).
  void submit(Block* block);
  void release(Block* block) noexcept;  // back to the pool unwritten
  // Waits until every submitted block is written; rethrows the first write error.
  void drain();
  // The same without the rethrow, for destructors.
  void wait_idle() noexcept;
  // Seconds acquire() and drain() spent waiting for the writing thread.
  double waited_seconds() const noexcept { return waited_; }

  // Held blocks: memory for sections whose offset is not known yet, at most `bytes` in all
  // (whole blocks; 0, the default: none). Taken and given back by the producer's thread only;
  // they never go through the writing thread.
  void set_hold_limit(std::uint64_t bytes) noexcept { hold_limit_ = bytes; }
  // Held blocks are cut from arenas of up to kHeldArenaBytes. `check(bytes)` is asked before
  // each new arena of `bytes` is made: false refuses it, so that the section asking spools from
  // there on. The memory plan (extract/stream.cpp) checks the resident memory with it: what
  // the pass holds besides the held blocks (the kernel's tables of re-embedded cells, above
  // all) is known only as it runs.
  static constexpr std::uint64_t kHeldArenaBytes = std::uint64_t{32} << 20;
  void set_hold_check(std::function<bool(std::uint64_t)> check) { hold_check_ = std::move(check); }
  std::uint64_t hold_limit() const noexcept { return hold_limit_; }
  // An empty held block, or null when the budget has no room for one more.
  Block* acquire_held();
  void release_held(Block* block) noexcept;
  // The most bytes of held blocks in use at once.
  std::uint64_t held_peak() const noexcept { return held_peak_; }

 private:
  void run() noexcept;
  void write(Block& block);
  void rethrow_locked();

  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::unique_ptr<Block>> blocks_;
  std::vector<Block*> free_;
  std::deque<Block*> pending_;
  std::size_t capacity_ = kQueuedBlocks;  // blocks that may exist
  bool writing_ = false;                  // the thread holds a block
  bool stop_ = false;
  std::exception_ptr error_;
  double waited_ = 0.0;  // the producer's, touched by it alone
  // The held blocks, the producer's alone.
  std::vector<std::unique_ptr<Block>> held_;
  std::vector<Block*> held_free_;
  std::uint64_t hold_limit_ = 0, held_peak_ = 0;
  std::function<bool(std::uint64_t)> hold_check_;
  std::vector<std::unique_ptr<char[]>> arenas_;
  char* arena_next_ = nullptr;       // the next block of the last arena
  std::uint64_t arena_blocks_ = 0;   // blocks left there
  std::thread thread_;
};

class MeshStreamWriter {
 public:
  // Writes `target` atomically at commit(); `fd` >= 0 writes that open descriptor instead
  // (standard output, named `target` in messages), with the spools in the temporary
  // directory. Throws Error(usage) for a format that cannot stream (VTP, GLB), Error(output)
  // when the output or a spool cannot be created.
  MeshStreamWriter(WriteQueue& queue, const std::filesystem::path& target, MeshFormat format, bool ascii, bool normals,
                   bool values, int fd = -1);
  ~MeshStreamWriter();
  MeshStreamWriter(const MeshStreamWriter&) = delete;
  MeshStreamWriter& operator=(const MeshStreamWriter&) = delete;

  // Appends the next part: vertices [first_vertex, first_vertex + vertices) from `chunk`
  // (whose positions may go on past them, for STL facets that use the next part's vertices)
  // and every triangle of `chunk`, whose indices are global. `done` (in (0, 1]) is about the
  // fraction of the whole mesh the parts so far make: the first part with vertices
  // extrapolates the counts from it to guess the header's length. A wrong guess costs one move
  // of the first section, never other bytes.
  void add(const Mesh& chunk, std::uint64_t first_vertex, std::size_t vertices, double done = 1.0);
  // Writes the header and the sections into the output's temporary file (once; later calls
  // do nothing), and gives the held blocks back to the queue.
  void complete();
  // complete(), then renames the output into place.
  void commit();

  std::uint64_t vertices() const noexcept { return vertices_; }
  std::uint64_t triangles() const noexcept { return triangles_; }
  // STL facets hold positions: parts must carry the next layer's edge vertices.
  bool needs_next_positions() const noexcept { return format_ == MeshFormat::stl; }
  std::uint64_t bytes_written() const noexcept { return bytes_; }
  // Bytes of the later sections that were held in memory and written once at their offset,
  // and those that went through a spool (written, then copied). With an output that takes
  // appended bytes only, the first section counts among them.
  std::uint64_t held_bytes() const noexcept { return held_bytes_; }
  std::uint64_t spooled_bytes() const noexcept { return spooled_bytes_; }
  // True when the first section went into the output at a guessed offset that proved wrong
  // and was moved (tests).
  bool moved_first_section() const noexcept { return moved_; }
  // Memory one writer holds at most (a block per section being filled, a text batch), and
  // what all writers of a process share (the queue's blocks in flight).
  static std::uint64_t buffer_bytes() noexcept;
  static std::uint64_t shared_buffer_bytes() noexcept;

 private:
  struct Section {
    AtomicFile* file = nullptr;  // the output (first section, placed) or a spool
    bool placed = false;         // written at base + bytes into the output
    std::uint64_t bytes = 0;     // length so far
    WriteQueue::Block* block = nullptr;  // being filled
    bool block_held = false;             // `block` is a held one
    // Not placed: the section's first bytes, in held blocks; once the budget is spent, the
    // rest goes to the spool (never held again, so that the spool is the section's tail).
    std::vector<WriteQueue::Block*> held;
    std::uint64_t held_bytes = 0;
    bool spilling = false;
  };
  std::string header(std::uint64_t vertices, std::uint64_t triangles);
  void place_first_section(std::uint64_t vertices, std::uint64_t triangles);
  char* claim(Section& s, std::size_t n);  // n <= kBlockBytes bytes at the section's end
  void append(Section& s, const char* data, std::size_t n);
  void append_text(Section& s);            // the text batch, then cleared
  void finish(Section& s);
  void release_blocks() noexcept;
  // Writes the held blocks of `s` at `at` in the output (or appends them), then gives them back.
  void write_held(Section& s, std::uint64_t at);

  WriteQueue& queue_;
  std::filesystem::path target_;
  MeshFormat format_;
  bool ascii_, normals_, values_;
  int fd_;
  std::unique_ptr<AtomicFile> out_;              // the output, from the start
  std::vector<std::unique_ptr<AtomicFile>> spools_;
  std::vector<Section> sections_;
  std::uint64_t base_ = 0;  // the first section's offset, once placed
  bool based_ = false;
  bool moved_ = false;
  bool completed_ = false;
  std::unique_ptr<fmt::memory_buffer> text_;
  std::uint64_t vertices_ = 0, triangles_ = 0, bytes_ = 0;
  std::uint64_t held_bytes_ = 0, spooled_bytes_ = 0;
};

}  // namespace saddle::io

// Memory hints for large blocks that are about to be filled, and the store of freed mesh
// blocks (saddle/mesh.hpp, detail::allocate_block).
#include <sys/mman.h>

#include <cstdint>
#include <mutex>
#include <new>

#include "saddle/mesh.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define SADDLE_REUSE_BLOCKS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SADDLE_REUSE_BLOCKS 0
#endif
#endif
#ifndef SADDLE_REUSE_BLOCKS
#define SADDLE_REUSE_BLOCKS 1
#endif

namespace saddle::detail {

void advise_huge_pages(void* p, std::size_t bytes) noexcept {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 2 * kHuge) return;
  const auto begin = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (begin + static_cast<std::uintptr_t>(bytes)) & ~(kHuge - 1);
  if (last > first) (void)::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

namespace {

// A block is its capacity and the address of its allocation (in a header one cache line long,
// which keeps the data 64-byte aligned) followed by the data: a block taken from the store may
// be larger than asked for, and free_block learns its size there. The alignment is made here
// from a plain allocation 64 bytes larger rather than by an aligned operator new: glibc carves
// an aligned request of n bytes out of a chunk of n + 64 + 32 and keeps only n of it; once a
// small allocation has taken the trimmed end, the freed block is too small for the next
// aligned request of the same size, so with a heap that keeps freed memory every extraction
// of a mesh too large for the store grew the heap and faulted fresh (huge) pages in: 483
// faults and about 120 ms of a 220 ms warm run at gyroid 256³ on a virtual machine.
constexpr std::size_t kHeader = 64;
constexpr std::uintptr_t kAlign = 64;

std::size_t& capacity_of(void* data) { return *reinterpret_cast<std::size_t*>(static_cast<char*>(data) - kHeader); }
void*& base_of(void* data) {
  return *reinterpret_cast<void**>(static_cast<char*>(data) - kHeader + sizeof(std::size_t));
}

void* fresh_block(std::size_t bytes) {
  if (bytes > std::size_t(-1) - 2 * kHeader) throw std::bad_alloc();
  void* base = ::operator new(bytes + 2 * kHeader);
  const auto at = (reinterpret_cast<std::uintptr_t>(base) + kHeader + kAlign - 1) & ~(kAlign - 1);
  void* data = reinterpret_cast<void*>(at);
  capacity_of(data) = bytes;
  base_of(data) = base;
  advise_huge_pages(data, bytes);
  return data;
}

void release(void* data) noexcept { ::operator delete(base_of(data)); }

// Oldest first. Trivially destructible (std::mutex and plain arrays), so a mesh freed while
// static objects are destroyed still finds it intact; blocks left here at exit stay reachable.
struct Store {
  std::mutex mutex;
  void* block[kReusedBlocks + 1] = {};
  std::size_t count = 0, bytes = 0;
};
Store g_store;

}  // namespace

void* allocate_block(std::size_t bytes) {
#if SADDLE_REUSE_BLOCKS
  {
    const std::lock_guard<std::mutex> lock(g_store.mutex);
    std::size_t best = g_store.count;
    for (std::size_t n = 0; n < g_store.count; ++n) {
      const std::size_t c = capacity_of(g_store.block[n]);
      if (c >= bytes && c / 2 <= bytes && (best == g_store.count || c < capacity_of(g_store.block[best]))) best = n;
    }
    if (best < g_store.count) {
      void* data = g_store.block[best];
      g_store.bytes -= capacity_of(data);
      for (std::size_t n = best + 1; n < g_store.count; ++n) g_store.block[n - 1] = g_store.block[n];
      --g_store.count;
      return data;
    }
  }
#endif
  return fresh_block(bytes);
}

void free_block(void* p, std::size_t bytes) noexcept {
  (void)bytes;
  if (!p) return;
#if SADDLE_REUSE_BLOCKS
  const std::size_t capacity = capacity_of(p);
  if (capacity > kReusedBytes / 2) {
    release(p);
    return;
  }
  void* evicted[kReusedBlocks + 1];
  std::size_t n_evicted = 0;
  {
    const std::lock_guard<std::mutex> lock(g_store.mutex);
    g_store.block[g_store.count++] = p;
    g_store.bytes += capacity;
    while (g_store.count > kReusedBlocks || g_store.bytes > kReusedBytes) {
      void* oldest = g_store.block[0];
      g_store.bytes -= capacity_of(oldest);
      for (std::size_t n = 1; n < g_store.count; ++n) g_store.block[n - 1] = g_store.block[n];
      --g_store.count;
      evicted[n_evicted++] = oldest;
    }
  }
  // The system calls of returning memory happen outside the lock.
  for (std::size_t n = 0; n < n_evicted; ++n) release(evicted[n]);
#else
  release(p);
#endif
}

std::size_t stored_blocks() noexcept {
  const std::lock_guard<std::mutex> lock(g_store.mutex);
  return g_store.count;
}

std::size_t stored_bytes() noexcept {
  const std::lock_guard<std::mutex> lock(g_store.mutex);
  return g_store.bytes;
}

void release_stored_blocks() noexcept {
  void* taken[kReusedBlocks + 1];
  std::size_t n_taken = 0;
  {
    const std::lock_guard<std::mutex> lock(g_store.mutex);
    n_taken = g_store.count;
    for (std::size_t n = 0; n < n_taken; ++n) taken[n] = g_store.block[n];
    g_store.count = 0;
    g_store.bytes = 0;
  }
  for (std::size_t n = 0; n < n_taken; ++n) release(taken[n]);
}

}  // namespace saddle::detail

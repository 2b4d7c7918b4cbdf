// saddle — an indexed triangle mesh in world coordinates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace saddle {

using Vec3f = std::array<float, 3>;
using Triangle = std::array<std::uint32_t, 3>;
static_assert(sizeof(Vec3f) == 3 * sizeof(float) && sizeof(Triangle) == 3 * sizeof(std::uint32_t),
              "mesh arrays are handed over as packed n x 3 arrays");

namespace detail {
// Asks for transparent huge pages on the whole aligned 2 MiB blocks inside [p, p + bytes), when
// there are at least two and the system allows it: memory nothing has touched yet then takes
// one page fault per 2 MiB instead of one per 4 KiB. A hint: no byte outside the range is
// affected, and its failure changes nothing.
void advise_huge_pages(void* p, std::size_t bytes) noexcept;

// Blocks of at least kReusedBlockBytes come from, and go back to, a small process-wide store
// of recently freed blocks (at most kReusedBlocks of them, kReusedBytes in all; none over half
// of that): a request takes the smallest stored block that holds it and is at most twice its
// size, else a fresh block (huge pages advised). A program that extracts one mesh after
// another (a Python loop over thresholds or volumes) then writes each into pages that the
// previous mesh already faulted in: the C library returns a freed mesh's pages to the system
// as soon as they top its heap, and faulting them in again cost more than the extraction on
// virtual machines (up to 20 us per 4 KiB page). Under AddressSanitizer every block is fresh
// and freed at once, so that use after free is still caught.
inline constexpr std::size_t kReusedBlockBytes = std::size_t{256} << 10;
inline constexpr std::size_t kReusedBlocks = 8;
inline constexpr std::size_t kReusedBytes = std::size_t{64} << 20;
// For blocks of about kReusedBlockBytes and more; free_block takes the `bytes` the block was
// allocated with.
void* allocate_block(std::size_t bytes);
void free_block(void* p, std::size_t bytes) noexcept;
// What the store holds now (blocks and their bytes), and returning all of it to the system.
std::size_t stored_blocks() noexcept;
std::size_t stored_bytes() noexcept;
void release_stored_blocks() noexcept;
}  // namespace detail

// An allocator whose resize() leaves new elements default-initialised instead of zeroing
// them. The extractor sizes its output once and then writes every element from several
// threads, so the pages of a large mesh are first touched in parallel by the threads that
// fill them rather than zeroed by one thread beforehand; large blocks ask for huge pages,
// which on a virtual machine cut the cost of those first touches (one fault per 2 MiB), and
// are reused once freed (detail::allocate_block). Otherwise a std::allocator.
template <class T>
struct UninitializedAllocator : std::allocator<T> {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = UninitializedAllocator<U>;
  };
  UninitializedAllocator() noexcept = default;
  template <class U>
  UninitializedAllocator(const UninitializedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n < detail::kReusedBlockBytes / sizeof(T)) return std::allocator<T>::allocate(n);
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(detail::allocate_block(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n < detail::kReusedBlockBytes / sizeof(T))
      std::allocator<T>::deallocate(p, n);
    else
      detail::free_block(p, n * sizeof(T));
  }
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
template <class T, class U>
bool operator==(const UninitializedAllocator<T>&, const UninitializedAllocator<U>&) noexcept {
  return true;
}

// The mesh's arrays: std::vector with the allocator above.
template <class T>
using Buffer = std::vector<T, UninitializedAllocator<T>>;

// Positions are in the frame ExtractOptions::frame chose: by default world coordinates,
// origin + D · (spacing ∘ index) (saddle/volume.hpp). `normals` and `values` are
// either empty or hold one entry per vertex; `vertex_component` and `triangle_component`
// (saddle/measure.hpp, attach_components) are either empty or hold one id per vertex and per
// triangle. Counts are 64-bit (size_t); vertex indices are
// 32-bit, which suffices for up to 4,294,967,295 vertices (48 GB of positions); extraction
// reports Error(too_large) beyond that.
//
// Handing the arrays over without a copy: a Mesh owns its four buffers, and moving it (or one
// buffer) moves them without copying a byte: data() stays the same pointer, valid while the
// moved-to object lives and is not resized. So `new Mesh(std::move(mesh))` gives a heap object
// whose lifetime can be tied to whoever reads the arrays (the Python binding keeps it in a
// capsule that its NumPy arrays reference). Vec3f and Triangle are three packed 4-byte values
// (12 bytes, asserted below), so positions/normals are an n x 3 float32 array and triangles
// an m x 3 uint32 array, row-major.
struct Mesh {
  Buffer<Vec3f> positions;
  Buffer<Vec3f> normals;
  Buffer<float> values;
  Buffer<Triangle> triangles;
  Buffer<std::uint32_t> vertex_component;
  Buffer<std::uint32_t> triangle_component;

  std::size_t vertex_count() const noexcept { return positions.size(); }
  std::size_t triangle_count() const noexcept { return triangles.size(); }
  bool has_normals() const noexcept { return !normals.empty(); }
  bool has_values() const noexcept { return !values.empty(); }
  bool has_components() const noexcept { return !vertex_component.empty(); }
};

}  // namespace saddle

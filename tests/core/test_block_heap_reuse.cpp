// A mesh block too large for the store of freed blocks (saddle/mesh.hpp) goes back to the C
// library; a program that tells glibc to keep freed memory (mallopt, or GLIBC_TUNABLES
// glibc.malloc.mmap_threshold / trim_threshold) then gets the same memory for its next mesh of
// that size, already faulted in, even when small allocations were made in between. (An
// aligned operator new could not: glibc carves an aligned block out of a larger chunk and
// keeps only the block, so once a small allocation takes the trimmed end, the freed block is
// too small for the next aligned request of the same size, and the heap grows instead.)
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <memory>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "saddle/mesh.hpp"
#include "sanitized.hpp"

namespace saddle {
namespace {

using test::kSanitizedBuild;

TEST(BlockHeapReuse, AFreedBlockTooLargeForTheStoreServesTheNextRequestOfItsSize) {
#if !defined(__GLIBC__)
  GTEST_SKIP() << "the reuse depends on glibc's allocator";
#else
  if (kSanitizedBuild) GTEST_SKIP() << "AddressSanitizer has its own allocator";
  ASSERT_EQ(mallopt(M_MMAP_THRESHOLD, 1 << 30), 1);
  ASSERT_EQ(mallopt(M_TRIM_THRESHOLD, 1 << 30), 1);
  const std::size_t bytes = detail::kReusedBytes / 2 + 4096;  // more than half the store: never stored
  void* a = detail::allocate_block(bytes);
  ASSERT_EQ(reinterpret_cast<std::uintptr_t>(a) % 64, 0u);
  std::memset(a, 1, bytes);
  const auto small = std::make_unique<char[]>(48);  // as a pipeline's bookkeeping would
  small[0] = 1;
  detail::free_block(a, bytes);
  EXPECT_EQ(detail::stored_blocks(), 0u);
  void* b = detail::allocate_block(bytes);
  EXPECT_EQ(b, a);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b) % 64, 0u);
  detail::free_block(b, bytes);
#endif
}

}  // namespace
}  // namespace saddle

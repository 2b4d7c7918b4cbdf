// The store of freed mesh blocks (saddle/mesh.hpp): a freed large block is handed to the next
// request it fits (at most twice the size asked for), the store stays within its bounds, small
// buffers never enter it, and under AddressSanitizer nothing is kept.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "saddle/mesh.hpp"

namespace saddle {
namespace {

constexpr std::size_t kBig = std::size_t{1} << 20;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif

void drain() { detail::release_stored_blocks(); }

TEST(BlockStore, AFreedBlockIsHandedToTheNextRequestItFits) {
  if (kAsan) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  drain();
  void* a = detail::allocate_block(kBig);
  std::memset(a, 7, kBig);
  detail::free_block(a, kBig);
  EXPECT_EQ(detail::stored_blocks(), 1u);
  EXPECT_EQ(detail::stored_bytes(), kBig);
  void* b = detail::allocate_block(kBig - 1000);
  EXPECT_EQ(b, a);
  EXPECT_EQ(detail::stored_blocks(), 0u);
  detail::free_block(b, kBig - 1000);
  // Stored with its whole capacity, not the smaller size the second request asked for.
  EXPECT_EQ(detail::stored_bytes(), kBig);
  drain();
}

TEST(BlockStore, ABlockMoreThanTwiceTheRequestIsNotHandedOut) {
  if (kAsan) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  drain();
  void* a = detail::allocate_block(4 * kBig);
  detail::free_block(a, 4 * kBig);
  void* b = detail::allocate_block(kBig);
  EXPECT_NE(b, a);
  EXPECT_EQ(detail::stored_blocks(), 1u);
  detail::free_block(b, kBig);
  // Of two blocks that fit, the smaller.
  void* c = detail::allocate_block(kBig - 64);
  EXPECT_EQ(c, b);
  detail::free_block(c, kBig - 64);
  drain();
}

TEST(BlockStore, KeepsAtMostItsBlockCountAndBytes) {
  if (kAsan) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  drain();
  std::vector<void*> blocks;
  for (std::size_t n = 0; n < detail::kReusedBlocks + 4; ++n) blocks.push_back(detail::allocate_block(kBig + n));
  for (std::size_t n = 0; n < blocks.size(); ++n) detail::free_block(blocks[n], kBig + n);
  EXPECT_EQ(detail::stored_blocks(), detail::kReusedBlocks);
  // The oldest went back to the system: the newest are kept.
  void* newest = detail::allocate_block(kBig + blocks.size() - 1);
  EXPECT_EQ(newest, blocks.back());
  detail::free_block(newest, kBig + blocks.size() - 1);
  drain();
  const std::size_t large = detail::kReusedBytes / 2;
  void* x = detail::allocate_block(large);
  void* y = detail::allocate_block(large);
  void* z = detail::allocate_block(large / 2);
  detail::free_block(x, large);
  detail::free_block(y, large);
  detail::free_block(z, large / 2);
  EXPECT_LE(detail::stored_bytes(), detail::kReusedBytes);
  EXPECT_EQ(detail::stored_blocks(), 2u);  // x left to make room
  drain();
  void* huge = detail::allocate_block(detail::kReusedBytes / 2 + 1);
  detail::free_block(huge, detail::kReusedBytes / 2 + 1);
  EXPECT_EQ(detail::stored_blocks(), 0u);  // over half the store: never kept
}

TEST(BlockStore, MeshBuffersReuseTheBlocksOfAFreedMesh) {
  if (kAsan) GTEST_SKIP() << "AddressSanitizer builds keep no freed block";
  drain();
  const std::size_t nv = 100000;
  const void* first = nullptr;
  {
    Mesh m;
    m.positions.resize(nv);
    m.positions[nv - 1] = {1.0f, 2.0f, 3.0f};
    first = m.positions.data();
  }
  EXPECT_EQ(detail::stored_blocks(), 1u);
  Mesh again;
  again.positions.resize(nv);
  EXPECT_EQ(static_cast<const void*>(again.positions.data()), first);
  // Small buffers are the C library's: they never enter the store.
  Buffer<float> small(100);
  small.clear();
  small.shrink_to_fit();
  EXPECT_EQ(detail::stored_blocks(), 0u);
  again = Mesh{};
  drain();
}

TEST(BlockStore, AnAddressSanitizerBuildKeepsNothing) {
  if (!kAsan) GTEST_SKIP() << "Release builds keep freed blocks";
  void* a = detail::allocate_block(kBig);
  detail::free_block(a, kBig);
  EXPECT_EQ(detail::stored_blocks(), 0u);
}

}  // namespace
}  // namespace saddle

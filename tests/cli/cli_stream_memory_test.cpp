// saddle extract --memory-limit on a volume twice the limit: the process's peak resident
// memory (VmHWM: the child's own report, and the kernel's ru_maxrss of the children of this
// test executable, which runs nothing else) stays under the limit. Without --memory-limit, too little available memory chooses slabs by itself.
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

constexpr int kN = 512;  // 128 MiB of uint8 samples

// Balls on a 128-sample lattice, cheap to compute. Written a layer at a time: a child started
// by posix_spawn inherits its parent's peak resident memory in ru_maxrss (it shares the
// parent's memory until exec), so this process must never hold the volume.
void write_balls(const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::binary);
  std::string layer(static_cast<std::size_t>(kN) * kN, '\0');
  for (int z = 0; z < kN; ++z) {
    std::size_t n = 0;
    for (int y = 0; y < kN; ++y)
      for (int x = 0; x < kN; ++x) {
        const int dx = x % 128 - 64, dy = y % 128 - 64, dz = z % 128 - 64;
        const int d = (dx * dx + dy * dy + dz * dz) / 48;
        layer[n++] = static_cast<char>(d > 255 ? 255 : d);
      }
    out.write(layer.data(), static_cast<std::streamsize>(layer.size()));
  }
  ASSERT_TRUE(out.good());
}

using CliStreamMemory = CliTest;

TEST_F(CliStreamMemory, PeakResidentMemoryStaysUnderALimitHalfTheVolume) {
  if (kSanitizedBuild) GTEST_SKIP() << "a sanitizer build's resident memory is not the program's";
  write_balls(path("big.raw"));
  const std::vector<std::string> input{"extract", "big.raw", "--dims", "512", "512", "512", "--type", "uint8",
                                       "--iso", "100", "-q"};
  std::vector<std::string> args = input;
  for (const char* a : {"-o", "slabs.ply", "--memory-limit", "64M", "--threads", "1", "--stats", "s.json"}) args.push_back(a);
  const CliResult r = run(args);
  ASSERT_EQ(r.status, 0) << r.err;
  constexpr std::uint64_t kLimit = std::uint64_t{64} << 20;
  const auto stats = nlohmann::json::parse(read_file(path("s.json")));
  EXPECT_LT(stats["peak_rss_bytes"].get<std::uint64_t>(), kLimit);
  EXPECT_LT(children_peak_rss(), kLimit) << "ru_maxrss of the child";
  EXPECT_GT(stats["streaming"]["slabs"].get<int>(), 8);
  EXPECT_EQ(stats["streaming"]["bytes_read"].get<std::uint64_t>(), std::uint64_t{kN} * kN * kN);
  EXPECT_GT(read_ply_header(path("slabs.ply")).faces, 100000u);

  // The automatic choice of slabs when the machine (SADDLE_AVAILABLE_MEMORY) has less memory
  // than the in-memory path needs: the same bytes (tests/extract: those of the in-memory path).
  args = input;
  args.pop_back();  // -q: the note is wanted
  for (const char* a : {"-o", "auto.ply"}) args.push_back(a);
  ::setenv("SADDLE_AVAILABLE_MEMORY", "100000000", 1);
  const CliResult automatic = run(args);
  ::unsetenv("SADDLE_AVAILABLE_MEMORY");
  ASSERT_EQ(automatic.status, 0) << automatic.err;
  EXPECT_NE(automatic.err.find("saddle: note: big.raw needs about 320.0 MiB in memory but 95.4 MiB is available: "
                               "extracting in slabs under a memory limit of 71.5 MiB (choose one with --memory-limit)\n"),
            std::string::npos)
      << automatic.err;
  EXPECT_TRUE(read_file(path("auto.ply")) == read_file(path("slabs.ply")));
}

}  // namespace
}  // namespace saddle::test

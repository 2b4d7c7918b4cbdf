// saddle extract --memory-limit writes the faces once where the limit leaves room: they are held
// in memory until their offset (after the last vertex) is known, and only what the room cannot
// hold goes through a spool. The files are the in-memory path's in every case, and the peak
// resident memory stays under the limit with the held faces counted.
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.hpp"
#include "cli/cli_volumes.hpp"

namespace saddle::test {
namespace {

class CliStreamHold : public CliTest {};

TEST_F(CliStreamHold, UnderARoomyLimitEveryFormatsFacesAreWrittenOnce) {
  write_gyroid(path("vol.raw"), 120, 100, 60);
  const std::vector<std::string> layout{"extract", "vol.raw", "--dims", "120", "100", "60", "--type", "uint8",
                                        "--iso", "128", "-q"};
  struct Case {
    std::string file;
    std::vector<std::string> flags;
  };
  const Case cases[] = {{"n.ply", {"--normals", "--values"}}, {"b.ply", {}}, {"a.ply", {"--ascii"}},
                        {"s.stl", {}},  {"o.obj", {"--normals"}}, {"f.off", {"--flip"}}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const auto args = concat(layout, c.flags);
    ASSERT_EQ(run(concat(args, {"-o", "mem-" + c.file})).status, 0);
    for (const char* threads : {"1", "2"}) {
      const CliResult r =
          run(concat(args, {"-o", "slab-" + c.file, "--memory-limit", "200M", "--threads", threads, "--stats", "s.json"}));
      ASSERT_EQ(r.status, 0) << r.err;
      EXPECT_TRUE(read_file(path("mem-" + c.file)) == read_file(path("slab-" + c.file))) << threads << " threads";
      const auto stats = nlohmann::json::parse(read_file(path("s.json")));
      const auto& s = stats["streaming"];
      EXPECT_EQ(s["spooled_bytes"].get<std::uint64_t>(), 0u) << "nothing written twice";
      const std::uint64_t held = s["held_bytes"].get<std::uint64_t>();
      if (c.file == "s.stl") {
        EXPECT_EQ(held, 0u) << "STL's facets are its first section";
      } else if (c.file == "b.ply") {
        EXPECT_EQ(held, 13 * stats["triangles"].get<std::uint64_t>()) << "every face record";
      } else {
        EXPECT_GT(held, 0u);
      }
      EXPECT_LE(s["held_peak_bytes"].get<std::uint64_t>(), s["hold_bytes"].get<std::uint64_t>());
      EXPECT_LE(s["estimated_peak_bytes"].get<std::uint64_t>(), std::uint64_t{200} << 20);
      if (!kSanitizedBuild) {
        EXPECT_LE(stats["peak_rss_bytes"].get<std::uint64_t>(), std::uint64_t{200} << 20);
      }
    }
  }
  EXPECT_EQ(files().size(), 1u + 2u * std::size(cases) + 1u) << "no spool is left";
}

TEST_F(CliStreamHold, ATightLimitHoldsWhatFitsAndSpoolsOnlyTheRest) {
  // 192^3 samples of period 16: about 30 MB of binary PLY faces, more than 80M leaves to hold.
  write_gyroid_in_layers(path("g.raw"), 192);
  const std::vector<std::string> layout{"extract", "g.raw", "--dims", "192", "192", "192", "--type", "uint8",
                                        "--iso", "128", "-q"};
  // 80M, or the least this build can stream with where that is more: a sanitizer build's
  // resident memory when it plans is larger than the program's (its shadow and allocator).
  const CliResult probe = run(concat(layout, {"-o", "probe.ply", "--memory-limit", "1M"}));
  ASSERT_EQ(probe.status, 4) << probe.err;
  ASSERT_GT(suggested_limit(probe), 0u) << probe.err;
  const std::uint64_t limit = std::max(std::uint64_t{80} << 20, suggested_limit(probe));
  ASSERT_TRUE(limit == std::uint64_t{80} << 20 || kSanitizedBuild) << probe.err;
  const std::string limit_text = std::to_string(limit >> 20) + "M";
  for (const std::string file : {"g.ply"}) {
    SCOPED_TRACE(file);
    ASSERT_EQ(run(concat(layout, {"-o", "mem-" + file})).status, 0);
    for (const char* threads : {"1", "2"}) {
      const CliResult r = run(
          concat(layout, {"-o", "slab-" + file, "--memory-limit", limit_text, "--threads", threads, "--stats", "s.json"}));
      ASSERT_EQ(r.status, 0) << r.err;
      EXPECT_TRUE(read_file(path("mem-" + file)) == read_file(path("slab-" + file))) << threads << " threads";
      const auto stats = nlohmann::json::parse(read_file(path("s.json")));
      const auto& s = stats["streaming"];
      const std::uint64_t held = s["held_bytes"].get<std::uint64_t>(), spooled = s["spooled_bytes"].get<std::uint64_t>();
      if (file == "g.ply") {
        EXPECT_EQ(held + spooled, 13 * stats["triangles"].get<std::uint64_t>());
      }
      EXPECT_LE(s["held_peak_bytes"].get<std::uint64_t>(), s["hold_bytes"].get<std::uint64_t>());
      EXPECT_GT(spooled, 0u) << "the faces do not fit";
      // A sanitizer build holds more of its own, and may leave no room to hold faces.
      if (!kSanitizedBuild) {
        EXPECT_GT(held, 0u) << "some faces fit";
        EXPECT_LE(stats["peak_rss_bytes"].get<std::uint64_t>(), std::uint64_t{80} << 20);
      }
    }
  }
}

TEST_F(CliStreamHold, WhiteNoiseHoldsOnlyWhatItsResidentMemoryLeavesRoomFor) {
  // The kernel's tables of re-embedded cells, about 15 bytes a cell here, are not in the plan:
  // the held faces stop where the resident memory says, and the peak stays under the limit.
  if (kSanitizedBuild) GTEST_SKIP() << "a sanitizer build's resident memory is not the program's";
  constexpr int kN = 128;
  std::string bytes(static_cast<std::size_t>(kN) * kN * kN, '\0');
  std::uint32_t state = 12345;
  for (char& b : bytes) {
    state = state * 1664525u + 1013904223u;  // a linear congruential generator's top byte
    b = static_cast<char>(state >> 24);
  }
  write_file(path("noise.raw"), bytes);
  bytes.clear();
  bytes.shrink_to_fit();
  const std::vector<std::string> layout{"extract", "noise.raw", "--dims", "128", "128", "128", "--type", "uint8",
                                        "--iso", "128", "-q", "--threads", "2"};
  ASSERT_EQ(run(concat(layout, {"-o", "mem.ply"})).status, 0);
  const CliResult r = run(concat(layout, {"-o", "slab.ply", "--memory-limit", "90M", "--stats", "s.json"}));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(read_file(path("mem.ply")) == read_file(path("slab.ply")));
  const auto stats = nlohmann::json::parse(read_file(path("s.json")));
  const auto& s = stats["streaming"];
  EXPECT_GT(s["held_bytes"].get<std::uint64_t>(), 0u);
  EXPECT_GT(s["spooled_bytes"].get<std::uint64_t>(), 0u);
  EXPECT_LE(stats["peak_rss_bytes"].get<std::uint64_t>(), std::uint64_t{90} << 20);
}

}  // namespace
}  // namespace saddle::test

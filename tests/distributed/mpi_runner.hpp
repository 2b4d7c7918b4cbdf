// The runs of the mpirun tests: the serial program, mpirun as a user runs it, and mpirun with
// every rank's exit status reported; the volumes they mesh, and what they check of every rank.
#pragma once

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {

inline const std::string kData = SADDLE_TEST_DATA;
inline const std::string kHead = kData + "/real/headsq/quarter.nhdr";
inline const std::string kBucky = kData + "/real/bucky/Bucky.raw";

class DistributedCli : public CliTest {
 protected:
  CliResult serial(const std::vector<std::string>& args) const { return run(concat({SADDLE_PROGRAM}, args)); }
  // mpirun as a user runs it: it ends the job when a rank exits with an error, and exits with
  // that status.
  CliResult plain_mpi(int ranks, const std::vector<std::string>& args) const {
    return run(concat({MPIEXEC, "--oversubscribe", "-n", std::to_string(ranks), SADDLE_PROGRAM}, args));
  }
  // Every rank through a shell that reports its exit status on stderr as "rank R exit S"; mpirun
  // is told not to end the other ranks when one exits with an error, so that every rank's own
  // status is seen.
  CliResult mpi(int ranks, const std::vector<std::string>& args) const { return mpi_with(ranks, {}, "", args); }
  // The same with more of mpirun's options, and a shell command each rank runs first.
  CliResult mpi_with(int ranks, const std::vector<std::string>& launcher, const std::string& setup,
                     const std::vector<std::string>& args) const {
    return run(concat(concat({MPIEXEC, "--oversubscribe", "--mca", "orte_abort_on_non_zero_status", "0"}, launcher),
                      concat({"-n", std::to_string(ranks), "/bin/sh", "-c",
                              setup + "\"$0\" \"$@\"; s=$?; echo \"rank $OMPI_COMM_WORLD_RANK exit $s\" >&2; exit $s",
                              SADDLE_PROGRAM},
                             args)));
  }
  // A float32 raw volume nx x ny x nz of a gyroid-like field, with `nan_layer` (if >= 0) NaN.
  std::string write_field(const std::string& name, int nx, int ny, int nz, int nan_layer = -1) const {
    std::vector<float> v;
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          v.push_back(k == nan_layer ? std::numeric_limits<float>::quiet_NaN()
                                     : static_cast<float>(std::sin(0.5 * i) * std::cos(0.4 * j) +
                                                          std::sin(0.4 * j) * std::cos(0.3 * k) +
                                                          std::sin(0.3 * k) * std::cos(0.5 * i)));
    std::string bytes(v.size() * sizeof(float), '\0');
    std::memcpy(bytes.data(), v.data(), bytes.size());
    write_file(path(name), bytes);
    return path(name).string();
  }
  // A 320 x 320 x 60 uint8 field ("field.raw"), about 0.9 MiB a layer with the records of its
  // cells: the limit a refusal suggests, a few MiB above the minimum, holds only a few of each of
  // three ranks' 20 layers, so that a memory limit per rank reads a slab in several parts.
  void write_wide_field() const {
    const int n = 320, nz = 60;
    std::string samples(static_cast<std::size_t>(n) * n * nz, '\0');
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
          samples[(static_cast<std::size_t>(z) * n + y) * n + x] = static_cast<char>(static_cast<unsigned char>(
              128.0 + 100.0 * (std::sin(0.21 * x) * std::cos(0.17 * y) + std::sin(0.17 * y) * std::cos(0.23 * z) +
                               std::sin(0.23 * z) * std::cos(0.21 * x)) / 3.0));
    write_file(path("field.raw"), samples);
  }
  static std::vector<std::string> raw_layout(int nx, int ny, int nz) {
    return {"--dims", std::to_string(nx), std::to_string(ny), std::to_string(nz), "--type", "float32"};
  }
};

// Lines of `err` that saddle printed (mpirun's own notes left out).
inline std::vector<std::string> saddle_lines(const std::string& err) {
  std::vector<std::string> out;
  for (const std::string& l : lines(err))
    if (l.rfind("saddle:", 0) == 0) out.push_back(l);
  return out;
}

inline void expect_every_rank_exits(const CliResult& r, int ranks, int status) {
  for (int rank = 0; rank < ranks; ++rank)
    EXPECT_NE(r.err.find("rank " + std::to_string(rank) + " exit " + std::to_string(status)), std::string::npos)
        << "rank " << rank << " did not exit " << status << ":\n" << r.err;
}

// Every rank printed the same one line.
inline void expect_one_message(const CliResult& r, int ranks, const std::string& expected) {
  const std::vector<std::string> got = saddle_lines(r.err);
  EXPECT_EQ(got, std::vector<std::string>(static_cast<std::size_t>(ranks), expected)) << r.err;
}

}  // namespace saddle::test

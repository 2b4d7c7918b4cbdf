// The VTK side of saddle_bench, in its own translation unit: VTK 9.1's headers are not valid
// C++20, so this file is compiled as C++17.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

struct VtkRun {
  std::vector<double> times;  // seconds per repetition; empty for an unknown method
  std::vector<long> faults;   // minor page faults per repetition (getrusage)
  std::uint64_t triangles = 0, vertices = 0;
};

VtkRun run_vtk(const std::string& method, const float* samples, const std::array<std::int64_t, 3>& dims,
               const std::array<double, 3>& spacing, const std::array<double, 3>& origin, double iso, int threads,
               int repeat);

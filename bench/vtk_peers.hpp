// The VTK side of saddle_bench, in its own translation unit: VTK 9.1's headers are not valid
// C++20, so this file is compiled as C++17.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

// One image over borrowed float32 samples, and one VTK filter run at a time on it.
class VtkPeer {
 public:
  // Sets vtkSMPTools to `threads` threads (its TBB backend, as Debian builds VTK).
  VtkPeer(const float* samples, const std::array<std::int64_t, 3>& dims, const std::array<double, 3>& spacing,
          const std::array<double, 3>& origin, int threads);
  ~VtkPeer();
  VtkPeer(const VtkPeer&) = delete;
  VtkPeer& operator=(const VtkPeer&) = delete;

  static bool knows(const std::string& method);
  // A fresh filter (vtk-flying-edges or vtk-marching-cubes) updated once; it and its output
  // stay alive until drop(), so that the caller can time the extraction without their freeing.
  void run(const std::string& method, double iso);
  void drop();
  std::uint64_t triangles() const;
  std::uint64_t vertices() const;

  // vtkSMPTools' backend in use and the threads it says it will use.
  static std::string backend();
  static int estimated_threads();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

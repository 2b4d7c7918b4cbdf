// Progress of write_mesh: bytes handed to the output file over the file's expected size.
// Binary PLY and STL sizes are exact; text formats are estimated from typical number widths,
// and the fraction stays below 1 until the file is in place.
#pragma once

#include <cstdint>
#include <functional>

#include "io/atomic_file.hpp"
#include "saddle/io.hpp"

namespace saddle::io {

std::uint64_t estimated_file_bytes(const Mesh& mesh, MeshFormat format, bool ascii);

class WriteProgress {
 public:
  WriteProgress(const std::function<void(double)>& callback, std::uint64_t expected_bytes);
  void attach(AtomicFile& file);  // reports 0, then after every write
  void done();                    // reports 1

 private:
  void report(double fraction);
  const std::function<void(double)>& callback_;
  double expected_;
  double last_ = 0.0;
};

}  // namespace saddle::io

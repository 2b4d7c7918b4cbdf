#include "io/write_progress.hpp"

#include <algorithm>
#include <cmath>

namespace saddle::io {

std::uint64_t estimated_file_bytes(const Mesh& mesh, MeshFormat format, bool ascii) {
  const std::uint64_t v = mesh.vertex_count(), t = mesh.triangle_count();
  const std::uint64_t n = mesh.has_normals() ? 1 : 0, s = mesh.has_values() ? 1 : 0;
  const std::uint64_t c = mesh.has_components() ? 1 : 0;
  // Shortest float text is about 9 characters plus a separator; an index has as many digits
  // as the vertex count.
  constexpr std::uint64_t kFloat = 10;
  const auto digits = static_cast<std::uint64_t>(v > 0 ? std::floor(std::log10(static_cast<double>(v))) + 1 : 1);
  switch (format) {
    case MeshFormat::ply:
      if (!ascii) return 256 + v * (12 + 12 * n + 4 * s + 4 * c) + t * (13 + 4 * c);
      return 256 + v * kFloat * (3 + 3 * n + s) + (v + t) * c * (digits + 1) + t * (2 + 3 * (digits + 1));
    case MeshFormat::stl: return 84 + 50 * t;
    case MeshFormat::obj:
      return 64 + v * (2 + 3 * kFloat) + n * v * (3 + 3 * kFloat) + t * (2 + 3 * (1 + digits) * (n ? 2 : 1) + 2 * n * 3);
    case MeshFormat::off: return 64 + v * 3 * kFloat + t * (2 + 3 * (digits + 1));
    // Compressed: the size is known only once written; floats shrink little, indices more.
    case MeshFormat::vtp: return 1024 + v * (10 + 10 * n + 3 * s) + t * 8;
    case MeshFormat::glb: return 1024 + v * (12 + 12 * n + 4 * s) + t * 12;
  }
  return 1;
}

WriteProgress::WriteProgress(const std::function<void(double)>& callback, std::uint64_t expected_bytes)
    : callback_(callback), expected_(static_cast<double>(std::max<std::uint64_t>(expected_bytes, 1))) {}

void WriteProgress::report(double fraction) {
  if (!callback_) return;
  last_ = std::clamp(fraction, last_, 1.0);
  callback_(last_);
}

void WriteProgress::attach(AtomicFile& file) {
  if (!callback_) return;
  report(0.0);
  // An estimate may fall short: hold the bar just below 1 until the rename succeeded.
  file.set_observer([this](std::size_t bytes) { report(std::min(static_cast<double>(bytes) / expected_, 0.99)); });
}

void WriteProgress::done() { report(1.0); }

}  // namespace saddle::io

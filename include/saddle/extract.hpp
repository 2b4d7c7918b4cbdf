// saddle — isosurface extraction.
//
// Three methods (docs/algorithms.md):
//   mc      classic marching cubes (Lorensen & Cline 1987): ambiguous faces resolved by the
//           colour in the minority, complement symmetric. Can leave cracks.
//   greedy  Natarajan 1991, Appendix A: every ambiguity resolved toward joining the white
//           corners. Crack-free, not topologically correct.
//   saddle  Natarajan 1991, Propositions 1-3, completed to the full trilinear topology: the
//           asymptotic decider on faces and an exact interior test. The default.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>

#include "saddle/mesh.hpp"
#include "saddle/volume.hpp"

namespace saddle {

enum class Method : std::uint8_t { mc, greedy, saddle };
std::string_view method_name(Method m);
std::optional<Method> parse_method(std::string_view name);

struct ExtractOptions {
  Method method = Method::saddle;
  bool normals = false;   // per-vertex normals from the gradient (in `frame`, unit length)
  bool values = false;    // per-vertex interpolated sample value (always the threshold, or
                          // the clamped position's value)
  bool flip = false;      // reverse orientation: normals toward black (increasing values)
  // Frame of the positions and normals. world: origin + D · (spacing ∘ index), D the volume's
  // direction matrix, in the file's own space (LPS for NRRD/MetaImage, RAS for NIfTI); the
  // winding is reversed when det D < 0, so that in every frame the right-hand-rule normal and
  // the gradient normal point from >= iso toward < iso (toward >= iso with flip).
  // axis_aligned: origin + spacing ∘ index (D ignored). index: sample indices.
  Frame frame = Frame::world;
  int threads = 0;        // 0: all hardware threads
  // Called from the calling thread with a fraction in [0,1]; may be empty.
  std::function<void(double)> progress;
};

struct ExtractStats {
  std::uint64_t crossed_cells = 0;       // cells with corners of both colours
  std::uint64_t ambiguous_cells = 0;     // cells that needed a face or interior decision
  std::uint64_t interior_vertices = 0;   // vertices placed inside cells
  std::uint32_t max_triangles_per_cell = 0;
  std::uint64_t visited_bricks = 0;      // bricks the min-max octree let through
  std::uint64_t total_bricks = 0;
  double seconds = 0.0;
};

// Extracts the isosurface F = iso. Throws Error(usage) for a non-finite iso, Error(bad_input)
// for a volume with NaN/Inf samples (first index in the message), Error(too_large) when the
// mesh would need more than 2^32-1 vertices.
Mesh extract(const Volume& volume, double iso, const ExtractOptions& options = {},
             ExtractStats* stats = nullptr);

// Holds a volume's min-max octree so that several thresholds reuse it.
class Extractor {
 public:
  explicit Extractor(const Volume& volume, int threads = 0);  // builds the octree; scans NaN/Inf
  ~Extractor();
  Extractor(const Extractor&) = delete;
  Extractor& operator=(const Extractor&) = delete;

  Mesh extract(double iso, const ExtractOptions& options = {}, ExtractStats* stats = nullptr) const;

  double octree_build_seconds() const noexcept;
  std::uint64_t octree_bytes() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace saddle

// saddle CLI — the subcommands. Each registers its options on a CLI::App and, once parsing
// succeeded, runs and returns the process exit status. Failures are thrown as saddle::Error
// and turned into one line on stderr by main().
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli_common.hpp"

namespace saddle::cli {

struct ExtractArgs {
  std::string input;  // empty: the built-in demo volume
  LayoutArgs layout;
  std::vector<double> isos;
  std::string output = "isosurface.ply";  // "-": standard output
  std::string format;                     // empty: from the output's extension
  std::string method = "saddle";
  bool normals = false;
  bool values = false;
  bool flip = false;
  std::string frame = "world";
  bool ascii = false;
  bool quiet = false;
  bool verify = false;
  int threads = 0;
  std::string stats_path;  // empty: no statistics file
  int smooth = 0;
  std::string interpolant = "trilinear";
  bool closed = false;
  std::size_t largest = 0;          // 0: keep every component
  std::uint64_t min_triangles = 0;
  double min_volume = 0.0;
  bool components = false;          // write per-vertex and per-face component ids
  std::string memory_limit;         // empty: in memory unless the volume would not fit
  std::string split_vertices;       // empty: one file per surface; N or "max": parts of <= N vertices
};
CLI::App* add_extract_command(CLI::App& app, ExtractArgs& args);
int run_extract(const ExtractArgs& args);

struct InfoArgs {
  std::string input;
  LayoutArgs layout;
  bool json = false;
  int bins = 16;
};
CLI::App* add_info_command(CLI::App& app, InfoArgs& args);
int run_info(const InfoArgs& args);

struct VerifyArgs {
  std::string volume;
  std::string mesh;
  LayoutArgs layout;
  double iso = 0.0;
  std::string json_path;  // empty: no JSON report
  bool index_coords = false;
  std::string frame = "world";
  std::optional<double> tolerance;
  std::string normals = "decreasing";
  bool skip_geometry = false;
  bool skip_self_intersections = false;
  std::optional<double> max_displacement;
  int threads = 0;
  bool closed = false;
  bool subset = false;
  std::string memory_limit;  // empty: no limit
};
CLI::App* add_verify_command(CLI::App& app, VerifyArgs& args);
int run_verify(const VerifyArgs& args);

}  // namespace saddle::cli

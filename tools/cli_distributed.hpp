// saddle extract started by mpirun or srun (builds with -DSADDLE_MPI=ON): every rank meshes
// its z-slab into the same output files (saddle/distributed.hpp, docs/scaling.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <vector>

#include "commands.hpp"
#include "saddle/extract.hpp"
#include "saddle/io.hpp"

namespace saddle::cli {

// After run_extract's checks of the options and output names (the part names too); `options`
// are the extraction options every path of the command shares, `split_vertices` the parsed
// --split-vertices (0: none), `check_input` the check of the outputs against the files the
// volume's reader opened (its data files), run on every rank once the volume is opened.
// Returns the exit status (0) on every rank, or throws the same Error on every rank.
int run_extract_distributed(const ExtractArgs& args, const std::vector<double>& isos,
                            const std::vector<std::filesystem::path>& outputs, const MeshWriteOptions& mesh_options,
                            const ExtractOptions& options, std::uint64_t split_vertices,
                            const std::function<void(const VolumeInfo&)>& check_input);

}  // namespace saddle::cli

// saddle CLI — outputs never destroy data.
//
// Before anything is written, every output of a run is compared with every input it read and
// with every other output, by the file they resolve to (symbolic links followed, then device
// and inode, so hard links and different spellings of one path are caught too). A match is
// refused with Error(usage), exit 1, naming both; nothing is written. "-" is standard output.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace saddle::cli {

// True for "-", which every output option takes as standard output.
inline bool is_stdout(const std::string& path) { return path == "-"; }

struct NamedFile {
  std::string role;  // "-o", "--stats", "the input volume", "the data file", "the mesh", ...
  std::filesystem::path path;
  std::string owner = {};  // for a data file: the header that names it
};

// Refuses two outputs that are the same file (two "-" included). Character devices other
// than standard output (/dev/null, a terminal) may be named more than once: nothing is lost.
void require_distinct_outputs(const std::vector<NamedFile>& outputs);

// Refuses an output that is one of `inputs` (existing files; a missing one is skipped here,
// its reader reports it).
void require_outputs_spare_inputs(const std::vector<NamedFile>& outputs,
                                  const std::vector<NamedFile>& inputs);

// The inputs a volume read brought in: the file given, then its detached data files.
std::vector<NamedFile> volume_inputs(const std::filesystem::path& volume,
                                     const std::vector<std::filesystem::path>& files_read);

}  // namespace saddle::cli

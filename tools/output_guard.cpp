#include "output_guard.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <optional>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle::cli {

namespace fs = std::filesystem;

namespace {

// What a path will write to: an existing file by (device, inode); a file yet to be created by
// its directory's (device, inode) and its name.
struct FileId {
  dev_t device = 0;
  ino_t inode = 0;
  std::string name;  // empty for an existing file
  bool character_device = false;
  bool operator==(const FileId& o) const {
    return device == o.device && inode == o.inode && name == o.name;
  }
};

FileId from_stat(const struct stat& s) {
  return {s.st_dev, s.st_ino, {}, S_ISCHR(s.st_mode)};
}

std::optional<FileId> output_id(const NamedFile& output) {
  struct stat s {};
  if (is_stdout(output.path.string())) {
    if (::fstat(STDOUT_FILENO, &s) != 0) return std::nullopt;
    return from_stat(s);
  }
  if (::stat(output.path.c_str(), &s) == 0) return from_stat(s);
  // Not there yet: it will be created where its last symbolic link (if any) points.
  const fs::path file = resolve_output(output.path).file;
  const fs::path directory = file.has_parent_path() ? file.parent_path() : fs::path(".");
  if (::stat(directory.c_str(), &s) != 0) return std::nullopt;  // reported when writing
  FileId id = from_stat(s);
  id.name = file.filename().string();
  id.character_device = false;
  return id;
}

std::string shown(const NamedFile& f) {
  return is_stdout(f.path.string()) ? std::string("standard output")
                                     : fmt::format("'{}'", f.path.string());
}

}  // namespace

void require_distinct_outputs(const std::vector<NamedFile>& outputs) {
  std::vector<std::optional<FileId>> ids;
  for (const NamedFile& output : outputs) ids.push_back(output_id(output));
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      const bool both_stdout =
          is_stdout(outputs[i].path.string()) && is_stdout(outputs[j].path.string());
      if (both_stdout) {
        throw Error(ErrorCode::usage, "-",
                    fmt::format("{} and {} both write to standard output; nothing was written",
                                outputs[j].role, outputs[i].role),
                    "send at most one output to '-'");
      }
      if (!ids[i] || !ids[j] || !(*ids[i] == *ids[j])) continue;
      // Two names for /dev/null or the terminal lose nothing; two for one file lose one output.
      const bool stdout_involved =
          is_stdout(outputs[i].path.string()) || is_stdout(outputs[j].path.string());
      if (ids[i]->character_device && !stdout_involved) continue;
      throw Error(ErrorCode::usage, outputs[i].path.string(),
                  fmt::format("{} {} and {} are the same file; nothing was written",
                              outputs[j].role, shown(outputs[j]), outputs[i].role),
                  "give each output its own name");
    }
  }
}

void require_outputs_spare_inputs(const std::vector<NamedFile>& outputs,
                                  const std::vector<NamedFile>& inputs) {
  for (const NamedFile& output : outputs) {
    const std::optional<FileId> out = output_id(output);
    if (!out || !out->name.empty()) continue;  // a file still to be created is no input
    for (const NamedFile& input : inputs) {
      struct stat s {};
      if (::stat(input.path.c_str(), &s) != 0) continue;
      if (!(from_stat(s) == *out)) continue;
      throw Error(ErrorCode::usage, output.path.string(),
                  fmt::format("{} is the same file as {} '{}'{}; writing it would destroy the "
                              "input, so nothing was written",
                              output.role, input.role, input.path.string(),
                              input.owner.empty() ? "" : fmt::format(" of '{}'", input.owner)),
                  "write the output to another file");
    }
  }
}

std::vector<NamedFile> volume_inputs(const fs::path& volume,
                                     const std::vector<fs::path>& files_read) {
  std::vector<NamedFile> inputs{{"the input volume", volume}};
  for (const fs::path& file : files_read) {
    if (file == volume) continue;
    inputs.push_back({"the data file", file, volume.string()});
  }
  return inputs;
}

}  // namespace saddle::cli

// saddle — the one exception type the library throws.
//
// Every failure the library reports is a saddle::Error carrying a code (which the command-line
// tool maps to its exit status), the context it happened in (a file path, a byte offset, the
// first bad sample index) and, where one helps, a hint on what to do. Kernels never throw;
// validation happens once, at the boundary (I/O, options, the NaN/Inf scan).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace saddle {

enum class ErrorCode : int {
  usage = 1,       // the request itself is wrong (bad option, NaN threshold, ...)
  bad_input = 2,   // an input file is missing, unreadable, malformed or holds unusable data
  output = 3,      // an output file could not be written
  too_large = 4,   // the input or result exceeds what can be represented or allocated
  internal = 5,    // a broken invariant: a bug in saddle
  cancelled = 6,   // a progress callback asked the work to stop (saddle/progress.hpp); the
                   // command-line tool never asks (an interrupt ends it by signal instead)
};

// Exit status the command-line tool uses for each code (documented in docs/cli.md).
constexpr int exit_status(ErrorCode code) { return static_cast<int>(code); }

class Error : public std::runtime_error {
 public:
  // `context` is usually a path; `problem` says what is wrong; `hint` what to do about it.
  Error(ErrorCode code, std::string context, std::string problem, std::string hint = {});

  ErrorCode code() const noexcept { return code_; }
  const std::string& context() const noexcept { return context_; }
  const std::string& problem() const noexcept { return problem_; }
  const std::string& hint() const noexcept { return hint_; }

 private:
  ErrorCode code_;
  std::string context_;
  std::string problem_;
  std::string hint_;
};

}  // namespace saddle

// saddle CLI — the standard streams and signals, made safe for a program whose output matters.
//
// - stdout carries results (info, verify, `-o -`, `--stats -`, `--json -`): every write is
//   checked, and a failure (full disk, closed descriptor, I/O error) is an Error(output),
//   exit 3, reported on stderr. SIGPIPE keeps its default, so `saddle info X | head` ends
//   quietly, as every Unix filter does.
// - stderr carries messages: writing them never fails the run and never throws (there is
//   nowhere left to report that stderr failed), so a closed or full stderr changes nothing
//   but what the user sees.
// - SIGINT, SIGTERM and SIGHUP remove every unfinished temporary output file and end the
//   process with 128 + the signal number and one line on stderr.
#pragma once

#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace saddle::cli {

// Call first in main(). Puts /dev/null on any of descriptors 0, 1, 2 that is closed, so that no
// file opened later can take their number (an error message would land in a mesh otherwise),
// and remembers that stdout was closed so that writing results to it fails as it should.
void prepare_standard_streams() noexcept;

// Installs the cleanup handler for SIGINT, SIGTERM and SIGHUP (a signal ignored at startup, as
// under nohup, stays ignored).
void install_signal_cleanup() noexcept;

// Throws Error(output) when stdout was closed at startup (results would be lost).
void require_stdout_open();

// Writes all of `text` to stdout. Throws Error(output) naming "standard output".
void print_out(std::string_view text);

// Writes `text` to stderr, ignoring any failure.
void print_err(std::string_view text) noexcept;

// fmt::print(stderr, ...) that never throws: formatting errors and write errors are dropped.
template <class... T>
void eprint(fmt::format_string<T...> format, T&&... args) noexcept {
  try {
    print_err(fmt::format(format, std::forward<T>(args)...));
  } catch (...) {
    // A message that cannot be formatted (out of memory) is lost, not fatal.
  }
}

}  // namespace saddle::cli

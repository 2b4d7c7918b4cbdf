// saddle — the command-line program: extract, info, verify.
//
// main() only parses and dispatches; it is also the one place where failures become a single
// line on stderr and the exit status documented in docs/cli.md.
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "commands.hpp"
#include "console.hpp"
#include "saddle/error.hpp"
#include "saddle/printable.hpp"

namespace {

// The size of the last allocation that failed, so that "out of memory" can say how much was
// wanted: std::bad_alloc carries no size, and by the time it reaches main the request is gone.
std::atomic<std::size_t> g_failed_allocation{0};

}  // namespace

// The program's operator new: the standard one (malloc, the new-handler loop, bad_alloc),
// recording the size that could not be had. Replacing it in the program, not the library,
// leaves library users' allocators alone. Every unaligned form of new and delete is replaced
// together, so that all of them pair malloc with free: the runtime's nothrow new (used by
// std::stable_sort's buffer, for one) or its delete would otherwise meet memory from the other
// allocator, which AddressSanitizer reports as an alloc-dealloc mismatch. The aligned forms are
// left to the runtime, whole.
void* operator new(std::size_t size) {
  if (size == 0) size = 1;
  for (;;) {
    if (void* p = std::malloc(size)) return p;
    const std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) {
      g_failed_allocation.store(size, std::memory_order_relaxed);
      throw std::bad_alloc();
    }
    handler();
  }
}
void* operator new[](std::size_t size) { return ::operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return ::operator new(size);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return ::operator new(size, tag); }

// GCC cannot see that the operator new above is malloc and warns on every inlined delete.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

// Messages must stay on one line so that scripts can grep them, and show no raw control
// characters from file names or arguments (saddle::Error escapes its parts already).
std::string one_line(std::string_view text) { return saddle::printable(text, 2048); }

std::string failed_size_text() {
  const std::size_t size = g_failed_allocation.load(std::memory_order_relaxed);
  return size == 0 ? std::string() : fmt::format("; an allocation of {} bytes failed", size);
}

void print_error(const saddle::Error& e) {
  std::string line = "saddle: error: ";
  if (!e.context().empty()) line += e.context() + ": ";
  line += e.problem();
  if (e.code() == saddle::ErrorCode::too_large && e.problem().find("out of memory") != std::string::npos) {
    line += failed_size_text();
  }
  if (!e.hint().empty()) line += " (hint: " + e.hint() + ")";
  saddle::cli::eprint("{}\n", one_line(line));
}

// CLI11 prints --help and --version to std::cout; a failure there must not pass for success.
int finish_cli11_exit(int status) {
  std::cout.flush();
  if (std::cout) return status;
  saddle::cli::eprint("saddle: error: standard output: writing failed\n");
  return saddle::exit_status(saddle::ErrorCode::output);
}

// The library names what it knows ("volume", "verify", "extract"); the user knows the files.
// Replaces such a context with the file the command was given.
saddle::Error name_the_file(const saddle::Error& e, const saddle::cli::ExtractArgs& extract_args,
                            const saddle::cli::VerifyArgs& verify_args, bool extracting, bool verifying) {
  const std::string& c = e.context();
  std::string file;
  if (extracting && (c == "volume" || c == "extract" || c == "verify" || c == "mesh")) {
    file = extract_args.input;  // empty for the demo volume: the library's word stays
  } else if (verifying && c == "volume") {
    file = verify_args.volume;
  } else if (verifying && (c == "mesh" || c == "verify")) {
    file = verify_args.mesh;
  }
  if (file.empty()) return e;
  return saddle::Error(e.code(), file, e.problem(), e.hint());
}

// CLI11's words for a command it does not know are "A subcommand is required"; a user who
// typed `saddle extarct` needs to hear that the word is not a command, and which ones exist.
std::string parse_error_text(const CLI::ParseError& e, const CLI::App& app, int argc, char** argv) {
  if (app.get_subcommands().empty() && argc > 1 && argv[1][0] != '-') {
    return fmt::format("unknown command '{}'", saddle::printable(argv[1], 60));
  }
  return e.what();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace saddle::cli;
  prepare_standard_streams();
  install_signal_cleanup();

  CLI::App app{"saddle " SADDLE_VERSION_STRING
               " - topologically correct isosurfaces from 3D volumes",
               "saddle"};
  app.set_version_flag("--version", "saddle " SADDLE_VERSION_STRING);
  app.require_subcommand(1);
  app.footer(exit_code_footer());

  ExtractArgs extract_args;
  InfoArgs info_args;
  VerifyArgs verify_args;
  CLI::App* extract = add_extract_command(app, extract_args);
  CLI::App* info = add_info_command(app, info_args);
  CLI::App* verify = add_verify_command(app, verify_args);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return finish_cli11_exit(app.exit(e));
  } catch (const CLI::CallForAllHelp& e) {
    return finish_cli11_exit(app.exit(e));
  } catch (const CLI::CallForVersion& e) {
    return finish_cli11_exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    std::string help = "saddle --help";
    for (const CLI::App* command : app.get_subcommands()) {
      help = "saddle " + command->get_name() + " --help";
    }
    const bool no_command = app.get_subcommands().empty();
    const std::string text = parse_error_text(e, app, argc, argv);
    eprint("saddle: error: {} (hint: {}see '{}')\n", one_line(text),
           no_command && text.starts_with("unknown command") ? "the commands are extract, info and verify; "
                                                            : "",
           help);
    return saddle::exit_status(saddle::ErrorCode::usage);
  }

  try {
    if (extract->parsed()) return run_extract(extract_args);
    if (info->parsed()) return run_info(info_args);
    if (verify->parsed()) return run_verify(verify_args);
    return saddle::exit_status(saddle::ErrorCode::usage);
  } catch (const saddle::Error& e) {
    print_error(name_the_file(e, extract_args, verify_args, extract->parsed(), verify->parsed()));
    return saddle::exit_status(e.code());
  } catch (const std::bad_alloc&) {
    // Not converted by the library (it converts its own phases): name the command's input.
    const std::string& input = extract->parsed() ? extract_args.input
                               : info->parsed()  ? info_args.input
                                                 : verify_args.mesh;
    eprint(
        "saddle: error: {}out of memory{} (hint: use a machine with more memory, or "
        "crop or downsample the volume)\n",
        input.empty() ? std::string() : one_line(saddle::printable(input, 512)) + ": ", failed_size_text());
    return saddle::exit_status(saddle::ErrorCode::too_large);
  } catch (const std::exception& e) {
    eprint(
        "saddle: error: internal error: {} (hint: this is a bug in saddle; please "
        "report it with the command line)\n",
        one_line(e.what()));
    return saddle::exit_status(saddle::ErrorCode::internal);
  }
}

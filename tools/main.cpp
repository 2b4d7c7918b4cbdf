// saddle — the command-line program: extract, info, verify.
//
// main() only parses and dispatches; it is also the one place where failures become a single
// line on stderr and the exit status documented in docs/cli.md.
#include <exception>
#include <iostream>
#include <new>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "commands.hpp"
#include "console.hpp"
#include "saddle/error.hpp"

namespace {

// Messages must stay on one line so that scripts can grep them.
std::string one_line(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return text;
}

void print_error(const saddle::Error& e) {
  std::string line = "saddle: error: ";
  if (!e.context().empty()) line += e.context() + ": ";
  line += e.problem();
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
    eprint("saddle: error: {} (hint: see '{}')\n", one_line(e.what()), help);
    return saddle::exit_status(saddle::ErrorCode::usage);
  }

  try {
    if (extract->parsed()) return run_extract(extract_args);
    if (info->parsed()) return run_info(info_args);
    if (verify->parsed()) return run_verify(verify_args);
    return saddle::exit_status(saddle::ErrorCode::usage);
  } catch (const saddle::Error& e) {
    print_error(e);
    return saddle::exit_status(e.code());
  } catch (const std::bad_alloc&) {
    eprint(
        "saddle: error: out of memory (hint: use a machine with more memory, or "
        "crop or downsample the volume)\n");
    return saddle::exit_status(saddle::ErrorCode::too_large);
  } catch (const std::exception& e) {
    eprint(
        "saddle: error: internal error: {} (hint: this is a bug in saddle; please "
        "report it with the command line)\n",
        one_line(e.what()));
    return saddle::exit_status(saddle::ErrorCode::internal);
  }
}

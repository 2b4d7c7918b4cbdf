// The program's surface: version, help, and how it reports a wrong command line.
#include <string>

#include <gtest/gtest.h>

#include "cli/cli_runner.hpp"

namespace saddle::test {
namespace {

using CliBasics = CliTest;

TEST_F(CliBasics, VersionPrintsTheLibraryVersion) {
  const CliResult r = run({"--version"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "saddle " SADDLE_VERSION_STRING "\n");
}

TEST_F(CliBasics, HelpListsSubcommandsAndExitCodes) {
  const CliResult r = run({"--help"});
  EXPECT_EQ(r.status, 0) << r.err;
  for (const char* word : {"extract", "info", "verify", "Exit status", "bad input"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from\n" << r.out;
  }
}

TEST_F(CliBasics, EverySubcommandHasHelpWithItsOptions) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> expected{
      {"extract", {"--iso", "--method", "--dims", "--stats", "--verify", "{iso}", "Exit status"}},
      {"info", {"--json", "--dims", "--type", "Exit status"}},
      {"verify", {"--iso", "--json", "--index-coords", "--tolerance", "Exit status"}},
  };
  for (const auto& [command, words] : expected) {
    const CliResult r = run({command, "--help"});
    EXPECT_EQ(r.status, 0) << command << ": " << r.err;
    for (const std::string& word : words) {
      EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from " << command;
    }
  }
}

TEST_F(CliBasics, NoSubcommandIsAUsageErrorOnOneLine) {
  const CliResult r = run({});
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
  EXPECT_EQ(r.err.rfind("saddle: error: ", 0), 0u) << r.err;
}

TEST_F(CliBasics, UnknownSubcommandOrOptionIsAUsageError) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"frobnicate"}, {"extract", "--no-such-flag"}}) {
    const CliResult r = run(args);
    EXPECT_EQ(r.status, 1) << args.back();
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
    EXPECT_NE(r.err.find("saddle: error: "), std::string::npos) << r.err;
  }
}

TEST_F(CliBasics, MalformedLayoutFlagsAreUsageErrors) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"info", "x.raw", "--dims", "32", "32"},
        {"info", "x.raw", "--dims", "32", "32", "1"},
        {"info", "x.raw", "--type", "complex128"},
        {"info", "x.raw", "--endian", "middle"},
        {"info", "x.raw", "--header-skip", "-1"},
        {"info", "x.raw", "--spacing", "1", "0", "1"}}) {
    const CliResult r = run(args);
    EXPECT_EQ(r.status, 1) << args[2] << ": " << r.err;
    EXPECT_EQ(lines(r.err).size(), 1u) << r.err;
  }
}

}  // namespace
}  // namespace saddle::test

// The command line as both binaries parse it, with the exit codes of common/exit_code.h instead of
// CLI11's own (105, 106, 109, ... for the kinds of parse error).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>

#include "common/exit_code.h"

namespace rimodo::service {

// Parses argv into `app`. nullopt: go on and run the subcommand. Otherwise the process exit code to
// return now, the message printed: 0 after --help or --version, the usage code after any parse
// error (an unknown flag, a missing or invalid argument, a file that does not exist, ...).
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int cli11_code = app.exit(e);  // prints help/version to stdout, an error to stderr
    return cli11_code == static_cast<int>(CLI::ExitCodes::Success) ? kExitSuccess : ExitCode(ErrorKind::kUsage);
  }
  return std::nullopt;
}

}  // namespace rimodo::service

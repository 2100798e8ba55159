// DBC diagnostics subcommands, candump-based: rimodo decode, rimodo dbc check, rimodo encode.
// Each returns the process exit code of its error's kind (common/exit_code.h; 0 on success); output goes
// to `out`, problems to `err`.
#pragma once

#include <filesystem>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "common/exit_code.h"

namespace rimodo::service {

struct DecodeCommandOptions {
  std::vector<std::filesystem::path> dbcs;  // looked up in order: the first that knows an id decodes it
  bool json = false;
  bool strict = false;      // also fail on frames of unknown ids or with problems (E2E failures are problems)
  bool choices = true;      // a value with a VAL_ choice prints as its name (false: the number)
  std::string input = "-";  // a candump log in any of its formats (plain, gzip or zstd), or "-" for stdin (plain)
};
// rimodo decode --dbc FILE [--dbc FILE2 ...] [--json] [--strict] [LOG|-]: every frame decoded, one
// a line, with the E2E state (CRC and COUNTER, the DBC's E2EDataID) of each protected message's frame. Bad lines are reported on `err` with their line number, counted, and skipped; blank
// lines, `#` comments and candump's DROPCOUNT lines are skipped. Exits with the input data's code
// (4) after the whole input if a line was bad (or, --strict, a frame unknown or with problems).
int RunDecode(const DecodeCommandOptions& options, std::istream& stdin_stream, std::ostream& out, std::ostream& err);

// rimodo dbc check [--strict] FILE...: the warnings and a one-line summary per file. Fails with the
// input data's code (4) if a file cannot be loaded, or in strict mode if there are warnings.
int RunDbcCheck(const std::vector<std::filesystem::path>& files, bool strict, std::ostream& out, std::ostream& err);

struct EncodeCommandOptions {
  std::vector<std::filesystem::path> dbcs;
  std::string message;
  std::vector<std::string> assignments;  // SIG=VALUE; VALUE a number or one of the signal's choice names
  bool clamp = false;                    // clamp out-of-range values instead of failing
  unsigned counter = 0;                  // COUNTER of E2E-protected messages (CRC is computed)
};
// rimodo encode --dbc FILE MSG SIG=VALUE ...: the frame in cansend's notation (123#0102...).
int RunEncode(const EncodeCommandOptions& options, std::ostream& out, std::ostream& err);

}  // namespace rimodo::service

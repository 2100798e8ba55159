// The process exit code of each error kind: one table for every subcommand of rimodo and rimodod
// (README "Exit codes"). A command makes its errors with their kind (common/expected.h) and maps
// the kind to the code here, in one place: `return ExitCode(status);`.
//
// The codes follow the common Unix habit rather than sysexits.h (64..78, which few tools use):
// 1 the generic failure, 2 a bad command line (as grep, bash and getopt/argparse tools exit),
// 128 + SIGINT for a run that was stopped. 3 and 4 tell the two user mistakes worth scripting on
// apart: the config (fix the file once) and the input data (this log, this truth.csv).
#pragma once

#include <array>
#include <string_view>

#include "common/expected.h"

namespace rimodo {

inline constexpr int kExitSuccess = 0;

struct ExitCodeRow {
  ErrorKind kind;
  int code;
  std::string_view name;  // as the README's table names the kind
};

// The table. A daemon stopping on SIGTERM is its normal end (kExitSuccess), not kInterrupted: that
// kind is for a tool stopped before it finished its work.
inline constexpr std::array<ExitCodeRow, 5> kExitCodes{{
    {ErrorKind::kRuntime, 1, "runtime"},
    {ErrorKind::kUsage, 2, "usage"},
    {ErrorKind::kConfig, 3, "config"},
    {ErrorKind::kInput, 4, "input data"},
    {ErrorKind::kInterrupted, 130, "interrupted"},
}};

constexpr int ExitCode(ErrorKind kind) {
  for (const ExitCodeRow& row : kExitCodes) {
    if (row.kind == kind) return row.code;
  }
  return 1;  // not reached: every kind has a row (exit_code_test)
}

// kExitSuccess for ok, else the code of the error's kind.
inline int ExitCode(const Status& status) { return status.ok() ? kExitSuccess : ExitCode(status.kind()); }
template <typename T>
int ExitCode(const Expected<T>& result) {
  return result.has_value() ? kExitSuccess : ExitCode(result.kind());
}

constexpr std::string_view ErrorKindName(ErrorKind kind) {
  for (const ExitCodeRow& row : kExitCodes) {
    if (row.kind == kind) return row.name;
  }
  return "runtime";
}

}  // namespace rimodo

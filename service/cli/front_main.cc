// rimodo, the front end: runs the DBC and candump commands (decode, dbc check, encode) itself and
// hands every other command line (the daemons, replay, sim, eval, plot, monitor, --help, --version,
// errors) to rimodo-full, the binary with every subcommand, next to this one (git-style, by execv
// of this executable's directory's rimodo-full, with the same argv).
//
// Why: rimodo-full links the estimator's Ceres stack, systemd and the rest, 41 shared libraries
// whose loading alone cost ~18 ms of CPU and ~33 ms wall on every start; this binary links only
// dbc/, can/ and their few libraries (tests/dbc_front_link.cmake holds it to that), so a whole
// `rimodo dbc check` costs about its parse. execv replaces this process: the exit code, the
// standard streams, the signals, the pid and the terminal are rimodo-full's, unchanged.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include "common/exit_code.h"
#include "service/cli/dbc_cli.h"
#include "service/cli/parse_command_line.h"

namespace {

// This executable's directory + "/rimodo-full" (from /proc/self/exe, so symlinks and PATH do not
// matter); empty if /proc/self/exe cannot be read.
std::string FullBinary() {
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return {};
  std::string path(self, static_cast<size_t>(n));
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return {};
  return path.substr(0, slash + 1) + "rimodo-full";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && rimodo::service::DbcCli::Handles(argv[1])) {
    // The same App as rimodo-full's, with only these subcommands: the same options, help and codes.
    CLI::App app{"rimodo: wheel-rim IMU odometry. Bias-free, filtered wheel speeds merged with the car's speedometer,\n"
                 "dead-reckoned pose, published on CAN."};
    app.set_version_flag("--version", std::string("rimodo ") + RIMODO_VERSION);
    app.require_subcommand(1);
    rimodo::service::DbcCli dbc_tools(app);
    if (auto rc = rimodo::service::ParseCommandLine(app, argc, argv)) return *rc;
    return dbc_tools.Dispatch().value_or(rimodo::ExitCode(rimodo::ErrorKind::kUsage));
  }
  const std::string full = FullBinary();
  if (!full.empty()) execv(full.c_str(), argv);  // returns only on failure
  std::fprintf(stderr, "rimodo: cannot run %s, which has every command but decode, dbc and encode: %s\n",
               full.empty() ? "rimodo-full (/proc/self/exe unreadable)" : full.c_str(), std::strerror(errno));
  return rimodo::ExitCode(rimodo::ErrorKind::kRuntime);
}

// The daemons' subcommands (rimodo run, rimodo control). Each returns the process exit code and logs its own errors.
#pragma once

#include <filesystem>

namespace rimodo::service {

// rimodo run --config FILE: the daemon on SocketCAN until SIGINT/SIGTERM.
int RunDaemon(const std::filesystem::path& config_path);
// `rimodo control --config FILE`: the controllers' daemon (control_daemon.cc).
int RunControlDaemon(const std::filesystem::path& config_path);

}  // namespace rimodo::service

// The daemons' subcommands (run, control) as both binaries declare them: rimodo, which has every
// subcommand, and rimodod, which has only these (the binary deploy/ starts).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "service/daemon/daemon_commands.h"

namespace rimodo::service {

class DaemonCli {
 public:
  explicit DaemonCli(CLI::App& app) {
    run_ = app.add_subcommand("run", "Run the daemon on the CAN interfaces named in the config");
    run_->add_option("--config,-c", config_, "Config file (TOML)")->required()->check(CLI::ExistingFile);
    control_ = app.add_subcommand(
        "control", "Run the cruise and trajectory controllers as their own daemon on CAN (the config's [control])");
    control_->add_option("--config,-c", config_, "Config file (TOML)")->required()->check(CLI::ExistingFile);
  }
  // After parsing: the exit code of the daemon subcommand given, or nullopt if it was another one.
  std::optional<int> Dispatch() const {
    if (*run_) return RunDaemon(config_);
    if (*control_) return RunControlDaemon(config_);
    return std::nullopt;
  }

 private:
  CLI::App* run_ = nullptr;
  CLI::App* control_ = nullptr;
  std::string config_;
};

}  // namespace rimodo::service

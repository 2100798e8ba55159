// rimodod: the daemons only (rimodo run, rimodo control), without the simulator and the offline
// tools: the binary a car runs (deploy/rimodo.service). `rimodod run -c FILE` is `rimodo run -c FILE`.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/exit_code.h"
#include "service/daemon/logging.h"
#include "service/cli/daemon_cli.h"
#include "service/cli/parse_command_line.h"

int main(int argc, char** argv) {
  rimodo::service::InstallLogger();  // the journal, with priorities, under systemd; else stderr
  CLI::App app{"rimodod: the rimodo daemons (run: the estimator on CAN; control: the controllers on CAN)."};
  app.set_version_flag("--version", std::string("rimodod ") + RIMODO_VERSION);
  app.require_subcommand(1);
  rimodo::service::DaemonCli daemons(app);
  if (auto rc = rimodo::service::ParseCommandLine(app, argc, argv)) return *rc;
  return daemons.Dispatch().value_or(rimodo::ExitCode(rimodo::ErrorKind::kUsage));
}

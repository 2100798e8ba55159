#include <spdlog/spdlog.h>

#include <sstream>
#include <system_error>

#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/tools/tool_commands.h"
#include "sim/fault_injector.h"

namespace rimodo::service {

namespace {

// True if the two paths name one file (the output would overwrite the log being read).
bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::exists(b, ec) && std::filesystem::equivalent(a, b, ec)) return true;
  return std::filesystem::weakly_canonical(a, ec) == std::filesystem::weakly_canonical(b, ec);
}

}  // namespace

Expected<std::vector<sim::FaultSpec>> ParseFaultSpecs(const std::vector<std::string>& texts) {
  std::vector<sim::FaultSpec> out;
  for (const std::string& t : texts) {
    auto spec = sim::ParseFaultSpec(t);
    if (!spec) return MakeError(spec.kind(), spec.error());
    out.push_back(*spec);
  }
  return out;
}

int RunInject(const InjectOptions& options) {
  auto faults = ParseFaultSpecs(options.faults);
  if (!faults) {
    spdlog::error("{}", faults.error());
    return ExitCode(faults.kind());
  }
  if (faults->empty()) {
    spdlog::error("inject: at least one --fault KIND[:TARGET]@START[:DURATION][=MAGNITUDE] is needed");
    return ExitCode(ErrorKind::kUsage);
  }
  if (SameFile(options.input, options.output)) {
    spdlog::error("inject: -o {} is the input log: write the faulty log to another file", options.output.string());
    return ExitCode(ErrorKind::kUsage);
  }
  ServiceConfig config;  // no --config: the built-in DBCs
  if (!options.config.empty()) {
    auto loaded = LoadConfig(options.config);
    if (!loaded) {
      spdlog::error("{}", loaded.error());
      return ExitCode(loaded.kind());
    }
    config = *loaded;
  }
  auto dbs = LoadDatabases(config);
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs.kind());
  }
  auto result = sim::InjectFaultsIntoLog(options.input, options.output, (*dbs)->catalog, *faults, options.seed);
  if (!result) {
    spdlog::error("{}", result.error());
    return ExitCode(result.kind());
  }
  std::istringstream lines(result->Summary());
  for (std::string line; std::getline(lines, line);) spdlog::info("inject: {}", line);
  return kExitSuccess;
}

}  // namespace rimodo::service

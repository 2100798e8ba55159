#include "service/node/databases.h"

#include <spdlog/spdlog.h>

#include "service/node/builtin_dbc.h"

namespace rimodo::service {

// Every error here is ErrorKind::kConfig: the DBCs the config names (or the built-in ones) do not
// load or lack what the config and the pipeline need.
namespace {

Expected<dbc::Database> Load(const std::string& path, std::string_view builtin, const char* builtin_name) {
  auto db = path.empty() ? dbc::Database::LoadString(builtin, builtin_name) : dbc::Database::LoadFile(path);
  if (!db) return MakeError(ErrorKind::kConfig, db.error());
  for (const auto& w : db->warnings()) spdlog::warn("{}", w.ToString());
  return db;
}

}  // namespace

messages::CatalogOptions CatalogOptionsFor(const ServiceConfig& config) {
  messages::CatalogOptions co;
  co.speedometer_message = config.speedometer_message;
  co.speedometer_signal = config.speedometer_signal;
  co.yaw_rate_message = config.yaw_rate_message;
  co.yaw_rate_signal = config.yaw_rate_signal;
  co.rimodo_dbc_name = config.rimodo_dbc.empty() ? "builtin rimodo.dbc" : config.rimodo_dbc;
  co.vehicle_dbc_name = config.vehicle_dbc.empty() ? "builtin e2o_dbw.dbc" : config.vehicle_dbc;
  return co;
}

Expected<std::unique_ptr<Databases>> LoadDatabases(const ServiceConfig& config, const LoadOptions& options) {
  auto out = std::make_unique<Databases>();
  auto rimodo = Load(config.rimodo_dbc, BuiltinRimodoDbc(), "builtin:rimodo.dbc");
  if (!rimodo) return MakeError(rimodo.kind(), rimodo.error());
  auto vehicle = Load(config.vehicle_dbc, BuiltinVehicleDbc(), "builtin:e2o_dbw.dbc");
  if (!vehicle) return MakeError(vehicle.kind(), vehicle.error());
  out->rimodo = std::move(rimodo).value();
  out->vehicle = std::move(vehicle).value();
  messages::CatalogOptions co = CatalogOptionsFor(config);
  co.require_dbw = options.require_dbw;
  auto catalog = messages::Catalog::Bind(out->rimodo, out->vehicle, co);
  if (!catalog) return MakeError(ErrorKind::kConfig, catalog.error());
  out->catalog = std::move(catalog).value();
  return out;
}

}  // namespace rimodo::service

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

Status Require(const dbc::Database& db, const std::string& db_name, const std::string& message,
               std::initializer_list<const char*> signals) {
  const dbc::Message* m = db.FindMessage(message);
  if (m == nullptr) return MakeError(ErrorKind::kConfig, db_name + ": has no message " + message);
  for (const char* s : signals) {
    if (m->FindSignal(s) == nullptr) {
      return MakeError(ErrorKind::kConfig, db_name + ": message " + message + " has no signal " + s);
    }
  }
  return Status::Ok();
}

}  // namespace

Expected<std::unique_ptr<Databases>> LoadDatabases(const ServiceConfig& config) {
  auto out = std::make_unique<Databases>();
  auto rimodo = Load(config.rimodo_dbc, BuiltinRimodoDbc(), "builtin:rimodo.dbc");
  if (!rimodo) return MakeError(rimodo.kind(), rimodo.error());
  auto vehicle = Load(config.vehicle_dbc, BuiltinVehicleDbc(), "builtin:e2o_dbw.dbc");
  if (!vehicle) return MakeError(vehicle.kind(), vehicle.error());
  out->rimodo = std::move(rimodo).value();
  out->vehicle = std::move(vehicle).value();
  const std::string rname = config.rimodo_dbc.empty() ? "builtin rimodo.dbc" : config.rimodo_dbc;
  const std::string vname = config.vehicle_dbc.empty() ? "builtin e2o_dbw.dbc" : config.vehicle_dbc;
  for (const char* gyro : {"WHEEL_GYRO_L", "WHEEL_GYRO_R"}) {
    if (Status s = Require(out->rimodo, rname, gyro, {"GYRO_X", "GYRO_Y", "GYRO_Z"}); !s.ok()) {
      return MakeError(s.kind(), s.message());
    }
  }
  struct Need {
    const char* message;
    std::initializer_list<const char*> signals;
  };
  for (const Need& n : {Need{"GNSS_FIX", {"LAT_DEG", "LON_DEG"}}, Need{"GNSS_STATUS", {"FIX_TYPE", "H_ACC_M"}},
                        Need{"INS_HEADING", {"YAW_DEG"}},
                        Need{"RIMODO_SPEED", {"SPEED_MPS", "ACCEL_MPS2", "SPEED_STD_MPS", "SOURCE", "VALID"}},
                        Need{"RIMODO_POSE", {"X_M", "Y_M", "YAW_RAD"}},
                        Need{"RIMODO_POSE_STD", {"X_STD_M", "Y_STD_M", "YAW_STD_RAD"}},
                        Need{"RIMODO_WHEELS", {"LEFT_MPS", "RIGHT_MPS", "YAW_RATE_RADPS"}},
                        Need{"RIMODO_STATUS", {"PAGE", "STATE"}}}) {
    if (Status s = Require(out->rimodo, rname, n.message, n.signals); !s.ok()) return MakeError(s.kind(), s.message());
  }
  const dbc::Message* speedo = out->vehicle.FindMessage(config.speedometer_message);
  if (speedo == nullptr) {
    return MakeError(ErrorKind::kConfig,
                     "vehicle.speedometer_message: " + vname + " has no message " + config.speedometer_message);
  }
  if (speedo->FindSignal(config.speedometer_signal) == nullptr) {
    return MakeError(ErrorKind::kConfig, "vehicle.speedometer_signal: message " + config.speedometer_message + " in " +
                                             vname + " has no signal " + config.speedometer_signal);
  }
  return out;
}

}  // namespace rimodo::service

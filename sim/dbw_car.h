// The simulated drive-by-wire car on the bus: the plant (vehicle_plant.h) with its sensors
// (sensor_suite.h), its DBW ECU (DBW_STATE at 50 Hz: engaged while commands enable it, the
// driver's pedals and steering), and a driver who sets the cruise (CRUISE_SETPOINT at 10 Hz: ENGAGE
// from engage_at_s, the set speed). It obeys DBW_LONG_CMD / DBW_STEER_CMD frames. The closed loop
// on simulated time and `rimodo sim --live` on a real bus both drive it.
#pragma once

#include <optional>
#include <vector>

#include "can/frame.h"
#include "can/message_codec.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "sim/scenario.h"
#include "sim/sensor_suite.h"
#include "sim/vehicle_plant.h"

namespace rimodo::sim {

class DbwCar {
 public:
  struct Options {
    uint64_t seed = 1;
    double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;  // start pose, ENU about the scenario's origin
    double set_speed_mps = 2.0;
    double engage_at_s = 5.0;          // the driver holds ENGAGE from here (after the bias's standstill)
    double brake_at_s = -1.0;          // the driver presses the brake for a second (negative: never)
    double nan_setpoint_at_s = -1.0;   // the set point carries a NaN from here (negative: never)
    VehiclePlant::Options plant;
  };
  // `car` gives the wheels' radius, the track and where on Earth (sensor_suite.h).
  DbwCar(const Scenario& car, const Options& options, const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc);

  // A frame from the bus: the DBW commands act on the plant (from t_s, through its actuator delay).
  void OnFrame(const can::Frame& frame, double t_s);
  // Advances to t_s; every frame the car puts on the bus meanwhile goes to `sink`, in time order.
  Status AdvanceTo(double t_s, const SensorSuite::Sink& sink);
  const VehiclePlant& plant() const { return plant_; }
  bool commanded() const { return long_enable_; }  // the last DBW_LONG_CMD enabled it

 private:
  Options options_;
  VehiclePlant plant_;
  SensorSuite sensors_;
  messages::Catalog catalog_;  // the DBW messages are required
  Status catalog_status_;
  can::MessageCodec tx_, rx_;
  std::optional<dbc::E2eLayout> setpoint_e2e_;
  double t_s_ = 0.0;
  uint32_t ecu_k_ = 0, hmi_k_ = 0;
  bool long_enable_ = false, steer_enable_ = false;
  control::Pedals pedals_;
  double steer_rad_ = 0.0;
  std::vector<std::pair<double, can::Frame>> batch_;
};

}  // namespace rimodo::sim

// The simulated sensors' frames, encoded once for the simulator (sensor_suite.h) and the WID
// importer (wid_import.h): the typed messages (can/messages) through one codec per bus, so both
// write the same bytes for the same readings.
#pragma once

#include <functional>
#include <type_traits>
#include <optional>
#include <string>
#include <utility>

#include "can/message_codec.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "sim/sensor_models.h"

namespace rimodo::sim {

class SensorFrames {
 public:
  // Each frame as it is made, at its time into the drive.
  using Sink = std::function<Status(double t_s, const Expected<can::Frame>& frame)>;

  // Binds the message schema to the databases (which must outlive it); status() says whether that
  // worked, and every frame asked for carries the error if it did not.
  SensorFrames(const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc, const std::string& speedometer_message,
               const std::string& speedometer_signal);
  const Status& status() const { return status_; }

  // A wheel gyro sample, clamped to the signals' ranges (a saturated gyro reads full scale).
  Expected<can::Frame> Gyro(const messages::WheelGyro& m) { return Encode(m, true); }
  Expected<can::Frame> Accel(const messages::WheelAccel& m) { return Encode(m, true); }
  Expected<can::Frame> Speedometer(double kph) { return Encode(messages::Speedometer{kph}, false); }
  Expected<can::Frame> Heading(const messages::InsHeading& m) { return Encode(m, false); }
  // The car's yaw-rate sensor (the vehicle DBC's YAW_RATE), in the signal's unit (deg/s), clamped
  // to its range; an error if the vehicle DBC has no such message.
  Expected<can::Frame> YawRate(double value) { return Encode(messages::YawRate{value}, true); }
  // One receiver epoch as a receiver sends it: GNSS_FIX at t_s, GNSS_STATUS 0.5 ms after (the
  // error's fix type and reported accuracy, the model's satellites), and, if given, GNSS_VEL
  // (speed, course clockwise from north) 1 ms after.
  Status GnssEpoch(double t_s, double lat_deg, double lon_deg, const GnssModel& model, const GnssError& error,
                   const std::optional<std::pair<double, double>>& speed_course, const Sink& sink);

 private:
  template <typename T>
  Expected<can::Frame> Encode(const T& m, bool clamp) {
    if (!status_.ok()) return MakeError(status_.message());
    constexpr bool vehicle = std::is_same_v<T, messages::Speedometer> || std::is_same_v<T, messages::YawRate>;
    can::MessageCodec& codec = vehicle ? vehicle_codec_ : codec_;
    return catalog_.Encode(m, codec, {clamp ? dbc::RangePolicy::kClamp : dbc::RangePolicy::kError});
  }
  messages::Catalog catalog_;
  can::MessageCodec codec_, vehicle_codec_;
  Status status_;
};

}  // namespace rimodo::sim

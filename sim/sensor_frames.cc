#include "sim/sensor_frames.h"

namespace rimodo::sim {

SensorFrames::SensorFrames(const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                           const std::string& speedometer_message, const std::string& speedometer_signal)
    : codec_(rimodo_dbc), vehicle_codec_(vehicle_dbc) {
  messages::CatalogOptions o;
  o.speedometer_message = speedometer_message;
  o.speedometer_signal = speedometer_signal;
  auto c = messages::Catalog::Bind(rimodo_dbc, vehicle_dbc, o);
  if (!c) {
    status_ = MakeError(c.error());
    return;
  }
  catalog_ = std::move(c).value();
}

Status SensorFrames::GnssEpoch(double t_s, double lat_deg, double lon_deg, const GnssModel& model, const GnssError& error,
                               const std::optional<std::pair<double, double>>& speed_course, const Sink& sink) {
  if (Status s = sink(t_s, Encode(messages::GnssFix{lat_deg, lon_deg}, false)); !s.ok()) return s;
  if (Status s = sink(t_s + 0.0005, Encode(messages::GnssStatus{error.fix_type, model.num_sats, error.reported_h_acc_m}, false));
      !s.ok()) {
    return s;
  }
  if (!speed_course) return Status::Ok();
  return sink(t_s + 0.001,
              Encode(messages::GnssVel{speed_course->first, speed_course->second, model.reported_speed_acc_mps}, false));
}

}  // namespace rimodo::sim

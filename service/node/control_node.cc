#include "service/node/control_node.h"

#include <cmath>

#include "estimator/local_frame.h"

namespace rimodo::service {
namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

bool E2eOk(can::E2eResult r) { return r == can::E2eResult::kOk || r == can::E2eResult::kUnprotected; }
}  // namespace

ControlNode::ControlNode(const ControlNodeOptions& options, const dbc::Database& rimodo_dbc,
                         const dbc::Database& vehicle_dbc, std::optional<control::Path> path)
    : options_(options),
      rimodo_dbc_(rimodo_dbc),
      vehicle_dbc_(vehicle_dbc),
      rimodo_rx_(rimodo_dbc),
      vehicle_rx_(vehicle_dbc),
      tx_(vehicle_dbc),
      loop_(options.loop, path),
      path_active_(path.has_value()) {}

std::vector<std::pair<uint32_t, bool>> ControlNode::InputIds() const {
  std::vector<std::pair<uint32_t, bool>> ids;
  for (const char* name : {"RIMODO_SPEED", "RIMODO_POSE", "RIMODO_ORIGIN"}) {
    if (const dbc::Message* m = rimodo_dbc_.FindMessage(name)) ids.emplace_back(m->id, m->is_extended);
  }
  for (const std::string& name : {std::string("DBW_STATE"), std::string("CRUISE_SETPOINT"), options_.speedometer_message}) {
    if (const dbc::Message* m = vehicle_dbc_.FindMessage(name)) ids.emplace_back(m->id, m->is_extended);
  }
  return ids;
}

void ControlNode::OnFrame(const can::TimedFrame& tf) {
  ++counters_.frames_in;
  const dbc::Message* rm = rimodo_dbc_.FindMessage(tf.frame.id, tf.frame.extended);
  const dbc::Message* vm = rm ? nullptr : vehicle_dbc_.FindMessage(tf.frame.id, tf.frame.extended);
  if (rm == nullptr && vm == nullptr) return;
  const std::string& name = rm ? rm->name : vm->name;
  const bool wanted = name == "RIMODO_SPEED" || name == "RIMODO_POSE" || name == "DBW_STATE" || name == "CRUISE_SETPOINT" ||
                      name == options_.speedometer_message || (name == "RIMODO_ORIGIN" && geo_path_);
  if (!wanted) return;
  auto d = rm ? rimodo_rx_.Decode(tf.frame) : vehicle_rx_.Decode(tf.frame);
  if (!d) return;
  const bool ok = E2eOk(d->e2e) && tf.frame.len == d->message->length;
  if (!ok) ++counters_.bad_e2e;
  const dbc::DecodeResult& r = d->result;
  const control::TimeNs t = tf.t_ns;
  ++counters_.frames_used;
  if (name == "RIMODO_SPEED" && options_.speed_source == ControlNodeOptions::SpeedSource::kRimodo) {
    // A corrupt frame marks the input corrupt (the gate ramps down); its values are not taken.
    in_.speed.t_ns = t;
    in_.speed.e2e_ok = ok;
    speed_corrupt_ |= !ok;
    if (ok) {
      in_.speed.speed_mps = r.Get("SPEED_MPS").value_or(NAN);
      in_.speed.valid = r.Get("VALID").value_or(0.0) != 0.0;
      in_.accel_mps2 = r.Get("ACCEL_MPS2").value_or(0.0);
    }
  } else if (name == "RIMODO_ORIGIN") {
    // rimodo's frame, once: the WGS84 path in it (the origin never moves while rimodo runs).
    if (!ok || r.Get("VALID").value_or(0.0) == 0.0) return;
    auto frame = estimator::LocalFrame::At(r.Get("LAT_DEG").value_or(NAN), r.Get("LON_DEG").value_or(NAN));
    if (!frame) return;
    std::vector<Eigen::Vector2d> local;
    for (const Eigen::Vector2d& ll : *geo_path_) {
      if (auto p = frame->ToLocal(ll.x(), ll.y())) local.push_back(*p);
    }
    auto path = control::Path::FromPoints(std::move(local));
    geo_path_.reset();
    if (!path) return;
    loop_.SetPath(std::move(*path));
    path_active_ = true;
  } else if (name == "RIMODO_POSE") {
    in_.pose.t_ns = t;
    in_.pose.valid = ok && r.Get("VALID").value_or(0.0) != 0.0;
    if (ok) in_.pose.pose = Eigen::Vector3d(r.Get("X_M").value_or(NAN), r.Get("Y_M").value_or(NAN), r.Get("YAW_RAD").value_or(NAN));
  } else if (name == "DBW_STATE") {
    in_.dbw.t_ns = t;
    in_.dbw.e2e_ok = ok;
    if (ok) {
      in_.dbw.engaged = r.Get("ENGAGED").value_or(0.0) != 0.0;
      in_.dbw.brake_pedal = r.Get("BRAKE_PEDAL").value_or(0.0) != 0.0;
      in_.dbw.accel_pedal = r.Get("ACCEL_PEDAL").value_or(0.0) != 0.0;
      in_.dbw.steer_override = r.Get("STEER_OVERRIDE").value_or(0.0) != 0.0;
      in_.dbw.fault = r.Get("FAULT").value_or(0.0) != 0.0;
    }
  } else if (name == "CRUISE_SETPOINT") {
    if (!ok) return;  // a corrupt set point is not a set point (counted)
    in_.setpoint.present = true;
    in_.setpoint.t_ns = t;
    in_.setpoint.set_speed_mps = r.Get("SET_SPEED_MPS").value_or(NAN);
    in_.setpoint.engage = r.Get("ENGAGE").value_or(0.0) != 0.0;
    in_.setpoint.cancel = r.Get("CANCEL").value_or(0.0) != 0.0;
  } else if (name == options_.speedometer_message && options_.speed_source == ControlNodeOptions::SpeedSource::kSpeedometer) {
    const auto kph = r.Get(options_.speedometer_signal);
    in_.speed.t_ns = t;
    in_.speed.e2e_ok = ok;
    if (!ok || !kph) return;
    // The middle of the 1 km/h interval (0 below 1 km/h), and a low-passed difference for the
    // acceleration.
    const double v = *kph < 1.0 ? 0.0 : (*kph + 0.5) / 3.6;
    if (last_speedo_) {
      const double dt = static_cast<double>(t - last_speedo_->first) * 1e-9;
      if (dt > 0.0) {
        const double alpha = dt / (options_.speedometer_accel_tau_s + dt);
        speedo_accel_ += alpha * ((v - last_speedo_->second) / dt - speedo_accel_);
      }
    }
    last_speedo_ = std::pair{t, v};
    in_.speed.speed_mps = v;
    in_.speed.valid = true;
    in_.accel_mps2 = speedo_accel_;
  }
}

const control::ControlOutputs& ControlNode::Step(can::TimeNs now_ns, std::vector<can::TimedFrame>* out) {
  const double dt = last_step_ns_ && now_ns > *last_step_ns_ ? static_cast<double>(now_ns - *last_step_ns_) * 1e-9
                                                               : 1.0 / options_.rate_hz;
  last_step_ns_ = now_ns;
  in_.now_ns = now_ns;
  // One corrupt frame between two steps is seen even if a good one followed it.
  const bool e2e_ok = in_.speed.e2e_ok;
  if (speed_corrupt_) in_.speed.e2e_ok = false;
  speed_corrupt_ = false;
  last_ = loop_.Step(in_, dt);
  in_.speed.e2e_ok = e2e_ok;
  const control::LongCommand& l = last_.longitudinal;
  auto emit = [&](const char* message, const std::map<std::string, double>& values) {
    auto f = tx_.Encode(message, values, {dbc::RangePolicy::kClamp});
    if (!f) {
      ++counters_.encode_errors;
      return;
    }
    out->push_back(can::TimedFrame{now_ns, "", *f});
    ++counters_.commands_out;
  };
  emit("DBW_LONG_CMD", {{"ENABLE", l.enable ? 1.0 : 0.0},
                        {"STATE", static_cast<double>(l.state)},
                        {"ACCEL_CMD_MPS2", l.accel_mps2},
                        {"THROTTLE_PCT", l.enable ? l.pedals.throttle_pct : 0.0},
                        {"BRAKE_PCT", l.enable ? l.pedals.brake_pct : 0.0}});
  const control::SteerCommand& s = last_.steer;
  emit("DBW_STEER_CMD", {{"ENABLE", s.enable ? 1.0 : 0.0},
                         {"STEER_ANGLE_CMD_DEG", s.steer_rad * kRadToDeg},
                         {"CURVATURE_CMD_1PM", s.curvature_1pm}});
  return last_;
}

}  // namespace rimodo::service

#include "service/node/pipeline.h"

#include <algorithm>
#include <cmath>

namespace rimodo::service {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}

const char* ToString(Input input) {
  switch (input) {
    case Input::kGyroLeft: return "gyro_left";
    case Input::kGyroRight: return "gyro_right";
    case Input::kSpeedometer: return "speedometer";
    case Input::kGnss: return "gnss";
    case Input::kHeading: return "heading";
    case Input::kAccelLeft: return "accel_left";
    case Input::kAccelRight: return "accel_right";
    case Input::kCount: break;
  }
  return "?";
}

const char* ToString(Health health) {
  switch (health) {
    case Health::kAbsent: return "absent";
    case Health::kOk: return "ok";
    case Health::kStale: return "stale";
    case Health::kInvalid: return "invalid";
  }
  return "?";
}

Pipeline::Pipeline(const ServiceConfig& config, const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc)
    : config_(config),
      rimodo_dbc_(rimodo_dbc),
      vehicle_dbc_(vehicle_dbc),
      rx_rimodo_(rimodo_dbc),
      rx_vehicle_(vehicle_dbc),
      tx_(rimodo_dbc),
      estimator_(config.estimator) {
  auto route = [&](const dbc::Database& db, can::MessageCodec* codec, const std::string& name, Input input) {
    const dbc::Message* m = db.FindMessage(name);
    if (m == nullptr) return;  // checked by the caller at start-up (CheckDatabases)
    routes_[{m->id, m->is_extended}] = Route{input, m, codec};
    InputState& st = inputs_[static_cast<size_t>(input)];
    if (m->cycle_time_ms && *m->cycle_time_ms > 0.0) st.period_s = std::max(*m->cycle_time_ms * 1e-3, 1e-3);
  };
  route(rimodo_dbc, &rx_rimodo_, "WHEEL_GYRO_L", Input::kGyroLeft);
  route(rimodo_dbc, &rx_rimodo_, "WHEEL_GYRO_R", Input::kGyroRight);
  route(rimodo_dbc, &rx_rimodo_, "WHEEL_ACCEL_L", Input::kAccelLeft);
  route(rimodo_dbc, &rx_rimodo_, "WHEEL_ACCEL_R", Input::kAccelRight);
  route(rimodo_dbc, &rx_rimodo_, "GNSS_STATUS", Input::kGnss);
  route(rimodo_dbc, &rx_rimodo_, "GNSS_FIX", Input::kGnss);
  route(rimodo_dbc, &rx_rimodo_, "GNSS_VEL", Input::kGnss);  // optional: a DBC without it still works
  route(rimodo_dbc, &rx_rimodo_, "INS_HEADING", Input::kHeading);
  route(vehicle_dbc, &rx_vehicle_, config.speedometer_message, Input::kSpeedometer);
  speed_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.speed_rate_hz));
  pose_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.pose_rate_hz));
  status_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.status_rate_hz));
  origin_.period_ns = 1'000'000'000;  // RIMODO_ORIGIN at 1 Hz: it changes once, at the first fix
}

std::vector<std::pair<uint32_t, bool>> Pipeline::InputIds() const {
  std::vector<std::pair<uint32_t, bool>> ids;
  for (const auto& [key, r] : routes_) ids.push_back(key);
  return ids;
}

void Pipeline::MarkGood(Input input, can::TimeNs t_ns, bool counter_jumped) {
  InputState& st = inputs_[static_cast<size_t>(input)];
  st.last_ns = t_ns;
  // opendbc's rule: a counter jump counts against the input, an intact frame for it; a frame after
  // a jump is used (it is good) but does not also pay its own jump back.
  if (!counter_jumped) st.bad = std::max(0, st.bad - 1);
}

void Pipeline::MarkBad(Input input) {
  InputState& st = inputs_[static_cast<size_t>(input)];
  st.bad = std::min(st.bad + 1, 2 * config_.max_bad_frames);
}

Health Pipeline::InputHealth(Input input, can::TimeNs now_ns) const {
  const InputState& st = inputs_[static_cast<size_t>(input)];
  if (st.bad >= config_.max_bad_frames) return Health::kInvalid;
  if (!st.last_ns) return Health::kAbsent;
  if (static_cast<double>(now_ns - *st.last_ns) * 1e-9 > config_.timeout_periods * st.period_s) return Health::kStale;
  return Health::kOk;
}

void Pipeline::Process(const can::TimedFrame& frame, std::vector<can::TimedFrame>* out) {
  OnFrame(frame);
  AdvanceTo(frame.t_ns, out);
}

void Pipeline::OnFrame(const can::TimedFrame& tf) {
  ++counters_.frames_in;
  if (tf.frame.error) {
    ++counters_.error_frames;
    bus_[tf.iface].OnFrame(tf.frame);
    return;
  }
  if (std::find(config_.interfaces.begin(), config_.interfaces.end(), tf.iface) == config_.interfaces.end()) {
    ++counters_.other_interface;
    return;
  }
  auto it = routes_.find({tf.frame.id, tf.frame.extended});
  if (it == routes_.end()) {
    // Our own outputs (and anything else on the bus) are not inputs.
    if (rimodo_dbc_.FindMessage(tf.frame.id, tf.frame.extended) == nullptr &&
        vehicle_dbc_.FindMessage(tf.frame.id, tf.frame.extended) == nullptr) {
      ++counters_.unknown_id;
    } else {
      ++counters_.not_needed;
    }
    return;
  }
  const Route& route = it->second;
  if (tf.frame.len != route.message->length) {
    // The DBC fixes each message's length; another length is a sender with a wrong DLC (or a
    // corrupt frame), and its bytes cannot be trusted to mean the DBC's signals.
    ++(tf.frame.len < route.message->length ? counters_.too_short : counters_.too_long);
    MarkBad(route.input);
    return;
  }
  auto decoded = route.codec->Decode(tf.frame);
  if (!decoded) {
    ++counters_.unknown_id;
    return;
  }
  switch (decoded->e2e) {
    case can::E2eResult::kBadCrc:
      ++counters_.bad_crc;
      MarkBad(route.input);
      return;
    case can::E2eResult::kTooShort:
      ++counters_.too_short;
      MarkBad(route.input);
      return;
    case can::E2eResult::kCounterJump:
      ++counters_.counter_jumps;  // frames were lost before this one; this one is good
      MarkBad(route.input);
      break;
    case can::E2eResult::kOk:
    case can::E2eResult::kUnprotected:
      break;
  }
  const dbc::DecodeResult& r = decoded->result;
  if (!r.problems.empty() || r.truncated) ++counters_.decode_problems;
  const can::TimeNs t = tf.t_ns;
  const std::string& name = route.message->name;
  bool used = false;
  if (route.input == Input::kGyroLeft || route.input == Input::kGyroRight) {
    auto x = r.Get("GYRO_X"), y = r.Get("GYRO_Y"), z = r.Get("GYRO_Z"), sat = r.Get("SATURATED");
    if (x && y && z) {
      estimator::WheelGyroSample s;
      s.t_ns = t;
      s.wheel = route.input == Input::kGyroLeft ? estimator::Wheel::kLeft : estimator::Wheel::kRight;
      s.rate_radps = Eigen::Vector3d(*x, *y, *z);
      s.saturated = sat.value_or(0.0) != 0.0;
      estimator_.Add(s);
      used = true;
    }
  } else if (route.input == Input::kAccelLeft || route.input == Input::kAccelRight) {
    auto x = r.Get("ACC_X"), y = r.Get("ACC_Y"), z = r.Get("ACC_Z");
    if (x && y && z) {
      estimator_.Add(estimator::WheelAccelSample{
          t, route.input == Input::kAccelLeft ? estimator::Wheel::kLeft : estimator::Wheel::kRight,
          Eigen::Vector3d(*x, *y, *z)});
      used = true;
    }
  } else if (route.input == Input::kSpeedometer) {
    if (auto kph = r.Get(config_.speedometer_signal)) {
      estimator_.Add(estimator::SpeedometerReading{t, *kph});
      used = true;
    }
  } else if (route.input == Input::kHeading) {
    auto yaw = r.Get("YAW_DEG");
    if (yaw) {
      // Heading clockwise from north -> ENU yaw counter-clockwise from east.
      const double yaw_enu = estimator::WrapAngle(M_PI / 2.0 - *yaw * kDegToRad);
      estimator_.Add(estimator::HeadingMeasurement{t, yaw_enu, r.Get("YAW_ACC_DEG").value_or(5.0) * kDegToRad});
      used = true;
    }
  } else if (name == "GNSS_STATUS") {
    if (auto fix = r.Get("FIX_TYPE")) gnss_fix_type_ = static_cast<int>(*fix);
    if (auto acc = r.Get("H_ACC_M")) gnss_h_acc_m_ = *acc;
    used = true;
  } else if (name == "GNSS_FIX") {
    auto lat = r.Get("LAT_DEG"), lon = r.Get("LON_DEG");
    if (lat && lon) {
      estimator_.Add(estimator::GnssFix{t, *lat, *lon, gnss_h_acc_m_.value_or(10.0), gnss_fix_type_.value_or(0)});
      used = true;
    }
  } else if (name == "GNSS_VEL") {
    if (auto v = r.Get("SPEED_MPS")) {
      // Without a fix (the last GNSS_STATUS's) a receiver's velocity is not a measurement.
      if (gnss_fix_type_.value_or(0) >= 2) {
        // Course clockwise from north -> the velocity's ENU yaw.
        const auto course = r.Get("COURSE_DEG");
        estimator_.Add(estimator::GnssVelocity{t, *v, r.Get("S_ACC_MPS").value_or(0.5),
                                               course ? estimator::WrapAngle(M_PI / 2.0 - *course * kDegToRad) : NAN});
      }
      used = true;
    }
  }
  if (!used) {
    ++counters_.missing_signals;
    MarkBad(route.input);
    return;
  }
  ++counters_.frames_used;
  MarkGood(route.input, t, decoded->e2e == can::E2eResult::kCounterJump);
}

can::BusState Pipeline::WorstBusState() const {
  can::BusState worst = can::BusState::kErrorActive;
  for (const auto& [iface, t] : bus_) worst = std::max(worst, t.state());
  return worst;
}

bool Pipeline::Due(Schedule& s, can::TimeNs now_ns) {
  if (now_ns - *s.next_ns > 1'000'000'000LL) {
    // A jump in time (a pause in the log, a clock step): resume from now instead of catching up.
    ++counters_.schedule_skips;
    s.next_ns = (now_ns / s.period_ns) * s.period_ns;
  }
  if (*s.next_ns > now_ns) return false;
  *s.next_ns += s.period_ns;
  return true;
}

void Pipeline::AdvanceTo(can::TimeNs now_ns, std::vector<can::TimedFrame>* out) {
  // Emit in the order of the schedules' instants (each output is evaluated and stamped at now_ns).
  for (;;) {
    Schedule* first = nullptr;
    for (Schedule* s : {&speed_, &pose_, &status_, &origin_}) {
      if (!s->next_ns) s->next_ns = (now_ns / s->period_ns + 1) * s->period_ns;  // first instant after the start
      if (*s->next_ns <= now_ns && (first == nullptr || *s->next_ns < *first->next_ns)) first = s;
    }
    if (first == nullptr) return;
    if (!Due(*first, now_ns)) continue;
    if (first == &speed_) EmitSpeed(now_ns, out);
    else if (first == &pose_) EmitPose(now_ns, out);
    else if (first == &status_) EmitStatus(now_ns, out);
    else EmitOrigin(now_ns, out);
  }
}

void Pipeline::Emit(const char* message, const std::map<std::string, double>& values, can::TimeNs t_ns,
                    std::vector<can::TimedFrame>* out) {
  auto f = tx_.Encode(message, values, {dbc::RangePolicy::kClamp});
  if (!f) {
    ++counters_.encode_errors;
    return;
  }
  ++counters_.frames_out;
  out->push_back(can::TimedFrame{t_ns, config_.output_interface, *f});
}

void Pipeline::EmitSpeed(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const estimator::SpeedEstimate s = estimator_.Speed(t_ns);
  const bool finite = std::isfinite(s.speed_mps) && std::isfinite(s.accel_mps2) && std::isfinite(s.speed_std_mps);
  const bool valid = s.valid && finite;
  Emit("RIMODO_SPEED",
       {{"SPEED_MPS", valid ? s.speed_mps : 0.0},
        {"ACCEL_MPS2", valid ? s.accel_mps2 : 0.0},
        {"SPEED_STD_MPS", valid ? s.speed_std_mps : 6.5535},
        {"SOURCE", valid ? static_cast<double>(s.source) : 0.0},
        {"VALID", valid ? 1.0 : 0.0}},
       t_ns, out);
  const estimator::WheelsEstimate w = estimator_.Wheels(t_ns);
  const bool wvalid = w.valid && std::isfinite(w.left_mps) && std::isfinite(w.right_mps);
  Emit("RIMODO_WHEELS",
       {{"LEFT_MPS", wvalid ? w.left_mps : 0.0},
        {"RIGHT_MPS", wvalid ? w.right_mps : 0.0},
        {"YAW_RATE_RADPS", wvalid ? w.yaw_rate_radps : 0.0}},
       t_ns, out);
}

void Pipeline::EmitPose(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const estimator::PoseEstimate p = estimator_.Pose(t_ns);
  const bool valid = p.valid && p.pose.allFinite() && p.covariance.allFinite();
  Emit("RIMODO_POSE",
       {{"X_M", valid ? p.pose.x() : 0.0}, {"Y_M", valid ? p.pose.y() : 0.0}, {"YAW_RAD", valid ? p.pose.z() : 0.0},
        {"VALID", valid ? 1.0 : 0.0}},
       t_ns, out);
  const double big = 1e6;
  Emit("RIMODO_POSE_STD",
       {{"X_STD_M", valid ? std::sqrt(std::max(0.0, p.covariance(0, 0))) : big},
        {"Y_STD_M", valid ? std::sqrt(std::max(0.0, p.covariance(1, 1))) : big},
        {"YAW_STD_RAD", valid ? std::sqrt(std::max(0.0, p.covariance(2, 2))) : big}},
       t_ns, out);
}

void Pipeline::EmitOrigin(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const auto& f = estimator_.frame();
  if (!f) {
    Emit("RIMODO_ORIGIN", {{"VALID", 0.0}}, t_ns, out);
    return;
  }
  Emit("RIMODO_ORIGIN",
       {{"VALID", 1.0}, {"ZONE", static_cast<double>(f->zone())}, {"NORTHP", f->northp() ? 1.0 : 0.0},
        {"LAT_DEG", f->lat0_deg()}, {"LON_DEG", f->lon0_deg()}},
       t_ns, out);
}

void Pipeline::EmitStatus(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  estimator::EstimatorState state = estimator_.State(t_ns);
  const estimator::SpeedEstimate speed = estimator_.Speed(t_ns);
  std::array<Health, static_cast<size_t>(Input::kCount)> h{};  // the first five are published
  bool any_lost = false;
  for (size_t i = 0; i < h.size(); ++i) {
    h[i] = InputHealth(static_cast<Input>(i), t_ns);
    // An input that was there and is now stale or invalid degrades the service.
    any_lost |= h[i] == Health::kInvalid || (h[i] == Health::kStale);
  }
  // So does an interface that is down or a controller in bus-off.
  any_lost |= io_.link_down || WorstBusState() == can::BusState::kBusOff;
  if (state == estimator::EstimatorState::kRunning && any_lost) state = estimator::EstimatorState::kDegraded;
  Emit("RIMODO_STATUS",
       {{"PAGE", 0.0},
        {"STATE", static_cast<double>(state)},
        {"HEALTH_GYRO_L", static_cast<double>(h[0])},
        {"HEALTH_GYRO_R", static_cast<double>(h[1])},
        {"HEALTH_SPEEDOMETER", static_cast<double>(h[2])},
        {"HEALTH_GNSS", static_cast<double>(h[3])},
        {"HEALTH_HEADING", static_cast<double>(h[4])},
        {"DROPPED_FRAMES", static_cast<double>(std::min<uint64_t>(counters_.dropped(), 65535))},
        {"ACCEL_STD_MPS2", speed.valid ? std::min(speed.accel_std_mps2, 2.55) : 2.55}},
       t_ns, out);
  const auto l = estimator_.Calibration(estimator::Wheel::kLeft);
  const auto r = estimator_.Calibration(estimator::Wheel::kRight);
  Emit("RIMODO_STATUS", {{"PAGE", 1.0}, {"GYRO_BIAS_L_RADPS", l.gyro_bias_z_radps}, {"WHEEL_RADIUS_L_M", l.radius_m}}, t_ns, out);
  Emit("RIMODO_STATUS", {{"PAGE", 2.0}, {"GYRO_BIAS_R_RADPS", r.gyro_bias_z_radps}, {"WHEEL_RADIUS_R_M", r.radius_m}}, t_ns, out);
  const estimator::SpeedCalibration c = estimator_.SpeedCalibrationState();
  Emit("RIMODO_STATUS",
       {{"PAGE", 3.0},
        {"SPEEDO_SCALE", c.speedometer_scale},
        {"SPEEDO_SCALE_STD", c.speedometer_scale_std},
        {"WHEEL_RATIO_ERR", c.wheel_ratio_error},
        {"SATURATED_L", l.saturated ? 1.0 : 0.0},
        {"SATURATED_R", r.saturated ? 1.0 : 0.0},
        {"WHEELS_DISAGREE", c.wheels_disagree ? 1.0 : 0.0},
        {"SPEEDO_DISAGREE", c.speedometer_disagree ? 1.0 : 0.0},
        {"SPEEDO_DELAY_MS", std::clamp(c.speedometer_delay_s * 1000.0, 0.0, 255.0)}},
       t_ns, out);
  auto sat = [](uint64_t v, uint64_t max) { return static_cast<double>(std::min(v, max)); };
  Emit("RIMODO_STATUS",
       {{"PAGE", 4.0},
        {"BUS_STATE", static_cast<double>(WorstBusState())},
        {"LINK_DOWN", io_.link_down ? 1.0 : 0.0},
        {"LINK_OUTAGES", sat(io_.link_outages, 255)},
        {"KERNEL_DROPPED", sat(io_.kernel_dropped, 65535)},
        {"TX_DROPPED", sat(io_.tx_dropped, 65535)}},
       t_ns, out);
}

}  // namespace rimodo::service

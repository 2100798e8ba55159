#include "service/node/pipeline.h"

#include <cassert>

#include <spdlog/spdlog.h>

#include "service/node/databases.h"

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
    case Input::kCommand: return "command";
    case Input::kYawRate: return "yaw_rate";
    case Input::kCount: break;
  }
  return "?";
}

namespace {

// The estimator's options with what only the DBC knows: the yaw-rate signal's resolution.
estimator::OdometryEstimator::Options EstimatorOptions(const ServiceConfig& config, const messages::Catalog& catalog) {
  estimator::OdometryEstimator::Options o = config.estimator;
  if (const dbc::Message* m = catalog.message(messages::MessageId::kYawRate)) {
    if (const dbc::Signal* s = m->FindSignal(config.yaw_rate_signal)) o.yaw_rate.quantum_radps = std::abs(s->factor * config.yaw_rate_scale);
  }
  return o;
}

}  // namespace

Expected<std::unique_ptr<Pipeline>> Pipeline::Create(const ServiceConfig& config, const dbc::Database& rimodo_dbc,
                                                     const dbc::Database& vehicle_dbc) {
  if (Status s = config.Check(); !s.ok()) return MakeError(ErrorKind::kConfig, s.message());
  auto catalog = messages::Catalog::Bind(rimodo_dbc, vehicle_dbc, CatalogOptionsFor(config));
  if (!catalog) return MakeError(catalog.kind(), catalog.error());
  if (config.estimator.heading == estimator::HeadingSource::kYawRate && catalog->message(messages::MessageId::kYawRate) == nullptr) {
    return MakeError(ErrorKind::kConfig, "heading.source = \"yaw_rate\": the vehicle DBC has no message " + config.yaw_rate_message +
                                             " (vehicle.yaw_rate_message)");
  }
  if (Status s = EstimatorOptions(config, *catalog).yaw_rate.Check(); !s.ok()) return MakeError(ErrorKind::kConfig, s.message());
  if (config.security_require && !config.security_key) {
    return MakeError(ErrorKind::kConfig, "security.require: no key loaded (security.key_file = \"" +
                                             config.security_key_file + "\")");
  }
  std::unique_ptr<dbc::SecOcDirectory> secoc;
  if (config.security_key) {
    auto directory = dbc::SecOcDirectory::Build(rimodo_dbc);
    if (!directory) return MakeError(ErrorKind::kConfig, directory.error());
    if (directory->empty() && config.security_require) {
      return MakeError(ErrorKind::kConfig, "security.require: the rimodo DBC authenticates no message (attribute SecOC)");
    }
    secoc = std::make_unique<dbc::SecOcDirectory>(std::move(*directory));
  }
  auto pipeline = std::unique_ptr<Pipeline>(new Pipeline(config, rimodo_dbc, vehicle_dbc, std::move(catalog).value()));
  if (secoc) {
    pipeline->secoc_ = std::move(secoc);
    auto make_cmac = [&]() -> Expected<dbc::Cmac> { return dbc::Cmac::Create(*config.security_key); };
    if (config.security_require) {
      auto cmac = make_cmac();
      if (!cmac) return MakeError(cmac.error());
      pipeline->gate_ = std::make_unique<can::SecOcGate>(*pipeline->secoc_, std::move(*cmac), can::SecOcGate::Options{});
    }
    if (config.security_sign) {
      auto cmac = make_cmac();
      if (!cmac) return MakeError(cmac.error());
      pipeline->signer_ = std::make_unique<can::SecOcFrameSigner>(*pipeline->secoc_, std::move(*cmac));
    }
  }
  return pipeline;
}

Pipeline::Pipeline(const ServiceConfig& config, const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                   messages::Catalog catalog)
    : config_(config),
      rimodo_dbc_(rimodo_dbc),
      vehicle_dbc_(vehicle_dbc),
      catalog_(std::move(catalog)),
      rx_rimodo_(rimodo_dbc),
      rx_vehicle_(vehicle_dbc),
      tx_(rimodo_dbc),
      estimator_(EstimatorOptions(config, catalog_)),
      inputs_(static_cast<size_t>(Input::kCount), config.HealthOptions()) {
  using messages::MessageId;
  auto route = [&](MessageId id, Input input) {
    const dbc::Message* m = catalog_.message(id);
    if (m == nullptr) return;  // optional and absent (the catalog refused any required one)
    routes_[{m->id, m->is_extended}] =
        Route{input, id, m, catalog_.bus(id) == messages::Bus::kVehicle ? &rx_vehicle_ : &rx_rimodo_};
    inputs_.SetPeriodFromDbc(static_cast<size_t>(input), *m);
  };
  route(MessageId::kWheelGyroL, Input::kGyroLeft);
  route(MessageId::kWheelGyroR, Input::kGyroRight);
  route(MessageId::kWheelAccelL, Input::kAccelLeft);
  route(MessageId::kWheelAccelR, Input::kAccelRight);
  route(MessageId::kGnssStatus, Input::kGnss);
  route(MessageId::kGnssFix, Input::kGnss);
  route(MessageId::kGnssVel, Input::kGnss);  // optional: a DBC without it still works
  route(MessageId::kInsHeading, Input::kHeading);
  route(MessageId::kSpeedometer, Input::kSpeedometer);
  route(MessageId::kYawRate, Input::kYawRate);  // optional: the car's DBC may have none
  route(MessageId::kDbwLongCmd, Input::kCommand);  // in the vehicle DBC when the car is drive-by-wire
  route(MessageId::kDbwState, Input::kCommand);
  speed_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.speed_rate_hz));
  pose_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.pose_rate_hz));
  status_.period_ns = static_cast<int64_t>(std::llround(1e9 / config.status_rate_hz));
  origin_.period_ns = 1'000'000'000;  // RIMODO_ORIGIN at 1 Hz: it changes once, at the first fix
}

std::vector<std::pair<uint32_t, bool>> Pipeline::InputIds() const {
  std::vector<std::pair<uint32_t, bool>> ids;
  for (const auto& [key, r] : routes_) ids.push_back(key);
  if (gate_) {  // the authenticators of the inputs
    for (const auto& e : secoc_->entries()) {
      const std::pair<uint32_t, bool> auth{e.auth->id, e.auth->is_extended};
      if (routes_.count({e.message->id, e.message->is_extended}) > 0 &&
          std::find(ids.begin(), ids.end(), auth) == ids.end()) {
        ids.push_back(auth);
      }
    }
  }
  return ids;
}

void Pipeline::Judged(Input input, can::FrameVerdict verdict, can::TimeNs t_ns) {
  inputs_.OnFrame(static_cast<size_t>(input), verdict, t_ns);
}

Health Pipeline::InputHealth(Input input, can::TimeNs now_ns) const {
  return inputs_.Health(static_cast<size_t>(input), now_ns);
}

void Pipeline::Process(const can::TimedFrame& frame, std::vector<can::TimedFrame>* out) {
  if (!OnFrame(frame)) return;  // from the far future: it makes nothing due
  AdvanceTo(frame.t_ns, out);
}

void Pipeline::StartSecOcFreshnessAt(uint64_t next) {
  if (!signer_ || next <= signer_->next_freshness()) return;
  auto cmac = dbc::Cmac::Create(*config_.security_key);
  assert(cmac);
  signer_ = std::make_unique<can::SecOcFrameSigner>(*secoc_, std::move(*cmac), next);
}

std::map<uint16_t, uint64_t> Pipeline::secoc_accepted() const {
  return gate_ ? gate_->verifier().latest() : std::map<uint16_t, uint64_t>{};
}

void Pipeline::RestoreSecOcAccepted(const std::map<uint16_t, uint64_t>& latest) {
  if (!gate_) return;
  for (const auto& [id, value] : latest) gate_->verifier().Restore(id, value);
}

// With security.require every frame of an authenticated message waits in the gate for its
// authenticator; what it proves authentic goes on, in order, with its own stamp.
bool Pipeline::SecOcIn(const can::TimedFrame& tf) {
  const auto route = gate_->Pass(tf, [this](const can::TimedFrame& f) { OnFrameInTime(f); });
  const can::SecOcGateCounters& g = gate_->counters();
  counters_.unauthenticated = g.unauthenticated;
  counters_.bad_mac = g.bad_mac + g.bad_auth_frame;
  counters_.replayed_auth = g.replayed;
  // A held frame makes nothing due yet: its authenticator, right behind it with its stamp, will
  // (so the outputs are those of the same drive without SecOC, frame for frame).
  return route != can::SecOcGate::Route::kHeld;
}


bool Pipeline::OnFrame(const can::TimedFrame& tf) {
  ++counters_.frames_in;
  if (newest_ns_ && tf.t_ns > *newest_ns_ + kFutureLimitNs) {
    if (++future_run_ < kClockStepFrames) {
      ++counters_.future_frames;
      return false;
    }
    ++counters_.clock_steps;  // not one stray frame: the clock (or the bus) moved on
  }
  future_run_ = 0;
  newest_ns_ = newest_ns_ ? std::max(*newest_ns_, tf.t_ns) : tf.t_ns;
  if (gate_) return SecOcIn(tf);
  OnFrameInTime(tf);
  return true;
}

void Pipeline::OnFrameInTime(const can::TimedFrame& tf) {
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
  if (const auto length = can::JudgeLength(tf.frame, *route.message)) {
    // The DBC fixes each message's length; another length is a sender with a wrong DLC (or a
    // corrupt frame), and its bytes cannot be trusted to mean the DBC's signals.
    ++(*length == can::FrameVerdict::kTooShort ? counters_.too_short : counters_.too_long);
    Judged(route.input, *length, tf.t_ns);
    return;
  }
  // Into the pipeline's own DecodedFrame: its signal vector is reused, no allocation per frame.
  can::DecodedFrame* decoded = &decoded_;
  if (!route.codec->DecodeInto(tf.frame, decoded).ok()) {
    ++counters_.unknown_id;
    return;
  }
  const can::FrameVerdict verdict = inputs_.Sequence(static_cast<size_t>(route.input), can::JudgeE2e(decoded->e2e),
                                                    decoded->counter_gap, tf.t_ns);
  switch (verdict) {
    case can::FrameVerdict::kRepeated:
    case can::FrameVerdict::kWrongSequence:
      ++(verdict == can::FrameVerdict::kRepeated ? counters_.repeated : counters_.wrong_sequence);
      Judged(route.input, verdict, tf.t_ns);
      return;
    case can::FrameVerdict::kSyncing:
      ++counters_.syncing;
      Judged(route.input, verdict, tf.t_ns);
      return;
    case can::FrameVerdict::kBadCrc:
      ++counters_.bad_crc;
      Judged(route.input, verdict, tf.t_ns);
      return;
    case can::FrameVerdict::kTooShort:
    case can::FrameVerdict::kTooLong:
      ++counters_.too_short;
      Judged(route.input, verdict, tf.t_ns);
      return;
    case can::FrameVerdict::kCounterJump:
      ++counters_.counter_jumps;  // frames were lost before this one; this one is good
      break;
    case can::FrameVerdict::kOk:
      break;
  }
  const dbc::DecodeResult& r = decoded->result;
  if (!r.problems.empty() || r.truncated) ++counters_.decode_problems;
  if (!Use(route, *decoded, tf.t_ns)) {
    ++counters_.missing_signals;
    inputs_.OnMissingSignal(static_cast<size_t>(route.input), verdict);
    return;
  }
  ++counters_.frames_used;
  Judged(route.input, verdict, tf.t_ns);
}

void Pipeline::FlushGnssFix() {
  if (!gnss_fix_waiting_) return;
  estimator::GnssFix fix = *gnss_fix_waiting_;
  gnss_fix_waiting_.reset();
  fix.h_acc_m = gnss_h_acc_m_.value_or(10.0);
  fix.fix_type = gnss_fix_type_.value_or(0);
  estimator_.Add(fix);
}

bool Pipeline::Use(const Route& route, const can::DecodedFrame& decoded, can::TimeNs t) {
  using messages::MessageId;
  switch (route.id) {
    case MessageId::kWheelGyroL:
    case MessageId::kWheelGyroR: {
      auto g = catalog_.Decode<messages::WheelGyro>(decoded);
      if (!g) return false;
      estimator::WheelGyroSample s;
      s.t_ns = t;
      s.wheel = g->side == messages::Side::kLeft ? estimator::Wheel::kLeft : estimator::Wheel::kRight;
      s.rate_radps = Eigen::Vector3d(g->gyro_x_radps, g->gyro_y_radps, g->gyro_z_radps);
      s.saturated = g->saturated;
      estimator_.Add(s);
      return true;
    }
    case MessageId::kWheelAccelL:
    case MessageId::kWheelAccelR: {
      auto a = catalog_.Decode<messages::WheelAccel>(decoded);
      if (!a) return false;
      estimator_.Add(estimator::WheelAccelSample{
          t, a->side == messages::Side::kLeft ? estimator::Wheel::kLeft : estimator::Wheel::kRight,
          Eigen::Vector3d(a->acc_x_mps2, a->acc_y_mps2, a->acc_z_mps2)});
      return true;
    }
    case MessageId::kSpeedometer: {
      auto v = catalog_.Decode<messages::Speedometer>(decoded);
      if (!v) return false;
      estimator_.Add(estimator::SpeedometerReading{t, v->speed_kph});
      return true;
    }
    case MessageId::kYawRate: {
      auto y = catalog_.Decode<messages::YawRate>(decoded);
      if (!y) return false;
      estimator_.Add(estimator::YawRateSample{t, y->value * config_.yaw_rate_scale * config_.yaw_rate_sign});
      return true;
    }
    case MessageId::kInsHeading: {
      auto h = catalog_.Decode<messages::InsHeading>(decoded);
      if (!h) return false;
      // Heading clockwise from north -> ENU yaw counter-clockwise from east.
      const double yaw_enu = estimator::WrapAngle(M_PI / 2.0 - h->yaw_deg * kDegToRad);
      estimator_.Add(estimator::HeadingMeasurement{t, yaw_enu, h->yaw_acc_deg * kDegToRad});
      return true;
    }
    case MessageId::kGnssStatus: {
      auto st = catalog_.Decode<messages::GnssStatus>(decoded);
      if (!st) return false;
      gnss_fix_type_ = st->fix_type;
      gnss_h_acc_m_ = st->h_acc_m;
      FlushGnssFix();  // the waiting fix takes its own epoch's status
      return true;
    }
    case MessageId::kGnssFix: {
      auto fix = catalog_.Decode<messages::GnssFix>(decoded);
      if (!fix) return false;
      FlushGnssFix();  // the previous fix's status never came: it goes with the last one
      gnss_fix_waiting_ = estimator::GnssFix{t, fix->lat_deg, fix->lon_deg, 10.0, 0};
      return true;
    }
    case MessageId::kGnssVel: {
      auto v = catalog_.Decode<messages::GnssVel>(decoded);
      if (!v) return false;
      FlushGnssFix();
      // Without a fix (the last GNSS_STATUS's) a receiver's velocity is not a measurement.
      if (gnss_fix_type_.value_or(0) >= 2) {
        // Course clockwise from north -> the velocity's ENU yaw.
        estimator_.Add(estimator::GnssVelocity{t, v->speed_mps, v->s_acc_mps,
                                               estimator::WrapAngle(M_PI / 2.0 - v->course_deg * kDegToRad)});
      }
      return true;
    }
    case MessageId::kDbwState: {
      auto s = catalog_.Decode<messages::DbwState>(decoded);
      if (!s) return false;
      dbw_state_ = *s;
      dbw_state_t_ns_ = t;
      return true;
    }
    case MessageId::kDbwLongCmd: {
      auto c = catalog_.Decode<messages::DbwLongCmd>(decoded);
      if (!c) return false;
      // Followed: enabled, and (when the DBW ECU reports) engaged without a driver's override, by
      // a DBW_STATE of the last 0.1 s (50 Hz): a silent ECU's last "engaged" says nothing now.
      constexpr can::TimeNs kDbwStateFreshNs = 100'000'000;
      const bool ecu_follows =
          !dbw_state_ || (t - dbw_state_t_ns_ <= kDbwStateFreshNs && dbw_state_->engaged && !dbw_state_->fault &&
                          !dbw_state_->brake_pedal && !dbw_state_->accel_pedal);
      estimator_.Add(estimator::AccelerationCommand{t, c->accel_cmd_mps2, c->enable && ecu_follows});
      return true;
    }
    default:
      return false;  // not an input (not routed)
  }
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

template <typename T>
void Pipeline::Emit(const T& message, can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  auto f = catalog_.Encode(message, tx_);
  if (!f) {
    ++counters_.encode_errors;
    return;
  }
  ++counters_.frames_out;
  out->push_back(can::TimedFrame{t_ns, config_.output_interface, *f});
  if (signer_) {  // an authenticated output is followed by its authenticator frame, stamped with it
    auto auth = signer_->AuthFor(*f);
    if (!auth) {
      ++counters_.encode_errors;  // the freshness counter ran out: a new key is due
    } else if (auth->has_value()) {
      out->push_back(can::TimedFrame{t_ns, config_.output_interface, **auth});
      ++counters_.auth_frames_out;
    }
  }
}

void Pipeline::EmitSpeed(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const estimator::SpeedEstimate s = estimator_.Speed(t_ns);
  const bool finite = std::isfinite(s.speed_mps) && std::isfinite(s.accel_mps2) && std::isfinite(s.speed_std_mps);
  const bool valid = s.valid && finite;
  Emit(messages::RimodoSpeed{valid ? s.speed_mps : 0.0, valid ? s.accel_mps2 : 0.0, valid ? s.speed_std_mps : 6.5535,
                             valid ? static_cast<int>(s.source) : 0, valid},
       t_ns, out);
  const estimator::WheelsEstimate w = estimator_.Wheels(t_ns);
  const bool wvalid = w.valid && std::isfinite(w.left_mps) && std::isfinite(w.right_mps);
  Emit(messages::RimodoWheels{wvalid ? w.left_mps : 0.0, wvalid ? w.right_mps : 0.0, wvalid ? w.yaw_rate_radps : 0.0},
       t_ns, out);
}

namespace {
// The largest std each field carries (the DBC's maximum); a std at or beyond it is not VALID.
constexpr double kMaxPoseStdM = 655.35, kMaxOdomStdM = 81.915, kMaxYawStdRad = 6.5535;
// A correlation coefficient within the DBC field's [-1, 127/128] (0 where a std is 0: nothing to correlate).
double Correlation(double cov, double std_a, double std_b) {
  return std_a > 0.0 && std_b > 0.0 ? std::clamp(cov / (std_a * std_b), -1.0, 0.9921875) : 0.0;
}
}  // namespace

void Pipeline::EmitPose(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const estimator::PoseEstimate p = estimator_.Pose(t_ns);
  const double big = 1e6;
  const double sx = std::sqrt(std::max(0.0, p.covariance(0, 0))), sy = std::sqrt(std::max(0.0, p.covariance(1, 1)));
  const double syaw = std::sqrt(std::max(0.0, p.covariance(2, 2)));
  // As odom's (EmitOdom): a std beyond RIMODO_POSE_STD's fields is not sent clipped under VALID.
  const bool std_fits = sx < kMaxPoseStdM && sy < kMaxPoseStdM && syaw < kMaxYawStdRad;
  const bool valid = p.valid && p.pose.allFinite() && p.covariance.allFinite() && std_fits;
  if (p.valid && !std_fits) ++counters_.pose_std_beyond_field;
  Emit(messages::RimodoPose{valid ? p.pose.x() : 0.0, valid ? p.pose.y() : 0.0, valid ? p.pose.z() : 0.0, valid}, t_ns,
       out);
  Emit(messages::RimodoPoseStd{valid ? sx : big, valid ? sy : big, valid ? syaw : big}, t_ns, out);
  Emit(messages::RimodoPoseCov{valid ? Correlation(p.covariance(0, 1), sx, sy) : 0.0,
                               valid ? Correlation(p.covariance(0, 2), sx, syaw) : 0.0,
                               valid ? Correlation(p.covariance(1, 2), sy, syaw) : 0.0},
       t_ns, out);
  EmitOdom(t_ns, out);
}

void Pipeline::EmitOdom(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const estimator::PoseEstimate o = estimator_.Odom(t_ns);
  // RIMODO_ODOM's 24-bit fields end at 16.7 km from the start: beyond, it is not VALID (a
  // classic frame has no room for more at 2 mm).
  constexpr double kMaxOdomM = 16777.0;
  const double sx = std::sqrt(std::max(0.0, o.covariance(0, 0))), sy = std::sqrt(std::max(0.0, o.covariance(1, 1)));
  const double syaw = std::sqrt(std::max(0.0, o.covariance(2, 2)));
  // Nor is it VALID once its std is beyond what RIMODO_ODOM_COV and RIMODO_ODOM_YAW can carry:
  // a clipped std claims more than the estimate knows (swapped wheels on the e2o: the error grew
  // to 787 m under a std sent as 81.9 m, VALID).
  const bool std_fits = sx < kMaxOdomStdM && sy < kMaxOdomStdM && syaw < kMaxYawStdRad;
  const bool valid = o.valid && o.pose.allFinite() && o.covariance.allFinite() && std::abs(o.pose.x()) < kMaxOdomM &&
                     std::abs(o.pose.y()) < kMaxOdomM && std_fits;
  if (o.valid && !std_fits) ++counters_.odom_std_beyond_field;
  Emit(messages::RimodoOdom{valid ? o.pose.x() : 0.0, valid ? o.pose.y() : 0.0, valid}, t_ns, out);
  Emit(messages::RimodoOdomYaw{valid ? o.pose.z() : 0.0, valid ? syaw : kMaxYawStdRad,
                               valid ? std::min(o.distance_m, 65535.0) : 0.0, valid},
       t_ns, out);
  Emit(messages::RimodoOdomCov{valid ? sx : kMaxOdomStdM, valid ? sy : kMaxOdomStdM,
                               valid ? Correlation(o.covariance(0, 1), sx, sy) : 0.0,
                               valid ? Correlation(o.covariance(0, 2), sx, syaw) : 0.0,
                               valid ? Correlation(o.covariance(1, 2), sy, syaw) : 0.0},
       t_ns, out);
}

void Pipeline::EmitOrigin(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  const auto map_odom = estimator_.MapFromOdom(t_ns);
  Emit(map_odom ? messages::RimodoMapOdom{map_odom->x(), map_odom->y(), map_odom->z(), true} : messages::RimodoMapOdom{},
       t_ns, out);
  const auto& f = estimator_.frame();
  if (!f) {
    Emit(messages::RimodoOrigin{}, t_ns, out);
    return;
  }
  Emit(messages::RimodoOrigin{true, f->zone(), f->northp(), f->lat0_deg(), f->lon0_deg()}, t_ns, out);
}

void Pipeline::EmitStatus(can::TimeNs t_ns, std::vector<can::TimedFrame>* out) {
  // Every change of the integrity verdict is a log line (the journal's record of what was
  // believed), a configuration that does not fit the car an error that names the likely cause.
  if (const estimator::SpeedIntegrity& ig = estimator_.integrity(); ig.fault() != logged_fault_) {
    if (ig.fault() == estimator::SpeedFault::kConfiguration) {
      spdlog::error("configuration check failed: {} (speed not VALID until restarted with a fitting config)",
                    ig.configuration_error());
    } else if (ig.fault() == estimator::SpeedFault::kNone) {
      spdlog::info("integrity: all speed sources agree again ({:.3f} s)", static_cast<double>(t_ns) * 1e-9);
    } else {
      spdlog::warn("integrity: {} ({:.3f} s){}", estimator::ToString(ig.fault()), static_cast<double>(t_ns) * 1e-9,
                   ig.speed_trusted() ? "" : ": speed not VALID");
    }
    logged_fault_ = ig.fault();
  }
  estimator::EstimatorState state = estimator_.State(t_ns);
  const estimator::SpeedEstimate speed = estimator_.Speed(t_ns);
  std::array<Health, static_cast<size_t>(Input::kCount)> h{};  // the first five are published
  bool any_lost = false;
  for (size_t i = 0; i < h.size(); ++i) {
    h[i] = InputHealth(static_cast<Input>(i), t_ns);
    // An input that was there and is now stale or invalid degrades the service.
    if (static_cast<Input>(i) == Input::kCommand || static_cast<Input>(i) == Input::kYawRate) continue;
    any_lost |= h[i] == Health::kInvalid || (h[i] == Health::kStale);
  }
  // A receiver that speaks but is wrong: its fixes disputed by the graph (two in a row beyond its
  // gate) or its Doppler speed outvoted by the wheels and the speedometer. Its frames are fine,
  // its data are not (a fix 50 m or 10 km away was gated while HEALTH_GNSS said ok).
  constexpr size_t kGnssHealth = static_cast<size_t>(Input::kGnss);
  if (h[kGnssHealth] == Health::kOk &&
      (estimator_.localizer().disputed() || estimator_.integrity().fault() == estimator::SpeedFault::kGnssSpeed)) {
    h[kGnssHealth] = Health::kInvalid;
    any_lost = true;
  }
  // So does an interface that is down or a controller in bus-off.
  any_lost |= io_.link_down || WorstBusState() == can::BusState::kBusOff;
  // The yaw-rate sensor: its frames may be fine and its rate wrong (a stuck or drifting sensor,
  // yaw_rate_check.h). Where it is the heading, or one of the fused heading's, its loss degrades
  // the service.
  constexpr size_t kYawRateHealth = static_cast<size_t>(Input::kYawRate);
  if (h[kYawRateHealth] == Health::kOk && estimator_.yaw_rate_check().faulted()) h[kYawRateHealth] = Health::kInvalid;
  const bool heading_uses_yaw_rate = config_.estimator.heading == estimator::HeadingSource::kYawRate ||
                                     config_.estimator.heading == estimator::HeadingSource::kFused;
  if (heading_uses_yaw_rate && (h[kYawRateHealth] == Health::kInvalid || h[kYawRateHealth] == Health::kStale)) {
    any_lost = true;
  }
  if (state == estimator::EstimatorState::kRunning && any_lost) state = estimator::EstimatorState::kDegraded;
  messages::RimodoStatusHealth health{static_cast<int>(state), static_cast<int>(h[0]), static_cast<int>(h[1]),
                                      static_cast<int>(h[2]), static_cast<int>(h[3]), static_cast<int>(h[4]),
                                      static_cast<double>(std::min<uint64_t>(counters_.dropped(), 65535)),
                                      speed.valid ? std::min(speed.accel_std_mps2, 2.55) : 2.55,
                                      static_cast<int>(estimator_.integrity().fault())};
  health.health_yaw_rate = static_cast<int>(h[kYawRateHealth]);
  Emit(health, t_ns, out);
  const auto l = estimator_.Calibration(estimator::Wheel::kLeft);
  const auto r = estimator_.Calibration(estimator::Wheel::kRight);
  Emit(messages::RimodoStatusWheel{messages::Side::kLeft, l.gyro_bias_z_radps, l.radius_m}, t_ns, out);
  Emit(messages::RimodoStatusWheel{messages::Side::kRight, r.gyro_bias_z_radps, r.radius_m}, t_ns, out);
  const estimator::SpeedCalibration c = estimator_.SpeedCalibrationState();
  Emit(messages::RimodoStatusSpeed{c.speedometer_scale, c.speedometer_scale_std, c.wheel_ratio_error, l.saturated,
                                   r.saturated, c.wheels_disagree, c.speedometer_disagree,
                                   std::clamp(c.speedometer_delay_s * 1000.0, 0.0, 255.0)},
       t_ns, out);
  auto sat = [](uint64_t v, uint64_t max) { return static_cast<double>(std::min(v, max)); };
  Emit(messages::RimodoStatusIo{static_cast<int>(WorstBusState()), io_.link_down, sat(io_.link_outages, 255),
                                sat(io_.kernel_dropped, 65535), sat(io_.tx_dropped, 65535)},
       t_ns, out);
}

}  // namespace rimodo::service

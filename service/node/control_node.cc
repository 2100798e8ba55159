#include "service/node/control_node.h"

#include <algorithm>
#include <cmath>

#include "estimator/local_frame.h"
#include "estimator/odometry_estimator.h"

namespace rimodo::service {
namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

// The gate's copies of rimodo's enumerations (control/ depends on common only) match them.
using control::RimodoState;
using control::SpeedSource;
using estimator::EstimatorState;
static_assert(static_cast<int>(SpeedSource::kNone) == static_cast<int>(estimator::SpeedSource::kNone));
static_assert(static_cast<int>(SpeedSource::kWheelImu) == static_cast<int>(estimator::SpeedSource::kWheelImu));
static_assert(static_cast<int>(SpeedSource::kSpeedometer) == static_cast<int>(estimator::SpeedSource::kSpeedometer));
static_assert(static_cast<int>(SpeedSource::kFused) == static_cast<int>(estimator::SpeedSource::kFused));
static_assert(static_cast<int>(SpeedSource::kOneWheelFused) == static_cast<int>(estimator::SpeedSource::kOneWheelFused));
static_assert(static_cast<int>(SpeedSource::kOneWheel) == static_cast<int>(estimator::SpeedSource::kOneWheel));
static_assert(static_cast<int>(RimodoState::kInit) == static_cast<int>(EstimatorState::kInit));
static_assert(static_cast<int>(RimodoState::kCalibrating) == static_cast<int>(EstimatorState::kCalibrating));
static_assert(static_cast<int>(RimodoState::kRunning) == static_cast<int>(EstimatorState::kRunning));
static_assert(static_cast<int>(RimodoState::kDegraded) == static_cast<int>(EstimatorState::kDegraded));
static_assert(static_cast<int>(RimodoState::kFault) == static_cast<int>(EstimatorState::kFault));

// What a decoded frame of a wanted message is worth to the controllers (see control_node.h).
enum class Receipt { kUse, kCorrupt, kUnprotected, kRepeated, kJump, kSyncing };
}  // namespace

const char* ToString(ControlInput input) {
  switch (input) {
    case ControlInput::kSpeed: return "speed";
    case ControlInput::kPose: return "pose";
    case ControlInput::kOrigin: return "origin";
    case ControlInput::kDbwState: return "dbw_state";
    case ControlInput::kSetpoint: return "setpoint";
    case ControlInput::kSpeedometer: return "speedometer";
    case ControlInput::kStatus: return "status";
    case ControlInput::kOdom: return "odom";
    case ControlInput::kOdomYaw: return "odom_yaw";
    case ControlInput::kMapOdom: return "map_odom";
    case ControlInput::kCount: break;
  }
  return "?";
}

const char* ToString(PathFrame frame) {
  switch (frame) {
    case PathFrame::kStart: return "start";
    case PathFrame::kMap: return "map";
  }
  return "?";
}

Status ControlNodeOptions::Check() const {
  if (Status s = loop.Check(); !s.ok()) return s;
  if (Status s = health.Check(); !s.ok()) return s;
  if (Status s = anchor.Check(); !s.ok()) return s;
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) return MakeError(ErrorKind::kConfig, "control.rate_hz: must be > 0, got " + std::to_string(rate_hz));
  if (!(speedometer_accel_tau_s > 0.0) || !std::isfinite(speedometer_accel_tau_s)) {
    return MakeError(ErrorKind::kConfig, "control node: speedometer_accel_tau_s must be > 0, got " + std::to_string(speedometer_accel_tau_s));
  }
  return Status::Ok();
}

Expected<std::unique_ptr<ControlNode>> ControlNode::Create(const ControlNodeOptions& options,
                                                           const dbc::Database& rimodo_dbc,
                                                           const dbc::Database& vehicle_dbc,
                                                           std::optional<control::Path> path,
                                                           PathFrame path_frame) {
  if (Status s = options.Check(); !s.ok()) return MakeError(ErrorKind::kConfig, s.message());
  messages::CatalogOptions co;
  co.speedometer_message = options.speedometer_message;
  co.speedometer_signal = options.speedometer_signal;
  co.require_dbw = true;
  auto catalog = messages::Catalog::Bind(rimodo_dbc, vehicle_dbc, co);
  if (!catalog) return MakeError(catalog.kind(), catalog.error());
  if (options.secoc_require && !options.secoc_key) {
    return MakeError(ErrorKind::kConfig, "security.require: no key loaded (security.key_file)");
  }
  auto node = std::unique_ptr<ControlNode>(
      new ControlNode(options, rimodo_dbc, vehicle_dbc, std::move(catalog).value(), std::move(path), path_frame));
  if (options.secoc_require) {
    auto directory = dbc::SecOcDirectory::Build(rimodo_dbc);
    if (!directory) return MakeError(ErrorKind::kConfig, directory.error());
    if (directory->empty()) {
      return MakeError(ErrorKind::kConfig, "security.require: the rimodo DBC authenticates no message (attribute SecOC)");
    }
    auto cmac = dbc::Cmac::Create(*options.secoc_key);
    if (!cmac) return MakeError(cmac.error());
    node->secoc_ = std::make_unique<dbc::SecOcDirectory>(std::move(*directory));
    node->gate_ = std::make_unique<can::SecOcGate>(*node->secoc_, std::move(*cmac), can::SecOcGate::Options{});
  }
  return node;
}

ControlNode::ControlNode(const ControlNodeOptions& options, const dbc::Database& rimodo_dbc,
                         const dbc::Database& vehicle_dbc, messages::Catalog catalog, std::optional<control::Path> path,
                         PathFrame path_frame)
    : options_(options),
      rimodo_dbc_(rimodo_dbc),
      vehicle_dbc_(vehicle_dbc),
      catalog_(std::move(catalog)),
      rimodo_rx_(rimodo_dbc),
      vehicle_rx_(vehicle_dbc),
      tx_(vehicle_dbc),
      inputs_(static_cast<size_t>(ControlInput::kCount), options.health),
      loop_(options.loop, path),
      path_active_(path.has_value()),
      path_frame_(path_frame),
      anchor_(options.anchor) {
  using messages::MessageId;
  const std::pair<MessageId, ControlInput> inputs[] = {
      {MessageId::kRimodoSpeed, ControlInput::kSpeed},   {MessageId::kRimodoPose, ControlInput::kPose},
      {MessageId::kRimodoOrigin, ControlInput::kOrigin}, {MessageId::kDbwState, ControlInput::kDbwState},
      {MessageId::kCruiseSetpoint, ControlInput::kSetpoint}, {MessageId::kSpeedometer, ControlInput::kSpeedometer},
      {MessageId::kRimodoStatus, ControlInput::kStatus}, {MessageId::kRimodoOdom, ControlInput::kOdom},
      {MessageId::kRimodoOdomYaw, ControlInput::kOdomYaw}, {MessageId::kRimodoMapOdom, ControlInput::kMapOdom}};
  for (const auto& [id, input] : inputs) inputs_.SetPeriodFromDbc(static_cast<size_t>(input), *catalog_.message(id));
}

std::vector<std::pair<uint32_t, bool>> ControlNode::InputIds() const {
  using messages::MessageId;
  std::vector<std::pair<uint32_t, bool>> ids;
  for (MessageId id : {MessageId::kRimodoSpeed, MessageId::kRimodoPose, MessageId::kRimodoOrigin, MessageId::kDbwState,
                       MessageId::kCruiseSetpoint, MessageId::kSpeedometer, MessageId::kRimodoStatus,
                       MessageId::kRimodoOdom, MessageId::kRimodoOdomYaw, MessageId::kRimodoMapOdom}) {
    if (const dbc::Message* m = catalog_.message(id)) ids.emplace_back(m->id, m->is_extended);
  }
  if (gate_) {  // the authenticators of what it reads
    for (const auto& e : secoc_->entries()) {
      const std::pair<uint32_t, bool> auth{e.auth->id, e.auth->is_extended};
      if (std::find(ids.begin(), ids.end(), std::make_pair(e.message->id, e.message->is_extended)) != ids.end() &&
          std::find(ids.begin(), ids.end(), auth) == ids.end()) {
        ids.push_back(auth);
      }
    }
  }
  return ids;
}

void ControlNode::OnFrame(const can::TimedFrame& tf) {
  ++counters_.frames_in;
  if (!gate_) {
    OnFrameChecked(tf);
    return;
  }
  gate_->Pass(tf, [this](const can::TimedFrame& f) { OnFrameChecked(f); });
  const can::SecOcGateCounters& g = gate_->counters();
  counters_.unauthenticated = g.unauthenticated;
  counters_.bad_mac = g.bad_mac + g.bad_auth_frame;
  counters_.replayed_auth = g.replayed;
}

void ControlNode::OnFrameChecked(const can::TimedFrame& tf) {
  using messages::MessageId;
  const dbc::Message* rm = rimodo_dbc_.FindMessage(tf.frame.id, tf.frame.extended);
  const dbc::Message* vm = rm ? nullptr : vehicle_dbc_.FindMessage(tf.frame.id, tf.frame.extended);
  const std::optional<MessageId> id = catalog_.Identify(rm ? rm : vm);
  if (!id) return;
  std::optional<ControlInput> input;
  switch (*id) {
    case MessageId::kRimodoSpeed: input = ControlInput::kSpeed; break;
    case MessageId::kRimodoPose: input = ControlInput::kPose; break;
    case MessageId::kRimodoOrigin:
      if (geo_path_) input = ControlInput::kOrigin;
      break;
    case MessageId::kDbwState: input = ControlInput::kDbwState; break;
    case MessageId::kCruiseSetpoint: input = ControlInput::kSetpoint; break;
    case MessageId::kSpeedometer: input = ControlInput::kSpeedometer; break;
    case MessageId::kRimodoStatus: input = ControlInput::kStatus; break;
    case MessageId::kRimodoOdom: input = ControlInput::kOdom; break;
    case MessageId::kRimodoOdomYaw: input = ControlInput::kOdomYaw; break;
    case MessageId::kRimodoMapOdom: input = ControlInput::kMapOdom; break;
    default: break;
  }
  if (!input) return;  // not wanted
  auto d = rm ? rimodo_rx_.Decode(tf.frame) : vehicle_rx_.Decode(tf.frame);
  if (!d) return;
  // The estimator's rules (can/input_monitor.h): the frame's length and E2E, then its COUNTER
  // after AUTOSAR E2E profile 1 (repeated: discarded; up to health.max_delta_counter: used; beyond:
  // discarded until health.sync_frames in sequence), for the input's health and the receipt alike.
  const size_t in = static_cast<size_t>(*input);
  const can::FrameVerdict verdict = inputs_.Sequence(in, can::Judge(tf.frame, *d), d->counter_gap, tf.t_ns);
  inputs_.OnFrame(in, verdict, tf.t_ns);
  Receipt receipt = Receipt::kUse;
  switch (verdict) {
    case can::FrameVerdict::kOk: break;
    case can::FrameVerdict::kCounterJump: counters_.frames_lost += d->counter_gap - 1; break;
    case can::FrameVerdict::kBadCrc:
    case can::FrameVerdict::kTooShort:
    case can::FrameVerdict::kTooLong: receipt = Receipt::kCorrupt; break;
    case can::FrameVerdict::kRepeated: receipt = Receipt::kRepeated; break;
    case can::FrameVerdict::kWrongSequence: receipt = Receipt::kJump; break;
    case can::FrameVerdict::kSyncing: receipt = Receipt::kSyncing; break;
  }
  // Only the car's speedometer may come without E2E (CatalogOptions::require_e2e checked the rest
  // at start-up; this holds should a codec ever not find the layout).
  if (receipt == Receipt::kUse && d->e2e == can::E2eResult::kUnprotected && *id != MessageId::kSpeedometer) {
    receipt = Receipt::kUnprotected;
  }
  switch (receipt) {
    case Receipt::kUse: break;
    case Receipt::kCorrupt: ++counters_.bad_e2e; break;
    case Receipt::kUnprotected: ++counters_.unprotected; break;
    case Receipt::kRepeated: ++counters_.repeated; return;  // discarded: nothing new
    case Receipt::kJump: ++counters_.counter_jumps; return;  // discarded until in sequence again
    case Receipt::kSyncing: ++counters_.syncing; return;     // a new sequence, used from its health.sync_frames-th frame
  }
  const bool ok = receipt == Receipt::kUse;
  if (ok) ++counters_.frames_used;
  Use(*id, *d, ok, tf.t_ns);
}

void ControlNode::Use(messages::MessageId id, const can::DecodedFrame& d, bool ok, control::TimeNs t) {
  using messages::MessageId;
  const bool rimodo_speed = options_.speed_source == ControlNodeOptions::SpeedSource::kRimodo;
  if (id == MessageId::kRimodoSpeed && rimodo_speed) {
    // A corrupt frame marks the input corrupt (the gate ramps down); its values are not taken.
    in_.speed.t_ns = t;
    in_.speed.e2e_ok = ok;
    speed_corrupt_ |= !ok;
    in_.speed.from_rimodo = true;
    if (ok) {
      const auto s = catalog_.Decode<messages::RimodoSpeed>(d);
      in_.speed.speed_mps = s ? s->speed_mps : NAN;
      in_.speed.valid = s && s->valid;
      in_.speed.source = static_cast<control::SpeedSource>(s ? s->source : 0);
      in_.speed.speed_std_mps = s ? s->speed_std_mps : NAN;
      in_.accel_mps2 = s ? s->accel_mps2 : 0.0;
    }
  } else if (id == MessageId::kRimodoStatus) {
    // Page 0 only (the other pages lack its signals); a corrupt one is not taken.
    if (!ok) return;
    const auto h = catalog_.Decode<messages::RimodoStatusHealth>(d);
    if (!h) return;
    in_.status.t_ns = t;
    in_.status.state = static_cast<control::RimodoState>(h->state);
    auto lost = [](int health) {
      return health == static_cast<int>(can::InputHealth::kStale) || health == static_cast<int>(can::InputHealth::kInvalid);
    };
    in_.status.speed_input_lost = lost(h->health_gyro_l) || lost(h->health_gyro_r) || lost(h->health_speedometer);
    in_.status.present = true;
  } else if (id == MessageId::kRimodoOrigin) {
    // rimodo's frame, once: the WGS84 path in it (the origin never moves while rimodo runs).
    const auto o = ok ? catalog_.Decode<messages::RimodoOrigin>(d) : Expected<messages::RimodoOrigin>(MakeError("corrupt"));
    if (!o || !o->valid) return;
    auto frame = estimator::LocalFrame::At(o->lat_deg, o->lon_deg);
    if (!frame) return;
    std::vector<Eigen::Vector2d> local;
    for (const Eigen::Vector2d& ll : *geo_path_) {
      if (auto p = frame->ToLocal(ll.x(), ll.y())) local.push_back(*p);
    }
    auto path = control::Path::FromPoints(std::move(local));
    geo_path_.reset();
    if (!path) return;
    SetPath(std::move(*path), PathFrame::kMap);
  } else if (id == MessageId::kRimodoPose) {
    // A corrupt pose is an invalid one (its values are kept: it is the time that says it is not new).
    const auto p = ok ? catalog_.Decode<messages::RimodoPose>(d) : Expected<messages::RimodoPose>(MakeError("corrupt"));
    map_pose_.t_ns = t;
    map_pose_.valid = ok && p && p->valid;
    if (ok) map_pose_.value = p ? Eigen::Vector3d(p->x_m, p->y_m, p->yaw_rad) : Eigen::Vector3d::Constant(NAN);
  } else if (id == MessageId::kRimodoOdom) {
    const auto p = ok ? catalog_.Decode<messages::RimodoOdom>(d) : Expected<messages::RimodoOdom>(MakeError("corrupt"));
    odom_xy_.t_ns = t;
    odom_xy_.valid = ok && p && p->valid;
    if (ok) odom_xy_.value = p ? Eigen::Vector3d(p->x_m, p->y_m, 0.0) : Eigen::Vector3d::Constant(NAN);
  } else if (id == MessageId::kRimodoOdomYaw) {
    const auto p = ok ? catalog_.Decode<messages::RimodoOdomYaw>(d) : Expected<messages::RimodoOdomYaw>(MakeError("corrupt"));
    odom_yaw_.t_ns = t;
    odom_yaw_.valid = ok && p && p->valid;
    if (ok) odom_yaw_.value = p ? Eigen::Vector3d(0.0, 0.0, p->yaw_rad) : Eigen::Vector3d::Constant(NAN);
  } else if (id == MessageId::kRimodoMapOdom) {
    const auto p = ok ? catalog_.Decode<messages::RimodoMapOdom>(d) : Expected<messages::RimodoMapOdom>(MakeError("corrupt"));
    map_odom_.t_ns = t;
    map_odom_.valid = ok && p && p->valid;
    if (ok) map_odom_.value = p ? Eigen::Vector3d(p->x_m, p->y_m, p->yaw_rad) : Eigen::Vector3d::Constant(NAN);
    map_odom_new_ = map_odom_.valid && map_odom_.value.allFinite();
  } else if (id == MessageId::kDbwState) {
    in_.dbw.t_ns = t;
    in_.dbw.e2e_ok = ok;
    if (!ok) return;
    const auto st = catalog_.Decode<messages::DbwState>(d);
    if (!st) return;
    in_.dbw.engaged = st->engaged;
    in_.dbw.brake_pedal = st->brake_pedal;
    in_.dbw.accel_pedal = st->accel_pedal;
    in_.dbw.steer_override = st->steer_override;
    in_.dbw.fault = st->fault;
  } else if (id == MessageId::kCruiseSetpoint) {
    if (!ok) return;  // a corrupt set point is not a set point (counted)
    const auto sp = catalog_.Decode<messages::CruiseSetpoint>(d);
    in_.setpoint.present = true;
    in_.setpoint.t_ns = t;
    in_.setpoint.set_speed_mps = sp ? sp->set_speed_mps : NAN;
    in_.setpoint.engage = sp && sp->engage;
    in_.setpoint.cancel = sp && sp->cancel;
  } else if (id == MessageId::kSpeedometer && !rimodo_speed) {
    const auto kph = ok ? catalog_.Decode<messages::Speedometer>(d) : Expected<messages::Speedometer>(MakeError("corrupt"));
    in_.speed.t_ns = t;
    in_.speed.e2e_ok = ok;
    in_.speed.from_rimodo = false;  // no SOURCE, SPEED_STD_MPS or RIMODO_STATUS to judge
    if (!kph) return;
    // The middle of the 1 km/h interval (0 below 1 km/h), and a low-passed difference for the
    // acceleration.
    const double v = kph->speed_kph < 1.0 ? 0.0 : (kph->speed_kph + 0.5) / 3.6;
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

template <typename T>
void ControlNode::Emit(const T& message, can::TimeNs now_ns, std::vector<can::TimedFrame>* out) {
  auto f = catalog_.Encode(message, tx_);
  if (!f) {
    ++counters_.encode_errors;
    return;
  }
  out->push_back(can::TimedFrame{now_ns, "", *f});
  ++counters_.commands_out;
}

// The pose the controller steers on, in the path's frame (control_node.h: PoseFrame, PathFrame).
// While control is not engaged the path is placed exactly at every step, so that it is placed at
// the engagement's pose (kStart) or by the newest T_map_odom (kMap on the odom pose); once engaged
// a start path stays where it was put and a map path follows RIMODO_MAP_ODOM through the anchor's
// smoothing. Without a path the pose goes through as received.
void ControlNode::TrackedPose(can::TimeNs now_ns) {
  const bool odom = options_.pose_frame == ControlNodeOptions::PoseFrame::kOdom;
  Received src = map_pose_;
  if (odom) {
    src.t_ns = std::min(odom_xy_.t_ns, odom_yaw_.t_ns);
    src.value = Eigen::Vector3d(odom_xy_.value.x(), odom_xy_.value.y(), odom_yaw_.value.z());
    src.valid = odom_xy_.valid && odom_yaw_.valid;
  }
  in_.pose.t_ns = src.t_ns;
  const bool usable = src.valid && src.value.allFinite();
  if (!path_active_) {
    in_.pose.pose = src.value;
    in_.pose.valid = usable;
    return;
  }
  std::optional<Eigen::Vector3d> exact;
  if (path_frame_ == PathFrame::kStart) {
    if (usable) exact = control::InversePose(src.value);
  } else if (!odom) {
    exact = Eigen::Vector3d::Zero();  // the map pose is in the path's frame
  } else if (map_odom_.valid && map_odom_.value.allFinite()) {
    exact = map_odom_.value;
  }
  if (!loop_.engaged() || !anchor_.anchored()) {
    if (exact) {
      anchor_.Reset(*exact, now_ns);
    } else {
      anchor_.Clear();
    }
  } else if (path_frame_ == PathFrame::kMap && odom && map_odom_new_) {
    anchor_.Offer(map_odom_.value);
  }
  map_odom_new_ = false;
  in_.pose.valid = usable && anchor_.anchored();
  in_.pose.pose = in_.pose.valid ? anchor_.Step(src.value, now_ns) : Eigen::Vector3d::Constant(NAN);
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
  TrackedPose(now_ns);
  last_ = loop_.Step(in_, dt);
  in_.speed.e2e_ok = e2e_ok;
  const control::LongCommand& l = last_.longitudinal;
  Emit(messages::DbwLongCmd{l.enable, static_cast<int>(l.state), l.accel_mps2, l.enable ? l.pedals.throttle_pct : 0.0,
                            l.enable ? l.pedals.brake_pct : 0.0},
       now_ns, out);
  const control::SteerCommand& st = last_.steer;
  Emit(messages::DbwSteerCmd{st.enable, st.steer_rad * kRadToDeg, st.curvature_1pm}, now_ns, out);
  return last_;
}

}  // namespace rimodo::service

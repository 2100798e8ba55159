#include "service/simulation/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include <GeographicLib/LocalCartesian.hpp>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/e2e.h"
#include "service/node/databases.h"
#include "service/node/pipeline.h"
#include "service/simulation/stream_fault_injector.h"
#include "sim/scenario.h"
#include "sim/dbw_car.h"
#include "sim/vehicle_simulator.h"

namespace rimodo::service {
namespace {

constexpr int64_t kEpochNs = 1'700'000'000'000'000'000LL;
constexpr double kStep = 0.005;        // the loop's time step: sensors, pipeline, faults
constexpr int kControlEvery = 4;       // 50 Hz control
constexpr double kSettleS = 15.0;      // after engaging: from here on the speed is scored
static_assert(static_cast<int>(control::Disengagement::kCount) <= 32, "the result's reason bits");

int64_t Stamp(double t_s) { return kEpochNs + static_cast<int64_t>(std::llround(t_s * 1e9)); }

// A scenario's path as waypoints every half metre, as far as its drive goes.
Expected<std::vector<Eigen::Vector2d>> TrackWaypoints(const std::string& name, Eigen::Vector3d* start) {
  auto scenario = sim::FindScenario(name);
  if (!scenario) return MakeError(ErrorKind::kUsage, "sim --closed-loop: track: " + scenario.error());
  const sim::VehicleSimulator drive(*scenario);
  std::vector<Eigen::Vector2d> pts;
  double next = 0.0;
  for (const sim::TruthState& s : drive.states()) {
    if (s.distance_m + 1e-9 < next) continue;
    pts.emplace_back(s.x_m, s.y_m);
    next += 0.5;
  }
  *start = Eigen::Vector3d(drive.states().front().x_m, drive.states().front().y_m, drive.states().front().yaw_rad);
  if (pts.size() < 2) return MakeError(ErrorKind::kUsage, "sim --closed-loop: track " + name + ": no path");
  return pts;
}

}  // namespace

ServiceConfig SimulatedE2oConfig() {
  ServiceConfig c;
  const sim::Scenario car = *sim::FindScenario("e2o-urban");
  c.estimator.track_m = car.track_m;
  c.estimator.left.radius_m = c.estimator.right.radius_m = car.wheel_radius_m;
  c.estimator.wheel_accel_std_radps2 = 6.0;
  c.heading_source = "yaw_rate";
  c.estimator.heading = estimator::HeadingSource::kYawRate;
  return c;
}

Expected<ClosedLoopResult> RunClosedLoop(const ClosedLoopOptions& o, const ServiceConfig& config,
                                         const ControlNodeOptions& control) {
  auto dbs = LoadDatabases(config, {.require_dbw = true});  // the config's DBCs (built-in by default), checked as for `rimodo run`
  if (!dbs) return MakeError(dbs.kind(), dbs.error());
  const dbc::Database* rdb = &(*dbs)->rimodo;
  const dbc::Database* vdb = &(*dbs)->vehicle;
  const sim::Scenario car = *sim::FindScenario("e2o-urban");  // the e2o: radius, track, where on Earth

  // The path (ENU about the scenario's origin) and the start pose.
  Eigen::Vector3d start(0.0, 0.0, 0.0);
  std::vector<Eigen::Vector2d> loop_enu;
  const bool tracking = !o.track.empty();
  if (tracking) {
    auto pts = TrackWaypoints(o.track, &start);
    if (!pts) return MakeError(pts.kind(), pts.error());
    loop_enu = std::move(*pts);
  }

  const double t_engage = o.standstill_s, t_end = o.standstill_s + o.duration_s;
  sim::DbwCar::Options caro;
  caro.seed = o.seed;
  caro.x_m = start[0];
  caro.y_m = start[1];
  caro.yaw_rad = start[2];
  caro.set_speed_mps = o.set_speed_mps;
  caro.engage_at_s = t_engage;
  caro.brake_at_s = o.brake_at_s >= 0.0 ? t_engage + o.brake_at_s : -1.0;
  caro.nan_setpoint_at_s = o.nan_setpoint_at_s >= 0.0 ? t_engage + o.nan_setpoint_at_s : -1.0;
  // The options are checked once here (Pipeline and ControlNode::Create check theirs too).
  ControlNodeOptions co = control;
  co.speed_source = o.speed_source;
  co.loop.set_speed_mps = o.set_speed_mps;
  co.loop.auto_engage = false;
  co.loop.steering = tracking;
  for (Status s : {car.Check(), caro.plant.Check(), config.Check(), co.loop.Check()}) {
    if (!s.ok()) return MakeError("sim --closed-loop: " + s.message());
  }
  sim::DbwCar dbw_car(car, caro, *rdb, *vdb);
  const sim::VehiclePlant& plant = dbw_car.plant();
  auto created = Pipeline::Create(config, *rdb, *vdb);
  if (!created) return MakeError(created.error());
  Pipeline& pipeline = **created;
  auto created_node = ControlNode::Create(co, *rdb, *vdb, std::nullopt);
  if (!created_node) return MakeError(created_node.error());
  ControlNode& node = **created_node;
  if (tracking && o.track_frame == ClosedLoopOptions::TrackFrame::kStart) {
    // The path relative to the car's start pose (x ahead, y to the left), as a planner on the car
    // would give it: the node places it at the pose where control engages.
    const Eigen::Rotation2Dd to_start(-start[2]);
    std::vector<Eigen::Vector2d> rel;
    for (const Eigen::Vector2d& p : loop_enu) rel.push_back(to_start * (p - start.head<2>()));
    auto path = control::Path::FromPoints(std::move(rel));
    if (!path) return MakeError(path.error());
    node.SetPath(std::move(*path), PathFrame::kStart);
  } else if (tracking) {
    // The path in WGS84, as a map would give it: the node puts it in rimodo's frame when
    // RIMODO_ORIGIN comes.
    const GeographicLib::LocalCartesian enu(car.origin_lat_deg, car.origin_lon_deg, 0.0);
    std::vector<Eigen::Vector2d> lat_lon;
    for (const Eigen::Vector2d& p : loop_enu) {
      double lat, lon, h;
      enu.Reverse(p.x(), p.y(), 0.0, lat, lon, h);
      lat_lon.emplace_back(lat, lon);
    }
    node.SetGeodeticPath(std::move(lat_lon));
  }
  std::optional<can::CandumpWriter> bus;
  if (!o.bus_log.empty()) {
    auto w = can::CandumpWriter::Create(o.bus_log);
    if (!w) return MakeError(w.kind(), w.error());
    bus.emplace(std::move(*w));
  }
  std::ofstream truth_out;
  const GeographicLib::LocalCartesian truth_enu(car.origin_lat_deg, car.origin_lon_deg, 0.0);
  if (!o.truth_csv.empty()) {
    truth_out.open(o.truth_csv, std::ios::trunc);
    if (!truth_out) return MakeError(ErrorKind::kRuntime, "cannot create " + o.truth_csv.string());
    truth_out << "t_s,x_m,y_m,yaw_rad,speed_mps,lat_deg,lon_deg\n";
  }
  const dbc::Message* speed_msg = pipeline.catalog().message(messages::MessageId::kRimodoSpeed);
  const dbc::Message* status_msg = pipeline.catalog().message(messages::MessageId::kRimodoStatus);
  std::vector<sim::FaultSpec> sensor_faults = o.sensor_faults;
  for (sim::FaultSpec& f : sensor_faults) f.start_s += t_engage;
  auto injector = StreamFaultInjector::Create(pipeline.catalog(), std::move(sensor_faults));
  if (!injector) return MakeError(injector.kind(), "sim --closed-loop: " + injector.error());
  can::MessageCodec rimodo_rx(*rdb);  // what rimodo says, for the result

  ClosedLoopResult res;
  std::vector<can::TimedFrame> outs, cmds;
  auto deliver = [&](const can::TimedFrame& tf) {
    if (bus) bus->Write(tf);
    ++res.frames;
  };
  auto fault_on = [&](double at, double t) { return at >= 0.0 && t >= t_engage + at; };
  double first_fault = 1e18;
  for (double at : {o.brake_at_s, o.stale_speed_at_s, o.bad_crc_at_s, o.nan_setpoint_at_s}) {
    if (at >= 0.0) first_fault = std::min(first_fault, t_engage + at);
  }
  for (const sim::FaultSpec& f : o.sensor_faults) first_fault = std::min(first_fault, t_engage + f.start_s);
  auto said = [&](const can::TimedFrame& out, double ts) {
    if (ts < first_fault || (out.frame.id != speed_msg->id && out.frame.id != status_msg->id)) return;
    auto d = rimodo_rx.Decode(out.frame);
    if (!d) return;
    if (out.frame.id == speed_msg->id) {
      if (auto s = pipeline.catalog().Decode<messages::RimodoSpeed>(*d)) {
        res.rimodo_sources_after_fault |= 1u << (s->source & 31);
        if (s->valid && ts >= first_fault + 0.3) {
          ++res.valid_frames_after_fault;
          const double truth = plant.state().speed_mps;  // at most a step (5 ms) old
          if (std::abs(s->speed_mps - truth) > std::max(3.0 * s->speed_std_mps, 0.05)) ++res.misleading_frames_after_fault;
        }
      }
    } else if (auto h = pipeline.catalog().Decode<messages::RimodoStatusHealth>(*d)) {
      res.rimodo_speed_faults_after_fault |= 1u << (h->speed_fault & 31);
      res.rimodo_states_after_fault |= 1u << (h->state & 31);
    }
  };
  // Scoring.
  double se = 0.0, peak = 0.0, ct_se = 0.0, ct_max = 0.0, pct_se = 0.0, pct_max = 0.0, v_sum = 0.0, v_min = 1e9, v_max = -1e9;
  uint64_t n = 0, ct_n = 0;
  double after_se = 0.0;
  uint64_t after_n = 0;
  std::vector<double> steady_v, steady_t;
  double pedal_var = 0.0;
  control::Pedals prev_pedals;
  bool prev_brake = false;
  std::optional<control::Path> truth_path;
  if (tracking) truth_path = *control::Path::FromPoints(loop_enu);
  size_t truth_hint = 0;
  double prev_lat_accel = NAN, jerk_max = 0.0, reanchor_jerk_max = 0.0, last_reanchor_t = -1e9;
  uint64_t reanchors_seen = 0;
  double last_pose_ct = 0.0, remaining_m = 1e18;

  const int steps = static_cast<int>(std::ceil(t_end / kStep));
  // A frame on the bus into rimodo, and rimodo's outputs to the controller, with the injected faults.
  auto through_rimodo = [&](const can::TimedFrame& tf, double ts) {
    outs.clear();
    pipeline.Process(tf, &outs);
    for (can::TimedFrame& out : outs) {
      said(out, ts);
      if (out.frame.id == speed_msg->id) {
        if (fault_on(o.stale_speed_at_s, ts)) {
          deliver(out);
          continue;  // it never reaches the controller
        }
        if (fault_on(o.bad_crc_at_s, ts)) out.frame.data[0] ^= 0x5A;  // the CRC byte
      }
      deliver(out);
      node.OnFrame(out);
    }
  };
  for (int k = 1; k <= steps; ++k) {
    const double t = k * kStep;
    // The car's frames of this step (sensors, DBW state, set point), in time order, through rimodo;
    // rimodo's outputs to the controller, with the injected faults; the controller also sees the
    // car's own frames (DBW_STATE, CRUISE_SETPOINT, the speedometer for the comparison run).
    Status s = dbw_car.AdvanceTo(t, [&](double ts, const Expected<can::Frame>& f) -> Status {
      if (!f) return MakeError(f.kind(), f.error());
      const can::TimedFrame tf{Stamp(ts), "can0", injector->Apply(ts, *f)};
      deliver(tf);
      node.OnFrame(tf);
      through_rimodo(tf, ts);
      return Status::Ok();
    });
    if (!s.ok()) return MakeError(s.kind(), s.message());
    if (k % kControlEvery == 0) {
      // The controller, and its commands to the plant through their frames.
      cmds.clear();
      const control::ControlOutputs& ctl = node.Step(Stamp(t), &cmds);
      for (can::TimedFrame& c : cmds) {
        c.iface = "can0";
        deliver(c);
      }
      // rimodo reads the commands too: the car's acceleration as commanded is one of its checks.
      for (const can::TimedFrame& c : cmds) through_rimodo(c, t);
      for (const can::TimedFrame& c : cmds) dbw_car.OnFrame(c.frame, t);
      const control::Pedals pedals = dbw_car.commanded() ? ctl.longitudinal.pedals : control::Pedals{};
      if (ctl.disengaged != control::Disengagement::kNone) res.disengagements.push_back({t - t_engage, ctl.disengaged});
      if (t >= first_fault) {
        res.limited_after_fault |= 1u << static_cast<int>(ctl.limited);
        if (ctl.ramping) res.ramped_after_fault |= 1u << static_cast<int>(ctl.ramp_reason);
      }
      last_pose_ct = ctl.cross_track_m;
      if (node.anchor().reanchors() != reanchors_seen) {
        reanchors_seen = node.anchor().reanchors();
        last_reanchor_t = t;
      }
      // The truth's lateral jerk at the control rate, while the path is scored.
      const sim::TruthState& now = plant.state();
      const double lat_accel = now.speed_mps * now.yaw_rate_radps;
      if (truth_path && std::isfinite(prev_lat_accel) && t >= t_engage + 5.0 && t < first_fault &&
          node.loop().engaged() && remaining_m > 3.0) {
        const double jerk = std::abs(lat_accel - prev_lat_accel) / (kControlEvery * kStep);
        jerk_max = std::max(jerk_max, jerk);
        if (t - last_reanchor_t <= 2.0) reanchor_jerk_max = std::max(reanchor_jerk_max, jerk);
      }
      prev_lat_accel = lat_accel;
      if (t >= t_engage) {
        pedal_var += std::abs(pedals.throttle_pct - prev_pedals.throttle_pct) + std::abs(pedals.brake_pct - prev_pedals.brake_pct);
        const bool braking = pedals.brake_pct > 0.0;
        if (braking != prev_brake) ++res.pedal_switches;
        prev_brake = braking;
        prev_pedals = pedals;
      }
    }
    // Scoring on the truth.
    const sim::TruthState& st = plant.state();
    if (truth_out.is_open() && k % 2 == 0) {
      double lat, lon, h;
      truth_enu.Reverse(st.x_m, st.y_m, 0.0, lat, lon, h);
      const int64_t ns = Stamp(t);
      char line[200];
      std::snprintf(line, sizeof(line), "%lld.%06lld,%.4f,%.4f,%.5f,%.4f,%.9f,%.9f\n",
                    static_cast<long long>(ns / 1'000'000'000LL), static_cast<long long>((ns % 1'000'000'000LL) / 1000),
                    st.x_m, st.y_m, std::remainder(st.yaw_rad, 2.0 * M_PI), st.speed_mps, lat, lon);
      truth_out << line;
    }
    if (truth_path) {
      const control::Path::Projection p = truth_path->Project(Eigen::Vector2d(st.x_m, st.y_m), truth_hint, 20.0);
      truth_hint = p.segment;
      remaining_m = truth_path->length_m() - p.s_m;
      if (t >= t_engage + 5.0 && t < first_fault && node.loop().engaged() && remaining_m > 3.0) {
        ct_se += p.cross_track_m * p.cross_track_m;
        ct_max = std::max(ct_max, std::abs(p.cross_track_m));
        pct_se += last_pose_ct * last_pose_ct;
        pct_max = std::max(pct_max, std::abs(last_pose_ct));
        ++ct_n;
      }
    }
    // The speed is scored once settled, before any fault, and (on the loop) before the stop at its end.
    if (t >= t_engage + kSettleS && t < first_fault && remaining_m > 3.0) {
      const double e = st.speed_mps - o.set_speed_mps;
      se += e * e;
      peak = std::max(peak, std::abs(e));
      v_sum += st.speed_mps;
      v_min = std::min(v_min, st.speed_mps);
      v_max = std::max(v_max, st.speed_mps);
      steady_v.push_back(st.speed_mps);
      steady_t.push_back(t);
      ++n;
    }
    if (res.stopped_after_s < 0.0 && t >= first_fault && st.speed_mps <= 0.0) res.stopped_after_s = t - first_fault;
    if (t >= first_fault + 2.0 && node.loop().engaged()) {
      const double e = st.speed_mps - o.set_speed_mps;
      after_se += e * e;
      ++after_n;
    }
    if (t >= first_fault) {
      res.min_accel_after_fault_mps2 = std::min(res.min_accel_after_fault_mps2, st.accel_mps2);
      res.max_speed_after_fault_mps = std::max(res.max_speed_after_fault_mps, st.speed_mps);
    }
  }
  res.rimodo_command_checks = pipeline.estimator().integrity().counters().command_checks;
  res.rimodo_command_outvoted = pipeline.estimator().integrity().counters().command_outvoted;
  if (bus) {
    if (Status s = bus->Close(); !s.ok()) return MakeError(s.kind(), s.message());
  }
  if (truth_out.is_open()) {
    truth_out.flush();
    if (!truth_out) return MakeError(ErrorKind::kRuntime, "write error on " + o.truth_csv.string());
  }
  if (n > 0) {
    res.speed_rms_error_mps = std::sqrt(se / static_cast<double>(n));
    res.speed_peak_error_mps = peak;
    res.oscillation_amplitude_mps = 0.5 * (v_max - v_min);
    // The limit cycle's period: mean time between upward crossings of the mean speed, with a
    // hysteresis of half the amplitude so that noise on a steady speed does not count as cycles.
    const double mean = v_sum / static_cast<double>(n);
    const double h = 0.25 * (v_max - v_min);
    std::vector<double> ups;
    bool low = false;
    for (size_t i = 0; i < steady_v.size(); ++i) {
      if (steady_v[i] < mean - h) low = true;
      if (low && steady_v[i] > mean + h) {
        ups.push_back(steady_t[i]);
        low = false;
      }
    }
    if (ups.size() >= 2) res.oscillation_period_s = (ups.back() - ups.front()) / static_cast<double>(ups.size() - 1);
  }
  if (after_n > 0) res.speed_rms_error_after_fault_mps = std::sqrt(after_se / static_cast<double>(after_n));
  if (ct_n > 0) {
    res.cross_track_rms_m = std::sqrt(ct_se / static_cast<double>(ct_n));
    res.cross_track_max_m = ct_max;
    res.pose_cross_track_rms_m = std::sqrt(pct_se / static_cast<double>(ct_n));
    res.pose_cross_track_max_m = pct_max;
  }
  res.lateral_jerk_max_mps3 = jerk_max;
  res.reanchor_jerk_max_mps3 = reanchor_jerk_max;
  res.reanchors = node.anchor().reanchors();
  res.pedal_activity_pct_per_s = pedal_var / o.duration_s;
  res.distance_m = plant.state().distance_m;
  res.engaged_at_end = node.loop().engaged();
  res.final_speed_mps = plant.state().speed_mps;
  return res;
}

}  // namespace rimodo::service

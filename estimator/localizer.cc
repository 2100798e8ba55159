#include "estimator/localizer.h"

#include <cassert>
#include <cmath>
#include <string>

#include "estimator/dead_reckoning.h"

namespace rimodo::estimator {

Status Localizer::Options::Check() const {
  // Named by the config key that sets the field; "(not a config key)" for those set in code only.
  if (Status s = graph.Check(); !s.ok()) return s;
  if (Status s = odometry.Check(); !s.ok()) return s;
  for (auto [v, name] : {std::pair{gnss_white_std_m, "localization.gnss_white_std_m"},
                         {gate_chi2, "localization.gate_chi2"},
                         {gate_max_prediction_s, "Localizer::Options::gate_max_prediction_s (not a config key)"},
                         {min_node_spacing_s, "localization.min_node_spacing_s"},
                         {heading_max_age_s, "Localizer::Options::heading_max_age_s (not a config key)"},
                         {initial_yaw_std_rad, "Localizer::Options::initial_yaw_std_rad (not a config key)"},
                         {covariance_period_s, "localization.covariance_period_s"},
                         {course_min_speed_mps, "localization.course_min_speed_mps"},
                         {course_std_floor_rad, "Localizer::Options::course_std_floor_rad (not a config key)"},
                         {rtk_bias_time_s, "Localizer::Options::rtk_bias_time_s (not a config key)"},
                         {rtk_accuracy_floor_m, "Localizer::Options::rtk_accuracy_floor_m (not a config key)"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(compass_std_floor_rad > 0.0) || !std::isfinite(compass_std_floor_rad)) {
    return MakeError("localization.compass_std_floor_deg: must be > 0, got " + std::to_string(compass_std_floor_rad * 180.0 / M_PI));
  }
  if (!(course_lever_arm_m >= 0.0) || !std::isfinite(course_lever_arm_m)) {
    return MakeError("localization.course_lever_arm_m: must be >= 0, got " + std::to_string(course_lever_arm_m));
  }
  if (!(align_distance_m >= 0.0) || !std::isfinite(align_distance_m)) {
    return MakeError("localization.align_distance_m: must be >= 0, got " + std::to_string(align_distance_m));
  }
  if (!(solve_period_s >= 0.0) || !std::isfinite(solve_period_s)) {
    return MakeError("localization.solve_period_s: must be >= 0, got " + std::to_string(solve_period_s));
  }
  if (!(max_node_gap_s > min_node_spacing_s) || !std::isfinite(max_node_gap_s)) {
    return MakeError("localization.min_node_spacing_s: must be < Localizer::Options::max_node_gap_s (" +
                     std::to_string(max_node_gap_s) + " s), got " + std::to_string(min_node_spacing_s));
  }
  if (gate_chi2 > 1000.0) {
    return MakeError("localization.gate_chi2: must be <= 1000 (a wider gate lets any fix in), got " + std::to_string(gate_chi2));
  }
  if (gate_reacquire_fixes < 1) return MakeError("localization.gate_reacquire_fixes: must be >= 1");
  if (gate_dispute_fixes < 1 || gate_dispute_fixes > gate_reacquire_fixes) {
    return MakeError("localization.gate_dispute_fixes: must be 1..localization.gate_reacquire_fixes");
  }
  if (!(odometry_gap_s > 0.0) || !(max_speed_mps > 0.0) || !std::isfinite(max_speed_mps)) {
    return MakeError("Localizer::Options::odometry_gap_s, max_speed_mps (not config keys): must be > 0");
  }
  if (!std::isfinite(compass_declination_rad)) return MakeError("heading.compass_declination_deg: must be finite");
  return Status::Ok();
}

Localizer::Localizer(const Options& options)
    : options_(options), preintegrator_(options.odometry), solver_(solver_options()) {}

namespace {
// a (+) d with first-order covariance: J_a Sa J_a^T + J_d Sd J_d^T (d's translation scaled by s).
void ComposeWithCovariance(Eigen::Vector3d* a, Eigen::Matrix3d* Sa, const Eigen::Vector3d& d_unscaled,
                           const Eigen::Matrix3d& Sd, double s) {
  const Eigen::Vector3d d(s * d_unscaled[0], s * d_unscaled[1], d_unscaled[2]);
  const double c = std::cos((*a)[2]), sn = std::sin((*a)[2]);
  Eigen::Matrix3d Ja = Eigen::Matrix3d::Identity();
  Ja(0, 2) = -sn * d[0] - c * d[1];
  Ja(1, 2) = c * d[0] - sn * d[1];
  Eigen::Matrix3d Jd;
  Jd << c * s, -sn * s, 0.0, sn * s, c * s, 0.0, 0.0, 0.0, 1.0;
  Eigen::Vector3d out;
  ComposePose(a->data(), d.data(), out.data());
  *Sa = Ja * (*Sa) * Ja.transpose() + Jd * Sd * Jd.transpose();
  *a = out;
}
}  // namespace

LocalizedPose Localizer::Compose(const Solution& s, const OdometryIncrement* open) const {
  LocalizedPose out;
  out.pose = s.pose;
  out.covariance = s.covariance;
  out.t_ns = s.t_ns;
  const double scale = s.calibration.scale;
  for (auto it = increments_.upper_bound(s.id); it != increments_.end(); ++it) {
    ComposeWithCovariance(&out.pose, &out.covariance, it->second.delta, it->second.covariance, scale);
    out.t_ns = it->second.t1_ns;
  }
  if (open != nullptr && open->t1_ns >= out.t_ns) {
    ComposeWithCovariance(&out.pose, &out.covariance, open->delta, open->covariance, scale);
    out.t_ns = open->t1_ns;
  }
  out.valid = true;
  return out;
}

std::optional<std::pair<double, double>> Localizer::HeadingFactorAt(TimeNs t_ns, double lat_deg, double lon_deg) const {
  if (!options_.use_compass || !heading_ || !frame_) return std::nullopt;
  if (std::abs(ToSeconds(t_ns - heading_->t_ns)) > options_.heading_max_age_s) return std::nullopt;
  auto gamma = frame_->ConvergenceRad(lat_deg, lon_deg);
  if (!gamma) return std::nullopt;
  // The compass gives the heading from (magnetic, + declination =) true north as an ENU yaw;
  // the frame's yaw is from grid east: yaw_grid = yaw_enu + gamma.
  const double yaw_grid = WrapAngle(heading_->yaw_rad + options_.compass_declination_rad + *gamma);
  return std::pair{yaw_grid, std::max(heading_->yaw_std_rad, options_.compass_std_floor_rad)};
}

void Localizer::AddHeading(const HeadingMeasurement& heading) {
  if (!std::isfinite(heading.yaw_rad) || !std::isfinite(heading.yaw_std_rad)) return;
  heading_ = heading;
}

void Localizer::AddGnssVelocity(const GnssVelocity& v) {
  if (pending_fix_) {
    pending_velocity_ = v;  // its fix waits for the odometry to reach it: so does it
    return;
  }
  if (!options_.use_gnss_course || !frame_ || !last_node_t_ns_ || !last_fix_lat_lon_) return;
  if (!std::isfinite(v.course_rad) || !std::isfinite(v.speed_mps) || v.speed_mps < options_.course_min_speed_mps) return;
  // The velocity comes with the fix just before it: only if that fix made the newest node.
  if (std::abs(ToSeconds(v.t_ns - *last_node_t_ns_)) > 0.05) return;
  auto gamma = frame_->ConvergenceRad(last_fix_lat_lon_->first, last_fix_lat_lon_->second);
  if (!gamma) return;
  // Driving backwards, the velocity points behind the car.
  const double yaw_enu = step_forward_ ? v.course_rad : v.course_rad + M_PI;
  const double s_noise = std::max(v.speed_acc_mps, 0.0) / v.speed_mps;
  const double s_slip = options_.course_lever_arm_m * std::abs(step_yaw_rate_radps_) / v.speed_mps;
  const double std_rad = std::sqrt(s_noise * s_noise + s_slip * s_slip +
                                   options_.course_std_floor_rad * options_.course_std_floor_rad);
  Command cmd;
  cmd.kind = Command::kCourse;
  cmd.id = next_id_ - 1;  // the newest node's
  cmd.t_ns = *last_node_t_ns_;
  cmd.heading = std::pair{WrapAngle(yaw_enu + *gamma), std_rad};
  queue_.push_back(std::move(cmd));
  ++counters_.courses_used;
}

void Localizer::AddStep(TimeNs t_ns, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q) {
  if (last_step_t_ns_ && t_ns > *last_step_t_ns_) {
    step_yaw_rate_radps_ = dtheta_rad / ToSeconds(t_ns - *last_step_t_ns_);
    if (ds_m != 0.0) step_forward_ = ds_m > 0.0;
  }
  const double gap_s = last_step_t_ns_ ? ToSeconds(t_ns - *last_step_t_ns_) : 0.0;
  last_step_t_ns_ = t_ns;
  const bool skipped = skipped_;
  skipped_ = false;
  if (!preintegrator_.started()) return;  // before the first node nothing is anchored
  if (gap_s > options_.odometry_gap_s || skipped) {
    // Beyond the paper: across a silence the car may have gone anywhere; the chain of nodes is
    // kept (the receiver's bias goes on) but says nothing of that motion, so the fixes after the
    // gap place the car (before: e2o after 10 s of silence, 15 m off for a minute with a 2.5 m std).
    const double reach_m = options_.max_speed_mps * gap_s;
    preintegrator_.AddUnknownMotion(reach_m * reach_m, M_PI * M_PI);
    gap_pending_ = true;
    ++counters_.odometry_gaps;
  }
  preintegrator_.Add(t_ns, ds_m, dtheta_rad, Q);
  if (pending_fix_ && preintegrator_.t_ns() >= pending_fix_->first.t_ns) {
    auto [fix, p] = *pending_fix_;
    pending_fix_.reset();
    ProcessFix(fix, p);
    if (pending_velocity_) {
      const GnssVelocity v = *pending_velocity_;
      pending_velocity_.reset();
      AddGnssVelocity(v);
    }
  } else if (!pending_fix_ && last_node_t_ns_ &&
             ToSeconds(preintegrator_.t_ns() - *last_node_t_ns_) >= options_.max_node_gap_s) {
    AddOdometryNode();
  }
}

void Localizer::SkipStep() {
  skipped_ = true;  // the gap runs from the last believed step (last_step_t_ns_) to the next
  ++counters_.skipped_steps;
}

void Localizer::AddOdometryNode() {
  // Without fixes (an outage) the chain still gets a node every max_node_gap_s: the window keeps
  // its meaning in time, the compass keeps its say, and the smoothed path has its corners.
  Command cmd;
  cmd.kind = Command::kNode;
  cmd.id = next_id_++;
  cmd.odometry = preintegrator_.Cut(preintegrator_.t_ns());
  cmd.t_ns = cmd.odometry.t1_ns;
  last_node_t_ns_ = cmd.t_ns;
  const TimeNs cmd_t_ns = cmd.t_ns;
  increments_[cmd.id] = cmd.odometry;
  if (frame_ && solution_) {
    const Eigen::Vector2d p = Compose(*solution_, nullptr).pose.head<2>();
    if (auto ll = frame_->ToGeodetic(p)) cmd.heading = HeadingFactorAt(cmd.t_ns, (*ll)[0], (*ll)[1]);
  }
  if (cmd.heading) ++counters_.headings_used;
  queue_.push_back(std::move(cmd));
  ++counters_.nodes;
  ++counters_.odometry_nodes;
  MaybeSolveInline(cmd_t_ns);
}

void Localizer::MaybeSolveInline(TimeNs t_ns) {
  if (!options_.solve_inline) return;  // the owner takes the work (TakeWork)
  if (last_inline_solve_t_ns_ && ToSeconds(t_ns - *last_inline_solve_t_ns_) < options_.solve_period_s) return;
  last_inline_solve_t_ns_ = t_ns;
  const LocalizerWork work = TakeWork();
  if (!work.empty()) ApplySolution(solver_.Solve(work));
}

void Localizer::AddGnss(const GnssFix& fix) {
  ++counters_.fixes;
  auto bad = [&] { ++counters_.fixes_bad; };
  if (fix.fix_type < 2 || !std::isfinite(fix.lat_deg) || !std::isfinite(fix.lon_deg)) return bad();
  if (!frame_) {
    auto f = LocalFrame::At(fix.lat_deg, fix.lon_deg);
    if (!f) return bad();
    frame_ = std::move(f).value();
  }
  auto p = frame_->ToLocal(fix.lat_deg, fix.lon_deg);
  if (!p) return bad();  // beyond the zone's extended range
  if (pending_fix_) {
    // The odometry never reached the pending fix's time (wheels lost): take it where it is.
    auto [old, q] = *pending_fix_;
    pending_fix_.reset();
    ++counters_.fixes_late;
    ProcessFix(old, q);  // the cut clamps to the odometry's end
    if (pending_velocity_) {
      const GnssVelocity v = *pending_velocity_;
      pending_velocity_.reset();
      AddGnssVelocity(v);
    }
  }
  if (!preintegrator_.started() || fix.t_ns <= preintegrator_.t_ns()) {
    ProcessFix(fix, *p);
  } else {
    pending_fix_ = std::pair{fix, *p};
  }
}

// The antenna's offset from the rear axle in the map frame at a yaw: R(yaw) p_AinB.
Eigen::Vector2d Localizer::AntennaOffset(double yaw_rad) const {
  return Eigen::Rotation2Dd(yaw_rad) * Eigen::Vector2d(options_.graph.antenna_x_m, options_.graph.antenna_y_m);
}

Localizer::FixErrorModel Localizer::ErrorModelFor(const GnssFix& fix) const {
  FixErrorModel m{options_.gnss_white_std_m,
                  GnssBiasModel{options_.graph.gnss_bias_std_m, options_.graph.gnss_bias_time_s, 0}};
  const bool rtk = fix.fix_type == 5 || fix.fix_type == 6;
  if (!options_.use_rtk_accuracy || !rtk || !std::isfinite(fix.h_acc_m) || !(fix.h_acc_m < options_.graph.gnss_bias_std_m)) {
    return m;  // a consumer fix, or an RTK mode claiming no better than the consumer model
  }
  const double h = std::max(fix.h_acc_m, options_.rtk_accuracy_floor_m);
  m.white_std_m = 0.5 * h;
  m.bias = GnssBiasModel{0.5 * std::sqrt(3.0) * h, options_.rtk_bias_time_s, fix.fix_type == 6 ? 2 : 1};
  return m;
}

void Localizer::ProcessFix(const GnssFix& fix, const Eigen::Vector2d& p_local) {
  last_fix_lat_lon_ = std::pair{fix.lat_deg, fix.lon_deg};
  // The fix's white noise; its slow error is the graph's beta (the receiver's h_acc is the total:
  // it sets the first node's prior, where beta and the position cannot be told apart). An RTK
  // fix brings its own split and beta (ErrorModelFor).
  const FixErrorModel model = ErrorModelFor(fix);
  const double white = model.white_std_m;
  const Eigen::Matrix2d R = Eigen::Vector2d(white * white, white * white).asDiagonal();
  const double sigma = std::max(fix.h_acc_m, white);
  Command cmd;
  cmd.heading = HeadingFactorAt(fix.t_ns, fix.lat_deg, fix.lon_deg);
  bool aligned_now = false;  // the graph starts at the anchor fix; this one becomes its second node
  if (!last_node_t_ns_) {
    // The first node: the fix with its accuracy, the compass's yaw if there is one.
    double yaw = cmd.heading ? cmd.heading->first : 0.0;
    double yaw_std = cmd.heading ? std::hypot(cmd.heading->second, options_.graph.compass_bias_prior_std_rad)
                                 : options_.initial_yaw_std_rad;
    TimeNs t0 = fix.t_ns;
    Eigen::Vector2d p0 = p_local;
    if (!options_.use_compass && options_.align_distance_m > 0.0) {
      // No compass: anchor at this fix and wait until both the fixes and the dead reckoning have
      // moved; the body's yaw at the anchor is the GNSS chord's angle minus the DR chord's (the DR
      // chord is in the anchor's body frame). Its std: the chord's white noise over its length.
      if (!align_anchor_) {
        align_anchor_ = std::pair{fix.t_ns, p_local};
        preintegrator_.Start(fix.t_ns);
        ++counters_.fixes_aligning;
        return;
      }
      const OdometryIncrement dr = preintegrator_.Current();
      const Eigen::Vector2d d_gnss = p_local - align_anchor_->second;
      const Eigen::Vector2d d_dr(dr.delta[0], dr.delta[1]);
      if (d_gnss.norm() < options_.align_distance_m || d_dr.norm() < 0.5 * options_.align_distance_m) {
        ++counters_.fixes_aligning;
        return;
      }
      yaw = WrapAngle(std::atan2(d_gnss.y(), d_gnss.x()) - std::atan2(d_dr.y(), d_dr.x()));
      yaw_std = std::max(0.02, 2.0 * std::sqrt(2.0) * white / d_gnss.norm());
      t0 = align_anchor_->first;
      p0 = align_anchor_->second;
      aligned_now = true;
      align_anchor_.reset();
    } else {
      preintegrator_.Start(fix.t_ns);  // with a compass (or no alignment asked): start here
    }
    cmd.kind = Command::kFirstNode;
    cmd.bias_model = model.bias;
    cmd.id = next_id_++;
    cmd.t_ns = t0;
    p0 -= AntennaOffset(yaw);  // the fix is the antenna's
    cmd.first_pose = Eigen::Vector3d(p0.x(), p0.y(), yaw);
    cmd.first_covariance = Eigen::Vector3d(sigma * sigma, sigma * sigma, yaw_std * yaw_std).asDiagonal();
    cmd.heading.reset();  // already in the prior
    last_node_t_ns_ = t0;
    Solution s;
    s.id = cmd.id;
    s.t_ns = cmd.t_ns;
    s.pose = cmd.first_pose;
    s.covariance = cmd.first_covariance;
    s.bias_model = model.bias;
    s.calibration.scale = options_.graph.scale_prior;
    s.calibration.scale_std = options_.graph.scale_prior_std;
    solution_ = s;
    queue_.push_back(std::move(cmd));
    ++counters_.fixes_used;
    ++counters_.nodes;
    if (aligned_now) --counters_.fixes_aligning;  // the anchor was counted while it waited
  } else {
    if (ToSeconds(fix.t_ns - *last_node_t_ns_) < options_.min_node_spacing_s) {
      ++counters_.fixes_decimated;
      return;
    }
    if (fix.t_ns < preintegrator_.t_ns() - 5'000'000) {
      ++counters_.fixes_late;  // stamped before the odometry's last step: placed inside it
    }
    cmd.kind = Command::kNode;
    cmd.bias_model = model.bias;
    cmd.id = next_id_++;
    cmd.odometry = preintegrator_.Cut(fix.t_ns);
    cmd.t_ns = cmd.odometry.t1_ns;
    last_node_t_ns_ = cmd.t_ns;
    increments_[cmd.id] = cmd.odometry;
    // Prune what the solution has passed.
    if (solution_) increments_.erase(increments_.begin(), increments_.upper_bound(solution_->id));
    // The gate: the fix against the prediction at the node.
    // Predicted fix: pose + beta (beta decays over the interval, its change is the process noise).
    const LocalizedPose pred = Compose(*solution_, nullptr);
    const double dt = ToSeconds(cmd.t_ns - solution_->t_ns);
    // Within the solution's regime beta decays; across a change of the receiver's mode it is new.
    const double phi =
        model.bias.regime == solution_->bias_model.regime ? std::exp(-std::max(dt, 0.0) / model.bias.time_s) : 0.0;
    const double q = model.bias.std_m * model.bias.std_m * (1.0 - phi * phi);
    const Eigen::Vector2d nu = p_local - pred.pose.head<2>() - AntennaOffset(pred.pose[2]) - phi * solution_->gnss_bias;
    const Eigen::Matrix2d S = pred.covariance.topLeftCorner<2, 2>() + R + q * Eigen::Matrix2d::Identity();
    const double d2 = nu.dot(S.ldlt().solve(nu));
    if (gap_pending_) {
      // After a silence: the node starts at the fix less the bias, its yaw the compass's if any.
      const double yaw0 = cmd.heading ? cmd.heading->first : pred.pose[2];
      const Eigen::Vector2d p0 = p_local - AntennaOffset(yaw0) - phi * solution_->gnss_bias;
      cmd.initial_pose = Eigen::Vector3d(p0.x(), p0.y(), yaw0);
      gap_pending_ = false;
    }
    // Only a fresh solution predicts well enough to gate (batch mode never solves on the way: there
    // the robust loss alone deals with outliers).
    const bool can_gate = options_.graph.window_s > 0.0 && dt <= options_.gate_max_prediction_s;
    if (can_gate && d2 > options_.gate_chi2 && consecutive_gated_ < options_.gate_reacquire_fixes) {
      ++consecutive_gated_;
      ++counters_.fixes_gated;
      if (consecutive_gated_ >= options_.gate_dispute_fixes) disputed_ = true;
    } else {
      if (can_gate && d2 > options_.gate_chi2) {
        ++counters_.fixes_reacquired;  // still disputed: the solution has yet to take it
      } else {
        disputed_ = false;
      }
      consecutive_gated_ = 0;
      cmd.gnss = std::pair{p_local, R};
      ++counters_.fixes_used;
    }
    if (cmd.heading) ++counters_.headings_used;
    queue_.push_back(std::move(cmd));
    ++counters_.nodes;
  }
  if (aligned_now) return ProcessFix(fix, p_local);
  MaybeSolveInline(fix.t_ns);
}

LocalizerSolver::Options Localizer::solver_options() const {
  return LocalizerSolver::Options{options_.graph, options_.covariance_period_s};
}

LocalizerWork Localizer::TakeWork() {
  LocalizerWork work;
  work.swap(queue_);
  return work;
}

void Localizer::ApplySolution(const LocalizerSolution& s) {
  ++counters_.solves;
  if (!s.usable) ++counters_.solver_failures;
  if (!s.covariance_ok) ++counters_.covariance_failures;
  if (s.usable) solution_ = s;
}

LocalizedPose Localizer::Pose(TimeNs now_ns) const {
  if (!solution_) return LocalizedPose{now_ns};
  const OdometryIncrement open = preintegrator_.Current();
  LocalizedPose p = Compose(*solution_, &open);
  p.pose[2] = WrapAngle(p.pose[2]);
  return p;
}

Localizer::Calibration Localizer::calibration() const {
  return solution_ ? solution_->calibration : Calibration{};
}

LocalizerCounters Localizer::counters() const {
  return counters_;
}

}  // namespace rimodo::estimator


#include "estimator/odometry_estimator.h"

#include <cassert>
#include <cmath>
#include <string>

namespace rimodo::estimator {

namespace {
// The largest yaw rate any car turns at: the bound on a turn no source measured.
constexpr double kMaxYawRateRadps = 1.0;
}  // namespace

double OdometryEstimator::Options::gyro_noise_std_radps() const {
  return gyro_noise_density_radps_sqrt_hz * std::sqrt(0.5 * gyro_rate_hz);
}

SpeedIntegrity::Options OdometryEstimator::Options::IntegrityOptions() const {
  SpeedIntegrity::Options o = integrity;
  o.track_m = track_m;
  o.max_scale_error = fusion.max_scale_error;
  o.rounding = fusion.rounding;
  return o;
}

RateKalmanFilter::Options OdometryEstimator::Options::RateFilterOptions() const {
  RateKalmanFilter::Options o = RateKalmanFilter::Options::FromDatasheet(
      gyro_noise_density_radps_sqrt_hz, gyro_bias_walk_radps_sqrt_s, wheel_accel_std_radps2, gyro_rate_hz);
  o.adaptation = bias_adaptation;
  o.max_period_s = max_sample_gap_s;
  return o;
}

Status OdometryEstimator::Options::Check() const {
  // Every sub-options struct of the estimator, and every field, each named by the config key that
  // sets it (service/node/config_keys.cc); "(not a config key)" for fields set in code only.
  if (!(xy_heading_bias_std_radps >= 0.0 && xy_heading_bias_std_radps < 1.0) || !(xy_heading_scale_std >= 0.0 && xy_heading_scale_std < 1.0)) {
    return MakeError("OdometryEstimator::Options::xy_heading_bias_std_radps, xy_heading_scale_std (not config keys): must be in [0, 1)");
  }
  if (!(track_rel_std >= 0.0 && track_rel_std < 1.0)) {
    return MakeError("OdometryEstimator::Options::track_rel_std (not a config key): must be in [0, 1)");
  }
  if (!heading_fusion.Valid()) {
    return MakeError("OdometryEstimator::Options::heading_fusion (not config keys): every field must be positive and finite");
  }
  if (!(speed_error_time_s >= 0.0 && speed_error_time_s <= 60.0)) {
    return MakeError("OdometryEstimator::Options::speed_error_time_s (not a config key): must be in [0, 60]");
  }
  if (!(distance_scale_std >= 0.0 && distance_scale_std < 0.5)) {
    return MakeError("OdometryEstimator::Options::distance_scale_std (not a config key): must be in [0, 0.5)");
  }
  if (Status s = bias.Check(); !s.ok()) return s;
  if (Status s = left.Check("wheels.left"); !s.ok()) return s;
  if (Status s = right.Check("wheels.right"); !s.ok()) return s;
  if (Status s = rls.Check(); !s.ok()) return s;
  if (Status s = zero_velocity.Check(); !s.ok()) return s;
  if (Status s = yaw_rate.Check(); !s.ok()) return s;
  if (Status s = yaw_rate_check.Check(); !s.ok()) return s;
  if (Status s = localization.Check(); !s.ok()) return s;
  auto positive = [](double v, const char* name) -> Status {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
    return Status::Ok();
  };
  for (auto [v, name] : {std::pair{track_m, "vehicle.track_m"}, {gyro_rate_hz, "sensor.gyro_rate_hz"},
                         {gyro_noise_density_radps_sqrt_hz, "sensor.gyro_noise_density_radps_sqrt_hz"},
                         {gyro_bias_walk_radps_sqrt_s, "sensor.gyro_bias_walk_radps_sqrt_s"},
                         {gyro_zero_rate_level_radps, "sensor.gyro_zero_rate_level_radps"},
                         {wheel_accel_std_radps2, "filter.wheel_accel_std_radps2"},
                         {radius_rel_std, "wheels.radius_rel_std"}, {distance_noise_ratio, "estimator.distance_noise_ratio"},
                         {wheel_timeout_s, "estimator.wheel_timeout_s"}, {speedometer_timeout_s, "estimator.speedometer_timeout_s"},
                         {max_sample_gap_s, "estimator.max_sample_gap_s"},
                         {initial_yaw_std_rad, "OdometryEstimator::Options::initial_yaw_std_rad (not a config key)"},
                         {gyro_full_scale_radps, "sensor.gyro_full_scale_radps"}}) {
    if (Status s = positive(v, name); !s.ok()) return s;
  }
  // Safety bounds: a wheel older than this still counts as present (a lost wheel must be noticed).
  if (wheel_timeout_s > 1.0) {
    return MakeError("estimator.wheel_timeout_s: must be <= 1 s (a lost wheel must be noticed), got " +
                     std::to_string(wheel_timeout_s));
  }
  if (speedometer_timeout_s > 5.0) {
    return MakeError("estimator.speedometer_timeout_s: must be <= 5 s (a lost speedometer must be noticed), got " +
                     std::to_string(speedometer_timeout_s));
  }
  if (!(saturation_margin > 0.5 && saturation_margin <= 1.0)) {
    return MakeError("sensor.saturation_margin: must be in (0.5, 1], got " + std::to_string(saturation_margin));
  }
  if (!std::isfinite(compass_declination_rad)) return MakeError("heading.compass_declination_deg: must be finite");
  if (!(radius_scale_from_gnss_max_std >= 0.0) || !std::isfinite(radius_scale_from_gnss_max_std)) {
    return MakeError("localization.radius_scale_max_std: must be >= 0, got " + std::to_string(radius_scale_from_gnss_max_std));
  }
  // The sub-options the constructor derives from the fields above.
  if (Status s = PseudoMeasurementBiasFilter::Options{gyro_noise_std_radps(), gyro_zero_rate_level_radps}.Check(); !s.ok()) {
    return s;
  }
  if (Status s = RateFilterOptions().Check(); !s.ok()) return s;
  if (Status s = DeadReckoning::Options{track_m, distance_noise_ratio}.Check(); !s.ok()) return s;
  if (Status s = SpinAxisLeak::Options{}.Check(); !s.ok()) return s;
  if (Status s = fusion.Check(); !s.ok()) return s;
  if (Status s = IntegrityOptions().Check(); !s.ok()) return s;
  if (!(restart_gap_s >= 0.2 && restart_gap_s <= 10.0)) {
    return MakeError("estimator.restart_gap_s: must be 0.2..10 s, got " + std::to_string(restart_gap_s));
  }
  if (!(saturation_settle_s >= 0.0 && saturation_settle_s <= 10.0)) {
    return MakeError("sensor.saturation_settle_s: must be 0..10 s, got " + std::to_string(saturation_settle_s));
  }
  if (!(slip_std_per_mps2 >= 0.0 && slip_std_per_mps2 <= 0.05)) {
    return MakeError("wheels.slip_std_per_mps2: must be 0..0.05, got " + std::to_string(slip_std_per_mps2));
  }
  if (!(restart_settle_s >= 0.0 && restart_settle_s <= 10.0)) {
    return MakeError("estimator.restart_settle_s: must be 0..10 s, got " + std::to_string(restart_settle_s));
  }
  if (Status s = wheel_ratio.Check(); !s.ok()) return s;
  if (Status s = gnss_speed.Check(); !s.ok()) return s;
  return Status::Ok();
}

namespace {
Localizer::Options LocalizerOptions(const OdometryEstimator::Options& o) {
  Localizer::Options l = o.localization;
  l.compass_declination_rad = o.compass_declination_rad;  // one declination for the estimator
  return l;
}
}  // namespace

OdometryEstimator::OdometryEstimator(const Options& options)
    : options_(options),
      bias_mean_{StaticBiasEstimator(options.bias), StaticBiasEstimator(options.bias)},
      bias_paper_{PseudoMeasurementBiasFilter({options.gyro_noise_std_radps(), options.gyro_zero_rate_level_radps}),
                  PseudoMeasurementBiasFilter({options.gyro_noise_std_radps(), options.gyro_zero_rate_level_radps})},
      kf_{RateKalmanFilter(options.RateFilterOptions()), RateKalmanFilter(options.RateFilterOptions())},
      rls_{RlsRateFilter(options.rls), RlsRateFilter(options.rls)},
      zero_velocity_{ZeroVelocityDetector(options.zero_velocity), ZeroVelocityDetector(options.zero_velocity)},
      dead_reckoning_{DeadReckoning({options.track_m, options.distance_noise_ratio}),
                      DeadReckoning({options.track_m, options.distance_noise_ratio}),
                      DeadReckoning({options.track_m, options.distance_noise_ratio}),
                      DeadReckoning({options.track_m, options.distance_noise_ratio}),
                      DeadReckoning({options.track_m, options.distance_noise_ratio})},
      yaw_rate_(options.yaw_rate),
      yaw_rate_check_(options.yaw_rate_check),
      odom_({options.track_m, options.distance_noise_ratio}),
      fusion_(options.fusion),
      integrity_(options.IntegrityOptions()),
      wheel_ratio_(options.wheel_ratio),
      radius_scale_std_(options.radius_rel_std),
      gnss_speed_([&] {
        GnssSpeedScale::Options o = options.gnss_speed;
        o.prior_std = options.radius_rel_std;
        return o;
      }()),
      localizer_(LocalizerOptions(options)) {
  fusion_.SetRadiusScale(radius_scale_, radius_scale_std_);
}

bool OdometryEstimator::Fresh(const WheelState& w, TimeNs now_ns) const {
  return w.last_t_ns && !w.saturated && !w.excluded && ToSeconds(now_ns - *w.last_t_ns) <= options_.wheel_timeout_s &&
         (!w.unsaturated_t_ns || ToSeconds(now_ns - *w.unsaturated_t_ns) >= options_.saturation_settle_s);
}

Eigen::Vector3d OdometryEstimator::StaticBiasStd(int i) const {
  return options_.bias_method == BiasMethod::kMean ? bias_mean_[i].bias_std_radps() : bias_paper_[i].bias_std_radps();
}

ZeroVelocityDetector::Speedometer OdometryEstimator::SpeedometerState(TimeNs t_ns) const {
  using S = ZeroVelocityDetector::Speedometer;
  if (!speedometer_ || ToSeconds(t_ns - speedometer_->t_ns) > options_.speedometer_timeout_s) return S::kAbsent;
  if (!integrity_.speedometer_ok()) return S::kAbsent;  // a speedometer the checks do not believe says nothing
  return speedometer_->speed_kph == 0.0 ? S::kZero : S::kMoving;
}

void OdometryEstimator::StartWheel(int i) {
  started_[i] = true;
  static_bias_[i] = bias_mean_[i].bias_radps();
  if (options_.bias_method == BiasMethod::kPaper) static_bias_[i] = bias_paper_[i].bias_radps();
  kf_[i].Reset(0.0, static_bias_[i].z());
  rls_[i].Reset(static_bias_[i].z());
}

void OdometryEstimator::StartRunning() {
  running_ = true;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double yaw = 0.0;
  double yaw_std = options_.initial_yaw_std_rad;
  if (heading_) {
    yaw = heading_->yaw_rad;
    yaw_std = heading_->yaw_std_rad;
  }
  cov(2, 2) = yaw_std * yaw_std;
  for (auto& dr : dead_reckoning_) dr.Reset(Eigen::Vector3d(0.0, 0.0, yaw), cov);
  odom_.Reset(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());  // REP-105: the odom frame is the start pose
  for (auto& w : wheels_) {
    w.pending_ds_m = 0.0;
    w.pending_dt_s = 0.0;
    w.pending = false;
  }
}

void OdometryEstimator::Add(const WheelAccelSample& sample) {
  const int i = static_cast<int>(sample.wheel);
  zero_velocity_[i].AddAccel(sample.t_ns, sample.accel_mps2);
  GravityPhaseCheck& g = gravity_[i];
  g.AddAccel(sample.t_ns, sample.accel_mps2.x(), sample.accel_mps2.y());
  const WheelState& w = wheels_[i];
  const double persist_s = options_.integrity.gravity_persist_s;
  const bool settled = !w.saturated && (!w.unsaturated_t_ns || ToSeconds(sample.t_ns - *w.unsaturated_t_ns) >=
                                                                  options_.saturation_settle_s + persist_s);
  auto& since = gravity_disagree_since_[i];
  if (!running_ || !settled || g.verdict() != GravityPhaseCheck::Verdict::kDisagree) {
    since.reset();
    return;
  }
  // A gyro that does not turn as its wheel's gravity does in every verdict for gravity_persist_s:
  // on clean drives the check alone disagrees in 0.04-0.6 % of its verdicts, near steps of the
  // acceleration and the ends of saturation, for at most 0.135 s in a row (the bench's clean
  // drives, the WID trials).
  if (!since) since = sample.t_ns;
  if (ToSeconds(sample.t_ns - *since) >= persist_s) integrity_.WheelDisagreesWithItsAccelerometer(sample.wheel);
}

void OdometryEstimator::Add(const WheelGyroSample& sample) {
  const int i = static_cast<int>(sample.wheel);
  WheelState& w = wheels_[i];
  zero_velocity_[i].AddGyro(sample.t_ns, sample.rate_radps.z());
  if (started_[i]) gravity_[i].AddGyro(sample.t_ns, sample.rate_radps.z() - kf_[i].bias_radps());
  const double gz = sample.rate_radps.z();
  const bool saturated =
      sample.saturated || std::abs(gz) >= options_.saturation_margin * options_.gyro_full_scale_radps;
  if (!started_[i]) {
    // Still window at start: the mean also decides when the window is complete and still; the
    // paper's filter runs only when it is the configured estimator.
    bias_mean_[i].Add(sample.t_ns, sample.rate_radps);
    if (options_.bias_method == BiasMethod::kPaper) bias_paper_[i].Update(sample.rate_radps);
    if (bias_mean_[i].ready()) StartWheel(i);
    w.last_t_ns = sample.t_ns;
    w.still = zero_velocity_[i].Standstill(sample.t_ns, SpeedometerState(sample.t_ns));
    if (started_[0] && started_[1] && !running_) StartRunning();
    if (wheels_[0].still && wheels_[1].still) fusion_.AddZeroVelocity(sample.t_ns);
    return;
  }
  const double dt = w.last_t_ns ? ToSeconds(sample.t_ns - *w.last_t_ns) : 0.0;
  if (dt <= 0.0) return;  // duplicate or out of order: ignored
  if (dt > options_.restart_gap_s) {
    // Back after a silence (or a clock step): the rate filter starts at the measured rate, and the
    // speed starts again if nothing else kept it going; it is not VALID until it has settled.
    kf_[i].Reset(gz - kf_[i].bias_radps(), kf_[i].bias_radps());
    if (fusion_.initialized() && ToSeconds(sample.t_ns - fusion_.t_ns()) > options_.restart_gap_s) {
      fusion_.Restart();
      ++restarts_;
    }
    settled_after_ns_ = sample.t_ns + static_cast<TimeNs>(options_.restart_settle_s * 1e9);
  }
  const bool still = zero_velocity_[i].Standstill(sample.t_ns, SpeedometerState(sample.t_ns));
  w.still = still;
  // Into saturation by a step (beyond the paper): a wheel reaches full scale by accelerating, a
  // sample at a time; one that jumps there from well below steps faster than any car, as the
  // step check of speed_integrity.h says, which sees no saturated sample: a gyro scaled, a stream
  // that changed its source (wheel-slip x1.3 at 8.27 m/s on long-cruise jumped from 27.6 rad/s
  // into the margin in one sample and was only "saturated", never flagged).
  if (saturated && !w.saturated && dt <= 0.2) {
    const double bound = options_.saturation_margin * options_.gyro_full_scale_radps;
    const double step_mps = WheelOpts(sample.wheel).radius_m * (bound - std::abs(w.last_rate_radps.z()));
    if (step_mps > options_.integrity.max_wheel_accel_mps2 * dt + 0.05) integrity_.WheelStepped(sample.wheel);
  }
  if (w.saturated && !saturated) {
    kf_[i].Reset(gz - kf_[i].bias_radps(), kf_[i].bias_radps());  // restart at the rate
    w.unsaturated_t_ns = sample.t_ns;
  }
  w.saturated = saturated;
  double omega = gz - kf_[i].bias_radps();
  if (!saturated) {
    kf_[i].Update(gz, dt, still);
    const int periods = std::max(1, static_cast<int>(std::lround(dt * options_.gyro_rate_hz)));
    rls_[i].Update(gz, periods);
    switch (options_.rate_filter) {
      case RateFilterKind::kKalman: omega = kf_[i].omega_radps(); break;
      case RateFilterKind::kRls: omega = rls_[i].omega_radps(); break;
      case RateFilterKind::kRaw: omega = gz - kf_[i].bias_radps(); break;
    }
  }
  // Yaw rate from the x/y axes: |(g_x, g_y) - b_xy - m omega|, less its noise floor (sign from the
  // wheels); m, the spin that leaks into x/y through a tilted sensor, is fitted as it drives.
  const Eigen::Vector2d gxy_biased = sample.rate_radps.head<2>() - static_bias_[i].head<2>();
  const double spin = gz - kf_[i].bias_radps();
  // The fit learns only from a wheel the checks believe, when everything has agreed for a while.
  if (!saturated && !w.excluded && integrity_.calibration_ok(sample.t_ns)) spin_leak_[i].Update(gxy_biased, spin, dt);
  const Eigen::Vector2d gxy = spin_leak_[i].Correct(gxy_biased, spin);
  const double noise2 = 2.0 * options_.gyro_noise_std_radps() * options_.gyro_noise_std_radps();
  const double mag = std::sqrt(std::max(0.0, gxy.squaredNorm() - noise2));
  // Below three noise sigmas the magnitude is rectified noise, whose sign (taken from the wheels)
  // would be systematic on a straight with unequal radii: call it zero there.
  w.gyro_yaw_rate_radps = mag < 3.0 * options_.gyro_noise_std_radps() ? 0.0 : mag;
  const WheelOptions& wo = WheelOpts(sample.wheel);
  const double raw = options_.rate_filter == RateFilterKind::kKalman && still
                         ? 0.0
                         : wo.radius_m * static_cast<double>(wo.axle_sign) * omega;
  // v = r s omega (configured radius), the left/right ratio and the GNSS radius scale applied.
  double v = radius_scale_ * (sample.wheel == Wheel::kLeft ? wheel_ratio_.CorrectLeft(raw)
                                                          : wheel_ratio_.CorrectRight(raw));
  // Per wheel: var = r^2 (sigma_g^2 + sigma_b^2), the filter's white noise and the bias's uncertainty.
  const double sb = StaticBiasStd(i).z(), sg = options_.gyro_noise_std_radps();
  w.speed_var_mps2 = wo.radius_m * wo.radius_m * (sg * sg + sb * sb);
  // The redundancy checks see every unsaturated sample (speed_integrity.h); a wheel they do not
  // believe is not used for the speed, and its distance is the fused speed's, as when saturated.
  // Frozen (beyond the paper): a moving wheel's gyro never repeats its three axes exactly for
  // long; a stuck sensor or gateway does (gyro-stuck on long-cruise was 0.8 m/s off while VALID once
  // the car slowed, 3 s after it froze). Standing, a quiet gyro may well repeat: no check there.
  w.repeats = sample.rate_radps == w.last_rate_radps ? w.repeats + 1 : 0;
  w.last_rate_radps = sample.rate_radps;
  const bool moving = fusion_.initialized() && std::abs(fusion_.filter_speed_mps()) > 1.0;
  if (running_ && moving && w.repeats + 1 >= options_.integrity.frozen_samples) integrity_.WheelFrozen(sample.wheel);
  if (saturated) {
    integrity_.DropWheel(sample.wheel);
  } else if (running_) {
    // The wheels' disagreement before this sample (the one that may exclude this wheel): while both
    // fed the state, their mean was off by up to half of it, and the published std said so
    // (Speed()). Once one is out that share stays in the state until the sources left correct it:
    // the state's variance takes that half, as the std had it (gyro-drift:left=0.2 on long-cruise: 0.19
    // m/s off at a std of 0.029, VALID, for 0.2 s after both wheels were excluded).
    // (The exclusion may have come between two samples, from the speedometer or the GNSS: the
    // residual is the last one seen with both wheels in.)
    if (!wheels_[0].excluded && !wheels_[1].excluded) last_wheel_residual_mps_ = integrity_.wheel_residual_mps(sample.t_ns);
    const bool was_excluded = w.excluded;
    w.excluded = !integrity_.AddWheel(sample.t_ns, sample.wheel, v, raw, w.gyro_yaw_rate_radps);
    if (w.excluded && !was_excluded && fusion_.initialized()) {
      fusion_.AddContamination(0.25 * last_wheel_residual_mps_ * last_wheel_residual_mps_);
      last_wheel_residual_mps_ = 0.0;
    }
  }
  if ((saturated || w.excluded) && fusion_.initialized()) {
    // A saturated gyro reads full scale, not the wheel's rate: the distance comes from the fused
    // speed (the calibrated speedometer) while it lasts, with its uncertainty.
    const SpeedFusion::Output fused = fusion_.OutputAt(sample.t_ns);
    v = fused.speed_mps;
    w.speed_var_mps2 = fused.speed_std_mps * fused.speed_std_mps;
  }
  if (dt <= options_.max_sample_gap_s) {
    w.pending_ds_m += 0.5 * (w.speed_mps + v) * dt;  // trapezoid over the sample period (lost samples widen it)
    w.pending_dt_s += dt;
    w.pending = true;
  } else {
    ++integration_gaps_;
    // The motion over a gap is not integrated: unknown, up to what a car can do from the speed it
    // had (|v| + a_max dt) dt in any direction and w_max dt of turn. The dead reckoning and odom
    // take it as variance at their next step, so no frame after the gap claims to know where the
    // car went (all inputs silent for 10 s on the e2o: odom 341 m off with VALID=1 after them).
    constexpr double kMaxAccelMps2 = 5.0;
    unknown_reach_m_ = std::max(unknown_reach_m_, (std::abs(w.speed_mps) + kMaxAccelMps2 * dt) * dt);
    unknown_gap_turn_rad_ = std::max(unknown_gap_turn_rad_, kMaxYawRateRadps * dt);
  }
  w.speed_mps = v;
  w.raw_speed_mps = raw;
  w.last_t_ns = sample.t_ns;
  if (running_ && wheels_[0].pending && wheels_[1].pending) StepDeadReckoning(sample.t_ns);
  UpdateVehicleSpeed(sample.t_ns);
}

void OdometryEstimator::StepDeadReckoning(TimeNs t_ns) {
  if (unknown_reach_m_ > 0.0 || unknown_gap_turn_rad_ > 0.0) {
    const double pv = unknown_reach_m_ * unknown_reach_m_, hv = unknown_gap_turn_rad_ * unknown_gap_turn_rad_;
    for (DeadReckoning& dr : dead_reckoning_) dr.AddUnknownMotion(pv, hv);
    odom_.AddUnknownMotion(pv, hv);
    unknown_reach_m_ = unknown_gap_turn_rad_ = 0.0;
  }
  StepDeadReckoningSources(t_ns);
  // The odom frame takes the step of the dead reckoning it follows (OdomSource()).
  const DeadReckoning::StepRecord& step = dead_reckoning_[static_cast<int>(OdomSource())].last_step();
  odom_.StepUnicycle(step.ds_m, step.dtheta_rad, step.Q);
}

HeadingSource OdometryEstimator::OdomSource() const {
  // Continuous by construction: the configured heading unless it is the compass, whose samples
  // replace the heading (a 2 deg noise would step the frame); then the wheel gyros' x/y axes.
  return options_.heading == HeadingSource::kCompass ? HeadingSource::kWheelGyro : options_.heading;
}

PoseEstimate OdometryEstimator::Odom(TimeNs now_ns) const {
  PoseEstimate out = DeadReckoned(odom_, now_ns);
  // Both gyros saturated (the e2o above ~35 km/h): no wheel is fresh, but odom's distance is the
  // fused speed's (its correlated error in the std) and its heading the car's yaw-rate sensor's,
  // which needs no wheel: VALID while the speed is and the sensor is in and unfaulted. Before,
  // e2o-urban's odom was VALID=0 for 35 of its 150 s, every stretch above 35 km/h.
  if (!out.valid && running_ && (OdomSource() == HeadingSource::kYawRate || OdomSource() == HeadingSource::kFused) &&
      yaw_rate_.RateAt(now_ns) && !yaw_rate_check_.faulted() && Speed(now_ns).valid) {
    out.valid = true;
  }
  // As the map pose (Pose()): while the checks exclude a wheel, the steps that moved the odom pose
  // were that wheel's before it was found, and no covariance says by how much.
  if (!integrity_.wheel_ok(Wheel::kLeft) || !integrity_.wheel_ok(Wheel::kRight)) out.valid = false;
  // Nor while the speed sources disagree (the speed is not trusted): odom integrates that speed
  // (the e2o replayed with the Husky's radius: 38 of 47 VALID odom frames were misleading).
  if (!integrity_.speed_trusted()) out.valid = false;
  return out;
}

void OdometryEstimator::AddGraphStep(TimeNs t_ns, double dt_s, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q,
                                     bool believed) {
  // The graph takes distances at the configured radius: its scale variable is the radius scale.
  const double k_s = 1.0 / radius_scale_;
  const double v_var = 0.25 * (wheels_[0].speed_var_mps2 + wheels_[1].speed_var_mps2);
  // The speed's error is not white from step to step: a filtered wheel speed, or the calibrated
  // speedometer while a gyro saturates, is off by the same for a second or more. Taken as a
  // first-order process of correlation time tau, its distance error over T >> tau has variance
  // 2 sigma^2 tau T: each step adds 2 sigma^2 tau dt (not sigma^2 dt^2, which gave e2o's
  // speedometer stretches 5 mm per 0.2 s where they drift by 5 cm, and an RTK receiver's
  // centimetre fixes were refused).
  const double ds_var = v_var * dt_s * std::max(dt_s, 2.0 * options_.speed_error_time_s);
  if (believed) {
    localizer_.AddStep(t_ns, ds_m * k_s, dtheta_rad, Eigen::Vector2d((Q(0, 0) + ds_var) * k_s * k_s, Q(1, 1)).asDiagonal());
  } else {
    localizer_.SkipStep();
  }
}

PoseEstimate OdometryEstimator::DeadReckoned(const DeadReckoning& dr, TimeNs now_ns) const {
  PoseEstimate out;
  out.t_ns = running_ ? pose_t_ns_ : now_ns;
  out.pose = dr.pose();
  out.covariance = dr.covariance();
  out.distance_m = dr.distance_m();
  out.valid = running_ && (Fresh(wheels_[0], now_ns) || Fresh(wheels_[1], now_ns)) && integrity_.speed_trusted();
  return out;
}

std::optional<Eigen::Vector3d> OdometryEstimator::MapFromOdom(TimeNs now_ns) const {
  // T_map_odom = T_map_base (+) inverse(T_odom_base): a path in odom is moved into the map by it.
  const PoseEstimate map = Pose(now_ns);
  if (!options_.localization_enabled || !localizer_.frame() || !map.valid || !running_) return std::nullopt;
  const Eigen::Vector3d o = odom_.pose();
  double inverse[3], out[3];
  InversePose(o.data(), inverse);
  ComposePose(map.pose.data(), inverse, out);
  return Eigen::Vector3d(out[0], out[1], WrapAngle(out[2]));
}

void OdometryEstimator::StepDeadReckoningSources(TimeNs t_ns) {
  const double dl = wheels_[0].pending_ds_m, dr = wheels_[1].pending_ds_m;
  const double dt = 0.5 * (wheels_[0].pending_dt_s + wheels_[1].pending_dt_s);
  // (a) heading from the wheel difference, eq. (16) as written.
  dead_reckoning_[0].Step(dl, dr);
  // (b) the paper's choice: theta from the compass, distance from the wheels.
  const double ds = 0.5 * (dl + dr);
  const double k = options_.distance_noise_ratio;
  const Eigen::Matrix2d Qds = Eigen::Vector2d(0.5 * k * k * ds * ds, 0.0).asDiagonal();
  // The dead reckoning's (and odom's) distance doubt that does not average over a drive: the
  // rolling radius's scale error, the same in every step (var += 2 D dD + dD^2, D the doubt so far),
  // and the speed's correlated error while it comes from the fusion (a saturated or excluded
  // gyro: 2 sigma^2 tau dt, as the graph's steps). Without them odom's along-track std stayed
  // at 5 mm while a zeroed gyro on the husky loop left it 6-20 cm off. The graph keeps Qds: its
  // scale is a variable.
  double distance_doubt_var = 0.0;
  if (ds != 0.0) {
    const double v_var = 0.25 * (wheels_[0].speed_var_mps2 + wheels_[1].speed_var_mps2);
    const double dD = options_.distance_scale_std * std::abs(ds);
    distance_doubt_var = (2.0 * distance_doubt_m_ + dD) * dD + v_var * dt * 2.0 * options_.speed_error_time_s;
    distance_doubt_m_ += dD;
  }
  if (heading_) {
    dead_reckoning_[1].SetHeading(heading_->yaw_rad + options_.compass_declination_rad,
                                  heading_->yaw_std_rad * heading_->yaw_std_rad);
    dead_reckoning_[1].StepUnicycle(ds, 0.0, Qds);
  } else {
    dead_reckoning_[1].Step(dl, dr);
  }
  // The graph takes only odometry whose speed is VALID; the rest is unknown motion to it (its
  // scale would learn a fault's distances).
  const bool odometry_believed = !options_.localization_enabled || Speed(t_ns).valid;
  // The increments the fused heading (e) combines (source 0 the yaw-rate sensor, 1 the x/y, 2 the wheels).
  std::array<HeadingFusion::Increment, HeadingFusion::kMaxSources> fused_in{};
  std::size_t fused_n = 0;
  // (c) beyond the paper: the yaw rate seen by the wheel gyros' x/y axes, its sign from the wheels.
  double n = 0.0, mag = 0.0, below_floor = 0.0;
  for (const auto& w : wheels_) {
    if (w.last_t_ns && !w.excluded && ToSeconds(t_ns - *w.last_t_ns) <= options_.wheel_timeout_s) {
      mag += w.gyro_yaw_rate_radps;
      n += 1.0;
      if (w.gyro_yaw_rate_radps == 0.0) below_floor += 1.0;
    }
  }
  // The sign comes from the wheels' speeds, not from this step's distances: live, the two wheels'
  // pending intervals can differ (frames bunch up), which flips the sign of dr - dl at times.
  const double wheel_yaw_rate = (wheels_[1].speed_mps - wheels_[0].speed_mps) / options_.track_m;
  if (n > 0.0) {
    mag /= n;
    // A saturated wheel's speed is the speedometer's, the same on both sides: then the sign comes
    // from the compass's yaw rate when it turns clearly, and is otherwise counted as noise.
    double sign_from = wheel_yaw_rate, ambiguous_var = 0.0;
    // So is an excluded wheel's (the fused speed too).
    // And so are wheels that disagree or that a check holds out (swapped sides turn it backwards).
    if (wheels_[0].saturated || wheels_[1].saturated || wheels_[0].excluded || wheels_[1].excluded ||
        wheel_ratio_.disagree() || !integrity_.wheel_ok(Wheel::kLeft) || !integrity_.wheel_ok(Wheel::kRight)) {
      if (const auto cr = CompassYawRate(t_ns); cr && std::abs(*cr) > 0.02) sign_from = *cr;
      else ambiguous_var = mag * mag;
    }
    const double yaw_rate = std::copysign(mag, sign_from);
    gyro_yaw_rate_ = yaw_rate;
    // The ratio learns only where the yaw rate's sign is beyond doubt: on a straight (the magnitude
    // at the noise floor) or in a turn clearly sharper than any radius mismatch could fake. Between
    // the two the sign comes from wheels the ratio itself corrects, a loop that would teach the
    // ratio its own rectified noise.
    const double v_raw = 0.5 * (wheels_[0].raw_speed_mps + wheels_[1].raw_speed_mps);
    const double fake = (std::abs(wheel_ratio_.ratio_error()) + 3.0 * wheel_ratio_.ratio_error_std()) * std::abs(v_raw);
    const bool unambiguous = mag == 0.0 || options_.track_m * mag > 4.0 * fake;
    if (n == 2.0 && unambiguous && !wheels_[0].saturated && !wheels_[1].saturated && !wheels_[0].still &&
        integrity_.calibration_ok(t_ns)) {
      const double raw_yaw = (wheels_[1].raw_speed_mps - wheels_[0].raw_speed_mps) / options_.track_m;
      // The floor at 3 sigma leaves up to that much unseen: count it as the measurement's noise.
      const double yaw_std = 2.0 * options_.gyro_noise_std_radps() / std::sqrt(n);
      wheel_ratio_.Add(t_ns, wheels_[0].raw_speed_mps, wheels_[1].raw_speed_mps, std::copysign(mag, raw_yaw), yaw_std,
                       options_.track_m);
    }
    const double sigma = options_.gyro_noise_std_radps() / std::sqrt(n) * dt;
    Eigen::Matrix2d Q = Qds;
    Q(1, 1) = sigma * sigma + ambiguous_var * dt * dt;
    // Its dead reckoning (odom's on this heading) also gathers the x/y axes' offset and scale
    // errors, which do not average: var += 2 S dS + dS^2 (the graph's steps keep the per-step Q).
    Eigen::Matrix2d Q_dr = Q;
    Q_dr(0, 0) += distance_doubt_var;
    if (!(wheels_[0].still && wheels_[1].still)) {
      const double dS = options_.xy_heading_bias_std_radps * dt + options_.xy_heading_scale_std * std::abs(yaw_rate * dt);
      Q_dr(1, 1) += (2.0 * xy_heading_doubt_rad_ + dS) * dS;
      xy_heading_doubt_rad_ += dS;
    }
    dead_reckoning_[2].StepUnicycle(ds, yaw_rate * dt, Q_dr);
    // For the fused heading: the same doubt, a sign in doubt counted as doubt too (a stretch of such
    // steps may all be the wrong way), and so is the turn a wheel's magnitude floor hides (up to 3
    // sigma, 3.7 mrad/s on the LSM6DS33: a gentle curve reads straight; with the doubt alone the
    // x/y took half the weight on the husky loop, and its odom drifted 0.21 % against 0.13 %).
    const double floor_radps = 3.0 * options_.gyro_noise_std_radps() * below_floor / n;
    // Not from a saturated wheel: its spin (full scale) corrects the tilt's leak into x/y wrongly.
    if (!wheels_[0].saturated && !wheels_[1].saturated) {
      fused_in[fused_n++] = {1, yaw_rate * dt, sigma * sigma,
                             options_.xy_heading_bias_std_radps * dt + options_.xy_heading_scale_std * std::abs(yaw_rate * dt) +
                                 (std::sqrt(ambiguous_var) + floor_radps) * dt};
    }
    if (options_.localization_enabled && options_.heading == HeadingSource::kWheelGyro) {
      AddGraphStep(t_ns, dt, ds, yaw_rate * dt, Q, odometry_believed);
    }
  } else if (wheels_[0].excluded || wheels_[1].excluded || !integrity_.wheel_ok(Wheel::kLeft) ||
             !integrity_.wheel_ok(Wheel::kRight)) {
    // No x/y rate and a wheel held out: the difference says nothing of the turn (an excluded
    // wheel's distance is the fused speed's). The heading is unknown up to any car's yaw rate over
    // the time it lasts, (w_max T)^2, so that no frame after it claims the turn it missed (swapped
    // wheels on the e2o: odom 787 m off with VALID=1 once the swap ended).
    Eigen::Matrix2d Q = Qds;
    const double d_turn = kMaxYawRateRadps * dt;
    Q(1, 1) = (2.0 * unknown_turn_rad_ + d_turn) * d_turn;
    Q(0, 0) += distance_doubt_var;
    unknown_turn_rad_ += d_turn;
    dead_reckoning_[2].StepUnicycle(ds, 0.0, Q);
  } else {
    unknown_turn_rad_ = 0.0;
    dead_reckoning_[2].Step(dl, dr);
  }
  if (n > 0.0) unknown_turn_rad_ = 0.0;
  // The wheel difference for the fused heading, where both wheels are in and believed, with a doubt
  // from the radius ratio's std (v / b) and the track's scale.
  if (n == 2.0 && !wheels_[0].saturated && !wheels_[1].saturated && !wheel_ratio_.disagree() &&
      integrity_.wheel_ok(Wheel::kLeft) && integrity_.wheel_ok(Wheel::kRight)) {
    // From the wheels' speeds, not this step's distances (whose intervals can differ live: 14 mrad
    // in one step of the husky loop's straight), their error correlated as the graph's distances'
    // (2 sigma^2 tau dt per step).
    const double b = options_.track_m, dtheta = wheel_yaw_rate * dt;
    const double v_abs = 0.5 * (std::abs(wheels_[0].speed_mps) + std::abs(wheels_[1].speed_mps));
    const double white = (wheels_[0].speed_var_mps2 + wheels_[1].speed_var_mps2) / (b * b) * dt * 2.0 * options_.speed_error_time_s;
    fused_in[fused_n++] = {2, dtheta, white, 3.0 * wheel_ratio_.ratio_error_std() * v_abs / b * dt + options_.track_rel_std * std::abs(dtheta)};
  }
  // (d) beyond the paper: the car's yaw-rate sensor, bias-corrected, checked against the wheels
  // (yaw_rate_check.h) where both are in; while it is silent or faulted, the step (c) took (the
  // wheel gyros' or the wheels').
  bool yaw_rate_step = false;
  bool yaw_rate_standing = false;
  std::optional<double> w = yaw_rate_.RateAt(t_ns);
  if (w && n == 2.0 && !wheels_[0].saturated && !wheels_[1].saturated && !wheels_[0].excluded && !wheels_[1].excluded &&
      integrity_.calibration_ok(t_ns)) {
    // The reference: the wheels' difference, with the radius ratio's doubt as its margin (the wheel
    // gyros' x/y rate was tried: its size rectifies a rough road and its axes' offsets, 0.1 rad/s
    // too many on WID trial02 at 2 m/s).
    const double v_raw = 0.5 * (std::abs(wheels_[0].raw_speed_mps) + std::abs(wheels_[1].raw_speed_mps));
    // The wheels' speeds have the estimated ratio taken out: what is left is its 3 sigma.
    const double ratio_doubt = 3.0 * wheel_ratio_.ratio_error_std();
    const auto missed = yaw_rate_check_.Add(t_ns, *w, wheel_yaw_rate, ratio_doubt * v_raw / options_.track_m, v_raw);
    if (missed) {
      // It turned the heading by this much before it was caught, and moved the position across the
      // track by driving on that heading: the frames it moved keep both in their std (the position's
      // in x and y, whichever way the track ran).
      const double heading_var = missed->heading_rad * missed->heading_rad;
      const double lateral_var = missed->lateral_m * missed->lateral_m;
      dead_reckoning_[3].AddHeadingVariance(heading_var);
      dead_reckoning_[3].AddUnknownMotion(lateral_var, 0.0);
      dead_reckoning_[4].AddHeadingVariance(heading_var);  // its weight at most 1
      dead_reckoning_[4].AddUnknownMotion(lateral_var, 0.0);
      if (OdomSource() == HeadingSource::kYawRate || OdomSource() == HeadingSource::kFused) {
        odom_.AddHeadingVariance(heading_var);
        odom_.AddUnknownMotion(lateral_var, 0.0);
      }
    }
  }
  if (yaw_rate_check_.faulted()) w.reset();
  if (!w) last_yaw_rate_radps_.reset();
  if (w && wheels_[0].still && wheels_[1].still) {
    // A car that stands does not turn (the sensor's offset is being learnt from it): no heading
    // step and no doubt added.
    dead_reckoning_[3].StepUnicycle(ds, 0.0, Qds);
    last_yaw_rate_radps_.reset();
    yaw_rate_step = true;
    yaw_rate_standing = true;
    if (options_.localization_enabled && options_.heading == HeadingSource::kYawRate) {
      Eigen::Matrix2d Q = Qds;
      Q(1, 1) = yaw_rate_.StepVariance(dt);  // the graph's steps keep a floor (an information matrix)
      AddGraphStep(t_ns, dt, ds, 0.0, Q, odometry_believed);
    }
  } else if (w) {
    Eigen::Matrix2d Q = Qds;
    Q(1, 1) = yaw_rate_.StepVariance(dt);
    // The dead reckoning (and odom) on the sensor: its heading's variance with the bias's and the
    // scale's errors accumulated, and the heading error the GNSS courses saw taken back, a little
    // each step (yaw_rate_sensor.h).
    Eigen::Matrix2d Q_dr = Qds;
    Q_dr(0, 0) += distance_doubt_var;
    Q_dr(1, 1) = yaw_rate_.TakeHeadingStep(dt, *w * dt);
    const double max_take = yaw_rate_.options().course_heading_rate_radps * dt;
    const double take = std::clamp(-yaw_rate_.HeadingError() - course_heading_taken_rad_, -max_take, max_take);
    course_heading_taken_rad_ += take;
    // Its frames are latency_s late: the heading at now is the integral's plus latency_s w, so each
    // step adds latency_s times the rate's change (0 over any straight; 0.16 m a 90 deg turn at
    // 5 m/s with 20 ms).
    const double lead = last_yaw_rate_radps_ ? yaw_rate_.options().latency_s * (*w - *last_yaw_rate_radps_) : 0.0;
    last_yaw_rate_radps_ = *w;
    dead_reckoning_[3].StepUnicycle(ds, *w * dt + take + lead, Q_dr);
    yaw_rate_step = true;
    // The fused heading's reference, led, its doubt on the led step (its take-back is weighted
    // apart, below). A turn's end is then a large step for the sensor as its start was: with the
    // doubt on w dt alone its start came at a weight of 0.87 and its end at 1.0, and e2o's first
    // turn kept 2.4 mrad.
    fused_in[fused_n++] = {0, *w * dt + lead, yaw_rate_.WhiteStepVariance(dt), yaw_rate_.StepDoubt(dt, *w * dt + lead)};
    if (options_.localization_enabled && options_.heading == HeadingSource::kYawRate) {
      // The graph's increments lead the latency too (not the courses' take-back: the graph has the
      // courses as factors). Without it an RTK receiver's centimetre fixes disagreed with every
      // increment in a turn and the gate refused 268 of e2o-rtk's 696 fixes.
      AddGraphStep(t_ns, dt, ds, *w * dt + lead, Q, odometry_believed);
    }
  } else {
    const DeadReckoning::StepRecord& c = dead_reckoning_[2].last_step();
    dead_reckoning_[3].StepUnicycle(c.ds_m, c.dtheta_rad, c.Q);
  }
  // (e) beyond the paper: the three combined into the best heading (heading_fusion.h). A car that
  // stands does not turn; with no source in, the step (c) took (an unknown turn, or the wheels').
  bool fused_step = false;
  fused_weight_.fill(0.0);
  if (yaw_rate_standing) {
    dead_reckoning_[4].StepUnicycle(ds, 0.0, Qds);
    fused_step = true;
    if (options_.localization_enabled && options_.heading == HeadingSource::kFused) {
      Eigen::Matrix2d Q = Qds;
      Q(1, 1) = yaw_rate_.StepVariance(dt);
      AddGraphStep(t_ns, dt, ds, 0.0, Q, odometry_believed);
    }
  } else if (fused_n > 0) {
    const HeadingFusion::Step f = fused_heading_.Fuse(fused_in.data(), fused_n, std::max(dt, 1e-6));
    fused_weight_ = f.weight;
    // The heading error the GNSS courses saw in the sensor (yaw_rate_sensor.h), taken back in the
    // share the fused heading had of it: the sensor's doubt, weighted by its weight as it came (the
    // whole of it overcorrected e2o's first turn, which the wheel gyros' x/y half measured: 1.50 %).
    for (std::size_t i = 0; i < fused_n; ++i) {
      if (fused_in[i].source != 0) continue;
      const double dS = yaw_rate_.StepDoubt(dt, fused_in[i].dtheta_rad);
      fused_sensor_doubt_[0] += dS;
      fused_sensor_doubt_[1] += f.weight[0] * dS;
    }
    const double share = fused_sensor_doubt_[0] > 0.0 ? fused_sensor_doubt_[1] / fused_sensor_doubt_[0] : 0.0;
    const double max_take = yaw_rate_.options().course_heading_rate_radps * dt;
    const double take = std::clamp(-share * yaw_rate_.HeadingError() - fused_course_taken_rad_, -max_take, max_take);
    fused_course_taken_rad_ += take;
    Eigen::Matrix2d Q_dr = Qds;
    Q_dr(0, 0) += distance_doubt_var;
    Q_dr(1, 1) = f.heading_var_rad2;
    dead_reckoning_[4].StepUnicycle(ds, f.dtheta_rad + take, Q_dr);
    fused_step = true;
    if (options_.localization_enabled && options_.heading == HeadingSource::kFused) {
      Eigen::Matrix2d Q = Qds;
      Q(1, 1) = f.white_var_rad2 + f.doubt_rad * f.doubt_rad;  // per step, as StepVariance
      AddGraphStep(t_ns, dt, ds, f.dtheta_rad, Q, odometry_believed);
    }
  } else {
    const DeadReckoning::StepRecord& c = dead_reckoning_[2].last_step();
    dead_reckoning_[4].StepUnicycle(c.ds_m, c.dtheta_rad, c.Q);
  }
  const bool graph_has_step = (options_.heading == HeadingSource::kWheelGyro && n > 0.0) ||
                              (options_.heading == HeadingSource::kYawRate && yaw_rate_step) ||
                              (options_.heading == HeadingSource::kFused && fused_step);
  if (options_.localization_enabled && !graph_has_step) {
    // Heading change from the wheel difference: [ds, dtheta] = A [ds_l, ds_r].
    const double k_s = 1.0 / radius_scale_, b = options_.track_m;
    const double sl = k * dl * k_s, sr = k * dr * k_s;
    Eigen::Matrix2d A;
    A << 0.5, 0.5, -1.0 / b, 1.0 / b;
    Eigen::Matrix2d Qw = A * Eigen::Vector2d(sl * sl, sr * sr).asDiagonal() * A.transpose();
    if (wheels_[0].excluded || wheels_[1].excluded) {
      // An excluded wheel's distance is the fused speed's, the same on both sides: the difference
      // says nothing of the turn. Unknown up to any car's yaw rate, so that the fixes and the
      // compass place the heading (swapped wheels on e2o's turns: the graph held 10 s of them as
      // straight with a tight std, the pose 25 m off while VALID after the fault).
      Qw(1, 1) += kMaxYawRateRadps * kMaxYawRateRadps * dt * dt;
    }
    if (odometry_believed) localizer_.AddStep(t_ns, ds * k_s, (dr - dl) / b, Qw);
    else localizer_.SkipStep();
  }
  pose_t_ns_ = t_ns;
  for (auto& ws : wheels_) {
    ws.pending_ds_m = 0.0;
    ws.pending_dt_s = 0.0;
    ws.pending = false;
  }
}

void OdometryEstimator::UpdateVehicleSpeed(TimeNs t_ns) {
  if (wheels_[0].still && wheels_[1].still) {
    fusion_.AddZeroVelocity(t_ns);
    return;
  }
  if (!running_) return;
  const bool l = Fresh(wheels_[0], t_ns);
  const bool r = Fresh(wheels_[1], t_ns);
  if (l && r) {
    // (v_l + v_r) / 2: the yaw rate cancels.
    const double z = 0.5 * (wheels_[0].speed_mps + wheels_[1].speed_mps);
    const double var = 0.25 * (wheels_[0].speed_var_mps2 + wheels_[1].speed_var_mps2);
    fusion_.AddWheels(t_ns, z, var, SpeedFusion::Wheels::kBoth);
    if (!wheels_[0].saturated && !wheels_[1].saturated) {
      // The Doppler scale compares against the configured radii (left/right corrected).
      const double vl = wheel_ratio_.CorrectLeft(wheels_[0].raw_speed_mps);
      const double vr = wheel_ratio_.CorrectRight(wheels_[1].raw_speed_mps);
      if (integrity_.calibration_ok(t_ns)) gnss_speed_.AddWheels(t_ns, 0.5 * (vl + vr), (vr - vl) / options_.track_m);
    }
    return;
  }
  if (!l && !r) return;
  // One wheel: v = v_l + (b/2) w or v = v_r - (b/2) w. |w| from that wheel's x/y axes; its sign
  // is the one whose speed the state (kept by the speedometer and, until now, both wheels) expects,
  // when the two candidates lie clearly apart as seen from it; else the compass's, when its rate is
  // the size the x/y axes see; else the correction's size becomes noise. Beyond the paper (one
  // wheel): a wrong sign is an error of b |w| (0.9 m/s on e2o's turns) that no std would cover.
  const WheelState& w = l ? wheels_[0] : wheels_[1];
  const double half_b = 0.5 * options_.track_m;
  double z = w.speed_mps, var = w.speed_var_mps2;
  const double sg = options_.gyro_noise_std_radps();
  const double c = half_b * w.gyro_yaw_rate_radps;  // the correction's size
  const double side = l ? 1.0 : -1.0;               // its sign for a left turn (w > 0)
  // (No state yet after a restart: the first measurement initialises it, the sign then not known.)
  const bool have_prior = fusion_.initialized();
  const SpeedFusion::Output prior = have_prior ? fusion_.OutputAt(t_ns) : SpeedFusion::Output{};
  const double d_left = std::abs(z + side * c - prior.speed_mps), d_right = std::abs(z - side * c - prior.speed_mps);
  const auto compass_rate = CompassYawRate(t_ns);
  const bool compass = compass_rate && std::abs(*compass_rate) > 0.02 &&
                       std::abs(std::abs(*compass_rate) - w.gyro_yaw_rate_radps) <= 0.5 * w.gyro_yaw_rate_radps + 0.05;
  double unresolved = 0.0;
  if (have_prior && c > 0.0 && std::abs(d_left - d_right) > 3.0 * prior.speed_std_mps + 0.1) {
    z += (d_left < d_right ? side : -side) * c;
    var += half_b * half_b * 4.0 * sg * sg;
  } else if (c > 0.0 && compass) {
    z += (*compass_rate > 0.0 ? side : -side) * c;
    var += half_b * half_b * 4.0 * sg * sg;
  } else {
    var += c * c + half_b * half_b * 4.0 * sg * sg;
    unresolved = c;
  }
  // An unresolved sign is the same error sample after sample, which the filter's std averages
  // away: the published std carries it whole (Speed()).
  one_wheel_unresolved_mps_ = unresolved;
  fusion_.AddWheels(t_ns, z, var, SpeedFusion::Wheels::kOne);
}

std::optional<double> OdometryEstimator::CompassYawRate(TimeNs t_ns) const {
  if (!heading_ || !compass_yaw_rate_radps_ || ToSeconds(t_ns - heading_->t_ns) > 0.2) return std::nullopt;
  // Only once the low-pass has settled (two time constants): it starts at one difference of two
  // noisy headings (2 deg each on e2o: 0.5 rad/s of noise; after a silence it read -3.9 rad/s in
  // a left turn, flipped the one-wheel correction and put the speed 0.9 m/s off while VALID).
  if (!compass_rate_since_ns_ || ToSeconds(t_ns - *compass_rate_since_ns_) < 1.0) return std::nullopt;
  return compass_yaw_rate_radps_;
}

void OdometryEstimator::Add(const SpeedometerReading& reading) {
  speedometer_ = reading;
  if (fusion_.initialized() && ToSeconds(reading.t_ns - fusion_.t_ns()) > options_.restart_gap_s) {
    // Back after a silence or a clock step, the speedometer first: the prediction over the gap means nothing.
    fusion_.Restart();
    ++restarts_;
    settled_after_ns_ = reading.t_ns + static_cast<TimeNs>(options_.restart_settle_s * 1e9);
  }
  const SpeedometerCalibration& k = fusion_.calibration();
  // The fusion takes only a reading the redundancy checks believe.
  if (integrity_.AddSpeedometer(reading.t_ns, reading.speed_kph, k.scale(), k.scale_std(), k.delay_s())) {
    fusion_.AddSpeedometer(reading.t_ns, reading.speed_kph, integrity_.calibration_ok(reading.t_ns));
  }
}

void OdometryEstimator::Add(const GnssFix& fix) {
  if (!first_fix_ && fix.fix_type >= 2) first_fix_ = fix;
  if (!options_.localization_enabled) return;
  localizer_.AddGnss(fix);
  ApplyGnssRadiusScale();
}

void OdometryEstimator::Add(const GnssVelocity& velocity) {
  integrity_.AddGnssSpeed(velocity);
  const uint64_t refused = yaw_rate_.courses_refused();
  yaw_rate_.AddCourse(velocity);
  if (yaw_rate_.courses_refused() != refused) {
    // The course disagrees with the sensor's heading beyond its gate: the heading that follows the
    // sensor claims no better than that disagreement (the sensor drifting where the wheels cannot
    // check it, or the receiver wrong: either way the std must not say the heading is known).
    const double nu2 = yaw_rate_.last_refused_innovation_rad() * yaw_rate_.last_refused_innovation_rad();
    auto at_least = [nu2](DeadReckoning& dr) { dr.AddHeadingVariance(nu2 - dr.covariance()(2, 2)); };
    at_least(dead_reckoning_[3]);
    if (fused_weight_[0] > 0.0) at_least(dead_reckoning_[4]);  // the sensor was in the fused heading
    if (OdomSource() == HeadingSource::kYawRate || (OdomSource() == HeadingSource::kFused && fused_weight_[0] > 0.0)) {
      at_least(odom_);
    }
  }
  if (options_.localization_enabled) localizer_.AddGnssVelocity(velocity);
  if (options_.radius_scale_from_gnss_speed && integrity_.calibration_ok(velocity.t_ns) && gnss_speed_.Add(velocity)) {
    ApplyGnssRadiusScale();
  }
}

// The GNSS hook of the speed fusion: the graph's wheel scale or the Doppler's, the more certain,
// once it is certain enough.
void OdometryEstimator::ApplyGnssRadiusScale() {
  const double max_std = options_.radius_scale_from_gnss_max_std;
  std::optional<std::pair<double, double>> best;
  if (options_.radius_scale_from_gnss_speed && gnss_speed_.updates() > 0 && gnss_speed_.scale_std() <= max_std) {
    best = {gnss_speed_.scale(), gnss_speed_.scale_std()};
  }
  const Localizer::Calibration c = localizer_.calibration();
  if (options_.localization_enabled && options_.radius_scale_from_gnss && c.valid && c.scale_std > 0.0 &&
      c.scale_std <= max_std && (!best || c.scale_std < best->second)) {
    best = {c.scale, c.scale_std};
  }
  if (best) SetRadiusScale(best->first, best->second);
}

void OdometryEstimator::Add(const YawRateSample& sample) {
  // Standing: both wheels' zero-velocity detectors, or, where a wheel's noise keeps its detector
  // from ever saying so (WID's left hub sensor: never in trial02), a speedometer at 0 and both
  // wheels' speeds (the bias-corrected gyros) within a few cm/s of 0.
  bool standing = wheels_[0].still && wheels_[1].still;
  if (!standing && SpeedometerState(sample.t_ns) == ZeroVelocityDetector::Speedometer::kZero) {
    constexpr double kStandingMps = 0.03;
    standing = true;
    for (const auto& w : wheels_) {
      standing = standing && w.last_t_ns && ToSeconds(sample.t_ns - *w.last_t_ns) <= options_.wheel_timeout_s &&
                 std::abs(w.speed_mps) < kStandingMps;
    }
  }
  yaw_rate_.Add(sample, running_ && standing);
}

void OdometryEstimator::Add(const HeadingMeasurement& heading) {
  integrity_.AddHeading(heading);
  if (options_.localization_enabled) localizer_.AddHeading(heading);
  if (heading_) {
    const double dt = ToSeconds(heading.t_ns - heading_->t_ns);
    if (dt > 0.0 && dt < 0.5) {
      const double rate = std::remainder(heading.yaw_rad - heading_->yaw_rad, 2.0 * M_PI) / dt;
      const double alpha = dt / (0.5 + dt);  // 0.5 s low-pass: the compass is noisy, only the sign is used
      compass_yaw_rate_radps_ = compass_yaw_rate_radps_ ? *compass_yaw_rate_radps_ + alpha * (rate - *compass_yaw_rate_radps_)
                                                        : rate;
      if (!compass_rate_since_ns_) compass_rate_since_ns_ = heading.t_ns;
    } else {
      compass_yaw_rate_radps_.reset();
      compass_rate_since_ns_.reset();
    }
  }
  heading_ = heading;
}

void OdometryEstimator::SetRadiusScale(double scale, double scale_std) {
  assert(scale > 0.0 && scale_std >= 0.0);
  radius_scale_ = scale;
  radius_scale_std_ = scale_std;
  fusion_.SetRadiusScale(1.0, scale_std);  // the wheel speeds reaching the fusion carry the scale already
}

SpeedEstimate OdometryEstimator::Speed(TimeNs now_ns) const {
  SpeedEstimate out;
  out.t_ns = now_ns;
  if (!fusion_.initialized()) return out;
  const SpeedFusion::Wheels wheels = fusion_.wheels_used(now_ns, options_.wheel_timeout_s);
  const bool speedometer = fusion_.speedometer_fresh(now_ns);
  switch (wheels) {
    case SpeedFusion::Wheels::kBoth: out.source = speedometer ? SpeedSource::kFused : SpeedSource::kWheelImu; break;
    case SpeedFusion::Wheels::kOne: out.source = speedometer ? SpeedSource::kOneWheelFused : SpeedSource::kOneWheel; break;
    case SpeedFusion::Wheels::kNone:
      out.source = speedometer ? SpeedSource::kSpeedometer : SpeedSource::kNone;
      break;
  }
  if (out.source == SpeedSource::kNone) return out;
  const SpeedFusion::Output o = fusion_.OutputAt(now_ns);
  out.t_ns = o.t_ns;
  out.speed_mps = o.speed_mps;
  out.accel_mps2 = o.accel_mps2;
  out.speed_std_mps = o.speed_std_mps;
  out.accel_std_mps2 = o.accel_std_mps2;
  if (wheels == SpeedFusion::Wheels::kNone) {
    // The speedometer alone: the filter's std assumes its interval and delay are as modelled; what
    // it can be off by is half a step, the acceleration over the delay and the reading's period,
    // and k's uncertainty: that bound is two of the published sigmas (beyond the paper, measured
    // on the saturating e2o drives, where the filter's own std was a third of the error).
    const SpeedometerCalibration& k = fusion_.calibration();
    const double half_step = 0.5 * kKphToMps / k.scale();
    const double timing = std::abs(o.accel_mps2) * (std::max(0.0, k.delay_s()) + 3.0 * k.delay_std_s() + 0.02);
    double bound = half_step + timing + (3.0 * k.scale_std() + 0.01) * std::abs(o.speed_mps);
    if (speedometer_) {
      // A state outside the last reading's interval (it came in with a wrong acceleration) is off
      // by at least that much.
      const SpeedInterval in = ReadingInterval(std::round(speedometer_->speed_kph), options_.fusion.rounding);
      const double v = std::abs(o.speed_mps) * k.scale();
      bound += std::max({0.0, in.lo_mps - v, v - in.hi_mps}) / k.scale();
    }
    out.speed_std_mps = std::max(out.speed_std_mps, 0.5 * bound);
  }
  // The wheels' own disagreement (within the margins that exclude one): their mean is off by up to
  // half of it. Beyond the paper, which has one wheel and trusts it.
  const double lr = 0.5 * integrity_.wheel_residual_mps(now_ns);
  if (wheels == SpeedFusion::Wheels::kBoth && lr > 0.0) out.speed_std_mps = std::hypot(out.speed_std_mps, lr);
  if (wheels == SpeedFusion::Wheels::kOne) out.speed_std_mps = std::hypot(out.speed_std_mps, one_wheel_unresolved_mps_);
  // Before the start-up check has passed, the configured radii are not yet confirmed by the data:
  // the wheels are only as good as the speedometer vouches for them, through any k the check
  // allows. The std covers their distance to the reading's interval (beyond the timing slack of
  // the delay) plus half a step (e2o replayed with the Husky's radii: 1.0 m/s off at a std of 0.02
  // while pulling away, below the speed at which the check can tell).
  if (!integrity_.startup_verified() && wheels != SpeedFusion::Wheels::kNone && speedometer_ &&
      std::abs(o.speed_mps) > 0.05) {
    const SpeedometerCalibration& k = fusion_.calibration();
    const SpeedInterval in = ReadingInterval(std::round(speedometer_->speed_kph), options_.fusion.rounding);
    const double e = options_.fusion.max_scale_error;
    const double v = std::abs(o.speed_mps);
    const double slack = std::abs(o.accel_mps2) * (std::max(0.0, k.delay_s()) + 0.05);
    const double distance = std::max({0.0, in.lo_mps / (1.0 + e) - v - slack, v - in.hi_mps / (1.0 - e) - slack});
    out.speed_std_mps = std::hypot(out.speed_std_mps, distance + 0.5 * (in.hi_mps - in.lo_mps));
  }
  // The wheels' slip while accelerating or braking (e2o: 0.045 m/s at 1.5 m/s^2 and 9 m/s, with a
  // std of 0.006 before this term).
  if (wheels != SpeedFusion::Wheels::kNone) {
    out.speed_std_mps = std::hypot(out.speed_std_mps, options_.slip_std_per_mps2 * o.accel_mps2 * o.speed_mps);
  }
  // VALID only when the sources agree (or one is left) and the speed has settled after a restart.
  out.valid = integrity_.speed_trusted() && (!settled_after_ns_ || now_ns >= *settled_after_ns_);
  // The result's own plausibility (beyond the paper): a std no controller can use is a state that
  // measurements the vote had not yet caught pulled away.
  if (out.speed_std_mps > options_.integrity.max_valid_std_mps) out.valid = false;
  return out;
}

WheelsEstimate OdometryEstimator::Wheels(TimeNs now_ns) const {
  WheelsEstimate out;
  out.t_ns = now_ns;
  if (!running_ || !Fresh(wheels_[0], now_ns) || !Fresh(wheels_[1], now_ns)) return out;
  out.t_ns = std::max(*wheels_[0].last_t_ns, *wheels_[1].last_t_ns);
  out.left_mps = wheels_[0].speed_mps;
  out.right_mps = wheels_[1].speed_mps;
  out.yaw_rate_radps = MotionFromWheels(out.left_mps, out.right_mps, options_.track_m).yaw_rate_radps;
  out.valid = true;
  return out;
}

PoseEstimate OdometryEstimator::Pose(TimeNs now_ns) const {
  PoseEstimate out = Pose(now_ns, options_.heading);
  if (!options_.localization_enabled) return out;
  const LocalizedPose l = localizer_.Pose(now_ns);
  if (localizer_.aligning()) {
    // RIMODO_ORIGIN already names the fixes' frame, and the heading in it is not known yet: the
    // dead reckoning's start frame would be a pose in the wrong frame. Not valid until aligned.
    out.valid = false;
    return out;
  }
  if (!l.valid) return out;  // before the first fix: the dead reckoning from the start point
  out.t_ns = l.t_ns;
  out.pose = l.pose;
  out.covariance = l.covariance;
  // The receiver says the pose is further off than its covariance allows: not VALID until a fix
  // agrees again (beyond the paper; e2o: 190 m off with a std of 5 m after both wheels saturated).
  if (localizer_.disputed()) out.valid = false;
  if (localizer_.odometry_unknown()) out.valid = false;
  // While the checks exclude a wheel, the odometry that moved this pose since the last fix was
  // that wheel's (it was wrong before it was found): not VALID until the fault is over.
  if (!integrity_.wheel_ok(Wheel::kLeft) || !integrity_.wheel_ok(Wheel::kRight)) out.valid = false;
  return out;
}

PoseEstimate OdometryEstimator::Pose(TimeNs now_ns, HeadingSource source) const {
  return DeadReckoned(dead_reckoning_[static_cast<int>(source)], now_ns);
}

EstimatorState OdometryEstimator::State(TimeNs now_ns) const {
  if (!wheels_[0].last_t_ns && !wheels_[1].last_t_ns) return EstimatorState::kInit;
  if (!running_) return EstimatorState::kCalibrating;
  if (!integrity_.speed_trusted()) return EstimatorState::kFault;
  if (integrity_.fault() != SpeedFault::kNone) return EstimatorState::kDegraded;
  if (!Fresh(wheels_[0], now_ns) || !Fresh(wheels_[1], now_ns)) return EstimatorState::kDegraded;
  return EstimatorState::kRunning;
}

WheelCalibration OdometryEstimator::Calibration(Wheel wheel) const {
  const int i = static_cast<int>(wheel);
  const double bias = started_[i] ? (options_.rate_filter == RateFilterKind::kRls ? rls_[i].bias_radps()
                                                                                   : kf_[i].bias_radps())
                                  : bias_mean_[i].bias_radps().z();
  const double ratio = wheel == Wheel::kLeft ? wheel_ratio_.CorrectLeft(1.0) : wheel_ratio_.CorrectRight(1.0);
  return WheelCalibration{bias, WheelOpts(wheel).radius_m * radius_scale_ * ratio, started_[i], wheels_[i].saturated};
}

SpeedCalibration OdometryEstimator::SpeedCalibrationState() const {
  SpeedCalibration c;
  const SpeedometerCalibration& k = fusion_.calibration();
  c.speedometer_scale = k.scale();
  c.speedometer_scale_std = k.scale_std();
  c.speedometer_delay_s = k.delay_s();
  c.speedometer_edges = k.edges();
  c.wheel_ratio_error = wheel_ratio_.ratio_error();
  c.wheel_ratio_error_std = wheel_ratio_.ratio_error_std();
  c.wheels_disagree = wheel_ratio_.disagree() || !integrity_.wheel_ok(Wheel::kLeft) || !integrity_.wheel_ok(Wheel::kRight);
  c.speedometer_disagree = fusion_.speedometer_disagree() || !integrity_.speedometer_ok();
  return c;
}

}  // namespace rimodo::estimator

// Vehicle speed from the wheel IMUs and the car's 1 km/h speedometer: rimodo's headline output.
//
// State x = [v, a]: the speed along the car's x axis at the centre of the rear axle (m/s, negative in
// reverse) and its rate (m/s^2), in the wheel IMUs' scale (configured radius times the GNSS radius
// scale, when the localisation has fixed it). Constant acceleration with white jerk:
//   x(t + dt) = F x(t) + w,  F = [1 dt; 0 1],  Q = q_j [dt^3/3 dt^2/2; dt^2/2 dt],  q_j = jerk_std^2.
// Measurements, each applied at its own time stamp:
//   (W) wheels: z = (v_l + v_r) / 2 or, with one wheel, z = v_w +- (b / 2) w (w the yaw rate, its
//       uncertainty added to the noise): z = [1 0] x + n.
//   (Z) zero velocity: both wheels' detectors say standstill: 0 = [1 0] x + n, n tiny.
//   (Q) a speedometer reading q: k |v(t - d)| in I(q) (speedometer_model.h), v(t - d) ~= v - d a, so the
//       reading constrains h x with h = [1, -d] to the interval I(q) / k on the side of the current
//       sign; the update is the exact posterior moments of the Gaussian prior times the interval
//       likelihood (interval_update.h), its edges blurred by k's uncertainty. 0 km/h constrains only
//       |v| < 1 km/h / k: below that the gyros carry the speed, reverse included.
//   (E) a step edge of the reading pins h x to E / k: Gaussian, noise from the reading period.
// All four go through one update, Update(h, posterior moments of h x): the Gaussian ones with the
// Kalman moments, the interval one with the censored ones; that is the only place P changes.
//
// Handover: a wheel whose gyro saturates (flag, or |omega| within a margin of full scale) is not
// used; with none, the speed follows the speedometer scaled by the calibrated k and the constant-
// acceleration prediction. When wheels come back after an outage their measurement noise starts
// inflated by the innovation and decays with `reentry_time_constant_s`, so the output slides back to
// the gyros instead of stepping.
// Output: the published speed never steps. An update moves the state's speed by d; the output
// takes at most `output_max_step_mps` of it at once and the rest as an offset that decays with
// `output_blend_time_s` (the state itself keeps the whole correction). With the wheels in use the
// corrections are far below the limit and the output is the state; the limit acts where the state
// learns in steps: at a speedometer edge while the gyros saturate, and when they come back.
// Disagreement: the wheel speed times k outside the reading's interval by more than
// `disagree_margin_kph` for `disagree_time_s` (a wrong radius, a spinning wheel) sets
// speedometer_disagree().
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"
#include "estimator/speedometer_model.h"

namespace rimodo::estimator {

class SpeedFusion {
 public:
  struct Options {
    double jerk_std_mps3 = 1.0;
    double initial_accel_std_mps2 = 2.0;
    SpeedometerRounding rounding = SpeedometerRounding::kTruncate;
    SpeedometerCalibration::Options calibration;
    double zero_velocity_std_mps = 0.002;
    double reentry_outage_s = 0.1;          // an outage longer than this triggers the slow return
    double reentry_time_constant_s = 1.0;
    double disagree_margin_kph = 1.5;
    double disagree_time_s = 2.0;
    double speedometer_timeout_s = 0.2;
    double output_max_step_mps = 0.005;
    double output_blend_time_s = 0.3;
    double max_scale_error = 0.10;          // |k - 1| beyond this: the wheels' radius or the speedometer is wrong
    double max_extrapolation_s = 0.1;       // OutputAt predicts at most this far past the last measurement
    Status Check() const;
  };
  enum class Wheels { kNone = 0, kOne = 1, kBoth = 2 };

  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit SpeedFusion(const Options& options);

  // Forgets the state (not the calibration): the next measurement starts it again. After a silence
  // or a clock step the prediction over the gap means nothing.
  void Restart();
  // (W): the wheels' speed at the rear axle's centre, its noise variance and how many wheels made it.
  void AddWheels(TimeNs t_ns, double z_mps, double var_mps2, Wheels wheels);
  // (Z)
  void AddZeroVelocity(TimeNs t_ns);
  // (Q)/(E): a speedometer reading; at an edge the calibration (k, delay) learns from it only if
  // `calibrate` (the redundancy checks have seen every source agree for a while).
  void AddSpeedometer(TimeNs t_ns, double speed_kph, bool calibrate = true);
  // A source that fed the state was found wrong (the redundancy checks excluded it): the state
  // holds its share of that source's error, which no measurement told the covariance. Adds var to
  // the speed's variance (a process-noise step at the current time), so the published std covers
  // what the state still carries and the sources left pull it back at their own weight. Beyond
  // the paper, which has no exclusion.
  void AddContamination(double var_mps2);
  // The GNSS hook: the wheel IMUs' scale relative to the configured radius and its std (1, 0 until
  // the localisation fixes it). The fused speed and the calibration are in the configured scale.
  void SetRadiusScale(double scale, double scale_std);

  // The published estimate at `now_ns`: the state predicted from its last measurement to now (at most
  // max_extrapolation_s), with the output blend.
  struct Output {
    TimeNs t_ns = 0;
    double speed_mps = 0.0, accel_mps2 = 0.0, speed_std_mps = 0.0, accel_std_mps2 = 0.0;
  };
  Output OutputAt(TimeNs now_ns) const;

  bool initialized() const { return t_ns_.has_value(); }
  TimeNs t_ns() const { return t_ns_.value_or(0); }
  double speed_mps() const { return radius_scale_ * (x_[0] - output_offset_mps_); }
  double filter_speed_mps() const { return radius_scale_ * x_[0]; }  // the state, without the output blend
  double accel_mps2() const { return radius_scale_ * x_[1]; }
  double speed_std_mps() const;  // filter + radius-scale uncertainty
  double accel_std_mps2() const { return radius_scale_ * std::sqrt(P_(1, 1)); }
  const SpeedometerCalibration& calibration() const { return calibration_; }
  bool speedometer_disagree() const { return speedometer_disagree_; }
  bool speedometer_fresh(TimeNs now_ns) const;
  Wheels wheels_used(TimeNs now_ns, double timeout_s) const;
  uint64_t interval_updates() const { return interval_updates_; }
  uint64_t edge_updates() const { return edge_updates_; }

 private:
  struct Prediction {
    Eigen::Vector2d x;
    Eigen::Matrix2d P;
    double output_offset_mps;
  };
  Prediction Predicted(double dt) const;
  void Predict(TimeNs t_ns);
  void Initialize(TimeNs t_ns, double v, double var);
  // The one covariance update: h x has the posterior moments `post` (given the prior ones).
  void Update(const Eigen::RowVector2d& h, double post_mean, double post_var);
  void GaussianUpdate(const Eigen::RowVector2d& h, double z, double r);
  std::optional<double> WheelSpeedAt(TimeNs t_ns) const;  // IMU-only speed history, for edges

  Options options_;
  SpeedometerCalibration calibration_;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P_ = Eigen::Matrix2d::Identity();
  std::optional<TimeNs> t_ns_;
  double radius_scale_ = 1.0, radius_scale_std_ = 0.0;
  double output_offset_mps_ = 0.0;  // correction not yet passed to the output
  // Wheel history for edge calibration: a short ring of (t, z).
  struct WheelPoint {
    TimeNs t_ns = 0;
    double v_mps = 0.0, var = 0.0;
  };
  std::array<WheelPoint, 128> history_{};
  size_t history_size_ = 0, history_head_ = 0;
  std::optional<TimeNs> last_wheel_t_ns_;
  Wheels last_wheels_ = Wheels::kNone;
  std::optional<TimeNs> reentry_t_ns_;
  double reentry_var_ = 0.0;
  double reentry_residual_mps_ = 0.0;  // wheels - state while they are let back in
  std::optional<SpeedometerReading> last_reading_;
  std::optional<TimeNs> disagree_since_ns_;
  bool speedometer_disagree_ = false;
  uint64_t interval_updates_ = 0, edge_updates_ = 0;
};

}  // namespace rimodo::estimator

#include "estimator/speed_fusion.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "estimator/interval_update.h"

namespace rimodo::estimator {

Status SpeedFusion::Options::Check() const {
  if (Status s = calibration.Check(); !s.ok()) return s;
  for (auto [v, name] : {std::pair{jerk_std_mps3, "fusion.jerk_std_mps3"},
                         {initial_accel_std_mps2, "SpeedFusion::Options::initial_accel_std_mps2 (not a config key)"},
                         {zero_velocity_std_mps, "fusion.zero_velocity_std_mps"},
                         {reentry_outage_s, "SpeedFusion::Options::reentry_outage_s (not a config key)"},
                         {reentry_time_constant_s, "fusion.reentry_time_constant_s"},
                         {disagree_margin_kph, "fusion.disagree_margin_kph"}, {disagree_time_s, "fusion.disagree_time_s"},
                         {speedometer_timeout_s, "estimator.speedometer_timeout_s"},
                         {output_max_step_mps, "SpeedFusion::Options::output_max_step_mps (not a config key)"}, {output_blend_time_s, "SpeedFusion::Options::output_blend_time_s (not a config key)"},
                         {max_scale_error, "SpeedFusion::Options::max_scale_error (not a config key)"},
                         {max_extrapolation_s, "SpeedFusion::Options::max_extrapolation_s (not a config key)"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  // Safety bounds: beyond them the speedometer check would never fire (detection disabled).
  if (disagree_margin_kph > 20.0) {
    return MakeError("fusion.disagree_margin_kph: must be <= 20 km/h (a wider margin disables the speedometer check), got " +
                     std::to_string(disagree_margin_kph));
  }
  if (disagree_time_s > 10.0) {
    return MakeError("fusion.disagree_time_s: must be <= 10 s (a longer wait disables the speedometer check), got " +
                     std::to_string(disagree_time_s));
  }
  if (speedometer_timeout_s > 5.0) {
    return MakeError("estimator.speedometer_timeout_s: must be <= 5 s (a lost speedometer must be noticed), got " +
                     std::to_string(speedometer_timeout_s));
  }
  return Status::Ok();
}

SpeedFusion::SpeedFusion(const Options& options) : options_(options), calibration_(options.calibration) {
}

void SpeedFusion::SetRadiusScale(double scale, double scale_std) {
  assert(scale > 0.0 && scale_std >= 0.0);
  radius_scale_ = scale;
  radius_scale_std_ = scale_std;
}

double SpeedFusion::speed_std_mps() const {
  const double filter = radius_scale_ * radius_scale_ * P_(0, 0);
  const double scale = radius_scale_std_ * x_[0];
  return std::sqrt(filter + scale * scale);
}

bool SpeedFusion::speedometer_fresh(TimeNs now_ns) const {
  return last_reading_ && ToSeconds(now_ns - last_reading_->t_ns) <= options_.speedometer_timeout_s;
}

SpeedFusion::Wheels SpeedFusion::wheels_used(TimeNs now_ns, double timeout_s) const {
  if (!last_wheel_t_ns_ || ToSeconds(now_ns - *last_wheel_t_ns_) > timeout_s) return Wheels::kNone;
  return last_wheels_;
}

void SpeedFusion::Restart() {
  t_ns_.reset();
  x_.setZero();
  P_.setIdentity();
  output_offset_mps_ = 0.0;
  history_size_ = history_head_ = 0;
  last_wheel_t_ns_.reset();
  last_wheels_ = Wheels::kNone;
  reentry_t_ns_.reset();
  reentry_var_ = 0.0;
  reentry_residual_mps_ = 0.0;
  last_reading_.reset();
  disagree_since_ns_.reset();
}

void SpeedFusion::Initialize(TimeNs t_ns, double v, double var) {
  x_ << v, 0.0;
  P_.setZero();
  P_(0, 0) = var;
  P_(1, 1) = options_.initial_accel_std_mps2 * options_.initial_accel_std_mps2;
  t_ns_ = t_ns;
}

SpeedFusion::Prediction SpeedFusion::Predicted(double dt) const {
  // x(t + dt) = F x(t), P(t + dt) = F P F' + Q (the model in the header).
  Eigen::Matrix2d F;
  F << 1.0, dt, 0.0, 1.0;
  const double qj = options_.jerk_std_mps3 * options_.jerk_std_mps3;
  Eigen::Matrix2d Q;
  Q << qj * dt * dt * dt / 3.0, qj * dt * dt / 2.0, qj * dt * dt / 2.0, qj * dt;
  return {F * x_, F * P_ * F.transpose() + Q, output_offset_mps_ * std::exp(-dt / options_.output_blend_time_s)};
}

void SpeedFusion::Predict(TimeNs t_ns) {
  assert(t_ns_);
  const double dt = ToSeconds(t_ns - *t_ns_);
  if (dt <= 0.0) return;  // a measurement at (or just before) the state's time is applied there
  const Prediction p = Predicted(dt);
  x_ = p.x;
  P_ = p.P;
  output_offset_mps_ = p.output_offset_mps;
  t_ns_ = t_ns;
}

SpeedFusion::Output SpeedFusion::OutputAt(TimeNs now_ns) const {
  assert(t_ns_);
  // Between measurements (the speedometer alone comes at 50 Hz) the output follows the model's
  // prediction rather than holding, so it has no staircase at the input's rate.
  const double dt = std::clamp(ToSeconds(now_ns - *t_ns_), 0.0, options_.max_extrapolation_s);
  const Prediction p = Predicted(dt);
  Output out;
  out.t_ns = *t_ns_ + static_cast<TimeNs>(dt * 1e9);
  out.speed_mps = radius_scale_ * (p.x[0] - p.output_offset_mps);
  out.accel_mps2 = radius_scale_ * p.x[1];
  const double scale = radius_scale_std_ * p.x[0];
  // The output blend holds back part of a correction on purpose: the published speed is that far
  // from the state, so its std says so (an honest std covers what is published).
  const double held = radius_scale_ * p.output_offset_mps;
  const double reentry = radius_scale_ * reentry_residual_mps_;
  out.speed_std_mps = std::sqrt(radius_scale_ * radius_scale_ * p.P(0, 0) + scale * scale + held * held + reentry * reentry);
  out.accel_std_mps2 = radius_scale_ * std::sqrt(p.P(1, 1));
  return out;
}

// Projection of a scalar posterior onto the state: with the prior moments mu = h x, s^2 = h P h^T
// and the posterior ones (m, v) of h x, the Gaussian on x with these moments along h is
//   x+ = x + K (m - mu),  P+ = P - K h P (1 - v / s^2),  K = P h^T / s^2.
// For a Gaussian measurement (z, r) the Kalman moments m = mu + s^2 / (s^2 + r) (z - mu) and
// v = s^2 r / (s^2 + r) make this exactly the Kalman update.
void SpeedFusion::Update(const Eigen::RowVector2d& h, double post_mean, double post_var) {
  const Eigen::Vector2d Ph = P_ * h.transpose();
  const double s2 = h * Ph;
  if (!(s2 > 0.0)) return;
  const Eigen::Vector2d K = Ph / s2;
  const Eigen::Vector2d dx = K * (post_mean - h * x_);
  x_ += dx;
  // The output takes at most output_max_step of the speed's correction now, the rest blended in.
  output_offset_mps_ += dx[0] - std::clamp(dx[0], -options_.output_max_step_mps, options_.output_max_step_mps);
  P_ -= (1.0 - post_var / s2) * K * Ph.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  P_(0, 0) = std::max(P_(0, 0), 1e-12);
  P_(1, 1) = std::max(P_(1, 1), 1e-12);
}

void SpeedFusion::GaussianUpdate(const Eigen::RowVector2d& h, double z, double r) {
  const double mu = h * x_;
  const double s2 = (h * P_ * h.transpose())(0, 0);
  Update(h, mu + s2 / (s2 + r) * (z - mu), s2 * r / (s2 + r));
}

std::optional<double> SpeedFusion::WheelSpeedAt(TimeNs t_ns) const {
  // Newest first; interpolate between the two points around t.
  const WheelPoint* after = nullptr;
  for (size_t i = 0; i < history_size_; ++i) {
    const WheelPoint& p = history_[(history_head_ + history_.size() - 1 - i) % history_.size()];
    if (p.t_ns >= t_ns) {
      after = &p;
      continue;
    }
    if (!after) return ToSeconds(t_ns - p.t_ns) <= 0.02 ? std::optional<double>(p.v_mps) : std::nullopt;
    const double span = ToSeconds(after->t_ns - p.t_ns);
    if (span > 0.05) return std::nullopt;  // a gap in the wheel data: no honest value
    const double w = span > 0.0 ? ToSeconds(t_ns - p.t_ns) / span : 0.0;
    return p.v_mps + w * (after->v_mps - p.v_mps);
  }
  return std::nullopt;
}

void SpeedFusion::AddWheels(TimeNs t_ns, double z_mps, double var_mps2, Wheels wheels) {
  assert(wheels != Wheels::kNone && var_mps2 > 0.0);
  history_[history_head_] = {t_ns, z_mps, var_mps2};
  history_head_ = (history_head_ + 1) % history_.size();
  history_size_ = std::min(history_size_ + 1, history_.size());
  if (!t_ns_) {
    Initialize(t_ns, z_mps, var_mps2);
  } else {
    Predict(t_ns);
    const bool back = !last_wheel_t_ns_ || ToSeconds(t_ns - *last_wheel_t_ns_) > options_.reentry_outage_s;
    if (back && last_wheel_t_ns_) {
      // Back after an outage: start from a noise as large as the disagreement, decaying.
      const double innovation = z_mps - x_[0];
      reentry_t_ns_ = t_ns;
      reentry_var_ = 9.0 * std::max(innovation * innovation, P_(0, 0));
    }
    double r = var_mps2;
    if (reentry_t_ns_) {
      const double age = ToSeconds(t_ns - *reentry_t_ns_);
      const double extra = reentry_var_ * std::exp(-2.0 * age / options_.reentry_time_constant_s);
      if (extra < 0.01 * var_mps2) {
        reentry_t_ns_.reset();
      } else {
        r += extra;
      }
    }
    GaussianUpdate(Eigen::RowVector2d(1.0, 0.0), z_mps, r);
    // While the wheels are let back in slowly the state is still away from them by a distance the
    // covariance does not hold (the inflated noise is a choice, not a measurement): the published
    // std carries it until the return is over.
    reentry_residual_mps_ = reentry_t_ns_ ? z_mps - x_[0] : 0.0;
  }
  last_wheel_t_ns_ = t_ns;
  last_wheels_ = wheels;
}

void SpeedFusion::AddContamination(double var_mps2) {
  assert(std::isfinite(var_mps2) && var_mps2 >= 0.0);
  if (!t_ns_) return;
  P_(0, 0) += var_mps2;
}

void SpeedFusion::AddZeroVelocity(TimeNs t_ns) {
  const double r = options_.zero_velocity_std_mps * options_.zero_velocity_std_mps;
  if (!t_ns_) {
    Initialize(t_ns, 0.0, r);
  } else {
    Predict(t_ns);
    GaussianUpdate(Eigen::RowVector2d(1.0, 0.0), 0.0, r);
    GaussianUpdate(Eigen::RowVector2d(0.0, 1.0), 0.0, 0.05 * 0.05);
  }
  // A standstill is the wheels' word: it keeps them "in use" (no slow return when the car moves off).
  reentry_t_ns_.reset();
  last_wheel_t_ns_ = t_ns;
  last_wheels_ = Wheels::kBoth;
}

void SpeedFusion::AddSpeedometer(TimeNs t_ns, double speed_kph, bool calibrate) {
  if (!std::isfinite(speed_kph) || speed_kph < 0.0) return;
  const double q = std::round(speed_kph);
  const double k = calibration_.scale();
  const double sk = calibration_.scale_std();
  const SpeedInterval in = ReadingInterval(q, options_.rounding);
  if (!t_ns_) {
    const double lo = q == 0.0 ? -in.hi_mps : in.lo_mps, hi = in.hi_mps;
    const double mid = 0.5 * (lo + hi) / k;
    Initialize(t_ns, mid, (hi - lo) * (hi - lo) / (12.0 * k * k) + (sk * mid) * (sk * mid));
  } else {
    Predict(t_ns);
  }
  const double sign = x_[0] < 0.0 ? -1.0 : 1.0;
  const double d = std::max(0.0, calibration_.delay_s());
  const double sd = calibration_.delay_std_s();
  const double period = ToSeconds(t_ns - (last_reading_ ? last_reading_->t_ns : t_ns));
  const bool consecutive = last_reading_ && period > 0.0 && period <= 3.0 * options_.calibration.reading_period_s;
  const double q_prev = last_reading_ ? std::round(last_reading_->speed_kph) : q;
  if (consecutive && std::abs(q - q_prev) == 1.0) {
    // (E) the reading stepped between the two samples: at their middle the delayed speed was on the edge.
    const double edge_kph = StepEdgeKph(std::min(q, q_prev), options_.rounding);
    const TimeNs t_mid = t_ns - static_cast<TimeNs>(0.5 * period * 1e9);
    if (const auto v_imu = WheelSpeedAt(t_mid); v_imu && calibrate) calibration_.AddEdge(t_mid, edge_kph, *v_imu, 0.003, x_[1]);
    const double age = ToSeconds(t_ns - t_mid) + d;
    const Eigen::RowVector2d h(1.0, -age);
    const double edge_mps = sign * edge_kph * kKphToMps / k;
    const double timing = std::abs(x_[1]) * period / std::sqrt(12.0);
    const double r = timing * timing + (edge_mps * sk / k) * (edge_mps * sk / k) + (x_[1] * sd) * (x_[1] * sd) + 1e-6;
    GaussianUpdate(h, edge_mps, r);
    ++edge_updates_;
  } else {
    // (Q) the reading as the interval it is.
    const Eigen::RowVector2d h(1.0, -d);
    double lo = in.lo_mps / k, hi = in.hi_mps / k;
    if (q == 0.0) {
      lo = -hi;
    } else if (sign < 0.0) {
      std::swap(lo, hi);
      lo = -lo;
      hi = -hi;
    }
    const double mu = h * x_;
    const double s2 = (h * P_ * h.transpose())(0, 0);
    const double blur = std::hypot(sk / k * std::abs(mu), x_[1] * sd);
    const ScalarMoments post = IntervalPosterior(mu, s2, lo, hi, blur);
    Update(h, post.mean, post.var);
    ++interval_updates_;
  }
  // Disagreement: the wheels' speed, through k, outside the reading's interval by a margin, or a k
  // no speedometer and tyre could make.
  if (std::abs(k - 1.0) > options_.max_scale_error && calibration_.edges() > 10) {
    speedometer_disagree_ = true;
  } else if (wheels_used(t_ns, 0.05) != Wheels::kNone && q > 0.0) {
    const double shown_kph = k * std::abs(x_[0]) / kKphToMps;
    const double outside = std::max(in.lo_mps / kKphToMps - shown_kph, shown_kph - in.hi_mps / kKphToMps);
    if (outside > options_.disagree_margin_kph) {
      if (!disagree_since_ns_) disagree_since_ns_ = t_ns;
      if (ToSeconds(t_ns - *disagree_since_ns_) >= options_.disagree_time_s) speedometer_disagree_ = true;
    } else {
      disagree_since_ns_.reset();
      speedometer_disagree_ = false;
    }
  }
  last_reading_ = SpeedometerReading{t_ns, speed_kph};
}

}  // namespace rimodo::estimator

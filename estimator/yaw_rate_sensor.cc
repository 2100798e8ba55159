#include "estimator/yaw_rate_sensor.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::estimator {

Status YawRateSensor::Options::Check() const {
  // Beyond 1 rad/s a sensor says nothing of a car's turn.
  auto positive = [](double v) { return v > 0.0 && v <= 1.0 && std::isfinite(v); };
  if (!positive(noise_std_radps)) {
    return MakeError("vehicle.yaw_rate_noise_std_radps: must be in (0, 1], got " + std::to_string(noise_std_radps));
  }
  if (!positive(bias_prior_std_radps)) {
    return MakeError("vehicle.yaw_rate_bias_std_radps: must be in (0, 1], got " + std::to_string(bias_prior_std_radps));
  }
  if (!(quantum_radps >= 0.0) || !std::isfinite(quantum_radps)) {
    return MakeError("vehicle.yaw_rate_signal: its resolution must be >= 0 rad/s, got " + std::to_string(quantum_radps));
  }
  if (!positive(timeout_s)) return MakeError("vehicle.yaw_rate_timeout_s: must be in (0, 1], got " + std::to_string(timeout_s));
  if (!(latency_s >= 0.0 && latency_s <= 0.5)) {
    return MakeError("vehicle.yaw_rate_latency_s: must be in [0, 0.5], got " + std::to_string(latency_s));
  }
  if (min_still_samples < 1) return MakeError("min_still_samples: must be >= 1");
  for (auto [v, field] : {std::pair{bias_walk_radps_sqrt_s, "bias_walk_radps_sqrt_s"},
                          {scale_prior_std, "scale_prior_std"}, {scale_walk_per_sqrt_s, "scale_walk_per_sqrt_s"},
                          {course_min_speed_mps, "course_min_speed_mps"}, {course_max_turn_radps, "course_max_turn_radps"},
                          {course_std_floor_rad, "course_std_floor_rad"}, {course_gate_sigma, "course_gate_sigma"},
                          {course_heading_rate_radps, "course_heading_rate_radps"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      return MakeError(std::string("YawRateSensor::Options::") + field + " (not a config key): must be > 0");
    }
  }
  return Status::Ok();
}

YawRateSensor::YawRateSensor(const Options& options) : options_(options) {
  P_(1, 1) = options.bias_prior_std_radps * options.bias_prior_std_radps;
  P_(2, 2) = options.scale_prior_std * options.scale_prior_std;
}

double YawRateSensor::WhiteVariance() const {
  return options_.noise_std_radps * options_.noise_std_radps + options_.quantum_radps * options_.quantum_radps / 12.0;
}

void YawRateSensor::Add(const YawRateSample& sample, bool still) {
  if (!std::isfinite(sample.yaw_rate_radps)) return;
  if (last_ && sample.t_ns <= last_->t_ns) return;  // out of order or repeated: the newest stands
  if (last_) {
    const double dt = static_cast<double>(sample.t_ns - last_->t_ns) * 1e-9;
    if (dt < 0.5) {
      period_s_ += 0.05 * (dt - period_s_);
      const double turned = (last_->yaw_rate_radps - bias_radps_) / (1.0 + scale_) * dt;
      psi_rad_ += turned;  // the sensor's own heading, for the course
      dpsi_rad_ += turned;
    }
  }
  last_ = sample;
  ++samples_;
  if (still) {
    still_sum_ += sample.yaw_rate_radps;
    ++still_n_;
    if (still_n_ >= options_.min_still_samples) {
      // The standstill's mean so far is the bias (a car that stands does not turn).
      bias_radps_ = still_sum_ / still_n_;
      // The standstill's estimate owes nothing to the course: its row and column are its own.
      P_.row(1).setZero();
      P_.col(1).setZero();
      P_(1, 1) = std::min(options_.bias_prior_std_radps * options_.bias_prior_std_radps, WhiteVariance() / still_n_);
      ++bias_updates_;
    }
  } else {
    still_sum_ = 0.0;
    still_n_ = 0;
  }
}

void YawRateSensor::AddCourse(const GnssVelocity& v) {
  if (!options_.use_gnss_course || !std::isfinite(v.course_rad) || !(v.speed_mps >= options_.course_min_speed_mps)) return;
  const std::optional<double> w = RateAt(v.t_ns);
  if (!w || std::abs(*w) > options_.course_max_turn_radps) return;
  const double r_std = std::max(options_.course_std_floor_rad, v.speed_acc_mps / v.speed_mps);
  const double R = r_std * r_std;
  const double z = std::remainder(psi_rad_ - v.course_rad, 2.0 * M_PI);
  if (!course_started_) {
    // The first course fixes c and c0 (the start heading is unknown, so this says nothing of the
    // bias); they are one value now, so fully correlated.
    c_rad_ = c0_rad_ = z;
    for (int i : {0, 3}) {
      P_.row(i).setZero();
      P_.col(i).setZero();
    }
    P_(0, 0) = P_(3, 3) = P_(0, 3) = P_(3, 0) = R;
    course_t_ns_ = v.t_ns;
    dpsi_rad_ = 0.0;
    course_started_ = true;
    return;
  }
  // Predict over the interval: c' = db + dk w (their means 0 after each reset); the white rate
  // noise integrates into c; db and dk walk.
  const double dt = std::max(0.0, static_cast<double>(v.t_ns - course_t_ns_) * 1e-9);
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 1) = dt;
  F(0, 2) = dpsi_rad_;
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  Q(0, 0) = WhiteVariance() * period_s_ * dt;
  Q(1, 1) = options_.bias_walk_radps_sqrt_s * options_.bias_walk_radps_sqrt_s * dt;
  Q(2, 2) = options_.scale_walk_per_sqrt_s * options_.scale_walk_per_sqrt_s * dt;
  P_ = F * P_ * F.transpose() + Q;
  course_t_ns_ = v.t_ns;
  dpsi_rad_ = 0.0;
  // Update with z = c + v.
  const double nu = std::remainder(z - c_rad_, 2.0 * M_PI);
  const double S = P_(0, 0) + R;
  if (nu * nu > options_.course_gate_sigma * options_.course_gate_sigma * S) {
    ++courses_refused_;
    last_refused_nu_rad_ = nu;
    // Courses refused in a row: start again from the next (the heading and course parted for good,
    // a slide or a frame error; the bias keeps what it had).
    if (++refused_in_row_ >= 25) {
      banked_error_rad_ += c_rad_ - c0_rad_;  // what this run saw stays seen
      course_started_ = false;
      refused_in_row_ = 0;  // the restarted filter gets its own 25
    }
    return;
  }
  refused_in_row_ = 0;
  const Eigen::Vector4d K = P_.col(0) / S;
  c_rad_ += K(0) * nu;
  bias_radps_ += K(1) * nu;  // db = b - b^: folded into b^
  scale_ += K(2) * nu;       // dk = k - k^
  c0_rad_ += K(3) * nu;
  const Eigen::RowVector4d h = P_.row(0);
  P_ -= K * h;
  P_ = 0.5 * (P_ + P_.transpose());
  ++courses_used_;
}

std::optional<double> YawRateSensor::RateAt(TimeNs now_ns) const {
  if (!last_ || static_cast<double>(now_ns - last_->t_ns) * 1e-9 > options_.timeout_s) return std::nullopt;
  return (last_->yaw_rate_radps - bias_radps_) / (1.0 + scale_);
}

double YawRateSensor::bias_std_radps() const {
  return std::sqrt(P_(1, 1));
}

double YawRateSensor::TakeHeadingStep(double dt_s, double dtheta_rad) {
  const double dS = StepDoubt(dt_s, dtheta_rad);
  const double var = WhiteStepVariance(dt_s) + (2.0 * sys_std_rad_ + dS) * dS;
  sys_std_rad_ += dS;
  return var;
}

double YawRateSensor::HeadingError() const {
  const double e = banked_error_rad_ + (course_started_ ? c_rad_ - c0_rad_ : 0.0);
  return std::clamp(e, -3.0 * sys_std_rad_, 3.0 * sys_std_rad_);
}

double YawRateSensor::StepVariance(double dt_s) const {
  // The white part, the bias's and the scale's (on the last rate) over the step.
  const double b = bias_std_radps();
  const double w = last_ ? (last_->yaw_rate_radps - bias_radps_) / (1.0 + scale_) : 0.0;
  return WhiteVariance() * dt_s * period_s_ + (b * b + P_(2, 2) * w * w) * dt_s * dt_s;
}

}  // namespace rimodo::estimator

#include "estimator/zero_velocity_detector.h"

#include <cmath>

namespace rimodo::estimator {

Status ZeroVelocityDetector::Options::Check() const {
  if (!(window_s > 0.0) || !std::isfinite(window_s)) return MakeError("zero_velocity.window_s: must be > 0");
  if (!(max_accel_std_mps2 > 0.0) || !std::isfinite(max_accel_std_mps2)) return MakeError("zero_velocity.max_accel_std_mps2: must be > 0");
  if (!(max_gyro_std_radps > 0.0) || !std::isfinite(max_gyro_std_radps)) return MakeError("zero_velocity.max_gyro_std_radps: must be > 0");
  return Status::Ok();
}

void ZeroVelocityDetector::Window::Add(const Sample& s) {
  if (q_.empty()) {
    ref_ = s.v;
    sum_.setZero();
    sum2_.setZero();
  }
  q_.push_back(s);
  const Eigen::Vector3d d = s.v - ref_;
  sum_ += d;
  sum2_ += d.cwiseProduct(d);
}

void ZeroVelocityDetector::Window::Trim(TimeNs oldest_ns) {
  bool removed = false;
  while (!q_.empty() && q_.front().t_ns < oldest_ns) {
    const Eigen::Vector3d d = q_.front().v - ref_;
    sum_ -= d;
    sum2_ -= d.cwiseProduct(d);
    q_.pop_front();
    removed = true;
    ++removals_;
  }
  if (removed && (removals_ >= kResum || q_.empty())) Resum();
}

void ZeroVelocityDetector::Window::Resum() {
  removals_ = 0;
  sum_.setZero();
  sum2_.setZero();
  if (q_.empty()) return;
  ref_ = q_.front().v;
  for (size_t i = 0; i < q_.size(); ++i) {
    const Eigen::Vector3d d = q_[i].v - ref_;
    sum_ += d;
    sum2_ += d.cwiseProduct(d);
  }
}

double ZeroVelocityDetector::Window::MaxStd(int axes) const {
  if (q_.size() < 5) return INFINITY;
  // Sample variance from the shifted sums: (S2 - S1^2 / n) / (n - 1), never below 0.
  const double n = static_cast<double>(q_.size());
  const Eigen::Vector3d var = ((sum2_ - sum_.cwiseProduct(sum_) / n) / (n - 1.0)).cwiseMax(0.0);
  return std::sqrt(var.head(axes).maxCoeff());
}

void ZeroVelocityDetector::AddGyro(TimeNs t_ns, double rate_z_radps) {
  gyro_.Add({t_ns, Eigen::Vector3d(rate_z_radps, 0.0, 0.0)});
  gyro_.Trim(t_ns - static_cast<TimeNs>(options_.window_s * 1e9));
}

void ZeroVelocityDetector::AddAccel(TimeNs t_ns, const Eigen::Vector3d& accel_mps2) {
  accel_.Add({t_ns, accel_mps2});
  accel_.Trim(t_ns - static_cast<TimeNs>(options_.window_s * 1e9));
}

bool ZeroVelocityDetector::Standstill(TimeNs now_ns, Speedometer speedometer) const {
  if (speedometer == Speedometer::kMoving) return false;
  const TimeNs window_ns = static_cast<TimeNs>(options_.window_s * 1e9);
  auto covers = [&](const Window& q) {
    return q.size() >= 5 && q.back().t_ns >= now_ns - window_ns / 4 && q.front().t_ns <= now_ns - window_ns / 2;
  };
  if (!covers(gyro_) || gyro_.MaxStd(1) > options_.max_gyro_std_radps) return false;
  if (!accel_.empty() && accel_.back().t_ns >= now_ns - window_ns / 4) {
    return covers(accel_) && accel_.MaxStd(2) <= options_.max_accel_std_mps2;
  }
  return speedometer == Speedometer::kZero;
}

}  // namespace rimodo::estimator

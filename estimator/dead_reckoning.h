// Differential-drive dead reckoning, the paper's eq. (16):
//   ds     = (ds_l + ds_r) / 2
//   dtheta = (ds_r - ds_l) / b
//   x'     = x + ds cos(theta + dtheta / 2)
//   y'     = y + ds sin(theta + dtheta / 2)
//   theta' = theta + dtheta
// Written once as a template on the scalar type so that the same kinematics serve the prediction
// here and Ceres's autodiff in the factor graph.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "common/expected.h"

namespace rimodo::estimator {

// The planar pose composition a (+) d: the pose d (in a's frame) seen from a's parent frame.
//   x' = x + cos(theta) dx - sin(theta) dy,  y' = y + sin(theta) dx + cos(theta) dy,  theta' = theta + dtheta.
// The one kinematic relation: dead reckoning below, and the factor graph's odometry factor
// (pose_graph_factors.h, through Ceres's autodiff), both go through it.
template <typename T>
void ComposePose(const T* a, const T* d, T* out) {
  using std::cos;
  using std::sin;
  const T c = cos(a[2]), s = sin(a[2]);
  out[0] = a[0] + c * d[0] - s * d[1];
  out[1] = a[1] + s * d[0] + c * d[1];
  out[2] = a[2] + d[2];
}

// The inverse pose: a (+) InversePose(a) = 0.
template <typename T>
void InversePose(const T* a, T* out) {
  using std::cos;
  using std::sin;
  const T c = cos(a[2]), s = sin(a[2]);
  out[0] = -c * a[0] - s * a[1];
  out[1] = s * a[0] - c * a[1];
  out[2] = -a[2];
}

// One step of eq. (16) as a pose increment in the step's start frame: ds along the mid-step heading.
template <typename T>
void UnicycleIncrement(const T& ds_m, const T& dtheta_rad, T* d) {
  using std::cos;
  using std::sin;
  d[0] = ds_m * cos(dtheta_rad / T(2.0));
  d[1] = ds_m * sin(dtheta_rad / T(2.0));
  d[2] = dtheta_rad;
}

// Eq. (16) with the heading change given: the increment ds along the mid-step heading,
//   x' = x + ds cos(theta + dtheta / 2),  y' = y + ds sin(theta + dtheta / 2),  theta' = theta + dtheta.
// The heading change comes from the wheels (below), the compass, or the wheel gyros' x/y axes.
template <typename T>
void PropagateUnicycle(const T* pose, const T& ds_m, const T& dtheta_rad, T* pose_out) {
  T d[3];
  UnicycleIncrement(ds_m, dtheta_rad, d);  // eq. (16), state update
  ComposePose(pose, d, pose_out);
}

// pose = [x_m, y_m, yaw_rad] in the local ENU frame; ds_l_m / ds_r_m are the wheels' travelled
// distances over the step; track_m is b, the distance between the wheels' contact points.
template <typename T>
void PropagateDifferentialDrive(const T* pose, const T& ds_l_m, const T& ds_r_m, const T& track_m, T* pose_out) {
  const T ds = (ds_l_m + ds_r_m) / T(2.0);        // eq. (16), first line
  const T dtheta = (ds_r_m - ds_l_m) / track_m;   // eq. (16), second line
  PropagateUnicycle(pose, ds, dtheta, pose_out);
}

// Wraps an angle to (-pi, pi].
inline double WrapAngle(double a_rad) {
  const double two_pi = 2.0 * M_PI;
  a_rad = std::fmod(a_rad + M_PI, two_pi);
  if (a_rad <= 0.0) a_rad += two_pi;
  return a_rad - M_PI;
}

// A planar pose with its covariance, advanced by eq. (16) with first-order covariance propagation
//   P' = F P F^T + G Q G^T,  F = d pose' / d pose,  G = d pose' / d [ds_l, ds_r],
//   Q = diag(sigma_l^2, sigma_r^2).
// StepUnicycle is the one place where the dead-reckoning covariance is updated.
class DeadReckoning {
 public:
  struct Options {
    double track_m = 0.555;
    // Wheel distance noise: sigma = distance_noise_ratio * |ds| per step (slip, radius error).
    double distance_noise_ratio = 0.01;
    // Named by the keys OdometryEstimator::Options takes them from.
    Status Check() const {
      if (!(track_m > 0.0) || !std::isfinite(track_m)) return MakeError("vehicle.track_m: must be > 0, got " + std::to_string(track_m));
      if (!(distance_noise_ratio > 0.0) || !std::isfinite(distance_noise_ratio)) {
        return MakeError("estimator.distance_noise_ratio: must be > 0, got " + std::to_string(distance_noise_ratio));
      }
      return Status::Ok();
    }
  };

  // The options must pass Check(); the owner (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit DeadReckoning(const Options& options) : options_(options) {}

  void Reset(const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance) {
    pose_ = pose;
    covariance_ = covariance;
    distance_m_ = 0.0;
    last_step_ = {};
  }

  // A step of eq. (16) from the two wheels' distances.
  void Step(double ds_l_m, double ds_r_m) {
    const double b = options_.track_m;
    const double sl = options_.distance_noise_ratio * std::abs(ds_l_m);
    const double sr = options_.distance_noise_ratio * std::abs(ds_r_m);
    // [ds, dtheta] = A [ds_l, ds_r]: its covariance is A diag(sl^2, sr^2) A^T.
    Eigen::Matrix2d A;
    A << 0.5, 0.5, -1.0 / b, 1.0 / b;
    const Eigen::Matrix2d Q = A * Eigen::Vector2d(sl * sl, sr * sr).asDiagonal() * A.transpose();
    StepUnicycle(0.5 * (ds_l_m + ds_r_m), (ds_r_m - ds_l_m) / b, Q);
  }

  // A step of eq. (16) with the heading change from elsewhere (compass, wheel-gyro yaw rate);
  // Q is the covariance of [ds, dtheta].
  void StepUnicycle(double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q) {
    const double mid = pose_[2] + 0.5 * dtheta_rad;
    const double c = std::cos(mid);
    const double s = std::sin(mid);
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 2) = -ds_m * s;
    F(1, 2) = ds_m * c;
    Eigen::Matrix<double, 3, 2> G;  // d pose' / d [ds, dtheta]
    G << c, -0.5 * ds_m * s,
         s, 0.5 * ds_m * c,
         0.0, 1.0;
    Eigen::Vector3d next;
    PropagateUnicycle(pose_.data(), ds_m, dtheta_rad, next.data());
    covariance_ = F * covariance_ * F.transpose() + G * Q * G.transpose();
    pose_ = next;
    distance_m_ += std::abs(ds_m);
    last_step_ = {ds_m, dtheta_rad, Q};
  }

  // The last StepUnicycle's (or Step's) [ds, dtheta] and their covariance: another dead reckoning
  // may take the same step (the odom frame, which starts at (0, 0, 0) with no uncertainty).
  struct StepRecord {
    double ds_m = 0.0, dtheta_rad = 0.0;
    Eigen::Matrix2d Q = Eigen::Matrix2d::Zero();
  };
  const StepRecord& last_step() const { return last_step_; }

  // Replaces the heading (the paper's use of the compass: theta_n is the INS's yaw), with its variance.
  void SetHeading(double yaw_rad, double yaw_var) {
    pose_[2] = pose_[2] + WrapAngle(yaw_rad - pose_[2]);
    covariance_.row(2).setZero();
    covariance_.col(2).setZero();
    covariance_(2, 2) = yaw_var;
  }

  // A heading error found after the fact (a sensor that turned it wrongly before it was caught):
  // its variance added to the heading's, and the same turn's effect on the position to come.
  void AddHeadingVariance(double var) { covariance_(2, 2) += std::max(0.0, var); }
  // Motion that was not measured (a gap in the inputs): the position's variance grows by
  // position_var in x and y, the heading's by heading_var.
  void AddUnknownMotion(double position_var, double heading_var) {
    covariance_(0, 0) += std::max(0.0, position_var);
    covariance_(1, 1) += std::max(0.0, position_var);
    covariance_(2, 2) += std::max(0.0, heading_var);
  }

  // Pose with the yaw wrapped to (-pi, pi].
  Eigen::Vector3d pose() const { return {pose_[0], pose_[1], WrapAngle(pose_[2])}; }
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  double distance_m() const { return distance_m_; }

 private:
  Options options_;
  Eigen::Vector3d pose_ = Eigen::Vector3d::Zero();  // yaw kept unwrapped internally
  Eigen::Matrix3d covariance_ = Eigen::Matrix3d::Zero();
  double distance_m_ = 0.0;
  StepRecord last_step_;
};

}  // namespace rimodo::estimator

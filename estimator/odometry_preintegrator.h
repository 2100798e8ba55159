// Dead reckoning between two factor-graph nodes: the odometry steps of eq. (16) accumulated into
// one increment in the first node's frame, with its covariance, cut at the GNSS time stamps.
//
// The steps come at the wheels' rate (~100-200 Hz), the GNSS at 5 Hz. As in the paper (Sec. IV):
// when a fix is stamped t_k inside a step [t_n, t_n+1], that step is split linearly at t_k,
// alpha = (t_k - t_n) / (t_n+1 - t_n): alpha of its ds and dtheta close the increment ending at the
// node t_k, the rest opens the next one.
//
// Covariance of the increment: (a) propagated, the default: each step's [ds, dtheta] covariance
// (from the wheel-speed and yaw-rate noise) through eq. (16)'s Jacobians, by DeadReckoning (the
// one place a dead-reckoning covariance is updated); or (b) the paper's rule, "a variance of 10 %
// of the value": sigma_i = 10 % of |delta_i| for x, y and theta (with small floors so a standstill
// increment is not infinitely certain).
#pragma once

#include <Eigen/Core>

#include "common/expected.h"
#include "estimator/dead_reckoning.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

enum class OdometryNoise { kPropagated, kPaperTenPercent };

struct OdometryIncrement {
  TimeNs t0_ns = 0, t1_ns = 0;
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();          // [dx_m, dy_m, dtheta_rad] in the t0 pose's frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double distance_m = 0.0;
};

class OdometryPreintegrator {
 public:
  struct Options {
    OdometryNoise noise = OdometryNoise::kPropagated;
    double paper_ratio = 0.10;        // (b): sigma = ratio * |value|
    double min_std_m = 0.005;         // floors of the increment's std (both rules)
    double min_std_rad = 0.0005;
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (Localizer::Options::Check (from OdometryEstimator::Options::Check)) checks them once at start-up.
  explicit OdometryPreintegrator(const Options& options);

  // Starts the increment at t_ns (the first node).
  void Start(TimeNs t_ns);
  bool started() const { return started_; }
  TimeNs t_ns() const { return t_ns_; }  // end of the last step added
  // One step of eq. (16) over (t_ns(), t_ns]: distance ds, heading change dtheta, their covariance Q.
  void Add(TimeNs t_ns, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q);
  // Motion nobody measured (the odometry was silent, or its clock stepped): the increment's
  // covariance grows by position_var_m2 in x and y and yaw_var_rad2 in the heading, at t_ns().
  void AddUnknownMotion(double position_var_m2, double yaw_var_rad2);
  // Closes the increment at t_cut_ns <= t_ns() and starts the next one there: the last step is
  // split linearly at t_cut (the paper's interpolation). t_cut before the last step's start is
  // clamped to it (counted by the caller as a late fix).
  OdometryIncrement Cut(TimeNs t_cut_ns);
  // The increment so far (not cut), for composing the output between nodes.
  OdometryIncrement Current() const;

 private:
  struct Step {
    TimeNs t0_ns = 0, t1_ns = 0;
    double ds = 0.0, dtheta = 0.0;
    Eigen::Matrix2d Q = Eigen::Matrix2d::Zero();
  };
  OdometryIncrement Finish(const DeadReckoning& dr, TimeNs t0, TimeNs t1) const;
  Options options_;
  bool started_ = false;
  TimeNs t0_ns_ = 0, t_ns_ = 0;
  DeadReckoning dr_;        // everything before the last step
  Step last_{};             // held back so that it can be split
  bool have_last_ = false;
};

}  // namespace rimodo::estimator

// Trajectory tracking by pure pursuit: steer the rear axle (rimodo's pose point) along a circle
// through a goal point on the path a lookahead distance ahead,
//   kappa = 2 sin(alpha) / L_d,   delta = atan(wheelbase kappa),
// alpha the goal's bearing from the heading, L_d its distance; the lookahead scheduled by speed,
// L = clamp(L_min + t_look v, L_min, L_max); the angle and its rate limited (and the safety gate
// limits them again). Pure pursuit rather than Stanley here: at 1-5 m/s with a 50 Hz pose whose
// noise is a few cm, the lookahead averages the pose noise, whereas Stanley's cross-track term
// (at the front axle, gain / v) amplifies it at low speed, exactly this car's regime.
#pragma once

#include <Eigen/Core>

#include "common/expected.h"
#include "control/path.h"

namespace rimodo::control {

class PurePursuit {
 public:
  struct Options {
    double wheelbase_m = 2.26;          // Mahindra e2o
    double lookahead_min_m = 2.5;
    double lookahead_time_s = 1.0;
    double lookahead_max_m = 12.0;
    double max_steer_rad = 0.6;
    double max_steer_rate_radps = 0.7;
    double goal_tolerance_m = 1.0;      // the path's end reached within this
    Status Check() const;
  };
  struct Output {
    double steer_rad = 0.0;     // road-wheel angle, positive left
    double curvature_1pm = 0.0;
    double cross_track_m = 0.0; // of the pose against the path (signed, left > 0)
    double s_m = 0.0;           // progress along the path
    bool done = false;          // at the path's end
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (ControlLoop::Options::Check) checks them once at start-up.
  PurePursuit(const Options& options, Path path);
  // pose: x_m, y_m, yaw_rad (rimodo's local frame, rear axle); v the speed; dt since the last step.
  Output Step(const Eigen::Vector3d& pose, double speed_mps, double dt_s);
  void Reset();
  const Path& path() const { return path_; }

 private:
  Options options_;
  Path path_;
  size_t segment_ = 0;
  double steer_rad_ = 0.0;
};

}  // namespace rimodo::control

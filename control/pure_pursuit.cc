#include "control/pure_pursuit.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::control {

Status PurePursuit::Options::Check() const {
  for (auto [v, name] : {std::pair{wheelbase_m, "trajectory.wheelbase_m"}, {lookahead_min_m, "trajectory.lookahead_min_m"},
                         {lookahead_max_m, "trajectory.lookahead_max_m"}, {max_steer_rad, "trajectory.max_steer_deg"},
                         {max_steer_rate_radps, "trajectory.max_steer_rate_degps"},
                         {goal_tolerance_m, "PurePursuit::Options::goal_tolerance_m (not a config key)"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(lookahead_time_s >= 0.0) || !std::isfinite(lookahead_time_s)) return MakeError("trajectory.lookahead_time_s: must be >= 0");
  if (lookahead_max_m < lookahead_min_m) return MakeError("trajectory.lookahead_max_m: must be >= trajectory.lookahead_min_m");
  return Status::Ok();
}

PurePursuit::PurePursuit(const Options& options, Path path) : options_(options), path_(std::move(path)) {
}

void PurePursuit::Reset() {
  segment_ = 0;
  steer_rad_ = 0.0;
}

PurePursuit::Output PurePursuit::Step(const Eigen::Vector3d& pose, double v, double dt_s) {
  const Options& o = options_;
  Output out;
  const Eigen::Vector2d p = pose.head<2>();
  const double lookahead = std::clamp(o.lookahead_min_m + o.lookahead_time_s * std::abs(v), o.lookahead_min_m, o.lookahead_max_m);
  // Forward from where it was, at most a few lookaheads on (a closed loop is not short-cut).
  const Path::Projection proj = path_.Project(p, segment_, 4.0 * lookahead + 5.0);
  segment_ = proj.segment;
  out.cross_track_m = proj.cross_track_m;
  out.s_m = proj.s_m;
  out.done = path_.length_m() - proj.s_m < o.goal_tolerance_m;
  // The goal: the path point a lookahead beyond the projection (past the end: the end itself).
  const Eigen::Vector2d goal = path_.PointAt(proj.s_m + lookahead);
  const Eigen::Vector2d d = goal - p;
  const double ld = std::max(d.norm(), 1e-3);
  const double alpha = std::atan2(d.y(), d.x()) - pose[2];
  double kappa = 2.0 * std::sin(alpha) / ld;
  if (v < 0.0) kappa = -kappa;  // not expected (no reverse tracking), kept consistent
  double steer = std::atan(o.wheelbase_m * kappa);
  const double step = o.max_steer_rate_radps * std::max(dt_s, 0.0);
  steer = std::clamp(std::clamp(steer, steer_rad_ - step, steer_rad_ + step), -o.max_steer_rad, o.max_steer_rad);
  if (!std::isfinite(steer)) steer = steer_rad_;
  steer_rad_ = steer;
  out.steer_rad = steer;
  out.curvature_1pm = std::tan(steer) / o.wheelbase_m;
  return out;
}

}  // namespace rimodo::control

#include "estimator/localizer_solver.h"

#include <algorithm>
#include <cassert>

namespace rimodo::estimator {

LocalizerSolver::LocalizerSolver(const Options& options) : options_(options), graph_(options.graph) {}

LocalizerSolution LocalizerSolver::Solve(const LocalizerWork& work) {
  assert(!work.empty());
  for (const LocalizerCommand& c : work) {
    if (c.kind == LocalizerCommand::kCourse) {
      // Its node is the newest unless it was never added (cannot happen: it is queued after it).
      if (!graph_.empty() && graph_.newest().id == c.id) graph_.AddCourse(c.heading->first, c.heading->second);
      continue;
    }
    if (c.kind == LocalizerCommand::kFirstNode) {
      graph_.AddFirstNode(c.t_ns, c.id, c.first_pose, c.first_covariance, c.bias_model ? &*c.bias_model : nullptr);
    } else {
      if (graph_.empty()) continue;  // cannot happen: the first node is queued first
      graph_.AddNode(c.id, c.odometry, c.initial_pose ? &*c.initial_pose : nullptr,
                     c.bias_model ? &*c.bias_model : nullptr);
    }
    if (c.gnss) graph_.AddGnss(c.gnss->first, c.gnss->second);
    if (c.heading) graph_.AddHeading(c.heading->first, c.heading->second);
  }
  // A solver that fell behind (several nodes at once) starts further from the optimum: more iterations.
  const int behind = static_cast<int>(std::min<size_t>(work.size(), 10));
  // Solving does not move the newest node's stamp: whether the covariance is due is known before,
  // and the solve then keeps its linearisation for it.
  const bool covariance_due = graph_.empty() || !last_covariance_t_ns_ ||
                              ToSeconds(graph_.newest().t_ns - *last_covariance_t_ns_) >= options_.covariance_period_s;
  const PoseGraph::Summary summary =
      graph_.Solve(options_.graph.window_s > 0.0 ? options_.graph.max_iterations * behind : 0, covariance_due);
  const PoseGraph::Node& newest = graph_.newest();
  bool covariance_ok = true;
  if (covariance_due) {
    if (auto m = graph_.NewestMarginals()) {
      last_marginals_ = *m;
      last_covariance_t_ns_ = newest.t_ns;
    } else {
      covariance_ok = false;
    }
  }
  LocalizerSolution s;
  s.id = newest.id;
  s.t_ns = newest.t_ns;
  s.pose = Eigen::Vector3d(newest.pose[0], newest.pose[1], newest.pose[2]);
  s.gnss_bias = Eigen::Vector2d(newest.gnss_bias[0], newest.gnss_bias[1]);
  s.bias_model = newest.bias_model;
  s.covariance = last_marginals_.pose_covariance;
  s.calibration.scale = graph_.scale();
  s.calibration.scale_std = last_marginals_.scale_std;
  s.calibration.compass_bias_rad = graph_.compass_bias_rad();
  s.calibration.compass_bias_std_rad = last_marginals_.compass_bias_std;
  s.calibration.valid = last_covariance_t_ns_.has_value();
  s.usable = summary.usable;
  s.covariance_ok = covariance_ok;
  return s;
}

}  // namespace rimodo::estimator

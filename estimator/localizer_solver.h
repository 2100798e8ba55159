// The localizer's solver side (localizer.h is the front end): applies a batch of the front end's
// queued nodes and factors to the PoseGraph, solves, computes the newest pose's marginal
// covariance (every covariance_period_s), and returns the solution as an immutable snapshot.
//
// No threads here: whoever owns a LocalizerSolver owns the thread it runs on. The Localizer runs
// its own inline (solve_inline: replay, tests); a service may run one on a thread of its own and
// hand the front end the snapshots (Localizer::TakeWork / ApplySolution), the fuse habit: the
// optimizer owns its thread, consumers receive a copy of its solution.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "estimator/measurements.h"
#include "estimator/odometry_preintegrator.h"
#include "estimator/pose_graph.h"

namespace rimodo::estimator {

// The newest solution's slow variables.
struct LocalizerCalibration {
  double scale = 1.0, scale_std = 0.0;
  double compass_bias_rad = 0.0, compass_bias_std_rad = 0.0;
  bool valid = false;
};

// One queued node or factor, from the front end to the solver.
struct LocalizerCommand {
  enum Kind { kFirstNode, kNode, kCourse } kind = kNode;  // kCourse: `heading` on node `id`
  uint64_t id = 0;
  TimeNs t_ns = 0;
  OdometryIncrement odometry;
  Eigen::Vector3d first_pose = Eigen::Vector3d::Zero();
  Eigen::Matrix3d first_covariance = Eigen::Matrix3d::Zero();
  std::optional<std::pair<Eigen::Vector2d, Eigen::Matrix2d>> gnss;
  std::optional<std::pair<double, double>> heading;  // yaw_grid, std
  // kNode after a silence of the odometry: the node starts here (the fix less the receiver's bias),
  // not at the composed prediction, which the robust GNSS loss would hold on to.
  std::optional<Eigen::Vector3d> initial_pose;
  // kFirstNode, kNode with a fix: the receiver's error model at this node (nullopt: the newest
  // node's, as for an odometry node in an outage).
  std::optional<GnssBiasModel> bias_model;
};
// What the front end queued since the last batch was taken, oldest first.
using LocalizerWork = std::vector<LocalizerCommand>;

// A solve's result at its newest node, and how the solve went.
struct LocalizerSolution {
  uint64_t id = 0;
  TimeNs t_ns = 0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Eigen::Vector2d gnss_bias = Eigen::Vector2d::Zero();
  GnssBiasModel bias_model;  // the newest node's
  LocalizerCalibration calibration;
  bool usable = true;         // false: the solver failed; the front end keeps its previous solution
  bool covariance_ok = true;  // false: the marginals failed; the covariance is the previous one
};

class LocalizerSolver {
 public:
  struct Options {
    PoseGraph::Options graph;
    double covariance_period_s = 1.0;
  };

  explicit LocalizerSolver(const Options& options);
  LocalizerSolver(const LocalizerSolver&) = delete;
  LocalizerSolver& operator=(const LocalizerSolver&) = delete;

  // Applies `work` (not empty) to the graph and solves; with more than one node in the batch (a
  // solver that fell behind) it allows more iterations.
  LocalizerSolution Solve(const LocalizerWork& work);

  // For benchmarks and batch output (from the solver's own thread).
  const PoseGraph& graph() const { return graph_; }

 private:
  Options options_;
  PoseGraph graph_;
  std::optional<TimeNs> last_covariance_t_ns_;
  PoseGraph::Marginals last_marginals_;
};

}  // namespace rimodo::estimator

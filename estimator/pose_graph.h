// Section IV of the paper: a factor graph of planar poses at the GNSS time stamps, odometry
// between-factors and GNSS position factors, solved by Ceres (Levenberg-Marquardt on a sparse
// Cholesky factorisation). Beyond the paper: compass heading factors with a compass-bias variable,
// a wheel-scale variable, robust losses, and a fixed-lag mode. The residuals are in
// pose_graph_factors.h.
//
// Two modes, one class:
//   batch (window_s <= 0): every node stays; Solve() once at the end gives the smoothed drive.
//   fixed lag (window_s > 0, default 20 s): before each Solve(), nodes older than the newest minus
//     window_s are marginalised: the factors that touch the oldest node are linearised at the
//     current estimate (robust weights applied) into H dx = -g over [oldest, its neighbours], the
//     oldest is eliminated by the Schur complement
//         H* = H_rr - H_rm H_mm^-1 H_mr,   g* = g_r - H_rm H_mm^-1 g_m,
//     and the result becomes a linear prior (LinearPrior) on the neighbours: the next pose, s and b.
//     The slow variables' random walk is added to that prior's covariance over the marginalised
//     interval (Sigma* += diag(q_s, q_b) dt), so s and b can drift. Memory and time per update are
//     bounded by the window, however long the drive.
// Not thread-safe: one thread owns a PoseGraph (Localizer runs it on the solver side).
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <deque>
#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "common/expected.h"
#include "estimator/chain_solver.h"
#include "estimator/measurements.h"
#include "estimator/odometry_preintegrator.h"

namespace rimodo::estimator {

enum class RobustLoss { kNone, kHuber, kCauchy };

// The receiver's slow error at a node (the graph's beta): first-order Gauss-Markov with std_m and
// time_s. A receiver has one such process per mode (a consumer fix: metres over a minute; RTK
// float: decimetres; RTK fixed: centimetres); a change of `regime` starts a new error, not
// correlated with the last node's (a receiver that gains or loses its RTK fix jumps to another
// error): the node's beta is then N(0, std_m^2) alone.
struct GnssBiasModel {
  double std_m = 3.0;
  double time_s = 60.0;
  // 0: the options' consumer model; Localizer: 1 RTK float, 2 RTK fixed. The regime, not the std,
  // says whether the error is the same process: a receiver's reported accuracy moves from fix to
  // fix within a mode.
  int regime = 0;
};

class PoseGraph {
 public:
  struct Options {
    double window_s = 20.0;                // <= 0: batch
    RobustLoss gnss_loss = RobustLoss::kCauchy;
    double gnss_loss_scale = 2.0;          // in sigmas: beyond it a fix's pull flattens
    RobustLoss heading_loss = RobustLoss::kHuber;
    double heading_loss_scale = 2.0;
    double scale_prior = 1.0;
    double scale_prior_std = 0.03;         // rolling radius vs configured: a few %
    double scale_walk_per_sqrt_s = 1e-5;   // tyre pressure, temperature, wear
    double compass_bias_prior_std_rad = 0.1;
    double compass_bias_walk_per_sqrt_s = 1e-4;
    double gnss_bias_std_m = 3.0;          // the receiver's slow error (sigma of the Gauss-Markov part)
    double gnss_bias_time_s = 60.0;        // its correlation time
    // The heading's calibration as a variable (beyond the paper): c = [k, w_b], the turn's scale
    // error and a heading-rate bias (rad/s), each with a prior std and a random walk; each
    // increment's turn is (1 + k) dtheta - w_b T (T its duration), its translation turned by half
    // the correction. Whatever turns the dead reckoning (the yaw-rate sensor, the wheel gyros, the
    // wheel difference's track) keeps a scale and a bias error its own filters did not find, the
    // same in every increment; white per-step noise cannot say that, so with an RTK receiver the
    // odometry of a turn disagreed with the centimetre fixes by 5-25 cm and the gate refused them.
    // false: no such variable (the paper's graph).
    bool heading_calibration = true;
    double heading_scale_prior_std = 0.005;
    double heading_scale_walk_per_sqrt_s = 1e-6;
    double heading_rate_bias_prior_std_radps = 1e-4;
    double heading_rate_bias_walk_per_sqrt_s = 5e-6;
    // The GNSS antenna in the body frame (x forward, y left of the rear axle, metres).
    double antenna_x_m = 0.0, antenna_y_m = 0.0;
    int max_iterations = 4;                // per fixed-lag update (warm-started: 1-3 usually suffice)
    // What solves the fixed-lag window: the chain's own Levenberg-Marquardt (chain_solver.h), or
    // Ceres's sparse one (as until issue 20: ~6x the time, the same optimum). Batch: always Ceres.
    enum class FixedLagSolver { kChain, kCeres };
    FixedLagSolver fixed_lag_solver = FixedLagSolver::kChain;
    int batch_max_iterations = 200;        // the batch solve starts from dead reckoning
    double function_tolerance = 1e-6;
    Status Check() const;
  };
  struct Node {
    TimeNs t_ns = 0;
    double pose[3] = {0.0, 0.0, 0.0};
    double gnss_bias[2] = {0.0, 0.0};
    uint64_t id = 0;
    GnssBiasModel bias_model;
  };
  struct Summary {
    int iterations = 0;
    bool usable = false;
    size_t marginalised = 0;
    double initial_cost = 0.0, final_cost = 0.0;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (Localizer::Options::Check (from OdometryEstimator::Options::Check)) checks them once at start-up.
  explicit PoseGraph(const Options& options);
  PoseGraph(const PoseGraph&) = delete;
  PoseGraph& operator=(const PoseGraph&) = delete;

  // The first node, with a prior on it (and on s and b); its beta's model is `bias` (nullptr: the
  // options' gnss_bias_std_m and gnss_bias_time_s).
  void AddFirstNode(TimeNs t_ns, uint64_t id, const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance,
                    const GnssBiasModel* bias = nullptr);
  // A node at the increment's end, initialised by composing the newest node with it (or at
  // `initial_pose`, when given). Its beta follows `bias` (nullptr: the newest node's model, e.g. an
  // odometry node in an outage).
  void AddNode(uint64_t id, const OdometryIncrement& odometry, const Eigen::Vector3d* initial_pose = nullptr,
               const GnssBiasModel* bias = nullptr);
  // The options' consumer model (regime 0).
  GnssBiasModel DefaultBiasModel() const { return {options_.gnss_bias_std_m, options_.gnss_bias_time_s, 0}; }
  // Factors on the newest node.
  void AddGnss(const Eigen::Vector2d& p_local_m, const Eigen::Matrix2d& covariance);
  void AddHeading(double yaw_grid_rad, double std_rad);
  // A GNSS course over ground on the newest node (no bias variable).
  void AddCourse(double yaw_grid_rad, double std_rad);

  // Marginalises what left the window, then solves (with `iterations` instead of the option's, if > 0).
  // marginals_next: NewestMarginals() will follow; the chain solver then keeps the solution's
  // linearisation for it (the same result, one evaluation of every factor fewer).
  Summary Solve(int iterations = 0, bool marginals_next = false);
  // Marginal covariance of the newest pose, and the std of s and b (Ceres's Covariance).
  struct Marginals {
    Eigen::Matrix3d pose_covariance = Eigen::Matrix3d::Zero();
    double scale_std = 0.0, compass_bias_std = 0.0, heading_scale_std = 0.0, heading_rate_bias_std = 0.0;
  };
  Expected<Marginals> NewestMarginals();          // forward elimination along the chain (ChainSolver)
  bool last_marginals_reused_solve() const { return chain_.last_marginal_reused(); }
  Expected<Marginals> NewestMarginalsByCeres();   // Ceres's Covariance (the reference, slower)

  bool empty() const { return nodes_.empty(); }
  size_t size() const { return nodes_.size(); }
  const Node& newest() const { return *nodes_.back(); }
  const Node& node(size_t i) const { return *nodes_[i]; }
  double scale() const { return scale_; }
  double compass_bias_rad() const { return compass_bias_; }
  double heading_scale_error() const { return heading_calib_[0]; }
  double heading_rate_bias_radps() const { return heading_calib_[1]; }
  bool has_heading_calibration() const { return options_.heading_calibration; }
  size_t residual_blocks() const { return static_cast<size_t>(problem_->NumResidualBlocks()); }
  uint64_t marginalised_total() const { return marginalised_total_; }

 private:
  void MarginaliseOldest();
  // Every residual block as it is added, numbered: Ceres (with fast removal) lists a parameter
  // block's residuals in an order set by their addresses, and the linearised sums must not depend
  // on where the heap put them (a replay is bit-for-bit repeatable).
  ceres::ResidualBlockId Track(ceres::ResidualBlockId id);
  Status BindChain();
  void InAddedOrder(std::vector<ceres::ResidualBlockId>* blocks) const;
  ceres::LossFunction* Loss(RobustLoss kind, double scale);

  Options options_;
  std::unique_ptr<ceres::Problem> problem_;
  std::deque<std::unique_ptr<Node>> nodes_;
  double scale_ = 1.0, compass_bias_ = 0.0;
  double heading_calib_[2] = {0.0, 0.0};  // [k, w_b]
  std::unique_ptr<ceres::LossFunction> gnss_loss_, heading_loss_;
  uint64_t marginalised_total_ = 0;
  std::unordered_map<ceres::ResidualBlockId, uint64_t> added_;
  uint64_t next_added_ = 0;
  // The chain solver's view: every residual block in the order it was added.
  std::vector<ceres::ResidualBlockId> chain_ids_;
  std::vector<ChainSolver::Factor> chain_factors_;
  std::vector<ChainSolver::Node> chain_nodes_;
  ChainSolver chain_;
  bool chain_bound_ = false;  // chain_ is bound to the graph as it is (no factor added or removed since)
};

}  // namespace rimodo::estimator

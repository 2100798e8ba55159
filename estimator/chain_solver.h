// Levenberg-Marquardt for the fixed-lag window's own structure (issue 20), in place of a general
// sparse solver.
//
// The window is a chain: node i holds [x, y, theta, beta_x, beta_y] (its pose and its GNSS bias),
// factors join a node to itself or to the next one (odometry, the bias's Gauss-Markov step, GNSS,
// heading, course), and a few global variables (wheel scale, compass bias, the heading's
// calibration) touch many nodes. The Gauss-Newton matrix is block tridiagonal with a dense border:
//
//         | D_0  U_0                B_0 |
//     H = | U_0' D_1  U_1           B_1 |        g = [g_0 ... g_{n-1}, g_G]
//         |      ...  ...  ...      ... |
//         | B_0' B_1'  ...  B_{n-1}'  C |
//
// and one forward elimination along the chain (each node's 5x5 block by Cholesky, its neighbour
// and the border updated by the Schur complement) and one backward substitution solve it in
// O(n (5 + G)^3), with no symbolic analysis, ordering or allocation per solve. Ceres spent most of
// a fixed-lag update (1.5 ms for ~100 nodes) in exactly those: a new reduced program, an AMD
// ordering, CHOLMOD's symbolic and supernodal factorisation, the J^T J product's structure, every
// solve. The residuals (the kinematics written once, pose_graph_factors.h; their Jacobians by hand,
// checked against autodiff's) and the robust losses stay Ceres's: the cost functions are evaluated
// directly.
//
// The minimiser follows Ceres's Levenberg-Marquardt (trust region): damping diag(J^T J) / radius
// with the diagonal clamped to [1e-6, 1e32], radius 1e4 at the start, a step kept when the cost
// falls by more than 1e-3 of the model's prediction, the radius then scaled by
// 1 / max(1/3, 1 - (2 rho - 1)^3), halved (then quartered...) on a refused step; robust losses
// through Ceres's corrector (Triggs et al.'s second-order correction of r and J). The sums run in
// the factors' order, so a replay is bit-for-bit repeatable.
//
// Not thread-safe; one owner (PoseGraph). The workspace is kept between solves: no allocation once
// the window is full.
#pragma once

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include "common/expected.h"

namespace rimodo::estimator {

class ChainSolver {
 public:
  static constexpr int kNodeDim = 5;       // pose [x, y, theta] then GNSS bias [bx, by]
  static constexpr int kMaxGlobalDim = 4;  // wheel scale, compass bias, heading scale and rate bias
  static constexpr int kMaxResiduals = 9;  // the largest factor: the first node's prior
  static constexpr int kMaxBlocks = 5;
  static constexpr int kMaxBlockSize = 3;

  struct Node {
    double* pose = nullptr;       // 3 values
    double* gnss_bias = nullptr;  // 2 values
  };
  struct Global {
    double* block = nullptr;
    int size = 0;
  };
  // A residual block: its cost function and loss (nullptr: squared), on up to kMaxBlocks
  // parameter blocks, each a node's pose or bias or a global.
  struct Factor {
    const ceres::CostFunction* cost = nullptr;
    const ceres::LossFunction* loss = nullptr;
    std::array<double*, kMaxBlocks> blocks{};
    int num_blocks = 0;
  };

  struct Options {
    int max_iterations = 4;  // steps, refused ones included (Ceres's max_num_iterations)
    double function_tolerance = 1e-6;
    double parameter_tolerance = 1e-8;
    double gradient_tolerance = 1e-10;
    double initial_trust_region_radius = 1e4;
    // Every solve starts here, as Ceres's does. Carrying the last solve's radius over was tried
    // (issue 20): a warm-started window converged in fewer steps, but near-undamped Gauss-Newton
    // steps through the Cauchy loss's non-convex region took other minima (1.4 m from Ceres's path
    // on chain_solver_test's multipath drive; the lever-arm test's RMSE 1.11 m instead of < 0.9).
    double min_relative_decrease = 1e-3;
    // A NewestMarginal will follow: the last step's candidate is evaluated with its Jacobians too
    // (not its cost alone), so that the solution's linearisation is at hand and the marginal does
    // not evaluate every factor again (issue 20: one cost-only evaluation instead of a full one).
    bool keep_linearisation = false;
  };
  struct Summary {
    int iterations = 0;  // as Ceres counts them: the evaluation at the start, then one per step
    int successful_steps = 0;
    bool usable = false;  // false: the start was not finite, or a factor's evaluation failed
    bool converged = false;
    double initial_cost = 0.0, final_cost = 0.0;
  };
  // The marginal covariance of the newest node and of the globals, from the same forward
  // elimination (undamped) at the current estimate.
  struct Marginal {
    Eigen::Matrix<double, kNodeDim, kNodeDim> newest = Eigen::Matrix<double, kNodeDim, kNodeDim>::Zero();
    Eigen::Matrix<double, kMaxGlobalDim, kMaxGlobalDim> globals = Eigen::Matrix<double, kMaxGlobalDim, kMaxGlobalDim>::Zero();
    std::array<int, kMaxGlobalDim> global_offset{};  // of each Global given, in `globals`
  };

  // Binds the problem: the nodes oldest first, the globals, the factors in the order their sums
  // run. An error when a factor touches an unknown block, two nodes that are not neighbours, or
  // exceeds the sizes above: such a problem is not a chain (the caller solves it otherwise).
  Status Bind(std::span<const Node> nodes, std::span<const Global> globals, std::span<const Factor> factors);

  // Minimises from the current values of the blocks (warm start), in place.
  Summary Solve(const Options& options);
  // At the current values: the last Solve's linearisation when it is of exactly these values (the
  // same bits), else the factors evaluated anew.
  Expected<Marginal> NewestMarginal();
  // Whether the last NewestMarginal used the linearisation the solve kept (for tests and benches).
  bool last_marginal_reused() const { return last_marginal_reused_; }

 private:
  using Mat5 = Eigen::Matrix<double, kNodeDim, kNodeDim>;
  using Vec5 = Eigen::Matrix<double, kNodeDim, 1>;
  // The globals always take kMaxGlobalDim: unused ones are padded with a unit diagonal (a zero
  // step), so that every block has a size known at compile time (Eigen's unrolled products).
  using Mat5G = Eigen::Matrix<double, kNodeDim, kMaxGlobalDim>;
  using MatG = Eigen::Matrix<double, kMaxGlobalDim, kMaxGlobalDim>;
  using VecG = Eigen::Matrix<double, kMaxGlobalDim, 1>;

  // Where a parameter block sits: node `stage` (-1: the globals) at `offset` within it.
  struct Location {
    int stage = -1;
    int offset = 0;
    int size = 0;
  };
  struct BoundFactor {
    const Factor* factor = nullptr;
    std::array<Location, kMaxBlocks> at{};
  };
  // The Gauss-Newton system J^T J, J^T r at one estimate.
  struct Normal {
    std::vector<Mat5> D, U;  // U[i]: between node i and node i + 1
    std::vector<Mat5G> B;
    std::vector<Vec5> g;
    MatG C;
    VecG gG;
    void Reset(size_t n, int global_dim);  // zero; the padding's diagonal 1
  };

  // The cost at the current values; with `normal`, the linearisation too. false: not finite or a
  // cost function failed.
  bool Evaluate(Normal* normal, double* cost) const;
  // Solves (H + damping) dx = -g by the chain's elimination; radius <= 0: undamped with a 1e-9
  // ridge (the marginals). false: not positive definite.
  bool SolveLinear(const Normal& normal, double radius);
  double ModelCostChange(const Normal& normal) const;  // -(g'dx + dx'H dx / 2)
  void SaveState();
  void RestoreState();
  // The linearisation normal_[k] is of the current values: remember them, or check them.
  void MarkLinearised(int k);
  bool LinearisedHere() const;
  void Step();  // x += dx

  std::vector<Node> nodes_;
  std::vector<Global> globals_;
  int global_dim_ = 0;
  std::vector<BoundFactor> factors_;
  std::vector<std::pair<const double*, Location>> lookup_;
  Normal normal_[2];
  // The elimination's workspace.
  std::vector<Mat5> Sinv_;  // each eliminated node's damped block, inverted
  std::vector<Mat5G> Bs_;
  std::vector<Vec5> gs_;
  std::vector<Vec5> dx_;
  VecG dxG_;
  std::vector<double> saved_;
  int linearised_ = -1;               // normal_[linearised_] is at linearised_at_ (-1: none)
  std::vector<double> linearised_at_;
  bool last_marginal_reused_ = false;
};

}  // namespace rimodo::estimator

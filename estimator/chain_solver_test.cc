#include "estimator/chain_solver.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "estimator/pose_graph.h"
#include "estimator/pose_graph_factors.h"

namespace rimodo::estimator {
namespace {

using Solver = PoseGraph::Options::FixedLagSolver;

// A fixed-lag drive with everything the graph has: odometry with a wrong wheel scale and a turn-rate
// bias, 5 Hz GNSS with a slow bias and 30 m outliers (the Cauchy loss at work), a biased compass.
class Drive {
 public:
  explicit Drive(PoseGraph* g) : g_(g) {
    g_->AddFirstNode(0, 0, Eigen::Vector3d::Zero(), Eigen::Vector3d(4.0, 4.0, 0.01).asDiagonal());
  }
  void Step() {
    std::normal_distribution<double> n(0.0, 1.0);
    ++i_;
    const double yaw_rate = (i_ / 50) % 2 == 0 ? 0.05 : -0.03;
    OdometryIncrement inc;
    inc.t0_ns = (i_ - 1) * 200'000'000LL;
    inc.t1_ns = i_ * 200'000'000LL;
    inc.delta = Eigen::Vector3d(1.6 / 1.02, 0.0, yaw_rate * 0.2 * 1.003 + 2e-4);
    inc.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
    truth_yaw_ += yaw_rate * 0.2;
    truth_ += 1.6 * Eigen::Vector2d(std::cos(truth_yaw_ - 0.5 * yaw_rate * 0.2), std::sin(truth_yaw_ - 0.5 * yaw_rate * 0.2));
    g_->AddNode(static_cast<uint64_t>(i_), inc);
    bias_ = 0.99 * bias_ + 0.3 * Eigen::Vector2d(n(rng_), n(rng_));
    Eigen::Vector2d z = truth_ + bias_ + 0.5 * Eigen::Vector2d(n(rng_), n(rng_));
    if (i_ % 37 == 0) z += Eigen::Vector2d(30.0, -20.0);  // multipath
    g_->AddGnss(z, Eigen::Matrix2d::Identity() * 1.0);
    if (i_ % 2 == 0) g_->AddHeading(truth_yaw_ + 0.03 + 0.02 * n(rng_), 0.02);
    if (i_ % 3 == 0) g_->AddCourse(truth_yaw_ + 0.01 * n(rng_), 0.02);
  }

 private:
  PoseGraph* g_;
  std::mt19937 rng_{11};
  int i_ = 0;
  double truth_yaw_ = 0.0;
  Eigen::Vector2d truth_ = Eigen::Vector2d::Zero(), bias_ = Eigen::Vector2d::Zero();
};

PoseGraph::Options Window(Solver solver, int iterations) {
  PoseGraph::Options o;
  o.window_s = 10.0;
  o.fixed_lag_solver = solver;
  o.max_iterations = iterations;
  o.function_tolerance = 1e-12;
  return o;
}

TEST(ChainSolver, ReachesTheOptimumCeresReachesOnTheSameWindowAtEveryUpdate) {
  // Iterated to convergence both, the two minimisers must agree on the window's optimum (they take
  // different paths: the same LM rules, other arithmetic).
  PoseGraph chain(Window(Solver::kChain, 30)), ceres(Window(Solver::kCeres, 30));
  Drive a(&chain), b(&ceres);
  for (int k = 0; k < 150; ++k) {
    a.Step();
    b.Step();
    const PoseGraph::Summary sa = chain.Solve(), sb = ceres.Solve();
    ASSERT_TRUE(sa.usable);
    ASSERT_TRUE(sb.usable);
    EXPECT_NEAR(sa.final_cost, sb.final_cost, 1e-6 * (1.0 + sb.final_cost)) << "update " << k;
    ASSERT_EQ(chain.size(), ceres.size());
    for (size_t i = 0; i < chain.size(); ++i) {
      for (int j = 0; j < 3; ++j) ASSERT_NEAR(chain.node(i).pose[j], ceres.node(i).pose[j], 1e-4) << "update " << k << " node " << i;
      for (int j = 0; j < 2; ++j) ASSERT_NEAR(chain.node(i).gnss_bias[j], ceres.node(i).gnss_bias[j], 1e-4);
    }
    EXPECT_NEAR(chain.scale(), ceres.scale(), 1e-7);
    EXPECT_NEAR(chain.compass_bias_rad(), ceres.compass_bias_rad(), 1e-7);
    EXPECT_NEAR(chain.heading_rate_bias_radps(), ceres.heading_rate_bias_radps(), 1e-9);
  }
  EXPECT_GT(chain.marginalised_total(), 50u);  // the window moved: the priors were in the problem
}

TEST(ChainSolver, WithTheFixedLagBudgetOfFourStepsStaysWithinMillimetresOfCeres) {
  PoseGraph chain(Window(Solver::kChain, 4)), ceres(Window(Solver::kCeres, 4));
  Drive a(&chain), b(&ceres);
  double worst_m = 0.0;
  for (int k = 0; k < 300; ++k) {
    a.Step();
    b.Step();
    ASSERT_TRUE(chain.Solve().usable);
    ASSERT_TRUE(ceres.Solve().usable);
    worst_m = std::max(worst_m, std::hypot(chain.newest().pose[0] - ceres.newest().pose[0],
                                           chain.newest().pose[1] - ceres.newest().pose[1]));
  }
  EXPECT_LT(worst_m, 1e-3);
}

TEST(ChainSolver, NeverEndsASolveAtAHigherCostThanItStarted) {
  PoseGraph g(Window(Solver::kChain, 2));
  Drive d(&g);
  for (int k = 0; k < 200; ++k) {
    d.Step();
    const PoseGraph::Summary s = g.Solve();
    ASSERT_TRUE(s.usable);
    EXPECT_LE(s.final_cost, s.initial_cost) << "update " << k;
  }
  // A solve from a far start: the cost falls (steps are only kept when they lower it).
  PoseGraph far(Window(Solver::kChain, 1));
  Drive e(&far);
  for (int k = 0; k < 20; ++k) e.Step();
  const PoseGraph::Summary one = far.Solve(1);
  const PoseGraph::Summary more = far.Solve(10);
  EXPECT_LE(more.final_cost, one.final_cost);
}

TEST(ChainSolver, GivesTheSameBitsForTheSameInputs) {
  PoseGraph a(Window(Solver::kChain, 4)), b(Window(Solver::kChain, 4));
  Drive da(&a), db(&b);
  for (int k = 0; k < 120; ++k) {
    da.Step();
    db.Step();
    a.Solve();
    b.Solve();
  }
  EXPECT_EQ(std::memcmp(a.newest().pose, b.newest().pose, sizeof(a.newest().pose)), 0);
  const double sa = a.scale(), sb = b.scale();
  EXPECT_EQ(std::memcmp(&sa, &sb, sizeof sa), 0);
}

TEST(ChainSolver, TheNewestMarginalIsCeresCovarianceWithRobustLossesAndTheHeadingCalibration) {
  PoseGraph g(Window(Solver::kChain, 4));
  Drive d(&g);
  for (int k = 0; k < 111; ++k) {  // ends on a multipath fix (i = 111 = 3 * 37): the loss is active
    d.Step();
    ASSERT_TRUE(g.Solve().usable);
  }
  auto m = g.NewestMarginals();
  auto ref = g.NewestMarginalsByCeres();
  ASSERT_TRUE(m) << m.error();
  ASSERT_TRUE(ref) << ref.error();
  EXPECT_TRUE(m->pose_covariance.isApprox(ref->pose_covariance, 1e-6)) << m->pose_covariance << "\n" << ref->pose_covariance;
  EXPECT_NEAR(m->scale_std, ref->scale_std, 1e-6 * ref->scale_std);
  EXPECT_NEAR(m->compass_bias_std, ref->compass_bias_std, 1e-6 * ref->compass_bias_std);
  EXPECT_NEAR(m->heading_rate_bias_std, ref->heading_rate_bias_std, 1e-6 * ref->heading_rate_bias_std);
}

TEST(ChainSolver, AMarginalFromTheLinearisationTheSolveKeptIsTheSameBitsAsOneEvaluatedAnew) {
  PoseGraph kept(Window(Solver::kChain, 4)), anew(Window(Solver::kChain, 4));
  Drive a(&kept), b(&anew);
  int reused = 0;
  for (int k = 0; k < 120; ++k) {
    a.Step();
    b.Step();
    ASSERT_TRUE(kept.Solve(0, /*marginals_next=*/true).usable);
    ASSERT_TRUE(anew.Solve(0, /*marginals_next=*/false).usable);
    // Keeping the linearisation does not change the solve.
    ASSERT_EQ(std::memcmp(kept.newest().pose, anew.newest().pose, sizeof(kept.newest().pose)), 0) << "update " << k;
    auto mk = kept.NewestMarginals();
    auto ma = anew.NewestMarginals();
    ASSERT_TRUE(mk) << mk.error();
    ASSERT_TRUE(ma) << ma.error();
    reused += kept.last_marginals_reused_solve() ? 1 : 0;
    EXPECT_FALSE(anew.last_marginals_reused_solve());
    const Eigen::Matrix3d pk = mk->pose_covariance, pa = ma->pose_covariance;
    EXPECT_EQ(std::memcmp(pk.data(), pa.data(), sizeof(double) * 9), 0) << "update " << k << "\n" << pk << "\n" << pa;
    EXPECT_EQ(mk->scale_std, ma->scale_std);
    EXPECT_EQ(mk->heading_rate_bias_std, ma->heading_rate_bias_std);
  }
  EXPECT_EQ(reused, 120);
  // A factor added since the solve: the graph has changed, the marginal is evaluated anew.
  a.Step();
  ASSERT_TRUE(kept.NewestMarginals());
  EXPECT_FALSE(kept.last_marginals_reused_solve());
}

TEST(ChainSolver, RefusesAFactorThatJoinsNodesThatAreNotNeighbours) {
  double p[3][3] = {}, b[3][2] = {};
  double scale = 1.0;
  std::vector<ChainSolver::Node> nodes{{p[0], b[0]}, {p[1], b[1]}, {p[2], b[2]}};
  std::vector<ChainSolver::Global> globals{{&scale, 1}};
  std::unique_ptr<ceres::CostFunction> odo(
      OdometryFactor::Create(Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Matrix3d::Identity()));
  ChainSolver::Factor f;
  f.cost = odo.get();
  f.num_blocks = 3;
  f.blocks = {p[0], p[1], &scale};
  ChainSolver solver;
  EXPECT_TRUE(solver.Bind(nodes, globals, std::vector<ChainSolver::Factor>{f}).ok());
  f.blocks = {p[0], p[2], &scale};
  const Status skip = solver.Bind(nodes, globals, std::vector<ChainSolver::Factor>{f});
  ASSERT_FALSE(skip.ok());
  EXPECT_NE(skip.message().find("not neighbours"), std::string::npos) << skip.message();
  double stray[3] = {};
  f.blocks = {p[0], stray, &scale};
  EXPECT_FALSE(solver.Bind(nodes, globals, std::vector<ChainSolver::Factor>{f}).ok());
}

}  // namespace
}  // namespace rimodo::estimator

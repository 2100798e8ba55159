#include "estimator/pose_graph.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "estimator/dead_reckoning.h"
#include "estimator/pose_graph_factors.h"

namespace rimodo::estimator {
namespace {

// DeadReckoning::StepUnicycle's analytic F = d pose' / d pose and G = d pose' / d [ds, dtheta]
// against Ceres's autodiff of the same template (PropagateUnicycle).
TEST(PoseGraphFactors, DeadReckoningsAnalyticJacobiansMatchAutodiffOfTheSameKinematics) {
  using J = ceres::Jet<double, 5>;
  for (double yaw : {-2.5, -0.3, 0.0, 0.7, 3.0}) {
    for (double ds : {0.0, 0.05, 1.3}) {
      for (double dth : {-0.2, 0.0, 0.05}) {
        const J pose[3] = {J(1.0, 0), J(-2.0, 1), J(yaw, 2)};
        J out[3];
        PropagateUnicycle(pose, J(ds, 3), J(dth, 4), out);
        // The analytic ones, as DeadReckoning::StepUnicycle writes them.
        const double mid = yaw + 0.5 * dth, c = std::cos(mid), s = std::sin(mid);
        const double F[3][3] = {{1, 0, -ds * s}, {0, 1, ds * c}, {0, 0, 1}};
        const double G[3][2] = {{c, -0.5 * ds * s}, {s, 0.5 * ds * c}, {0, 1}};
        for (int r = 0; r < 3; ++r) {
          for (int k = 0; k < 3; ++k) EXPECT_NEAR(out[r].v[k], F[r][k], 1e-12);
          for (int k = 0; k < 2; ++k) EXPECT_NEAR(out[r].v[3 + k], G[r][k], 1e-12);
        }
      }
    }
  }
}

TEST(PoseGraphFactors, TheLinearPriorsAnalyticJacobianMatchesNumericDifferences) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(4, 4);
  const Eigen::MatrixXd H = A * A.transpose() + Eigen::MatrixXd::Identity(4, 4);
  const Eigen::VectorXd g = Eigen::VectorXd::Random(4), x0 = Eigen::VectorXd::Random(4);
  LinearPrior prior({3, 1}, x0, {false, false, true, false}, H, g);
  EXPECT_TRUE((prior.J().transpose() * prior.J()).isApprox(H, 1e-9));
  EXPECT_TRUE((prior.J().transpose() * prior.e()).isApprox(g, 1e-9));
  double p0[3] = {x0[0] + 0.1, x0[1] - 0.2, x0[2] + 0.3}, p1[1] = {x0[3] + 0.05};
  const double* params[2] = {p0, p1};
  double r[4], j0[12], j1[4];
  double* jac[2] = {j0, j1};
  ASSERT_TRUE(prior.Evaluate(params, r, jac));
  const double h = 1e-6;
  for (int k = 0; k < 3; ++k) {
    double q[3] = {p0[0], p0[1], p0[2]};
    q[k] += h;
    const double* pp[2] = {q, p1};
    double r2[4];
    prior.Evaluate(pp, r2, nullptr);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR((r2[i] - r[i]) / h, j0[i * 3 + k], 1e-5);
  }
}

TEST(PoseGraph, MarginalisesWhatLeavesTheWindowAndKeepsTheNewestPose) {
  PoseGraph::Options o;
  o.window_s = 2.0;
  PoseGraph g(o);
  g.AddFirstNode(0, 0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 1.0, 0.01).asDiagonal());
  for (int i = 1; i <= 50; ++i) {
    OdometryIncrement inc;
    inc.t0_ns = (i - 1) * 200'000'000LL;
    inc.t1_ns = i * 200'000'000LL;
    inc.delta = Eigen::Vector3d(1.0, 0.0, 0.0);
    inc.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
    g.AddNode(static_cast<uint64_t>(i), inc);
    g.AddGnss(Eigen::Vector2d(static_cast<double>(i), 0.0), Eigen::Matrix2d::Identity() * 0.25);
    if (i % 3 == 0) g.AddHeading(0.01, 0.05);
    ASSERT_TRUE(g.Solve().usable);
  }
  EXPECT_LE(g.size(), 12u);
  EXPECT_NEAR(g.newest().pose[0], 50.0, 0.05);
  EXPECT_NEAR(g.newest().pose[1], 0.0, 0.05);
  EXPECT_NEAR(g.scale(), 1.0, 0.01);
  auto m = g.NewestMarginals();
  ASSERT_TRUE(m) << m.error();
  EXPECT_GT(m->pose_covariance(0, 0), 0.0);
  EXPECT_LT(m->pose_covariance(0, 0), 9.0);
  // The chain's forward elimination gives Ceres's own marginal covariance.
  auto ref = g.NewestMarginalsByCeres();
  ASSERT_TRUE(ref) << ref.error();
  EXPECT_TRUE(m->pose_covariance.isApprox(ref->pose_covariance, 1e-6)) << m->pose_covariance << "\n" << ref->pose_covariance;
  EXPECT_NEAR(m->scale_std, ref->scale_std, 1e-6 * ref->scale_std + 1e-12);
}

}  // namespace
}  // namespace rimodo::estimator

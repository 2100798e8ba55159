#include "estimator/pose_graph_factors.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

namespace rimodo::estimator {
namespace {

// Evaluates `analytic` and `autodiff` (the same residual) at `points` random parameter values and
// expects the same residuals (the same bits: both run the functor's arithmetic on the value) and
// Jacobians within 1e-12 of autodiff's, relative to the largest entry of the block.
void ExpectTheSameAsAutodiff(const ceres::CostFunction& analytic, const ceres::CostFunction& autodiff, double spread,
                             int points = 50) {
  ASSERT_EQ(analytic.num_residuals(), autodiff.num_residuals());
  ASSERT_EQ(analytic.parameter_block_sizes(), autodiff.parameter_block_sizes());
  const int nr = analytic.num_residuals();
  const std::vector<int32_t>& sizes = analytic.parameter_block_sizes();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-spread, spread);
  for (int t = 0; t < points; ++t) {
    std::vector<std::vector<double>> x(sizes.size());
    std::vector<const double*> xp;
    for (size_t k = 0; k < sizes.size(); ++k) {
      for (int i = 0; i < sizes[k]; ++i) x[k].push_back(u(rng));
      xp.push_back(x[k].data());
    }
    std::vector<double> ra(nr), rd(nr);
    std::vector<std::vector<double>> ja(sizes.size()), jd(sizes.size());
    std::vector<double*> jap, jdp;
    for (size_t k = 0; k < sizes.size(); ++k) {
      ja[k].assign(nr * sizes[k], 0.0);
      jd[k].assign(nr * sizes[k], 0.0);
      jap.push_back(ja[k].data());
      jdp.push_back(jd[k].data());
    }
    ASSERT_TRUE(analytic.Evaluate(xp.data(), ra.data(), jap.data()));
    ASSERT_TRUE(autodiff.Evaluate(xp.data(), rd.data(), jdp.data()));
    for (int i = 0; i < nr; ++i) EXPECT_EQ(ra[i], rd[i]) << "residual " << i << " at point " << t;
    for (size_t k = 0; k < sizes.size(); ++k) {
      double scale = 1.0;
      for (double v : jd[k]) scale = std::max(scale, std::abs(v));
      for (size_t i = 0; i < ja[k].size(); ++i) {
        EXPECT_NEAR(ja[k][i], jd[k][i], 1e-12 * scale) << "block " << k << " entry " << i << " at point " << t;
      }
    }
    // A block not wanted (nullptr) is skipped, the others still written.
    std::vector<double> r2(nr), j1(nr * sizes[1], 0.0);
    std::vector<double*> some(sizes.size(), nullptr);
    some[1] = j1.data();
    ASSERT_TRUE(analytic.Evaluate(xp.data(), r2.data(), some.data()));
    EXPECT_EQ(j1, ja[1]);
  }
}

Eigen::Matrix3d OdometryCovariance() {
  Eigen::Matrix3d c;
  c << 4e-4, 1e-5, 2e-6, 1e-5, 9e-4, -3e-6, 2e-6, -3e-6, 1e-6;
  return c;
}

TEST(PoseGraphFactors, TheOdometryFactorsHandWrittenJacobiansAreAutodiffs) {
  const Eigen::Vector3d delta(1.6, 0.07, 0.04);
  std::unique_ptr<ceres::CostFunction> a(OdometryFactor::Create(delta, OdometryCovariance()));
  ceres::AutoDiffCostFunction<OdometryFactor, 3, 3, 3, 1> d(new OdometryFactor(delta, OdometryCovariance()));
  ExpectTheSameAsAutodiff(*a, d, 3.0);
}

TEST(PoseGraphFactors, TheOdometryFactorsJacobiansWithTheHeadingCalibrationAreAutodiffs) {
  const Eigen::Vector3d delta(1.6, -0.05, -0.3);
  std::unique_ptr<ceres::CostFunction> a(OdometryFactor::CreateWithHeadingCalibration(delta, OdometryCovariance(), 0.2));
  ceres::AutoDiffCostFunction<OdometryFactor, 3, 3, 3, 1, 2> d(new OdometryFactor(delta, OdometryCovariance(), 0.2));
  ExpectTheSameAsAutodiff(*a, d, 3.0);
}

TEST(PoseGraphFactors, TheGnssFactorsJacobiansWithALeverArmAreAutodiffs) {
  Eigen::Matrix2d cov;
  cov << 4.0, 0.5, 0.5, 2.0;
  const Eigen::Vector2d z(3.0, -1.0), lever(1.2, -0.3);
  std::unique_ptr<ceres::CostFunction> a(GnssFactor::Create(z, cov, lever));
  ceres::AutoDiffCostFunction<GnssFactor, 2, 3, 2> d(new GnssFactor(z, cov, lever));
  ExpectTheSameAsAutodiff(*a, d, 5.0);
}

TEST(PoseGraphFactors, TheGnssBiasFactorsJacobiansAreAutodiffsCorrelatedOrNot) {
  std::unique_ptr<ceres::CostFunction> a(GnssBiasFactor::Create(0.2, 3.0, 60.0));
  ceres::AutoDiffCostFunction<GnssBiasFactor, 2, 2, 2> d(new GnssBiasFactor(0.2, 3.0, 60.0));
  ExpectTheSameAsAutodiff(*a, d, 5.0);
  std::unique_ptr<ceres::CostFunction> ai(GnssBiasFactor::CreateIndependent(0.4));
  ceres::AutoDiffCostFunction<GnssBiasFactor, 2, 2, 2> di(new GnssBiasFactor(GnssBiasFactor::Independent{}, 0.4));
  ExpectTheSameAsAutodiff(*ai, di, 5.0);
}

TEST(PoseGraphFactors, TheHeadingAndCourseFactorsJacobiansAreAutodiffsAcrossTheWrap) {
  // Angles up to +-4 rad: the wrap at +-pi is crossed.
  std::unique_ptr<ceres::CostFunction> a(HeadingFactor::Create(3.1, 0.02));
  ceres::AutoDiffCostFunction<HeadingFactor, 1, 3, 1> d(new HeadingFactor(3.1, 0.02));
  ExpectTheSameAsAutodiff(*a, d, 4.0);
  std::unique_ptr<ceres::CostFunction> ac(CourseFactor::Create(-3.1, 0.05));
  ceres::AutoDiffCostFunction<CourseFactor, 1, 3> dc(new CourseFactor(-3.1, 0.05));
  // One block: the nullptr check of ExpectTheSameAsAutodiff needs a second, so it is checked here.
  const double p[3] = {1.0, 2.0, 0.5};
  const double* pp[1] = {p};
  double ra, rd, ja[3], jd[3];
  double* jap[1] = {ja};
  double* jdp[1] = {jd};
  ASSERT_TRUE(ac->Evaluate(pp, &ra, jap));
  ASSERT_TRUE(dc.Evaluate(pp, &rd, jdp));
  EXPECT_EQ(ra, rd);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ja[i], jd[i], 1e-12 * 20.0);
}

}  // namespace
}  // namespace rimodo::estimator

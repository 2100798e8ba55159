#include "estimator/dead_reckoning.h"

#include <gtest/gtest.h>

namespace rimodo::estimator {
namespace {

TEST(DeadReckoning, EqualWheelDistancesMoveStraightAlongTheHeading) {
  const double pose[3] = {1.0, 2.0, M_PI / 2};
  double out[3];
  PropagateDifferentialDrive(pose, 0.5, 0.5, 0.555, out);
  EXPECT_NEAR(out[0], 1.0, 1e-12);
  EXPECT_NEAR(out[1], 2.5, 1e-12);
  EXPECT_DOUBLE_EQ(out[2], M_PI / 2);
}

TEST(DeadReckoning, OppositeWheelDistancesTurnOnTheSpot) {
  const double pose[3] = {0.0, 0.0, 0.0};
  double out[3];
  PropagateDifferentialDrive(pose, -0.1, 0.1, 0.5, out);
  EXPECT_NEAR(out[0], 0.0, 1e-12);
  EXPECT_NEAR(out[1], 0.0, 1e-12);
  EXPECT_NEAR(out[2], 0.4, 1e-12);
}

TEST(DeadReckoning, ManySmallStepsOnACircleCloseTheCircle) {
  // Radius R about the centre: ds_l = (R - b/2) dphi, ds_r = (R + b/2) dphi.
  const double R = 6.0, b = 0.555;
  DeadReckoning dr({.track_m = b, .distance_noise_ratio = 0.01});
  dr.Reset(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  const int n = 2000;
  const double dphi = 2.0 * M_PI / n;
  for (int k = 0; k < n; ++k) dr.Step((R - b / 2) * dphi, (R + b / 2) * dphi);
  EXPECT_NEAR(dr.pose()[0], 0.0, 1e-9);
  EXPECT_NEAR(dr.pose()[1], 0.0, 1e-9);
  EXPECT_NEAR(dr.distance_m(), 2.0 * M_PI * R, 1e-9);
  // Halfway round, the pose is at (0, 2R) heading west. Eq. (16) moves the arc length R dphi along
  // the chord, whose true length is 2R sin(dphi/2) = R dphi (1 - dphi^2/24 + ...): the diameter
  // comes out long by exactly that factor.
  dr.Reset(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  for (int k = 0; k < n / 2; ++k) dr.Step((R - b / 2) * dphi, (R + b / 2) * dphi);
  EXPECT_NEAR(dr.pose()[0], 0.0, 1e-9);
  EXPECT_NEAR(dr.pose()[1], 2.0 * R * (dphi / 2) / std::sin(dphi / 2), 1e-9);
  EXPECT_NEAR(std::abs(dr.pose()[2]), M_PI, 1e-9);
}

TEST(DeadReckoning, CovarianceJacobiansMatchNumericDifferences) {
  // Propagate a tiny covariance through one step and compare with finite differences of eq. (16).
  const double b = 0.555, dl = 0.3, dr_m = 0.45;
  const Eigen::Vector3d x0(1.0, -2.0, 0.7);
  const double h = 1e-7;
  Eigen::Matrix3d F;
  Eigen::Matrix<double, 3, 2> G;
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d xp = x0, xm = x0, op, om;
    xp[j] += h;
    xm[j] -= h;
    PropagateDifferentialDrive(xp.data(), dl, dr_m, b, op.data());
    PropagateDifferentialDrive(xm.data(), dl, dr_m, b, om.data());
    F.col(j) = (op - om) / (2 * h);
  }
  for (int j = 0; j < 2; ++j) {
    Eigen::Vector3d op, om;
    PropagateDifferentialDrive(x0.data(), dl + (j == 0 ? h : 0), dr_m + (j == 1 ? h : 0), b, op.data());
    PropagateDifferentialDrive(x0.data(), dl - (j == 0 ? h : 0), dr_m - (j == 1 ? h : 0), b, om.data());
    G.col(j) = (op - om) / (2 * h);
  }
  const Eigen::Matrix3d P0 = Eigen::Vector3d(0.01, 0.02, 0.003).asDiagonal();
  const double k = 0.01;
  const Eigen::Vector2d q((k * dl) * (k * dl), (k * dr_m) * (k * dr_m));
  const Eigen::Matrix3d expected = F * P0 * F.transpose() + G * q.asDiagonal() * G.transpose();
  DeadReckoning dr({.track_m = b, .distance_noise_ratio = k});
  dr.Reset(x0, P0);
  dr.Step(dl, dr_m);
  EXPECT_TRUE(dr.covariance().isApprox(expected, 1e-6)) << dr.covariance() << "\nvs\n" << expected;
}

TEST(WrapAngle, MapsAnglesIntoMinusPiExclusiveToPiInclusive) {
  EXPECT_NEAR(WrapAngle(3 * M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-M_PI), M_PI, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, 1e-12);
  EXPECT_NEAR(WrapAngle(2 * M_PI + 0.25), 0.25, 1e-12);
}

TEST(ComposePose, UndoesAPoseWithItsInverse) {
  const double a[3] = {3.0, -2.0, 2.5}, b[3] = {0.7, 1.1, -0.4};
  double inv[3], zero[3], ab[3], back[3];
  InversePose(a, inv);
  ComposePose(a, inv, zero);
  EXPECT_NEAR(zero[0], 0.0, 1e-12);
  EXPECT_NEAR(zero[1], 0.0, 1e-12);
  EXPECT_NEAR(zero[2], 0.0, 1e-12);
  ComposePose(a, b, ab);
  ComposePose(inv, ab, back);  // a^-1 (+) (a (+) b) = b
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], b[i], 1e-12);
}

}  // namespace
}  // namespace rimodo::estimator

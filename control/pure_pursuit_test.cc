#include "control/pure_pursuit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace rimodo::control {
namespace {

// A 40 m x 20 m rounded rectangle (straights and quarter circles of 8 m radius), counter-clockwise.
Path Loop() {
  std::vector<Eigen::Vector2d> pts;
  const double r = 8.0, w = 40.0, h = 20.0;
  auto arc = [&](double cx, double cy, double a0) {
    for (int k = 0; k <= 20; ++k) {
      const double a = a0 + k * (M_PI / 2) / 20;
      pts.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a));
    }
  };
  pts.emplace_back(r, 0.0);
  arc(w - r, r, -M_PI / 2);
  arc(w - r, h - r, 0.0);
  arc(r, h - r, M_PI / 2);
  arc(r, r, M_PI);  // back at (r, 0)
  return *Path::FromPoints(pts);
}

// A kinematic bicycle at the rear axle, the steering through a 0.1 s lag, the pose noisy.
struct Bicycle {
  Eigen::Vector3d pose{8.0, -0.5, 0.0};  // starts half a metre right of the path
  double steer = 0.0;
  void Step(double cmd, double v, double dt, double wheelbase) {
    steer += (cmd - steer) * dt / 0.1;
    pose[0] += v * std::cos(pose[2]) * dt;
    pose[1] += v * std::sin(pose[2]) * dt;
    pose[2] += v * std::tan(steer) / wheelbase * dt;
  }
};

TEST(PurePursuit, FollowsALoopOfStraightsAndTurnsWithinAFewCentimetres) {
  PurePursuit pp({}, Loop());
  Bicycle car;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.02);
  double se = 0.0, worst = 0.0;
  int count = 0;
  bool done = false;
  for (int k = 0; k < 200 * 50 && !done; ++k) {
    const Eigen::Vector3d seen = car.pose + Eigen::Vector3d(n(rng), n(rng), 0.1 * n(rng));
    const PurePursuit::Output out = pp.Step(seen, 2.0, 0.02);
    done = out.done;
    car.Step(out.steer_rad, 2.0, 0.02, 2.26);
    const double e = pp.path().Project(car.pose.head<2>(), 0, 1e9).cross_track_m;
    if (k * 0.02 > 5.0) {  // after the initial offset is taken out
      se += e * e;
      worst = std::max(worst, std::abs(e));
      ++count;
    }
  }
  EXPECT_TRUE(done);
  EXPECT_LT(std::sqrt(se / count), 0.15);
  EXPECT_LT(worst, 0.4);  // corner cutting of a lookahead-based tracker, bounded
}

TEST(PurePursuit, SteersTowardThePathAndKeepsTheLimits) {
  PurePursuit pp({}, *Path::FromPoints({{0.0, 0.0}, {100.0, 0.0}}));
  // 3 m left of a path heading east: steer right, rate-limited from 0 on the first step.
  const auto first = pp.Step(Eigen::Vector3d(0.0, 3.0, 0.0), 2.0, 0.02);
  EXPECT_LT(first.steer_rad, 0.0);
  EXPECT_NEAR(first.steer_rad, -0.7 * 0.02, 1e-12);
  EXPECT_NEAR(first.cross_track_m, 3.0, 1e-9);
  PurePursuit::Output out;
  for (int k = 0; k < 100; ++k) out = pp.Step(Eigen::Vector3d(0.0, 3.0, M_PI / 2), 2.0, 0.02);
  EXPECT_NEAR(out.steer_rad, -0.6, 1e-12);  // facing away: full lock, no more
}

TEST(Path, ParsesCsvAndNamesTheBadLine) {
  auto p = Path::ParseCsv("x_m,y_m\n0,0\n3,4\n\n# a comment\n3,10\n", "loop.csv");
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->size(), 3u);
  EXPECT_DOUBLE_EQ(p->length_m(), 11.0);
  EXPECT_TRUE((p->PointAt(2.5) - Eigen::Vector2d(1.5, 2.0)).norm() < 1e-12);
  auto bad = Path::ParseCsv("x_m,y_m\n0,0\n1;2\n", "loop.csv");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("loop.csv:3:"), std::string::npos) << bad.error();
  EXPECT_FALSE(Path::ParseCsv("0,0\n1,1\n", "x.csv"));                // no header
  EXPECT_FALSE(Path::ParseCsv("x_m,y_m\n1,1\n1,1\n", "x.csv"));       // one distinct point
}

TEST(PurePursuitOptions, NameTheBadField) {
  PurePursuit::Options o;
  o.lookahead_max_m = 1.0;
  EXPECT_NE(o.Check().message().find("trajectory.lookahead_max_m"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::control

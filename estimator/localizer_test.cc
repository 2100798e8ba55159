#include "estimator/localizer.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>

#include "estimator/dead_reckoning.h"

namespace rimodo::estimator {
namespace {

constexpr TimeNs kMs = 1'000'000;
constexpr double kLat0 = 48.0, kLon0 = 11.0;

// A seeded synthetic drive for the localizer: a car at v on a path of straights and turns, its
// odometry at 100 Hz (distances scaled by 1 / true_scale, as a wrong configured radius does,
// heading changes with white noise), GNSS fixes at 5 Hz with white noise, a biased compass at 5 Hz.
struct Drive {
  double v = 5.0, true_scale = 1.02, gnss_std = 2.0, compass_bias = 0.03, compass_std = 0.02;
  double gyro_std = 0.001;     // per step (rad)
  double odometry_yaw_scale = 1.0;  // the odometry's heading change over the true one (a wrong track)
  bool gnss_velocity = false;       // GNSS_VEL after each fix: speed and course, 0.01 rad noise
  Eigen::Vector2d p_AinB = Eigen::Vector2d::Zero();  // the antenna, in the body frame (the fixes are its)
  std::function<double(double)> yaw_rate = [](double t) { return std::fmod(t, 40.0) < 10.0 ? 0.15 : 0.0; };
  std::function<Eigen::Vector2d(double, const Eigen::Vector2d&)> gnss_error = [](double, const Eigen::Vector2d& w) { return w; };
  std::function<bool(double)> gnss_on = [](double) { return true; };
  // The receiver's mode and reported accuracy at a fix (default: a 3-D fix at gnss_std).
  std::function<std::pair<int, double>(double)> fix_mode = nullptr;
  Eigen::Vector3d truth = Eigen::Vector3d(0.0, 0.0, 0.3);
  std::vector<std::pair<TimeNs, Eigen::Vector3d>> truth_at;  // at every fix
  LocalFrame frame = *LocalFrame::At(kLat0, kLon0);

  void Run(Localizer& l, double until_s, const std::function<void(TimeNs, const Eigen::Vector3d&)>& each = nullptr) {
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 1.0);
    for (TimeNs t = 0; t <= static_cast<TimeNs>(until_s * 1e9); t += 10 * kMs) {
      const double ts = ToSeconds(t);
      if (t > 0) {
        const double ds = v * 0.01, dth = yaw_rate(ts) * 0.01;
        PropagateUnicycle(truth.data(), ds, dth, truth.data());
        Eigen::Matrix2d Q = Eigen::Vector2d(1e-8, gyro_std * gyro_std).asDiagonal();
        l.AddStep(t, ds / true_scale, odometry_yaw_scale * dth + gyro_std * n(rng), Q);
      }
      if (t % (200 * kMs) == 0) {
        if (gnss_on(ts)) {
          const Eigen::Vector2d white(gnss_std * n(rng), gnss_std * n(rng));
          const Eigen::Vector2d p = truth.head<2>() + Eigen::Rotation2Dd(truth[2]) * p_AinB + gnss_error(ts, white);
          const Eigen::Vector2d ll = *frame.ToGeodetic(p);
          const auto [fix_type, h_acc] = fix_mode ? fix_mode(ts) : std::pair{3, gnss_std};
          l.AddGnss(GnssFix{t + 2 * kMs, ll[0], ll[1], h_acc, fix_type});
          truth_at.push_back({t, truth});
          if (gnss_velocity) {
            const double gamma = *frame.ConvergenceRad(ll[0], ll[1]);
            l.AddGnssVelocity(GnssVelocity{t + 3 * kMs, v, 0.05, truth[2] - gamma + 0.01 * n(rng)});
          }
        }
        // A compass heading, ENU from true north: grid yaw - gamma (~0 here near 9 E? no: zone 32, 11 E).
        const double gamma = *frame.ConvergenceRad(kLat0, kLon0);
        l.AddHeading(HeadingMeasurement{t + 1 * kMs, truth[2] - gamma + compass_bias + compass_std * n(rng), compass_std});
      }
      if (each) each(t, truth);
    }
  }
};

Localizer::Options WhiteGnss(double std_m) {
  Localizer::Options o;
  o.gnss_white_std_m = std_m;  // the synthetic receiver's noise is all white
  return o;
}

TEST(Localizer, FindsTheWheelScaleTheCompassBiasAndThePoseFromGnssAndOdometry) {
  Drive d;
  Localizer l(WhiteGnss(d.gnss_std));
  double sq = 0;
  int n = 0;
  d.Run(l, 300.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
    if (ToSeconds(t) < 60.0 || t % (100 * kMs) != 0) return;
    const LocalizedPose p = l.Pose(t);
    ASSERT_TRUE(p.valid);
    sq += (p.pose.head<2>() - truth.head<2>()).squaredNorm();
    ++n;
  });
  const auto c = l.calibration();
  EXPECT_NEAR(c.scale, d.true_scale, 3 * c.scale_std + 1e-3);
  EXPECT_LT(c.scale_std, 0.01);
  EXPECT_NEAR(c.compass_bias_rad, d.compass_bias, 0.01);  // the factor is theta + b = z
  EXPECT_LT(std::sqrt(sq / n), 0.8);                         // white 2 m GNSS averaged by the odometry
  EXPECT_EQ(l.counters().fixes_gated, 0u);
}

// An RTK receiver: 1 cm white when fixed (FIX_TYPE 6, h_acc 0.014 m); from 100 to 130 s in float
// (FIX_TYPE 5, h_acc 0.4 m) with a 0.3 m error that wanders. The default options (a consumer
// receiver's 0.5 m white and 3 m beta) are not changed: the fixes' own type and accuracy are used.
struct RtkScore {
  double fixed_rmse = 0.0, fixed_std = 0.0, float_max_nees = 0.0, float_std = 0.0, refixed_rmse = 0.0;
};
RtkScore ScoreRtkDrive(bool use_rtk_accuracy, bool jitter_accuracy = false) {
  Drive d;
  d.gnss_std = 0.01;
  d.compass_std = 0.05;
  auto floating = [](double t) { return t >= 100.0 && t < 130.0; };
  d.gnss_error = [floating](double t, const Eigen::Vector2d& w) -> Eigen::Vector2d {
    if (!floating(t)) return w;
    return w + Eigen::Vector2d(0.25 * std::cos(0.1 * t), 0.2 * std::sin(0.07 * t));
  };
  d.fix_mode = [floating, jitter_accuracy](double t) {
    // A real receiver's reported accuracy moves from fix to fix (+-20 % here) within its mode.
    const double k = jitter_accuracy ? 1.0 + 0.2 * std::sin(7.3 * t) : 1.0;
    return floating(t) ? std::pair{5, 0.4 * k} : std::pair{6, 0.014 * k};
  };
  Localizer::Options o;
  o.use_rtk_accuracy = use_rtk_accuracy;
  Localizer l(o);
  RtkScore r;
  double fixed_sq = 0, fixed_var = 0, refixed_sq = 0, float_var = 0;
  int fixed_n = 0, refixed_n = 0, float_n = 0;
  d.Run(l, 200.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
    const double ts = ToSeconds(t);
    if (ts < 40.0 || t % (100 * kMs) != 0) return;
    const LocalizedPose p = l.Pose(t);
    if (!p.valid) return;
    const Eigen::Vector2d e = p.pose.head<2>() - truth.head<2>();
    const Eigen::Matrix2d P = p.covariance.topLeftCorner<2, 2>();
    if (ts < 100.0) {
      fixed_sq += e.squaredNorm();
      fixed_var += P.trace();
      ++fixed_n;
    } else if (ts < 130.0) {
      r.float_max_nees = std::max(r.float_max_nees, e.dot(P.ldlt().solve(e)));
      float_var += P.trace();
      ++float_n;
    } else if (ts > 150.0) {
      refixed_sq += e.squaredNorm();
      ++refixed_n;
    }
  });
  EXPECT_GT(fixed_n, 500);
  EXPECT_GT(float_n, 250);
  r.fixed_rmse = std::sqrt(fixed_sq / fixed_n);
  r.fixed_std = std::sqrt(fixed_var / fixed_n);
  r.float_std = std::sqrt(float_var / float_n);
  r.refixed_rmse = std::sqrt(refixed_sq / refixed_n);
  return r;
}

TEST(Localizer, WithAnRtkReceiverHoldsTheCentimetreWhenFixedAndWidensItsStdInFloat) {
  const RtkScore rtk = ScoreRtkDrive(true), consumer = ScoreRtkDrive(false);
  std::printf("RTK fixed: RMSE %.4f m, std %.4f m; float: std %.3f m, max NEES %.2f; fixed again: RMSE %.4f m "
              "(taken as consumer fixes: RMSE %.4f m, std %.3f m)\n",
              rtk.fixed_rmse, rtk.fixed_std, rtk.float_std, rtk.float_max_nees, rtk.refixed_rmse, consumer.fixed_rmse,
              consumer.fixed_std);
  EXPECT_LT(rtk.fixed_rmse, 0.03);
  EXPECT_LT(rtk.fixed_std, 0.05);
  EXPECT_GT(rtk.fixed_std, 0.5 * rtk.fixed_rmse) << "an honest std, not a collapsed one";
  EXPECT_GT(rtk.float_std, 0.1) << "float: decimetres, and it says so";
  EXPECT_LT(rtk.float_max_nees, 13.8) << "the float error stays within the 99.9 % ellipse";
  EXPECT_LT(rtk.refixed_rmse, 0.03) << "back to the centimetre once fixed again";
  EXPECT_GT(consumer.fixed_std, 0.3) << "taken as a consumer receiver, the std is metres";
}

TEST(Localizer, KeepsOneRtkErrorProcessPerModeWhileTheReportedAccuracyMovesFromFixToFix) {
  // Were each new h_acc a new error (no correlation with the last fix's), the 5 Hz fixes would
  // average as if white and the std would shrink below the error.
  const RtkScore r = ScoreRtkDrive(true, true), steady = ScoreRtkDrive(true, false);
  std::printf("moving h_acc: float std %.3f m (steady %.3f), fixed std %.4f m (steady %.4f)\n", r.float_std,
              steady.float_std, r.fixed_std, steady.fixed_std);
  EXPECT_GT(r.float_std, 0.8 * steady.float_std);
  EXPECT_GT(r.fixed_std, 0.8 * steady.fixed_std);
  EXPECT_LT(r.fixed_rmse, 0.03);
  EXPECT_GT(r.fixed_std, 0.5 * r.fixed_rmse);
  EXPECT_GT(r.float_std, 0.1);
  EXPECT_LT(r.float_max_nees, 13.8);
}

TEST(Localizer, PlacesTheRearAxleNotTheAntennaWhenTheLeverArmIsConfigured) {
  // The antenna 1.5 m ahead of the rear axle and 0.3 m to its left, the fixes its.
  auto rmse = [](bool configured, bool on_axle = false) {
    Drive d;
    d.p_AinB = on_axle ? Eigen::Vector2d::Zero() : Eigen::Vector2d(1.5, 0.3);
    Localizer::Options o = WhiteGnss(d.gnss_std);
    if (configured) {
      o.graph.antenna_x_m = 1.5;
      o.graph.antenna_y_m = 0.3;
    }
    Localizer l(o);
    double sq = 0;
    int n = 0;
    d.Run(l, 200.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
      if (ToSeconds(t) < 60.0 || t % (100 * kMs) != 0) return;
      const LocalizedPose p = l.Pose(t);
      if (!p.valid) return;
      sq += (p.pose.head<2>() - truth.head<2>()).squaredNorm();
      ++n;
    });
    EXPECT_GT(n, 1000);
    return std::sqrt(sq / n);
  };
  const double with = rmse(true), without = rmse(false), on_axle = rmse(false, true);
  // Measured (seed 5): 0.76 m on the axle; 1.01 configured, 1.88 not. The lever takes most of the
  // offset out, not all of it (0.25 m left, not yet explained: the note says so).
  EXPECT_LT(with, 0.6 * without) << "the lever arm takes the antenna's offset out";
  EXPECT_LT(with, on_axle + 0.35);
  EXPECT_GT(without, on_axle + 0.5) << "the pose is the antenna's, 1.5 m off";
  std::printf("pose RMSE: antenna on the axle %.3f m; 1.5 m ahead, configured %.3f m, not configured %.3f m\n", on_axle, with,
              without);
}

TEST(Localizer, LetsA30MetreMultipathJumpMoveTheEstimateByLessThanAMetre) {
  Drive clean_drive, jump_drive;
  jump_drive.gnss_error = [](double t, const Eigen::Vector2d& w) {
    return t >= 60.0 && t < 65.0 ? Eigen::Vector2d(w + Eigen::Vector2d(30.0, 0.0)) : w;
  };
  Localizer clean(WhiteGnss(2.0)), jump(WhiteGnss(2.0));
  std::vector<Eigen::Vector2d> a, b;
  clean_drive.Run(clean, 90.0, [&](TimeNs t, const Eigen::Vector3d&) {
    if (t % (100 * kMs) == 0) a.push_back(clean.Pose(t).pose.head<2>());
  });
  jump_drive.Run(jump, 90.0, [&](TimeNs t, const Eigen::Vector3d&) {
    if (t % (100 * kMs) == 0) b.push_back(jump.Pose(t).pose.head<2>());
  });
  ASSERT_EQ(a.size(), b.size());
  double moved = 0;
  for (size_t i = 0; i < a.size(); ++i) moved = std::max(moved, (a[i] - b[i]).norm());
  EXPECT_LT(moved, 1.0);
  EXPECT_GE(jump.counters().fixes_gated, clean.counters().fixes_gated + 20);  // most of the 25 jumped fixes
}

TEST(Localizer, IsDisputedWhileTheFixesJumpAwayAndNotOnceOneAgreesAgain) {
  Drive d;
  d.gnss_error = [](double t, const Eigen::Vector2d& w) {
    return t >= 60.0 && t < 65.0 ? Eigen::Vector2d(w + Eigen::Vector2d(30.0, 0.0)) : w;
  };
  Localizer l(WhiteGnss(2.0));
  bool before = false, during = false, after = false;
  d.Run(l, 80.0, [&](TimeNs t, const Eigen::Vector3d&) {
    const double ts = ToSeconds(t);
    if (ts > 30.0 && ts < 60.0) before |= l.disputed();
    if (ts > 61.0 && ts < 65.0) during |= l.disputed();
    if (ts > 70.0) after |= l.disputed();
  });
  EXPECT_FALSE(before);
  EXPECT_TRUE(during);  // the jump is gated: receiver and pose disagree, the pose may be the wrong one
  EXPECT_FALSE(after);
}

TEST(Localizer, TakesTheFixesAfterASilenceOfTheOdometryAndIsBackWithinThreeSigmaInFiveSeconds) {
  // 10 s without odometry (nor fixes) while the car drives on, 50 m with turns. Before the gap
  // was taken as unknown motion, the fixes after it were gated for 10 s (the pose stood still)
  // and the pose was 50 m off for a minute.
  Drive d;
  Localizer l(WhiteGnss(2.0));
  int late_bad = 0, checked = 0;
  uint64_t gated_before = 0;
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d truth = d.truth;
  for (TimeNs t = 0; t <= 120'000 * kMs; t += 10 * kMs) {
    const double ts = ToSeconds(t);
    if (t > 0) PropagateUnicycle(truth.data(), d.v * 0.01, d.yaw_rate(ts) * 0.01, truth.data());
    if (ts > 60.0 && ts < 70.0) continue;  // the bus is silent
    if (ts == 60.0) gated_before = l.counters().fixes_gated;
    if (t > 0) l.AddStep(t, d.v * 0.01, d.yaw_rate(ts) * 0.01, Eigen::Vector2d(1e-8, 1e-6).asDiagonal());
    if (t % (200 * kMs) == 0) {
      const Eigen::Vector2d ll = *d.frame.ToGeodetic(truth.head<2>() + Eigen::Vector2d(2.0 * n(rng), 2.0 * n(rng)));
      l.AddGnss(GnssFix{t + 2 * kMs, ll[0], ll[1], 2.0, 3});
      const double gamma = *d.frame.ConvergenceRad(kLat0, kLon0);
      l.AddHeading(HeadingMeasurement{t + 1 * kMs, truth[2] - gamma + 0.02 * n(rng), 0.02});
    }
    if (ts >= 75.0 && t % (100 * kMs) == 0) {
      const LocalizedPose p = l.Pose(t);
      const Eigen::Vector2d e = p.pose.head<2>() - truth.head<2>();
      ++checked;
      late_bad += std::abs(e.x()) > std::max(3.0 * std::sqrt(p.covariance(0, 0)), 1.0) ||
                  std::abs(e.y()) > std::max(3.0 * std::sqrt(p.covariance(1, 1)), 1.0);
    }
  }
  EXPECT_EQ(l.counters().odometry_gaps, 1u);
  EXPECT_LE(l.counters().fixes_gated - gated_before, 2u);
  EXPECT_GT(checked, 400);
  EXPECT_EQ(late_bad, 0) << "of " << checked << " poses from 5 s after the silence";
}

TEST(Localizer, TakesSkippedStepsAsUnknownMotionIsNotBelievedUntilAFixAndKeepsItsScale) {
  // 3 s of odometry its owner does not believe (a fault's distances: here three times too long),
  // skipped while the car drives on and the fixes go on. Fed as steps they would teach the scale.
  for (const bool skip : {true, false}) {
    Drive d;
    Localizer l(WhiteGnss(2.0));
    std::mt19937 rng(9);
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Vector3d truth = d.truth;
    bool unknown_while_skipping = true, believed_later = false;
    int late_bad = 0, checked = 0;
    for (TimeNs t = 0; t <= 120'000 * kMs; t += 10 * kMs) {
      const double ts = ToSeconds(t);
      if (t > 0) PropagateUnicycle(truth.data(), d.v * 0.01, d.yaw_rate(ts) * 0.01, truth.data());
      const bool faulty = ts > 60.0 && ts <= 63.0;
      if (t > 0 && faulty && skip) {
        l.SkipStep();
        unknown_while_skipping &= l.odometry_unknown();
      } else if (t > 0) {
        const double k = faulty ? 3.0 : 1.0;
        l.AddStep(t, k * d.v * 0.01 / d.true_scale, d.yaw_rate(ts) * 0.01, Eigen::Vector2d(1e-8, 1e-6).asDiagonal());
      }
      if (t % (200 * kMs) == 0) {
        const Eigen::Vector2d ll = *d.frame.ToGeodetic(truth.head<2>() + Eigen::Vector2d(2.0 * n(rng), 2.0 * n(rng)));
        l.AddGnss(GnssFix{t + 2 * kMs, ll[0], ll[1], 2.0, 3});
        const double gamma = *d.frame.ConvergenceRad(kLat0, kLon0);
        l.AddHeading(HeadingMeasurement{t + 1 * kMs, truth[2] - gamma + 0.02 * n(rng), 0.02});
      }
      if (ts > 64.0 && !l.odometry_unknown()) believed_later = true;
      if (ts >= 68.0 && t % (100 * kMs) == 0) {
        const LocalizedPose p = l.Pose(t);
        const Eigen::Vector2d e = p.pose.head<2>() - truth.head<2>();
        ++checked;
        late_bad += std::abs(e.x()) > std::max(3.0 * std::sqrt(p.covariance(0, 0)), 1.0) ||
                    std::abs(e.y()) > std::max(3.0 * std::sqrt(p.covariance(1, 1)), 1.0);
      }
    }
    if (!skip) {
      // The contrast: the same distances believed move the scale.
      EXPECT_GT(std::abs(l.calibration().scale - d.true_scale), 0.01);
      continue;
    }
    EXPECT_TRUE(unknown_while_skipping);
    EXPECT_TRUE(believed_later);
    EXPECT_EQ(l.counters().skipped_steps, 300u);
    EXPECT_EQ(l.counters().odometry_gaps, 1u);
    EXPECT_NEAR(l.calibration().scale, d.true_scale, 0.01);
    EXPECT_GT(checked, 400);
    EXPECT_EQ(late_bad, 0) << "of " << checked << " poses from 5 s after the skipped steps";
  }
}

TEST(Localizer, DuringAMinuteWithoutGnssDriftsNoFasterThanItsDeadReckoning) {
  Drive d;
  d.gyro_std = 1e-4;  // a good heading: over 60 s its random walk costs ~1 m
  d.gnss_on = [](double t) { return t < 100.0 || t >= 160.0; };
  Localizer l(WhiteGnss(2.0));
  double err_at_start = 0, worst = 0;
  d.Run(l, 170.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
    if (t % (100 * kMs) != 0) return;
    const double e = (l.Pose(t).pose.head<2>() - truth.head<2>()).norm();
    if (t == 100'000 * kMs) err_at_start = e;
    if (t > 100'000 * kMs && t < 160'000 * kMs) worst = std::max(worst, e);
  });
  // 60 s at 5 m/s: 300 m on dead reckoning with the scale and heading the graph found.
  EXPECT_LT(worst - err_at_start, 0.01 * 300.0);
  // The chain went on through the outage, a node a second.
  EXPECT_GE(l.counters().odometry_nodes, 55u);
  EXPECT_LE(l.counters().odometry_nodes, 61u);
}

TEST(Localizer, KeepsItsWindowBoundedHoweverLongTheDrive) {
  Drive d;
  Localizer l(WhiteGnss(2.0));
  size_t at_60 = 0;
  d.Run(l, 100.0, [&](TimeNs t, const Eigen::Vector3d&) {
    if (t == 60'000 * kMs) at_60 = l.graph().residual_blocks();
  });
  // 20 s at 5 Hz: ~100 nodes, whatever the length.
  EXPECT_LE(l.graph().size(), 102u);
  EXPECT_GE(l.graph().size(), 95u);
  EXPECT_LE(l.graph().residual_blocks(), at_60 + 5);
  EXPECT_GT(l.graph().marginalised_total(), 350u);
}

TEST(Localizer, AgreesWithTheBatchSolutionAtTheNewestPose) {
  Drive d1, d2;
  Localizer fixed(WhiteGnss(2.0));
  Localizer::Options bo = WhiteGnss(2.0);
  bo.graph.window_s = 0.0;
  bo.solve_inline = false;
  Localizer batch(bo);
  d1.Run(fixed, 80.0);
  d2.Run(batch, 80.0);
  EXPECT_EQ(batch.counters().solves, 0u);  // not inline: the queue waits for its owner
  EXPECT_TRUE(batch.work_pending());
  LocalizerSolver solver(batch.solver_options());
  const LocalizerWork work = batch.TakeWork();
  EXPECT_FALSE(batch.work_pending());
  batch.ApplySolution(solver.Solve(work));
  const Eigen::Vector3d a = fixed.graph().newest().pose[0] * Eigen::Vector3d::UnitX() +
                            fixed.graph().newest().pose[1] * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d b = solver.graph().newest().pose[0] * Eigen::Vector3d::UnitX() +
                            solver.graph().newest().pose[1] * Eigen::Vector3d::UnitY();
  EXPECT_LT((a - b).norm(), 1.0);  // the marginal priors carry what left the window (2 m GNSS noise)
  EXPECT_EQ(solver.graph().size(), batch.counters().nodes);
  EXPECT_TRUE(batch.graph().empty());  // the inline solver never ran
  EXPECT_EQ(batch.counters().solves, 1u);
}

// What a service's solver thread does, on one thread: the owner takes the queued work after each
// step, solves it with a solver of its own and hands the solution back. Done as often as the
// inline solver, it solves what the inline solver solves. (Not to the bit: two graphs in one process
// differ in the last bits, inline ones too, as Ceres visits residual blocks in address order.)
TEST(Localizer, GivesTheInlinePoseWhenItsOwnerSolvesTheQueuedWorkAsOften) {
  Drive d1, d2;
  Localizer inline_solved(WhiteGnss(2.0));
  Localizer::Options o = WhiteGnss(2.0);
  o.solve_inline = false;
  Localizer owner_solved(o);
  LocalizerSolver solver(owner_solved.solver_options());
  d1.Run(inline_solved, 60.0);
  d2.Run(owner_solved, 60.0, [&](TimeNs, const Eigen::Vector3d&) {
    const LocalizerWork work = owner_solved.TakeWork();
    if (!work.empty()) owner_solved.ApplySolution(solver.Solve(work));
  });
  const LocalizedPose a = inline_solved.Pose(60'000 * kMs), b = owner_solved.Pose(60'000 * kMs);
  ASSERT_TRUE(a.valid && b.valid);
  EXPECT_LT((a.pose - b.pose).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((a.covariance - b.covariance).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(inline_solved.calibration().scale, owner_solved.calibration().scale, 1e-9);
  EXPECT_EQ(inline_solved.counters().solves, owner_solved.counters().solves);
  EXPECT_EQ(inline_solved.counters().fixes_used, owner_solved.counters().fixes_used);
  EXPECT_GT(owner_solved.counters().solves, 250u);  // a solve per node
  EXPECT_TRUE(owner_solved.graph().empty());        // all of it in the owner's solver
}

// A solver on its own thread falls behind: it solves several nodes at once, and the front end
// composes the newest solution it has with the dead reckoning since.
TEST(Localizer, KeepsAPoseWhileItsSolverFallsBehindAndCatchesUp) {
  Localizer::Options o = WhiteGnss(2.0);
  o.solve_inline = false;
  Localizer l(o);
  LocalizerSolver solver(l.solver_options());
  Drive d;
  d.Run(l, 60.0, [&](TimeNs t, const Eigen::Vector3d&) {
    EXPECT_TRUE(l.Pose(t).pose.allFinite());
    if (t % (3'000 * kMs) != 0) return;  // a solve every 3 s: 15 nodes at once
    const LocalizerWork work = l.TakeWork();
    if (!work.empty()) l.ApplySolution(solver.Solve(work));
  });
  if (const LocalizerWork work = l.TakeWork(); !work.empty()) l.ApplySolution(solver.Solve(work));
  const auto p = l.Pose(60'000 * kMs);
  EXPECT_TRUE(p.valid);
  EXPECT_TRUE(p.pose.allFinite() && p.covariance.allFinite());
  // Big batches with few iterations: a sanity bound, the accuracy is the inline tests' business.
  EXPECT_LT((p.pose.head<2>() - d.truth.head<2>()).norm(), 10.0);
  EXPECT_GE(l.counters().solves, 19u);
  EXPECT_LE(l.counters().solves, 21u);
  EXPECT_EQ(solver.graph().newest().id + 1, l.counters().nodes);  // every queued node reached the graph
}

TEST(Localizer, StartsItsFrameAtTheFirstFixAndIgnoresFixesWithoutAPosition) {
  Localizer l({});
  l.AddGnss(GnssFix{0, 48.0, 11.0, 3.0, 0});  // no fix
  EXPECT_FALSE(l.frame());
  l.AddGnss(GnssFix{1, NAN, 11.0, 3.0, 3});
  EXPECT_FALSE(l.frame());
  l.AddGnss(GnssFix{2, 48.0, 11.0, 3.0, 3});
  ASSERT_TRUE(l.frame());
  EXPECT_EQ(l.frame()->ZoneName(), "32n");
  EXPECT_EQ(l.counters().fixes_bad, 2u);
  EXPECT_NEAR(l.Pose(2).pose.head<2>().norm(), 0.0, 1e-9);
}

TEST(Localizer, WithoutACompassTakesTheHeadingFromTheFirstMetresOfMotion) {
  // The car starts heading 2.5 rad from the frame's x axis; nothing tells the localizer so. Started
  // with yaw 0 the robust loss and the gate would reject the fixes; aligned by the first 20 m it
  // tracks as with a compass.
  Drive d;
  d.truth = Eigen::Vector3d(0.0, 0.0, 2.5);
  Localizer::Options o = WhiteGnss(d.gnss_std);
  o.use_compass = false;
  Localizer l(o);
  double sq = 0;
  int n = 0;
  bool aligning_early = false;
  d.Run(l, 120.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
    if (t == 2000 * kMs) aligning_early = l.aligning() && !l.Pose(t).valid;  // 10 m driven: not yet
    if (ToSeconds(t) < 30.0 || t % (100 * kMs) != 0) return;
    const LocalizedPose p = l.Pose(t);
    ASSERT_TRUE(p.valid);
    sq += (p.pose.head<2>() - truth.head<2>()).squaredNorm();
    ++n;
  });
  EXPECT_TRUE(aligning_early);
  EXPECT_FALSE(l.aligning());
  EXPECT_LT(std::sqrt(sq / n), 1.5);
  EXPECT_GT(l.counters().fixes_aligning, 10u);  // 20 m at 5 m/s: four seconds of fixes
  EXPECT_LT(l.counters().fixes_gated, l.counters().fixes / 50);
}

TEST(Localizer, HoldsTheHeadingWithTheGnssCourseWhenTheOdometrysTurnsAreWrong) {
  // No compass; the odometry turns 4 % too much (a wrong track width) and the receiver's error
  // wanders slowly (3 m, turning over a minute): the fixes alone let the heading drift in every
  // turn, the Doppler course holds it.
  auto run = [](bool course, LocalizerCounters* counters) {
    Drive d;
    d.odometry_yaw_scale = 1.04;
    d.gnss_velocity = course;
    d.gnss_error = [](double t, const Eigen::Vector2d& w) -> Eigen::Vector2d {
      return Eigen::Vector2d(3.0 * std::cos(t / 60.0), 3.0 * std::sin(t / 60.0)) + 0.2 * w;
    };
    Localizer::Options o = WhiteGnss(0.5);
    o.use_compass = false;
    Localizer l(o);
    double sq = 0;
    int n = 0;
    d.Run(l, 160.0, [&](TimeNs t, const Eigen::Vector3d& truth) {
      if (ToSeconds(t) < 30.0 || t % (100 * kMs) != 0) return;
      const LocalizedPose p = l.Pose(t);
      if (!p.valid) return;
      sq += std::pow(WrapAngle(p.pose[2] - truth[2]), 2);
      ++n;
    });
    *counters = l.counters();
    return std::sqrt(sq / n);
  };
  LocalizerCounters with, without;
  const double yaw_rmse_course = run(true, &with), yaw_rmse_fixes = run(false, &without);
  EXPECT_GT(with.courses_used, with.fixes_used / 2);
  EXPECT_EQ(without.courses_used, 0u);
  EXPECT_LT(yaw_rmse_course, 0.02);
  EXPECT_LT(yaw_rmse_course, 0.5 * yaw_rmse_fixes) << yaw_rmse_course << " vs " << yaw_rmse_fixes;
}

}  // namespace
}  // namespace rimodo::estimator

#include "estimator/speed_integrity.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace rimodo::estimator {
namespace {

constexpr TimeNs kMs = 1'000'000;

// A car driving straight at v (signed; its speedometer k = 1, truncating), both wheels at 200 Hz, the
// speedometer at 50 Hz, the GNSS at 5 Hz with the compass; each sensor can be made to lie.
struct Drive {
  SpeedIntegrity integrity{SpeedIntegrity::Options{}};
  TimeNs t = 0;
  bool gnss = true;
  bool right = true;
  // The DBW command's acceleration at t (50 Hz, followed), when there is one.
  std::function<double(TimeNs)> command;
  // Run for `seconds` with the truth v(t) and what each sensor reports of it.
  template <typename Truth, typename Left, typename Right, typename Speedo>
  void Run(double seconds, Truth v, Left left, Right right, Speedo speedo) {
    const TimeNs end = t + static_cast<TimeNs>(seconds * 1e9);
    for (; t < end; t += 5 * kMs) {
      const double vt = v(t);
      integrity.AddWheel(t, Wheel::kLeft, left(t, vt), left(t, vt), 0.0);
      if (this->right) integrity.AddWheel(t + kMs, Wheel::kRight, right(t, vt), right(t, vt), 0.0);
      if (command && t % (20 * kMs) == 0) integrity.AddCommand({t + 4 * kMs, command(t), true});
      if (t % (20 * kMs) == 0) integrity.AddSpeedometer(t + 2 * kMs, speedo(t, vt), 1.0, 0.002, 0.0);
      if (gnss && t % (200 * kMs) == 0) {
        integrity.AddHeading({t + 3 * kMs, 0.3, 0.01});
        integrity.AddGnssSpeed({t + 3 * kMs, std::abs(vt), 0.05, vt >= 0.0 ? 0.3 : 0.3 + M_PI});
      }
    }
  }
  static auto Same() {
    return [](TimeNs, double v) { return v; };
  }
  static auto Speedometer() {
    return [](TimeNs, double v) { return std::floor(std::abs(v) * 3.6); };
  }
  void Clean(double seconds, double v) {
    Run(seconds, [v](TimeNs) { return v; }, Same(), Same(), Speedometer());
  }
};

TEST(SpeedIntegrity, AcceptsACleanDriveAndPassesItsStartUpCheck) {
  Drive d;
  d.Clean(5.0, 8.0);
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);
  EXPECT_TRUE(d.integrity.speed_trusted());
  EXPECT_TRUE(d.integrity.startup_verified());
  EXPECT_EQ(d.integrity.counters().exclusions, 0u);
}

TEST(SpeedIntegrity, ExcludesAWheelWhoseGyroReadsZeroAndKeepsTheSpeedTrusted) {
  Drive d;
  d.Clean(5.0, 8.0);
  d.Run(1.0, [](TimeNs) { return 8.0; }, [](TimeNs, double) { return 0.0; }, Drive::Same(), Drive::Speedometer());
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kLeftWheel);
  EXPECT_TRUE(d.integrity.speed_trusted());  // one wheel and the speedometer carry it
  EXPECT_GE(d.integrity.counters().wheel_steps, 1u);
}

TEST(SpeedIntegrity, LetsTheCalibrationsLearnOnlyAfterEverySourceHasAgreedForCalibrationQuietS) {
  Drive d;
  d.Clean(5.0, 8.0);
  EXPECT_TRUE(d.integrity.calibration_ok(d.t));
  d.Run(1.0, [](TimeNs) { return 8.0; }, [](TimeNs, double) { return 0.0; }, Drive::Same(), Drive::Speedometer());
  EXPECT_FALSE(d.integrity.calibration_ok(d.t));
  d.Clean(4.0, 8.0);  // back after recover_s (2 s), quiet for 2 s of the 5
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_FALSE(d.integrity.calibration_ok(d.t));
  d.Clean(3.5, 8.0);
  EXPECT_TRUE(d.integrity.calibration_ok(d.t));
}

TEST(SpeedIntegrity, ExcludesAFrozenWheelAtOnceAndLetsItBackAfterAgreeingForRecoverS) {
  Drive d;
  d.Clean(5.0, 8.0);
  d.integrity.WheelFrozen(Wheel::kRight);
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);  // named at the next evaluation
  d.Clean(0.1, 8.0);
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kRightWheel);
  EXPECT_EQ(d.integrity.counters().frozen, 1u);
  d.Clean(2.5, 8.0);
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));
}

TEST(SpeedIntegrity, ExcludesAWheelThatDriftsAwayOnlyOnceItDisagreesAndLetsItBackAfterAgreeingForRecoverS) {
  Drive d;
  d.Clean(5.0, 8.0);
  const TimeNs t0 = d.t;
  // The right wheel slips: 1 m/s^2 away from the truth, no step.
  d.Run(0.05, [](TimeNs) { return 8.0; }, Drive::Same(),
        [t0](TimeNs t, double v) { return v + 1.0 * static_cast<double>(t - t0) * 1e-9; }, Drive::Speedometer());
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));  // 5 cm/s: within the margins
  d.Run(1.0, [](TimeNs) { return 8.0; }, Drive::Same(),
        [t0](TimeNs t, double v) { return v + 1.0 * static_cast<double>(t - t0) * 1e-9; }, Drive::Speedometer());
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kLeft));
  d.Clean(1.0, 8.0);
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kRight)) << "back before recover_s";
  d.Clean(1.5, 8.0);
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);
}

TEST(SpeedIntegrity, ExcludesASpeedometerThatReadsZeroWhileBothWheelsAndTheGnssSayTheCarMoves) {
  Drive d;
  d.Clean(5.0, 8.0);
  d.Run(0.5, [](TimeNs) { return 8.0; }, Drive::Same(), Drive::Same(), [](TimeNs, double) { return 0.0; });
  EXPECT_FALSE(d.integrity.speedometer_ok());
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kSpeedometer);
  EXPECT_TRUE(d.integrity.speed_trusted());
}

TEST(SpeedIntegrity, KeepsSwappedWheelsOutUntilAGnssEpochConfirmsTheirSignThenFaultsTheSign) {
  Drive d;
  d.Clean(5.0, 8.0);
  // Both wheel streams now say -8 m/s: the speedometer (unsigned) agrees with their magnitude.
  d.gnss = false;
  d.Run(3.0, [](TimeNs) { return 8.0; }, [](TimeNs, double v) { return -v; }, [](TimeNs, double v) { return -v; },
        Drive::Speedometer());
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kLeft)) << "their sign is in doubt: magnitude alone does not bring them back";
  EXPECT_FALSE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_TRUE(d.integrity.speed_trusted());  // the speedometer carries it
  d.gnss = true;
  d.Run(1.0, [](TimeNs) { return 8.0; }, [](TimeNs, double v) { return -v; }, [](TimeNs, double v) { return -v; },
        Drive::Speedometer());
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kWheelSign);
  EXPECT_FALSE(d.integrity.speed_trusted());
  EXPECT_GE(d.integrity.counters().sign_faults, 1u);
}

TEST(SpeedIntegrity, ReversingWithTheGnssCourseBehindTheHeadingIsNoFault) {
  Drive d;
  d.Clean(4.0, -2.5);
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);
  EXPECT_TRUE(d.integrity.startup_verified());
}

TEST(SpeedIntegrity, NamesSwappedWheelsAsAConfigurationErrorWhenTheyAreSwappedFromTheStart) {
  Drive d;
  d.Run(5.0, [](TimeNs) { return 8.0; }, [](TimeNs, double v) { return -v; }, [](TimeNs, double v) { return -v; },
        Drive::Speedometer());
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kConfiguration);
  EXPECT_FALSE(d.integrity.speed_trusted());
  EXPECT_NE(d.integrity.configuration_error().find("left/right wheel frames swapped"), std::string::npos)
      << d.integrity.configuration_error();
}

TEST(SpeedIntegrity, NamesTheWheelWithTheWrongAxleSign) {
  Drive d;
  d.Run(5.0, [](TimeNs) { return 8.0; }, [](TimeNs, double v) { return -v; }, Drive::Same(), Drive::Speedometer());
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kConfiguration);
  EXPECT_NE(d.integrity.configuration_error().find("wheels.left.axle_sign wrong?"), std::string::npos)
      << d.integrity.configuration_error();
}

TEST(SpeedIntegrity, NamesARadiusForAnotherVehicleByHowFarOffItIs) {
  Drive d;
  // Both wheels read 40 % low: the radius of another car's wheels.
  d.Run(5.0, [](TimeNs) { return 8.0; }, [](TimeNs, double v) { return 0.6 * v; },
        [](TimeNs, double v) { return 0.6 * v; }, Drive::Speedometer());
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kConfiguration);
  EXPECT_NE(d.integrity.configuration_error().find("radius"), std::string::npos) << d.integrity.configuration_error();
  EXPECT_NE(d.integrity.configuration_error().find("another vehicle"), std::string::npos);
}

TEST(SpeedIntegrity, SaysNoTwoSourcesAgreeWhenWheelsAndSpeedometerAllDiffer) {
  Drive d;
  d.Clean(5.0, 8.0);
  d.gnss = false;
  d.Run(1.0, [](TimeNs) { return 8.0; }, [](TimeNs, double) { return 3.0; }, [](TimeNs, double) { return 12.0; },
        [](TimeNs, double) { return 50.0; });
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNoAgreement);
  EXPECT_FALSE(d.integrity.speed_trusted());
}

// One wheel left (the right one lost) and the speedometer stuck at 54 km/h while the car brakes at
// 3 m/s^2 from 15 m/s, no GNSS: two sources that disagree are a tie. The DBW command's braking
// (the car follows it 0.2 s later) says which one moves as commanded.
struct BrakingOnOneWheel {
  static double Accel(TimeNs t) { return t >= 9'000 * kMs && t < 11'000 * kMs ? -3.0 : 0.0; }
  static double Speed(TimeNs t) {  // the command's integral, 0.2 s later
    const double s = std::clamp(static_cast<double>(t) * 1e-9 - 0.2, 9.0, 11.0) - 9.0;
    return 15.0 - 3.0 * s;
  }
  // Up to `until_s`.
  static void Run(Drive& d, double until_s) {
    if (d.t == 0) {
      d.Clean(8.0, 15.0);  // the start-up check passes (with the GNSS)
      ASSERT_TRUE(d.integrity.startup_verified());
      d.gnss = false;
      d.right = false;
    }
    d.Run(until_s - static_cast<double>(d.t) * 1e-9, Speed, Drive::Same(), Drive::Same(),
          [](TimeNs t, double v) { return t >= 9'000 * kMs ? 54.0 : std::floor(v * 3.6); });
  }
};

TEST(SpeedIntegrity, BreaksALoneWheelAgainstAStuckSpeedometerTieByTheCommandedBraking) {
  Drive without;
  BrakingOnOneWheel::Run(without, 10.6);
  EXPECT_EQ(without.integrity.fault(), SpeedFault::kNoAgreement);  // a tie: neither may be believed
  EXPECT_FALSE(without.integrity.speed_trusted());

  Drive with;
  with.command = BrakingOnOneWheel::Accel;
  BrakingOnOneWheel::Run(with, 10.6);  // 1.4 s into the braking, 2.2 m/s below the stuck reading
  EXPECT_TRUE(with.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_FALSE(with.integrity.speedometer_ok());
  EXPECT_TRUE(with.integrity.command_ok());
  EXPECT_EQ(with.integrity.fault(), SpeedFault::kSpeedometer);
  EXPECT_TRUE(with.integrity.speed_trusted());
  // Cruising again, the command cannot tell the two apart, but the speedometer, outvoted, does not
  // vote until it agrees again.
  BrakingOnOneWheel::Run(with, 14.0);
  EXPECT_TRUE(with.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_FALSE(with.integrity.speedometer_ok());
  EXPECT_TRUE(with.integrity.speed_trusted());
}

TEST(SpeedIntegrity, ACommandTheCarDoesNotFollowIsOutvotedAndIsNoFault) {
  // The car gains 2.5 m/s^2 for 3 s that the command's 0 does not ask for (a driver's foot the DBW
  // ECU does not report, a steep hill): every source agrees with the others, none with the command.
  Drive d;
  d.command = [](TimeNs) { return 0.0; };
  d.Clean(4.0, 10.0);
  const auto downhill = [](TimeNs t) { return 10.0 + 2.5 * std::clamp(static_cast<double>(t) * 1e-9 - 4.0, 0.0, 3.0); };
  d.Run(3.0, downhill, Drive::Same(), Drive::Same(), Drive::Speedometer());
  EXPECT_FALSE(d.integrity.command_ok());
  EXPECT_GE(d.integrity.counters().command_outvoted, 1u);
  EXPECT_EQ(d.integrity.counters().exclusions, 0u);
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);
  EXPECT_TRUE(d.integrity.calibration_ok(d.t + 10'000 * kMs));
}

TEST(SpeedIntegrity, SourcesAllOutByTheirOwnChecksComeBackOnceTheyAgreeAgain) {
  // Both wheels frozen and the speedometer stepping (as after forged frames), no GNSS: none is
  // left to vote, so all do, and they come back after agreeing for recover_s.
  Drive d;
  d.Clean(5.0, 8.0);
  d.gnss = false;
  d.integrity.WheelFrozen(Wheel::kLeft);
  d.integrity.WheelFrozen(Wheel::kRight);
  d.Run(0.1, [](TimeNs) { return 8.0; }, Drive::Same(), Drive::Same(), [](TimeNs, double) { return 90.0; });
  EXPECT_FALSE(d.integrity.speedometer_ok());
  EXPECT_FALSE(d.integrity.speed_trusted());
  d.Clean(SpeedIntegrity::Options{}.recover_s + 1.0, 8.0);
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kLeft));
  EXPECT_TRUE(d.integrity.wheel_ok(Wheel::kRight));
  EXPECT_TRUE(d.integrity.speedometer_ok());
  EXPECT_EQ(d.integrity.fault(), SpeedFault::kNone);
}

TEST(SpeedIntegrityOptions, RefusesMarginsThatWouldLetAnyFaultThroughByTheirKey) {
  EXPECT_TRUE(SpeedIntegrity::Options{}.Check().ok());
  SpeedIntegrity::Options o;
  o.wheel_margin_mps = 50.0;
  EXPECT_NE(o.Check().message().find("integrity.wheel_margin_mps"), std::string::npos);
  o = {};
  o.recover_s = 0.0;
  EXPECT_NE(o.Check().message().find("integrity.recover_s"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::estimator

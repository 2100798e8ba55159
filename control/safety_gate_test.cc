#include "control/safety_gate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace rimodo::control {
namespace {

constexpr TimeNs kNow = 10'000'000'000;
const SpeedInput kGoodSpeed{kNow - 10'000'000, 2.0, true, true};
const DbwState kQuietDriver{kNow - 10'000'000};

TEST(SafetyGate, PassesFreshValidInput) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check({1'000'000'000, 2.0, true}, 1'050'000'000), SafetyGate::Verdict::kOk);
  const auto d = gate.Evaluate(kQuietDriver, kGoodSpeed, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kContinue);
  EXPECT_EQ(d.reason, Disengagement::kNone);
}

TEST(SafetyGate, RejectsInputOlderThan100Ms) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check({1'000'000'000, 2.0, true}, 1'101'000'000), SafetyGate::Verdict::kStale);
}

TEST(SafetyGate, RejectsInvalidCorruptAndNotANumberInput) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check({0, 2.0, false}, 0), SafetyGate::Verdict::kInvalid);
  EXPECT_EQ(gate.Check({0, std::numeric_limits<double>::quiet_NaN(), true}, 0), SafetyGate::Verdict::kNotANumber);
  EXPECT_EQ(gate.Check({0, 2.0, true, false}, 0), SafetyGate::Verdict::kCorrupt);
}

TEST(SafetyGate, HandsBackAtOnceOnTheDriversPedalsSteeringOrADbwFault) {
  struct Case {
    DbwState dbw;
    Disengagement reason;
  };
  DbwState brake = kQuietDriver, accel = kQuietDriver, steer = kQuietDriver, fault = kQuietDriver;
  brake.brake_pedal = true;
  accel.accel_pedal = true;
  steer.steer_override = true;
  fault.fault = true;
  for (const Case& c : {Case{brake, Disengagement::kDriverBrake}, Case{accel, Disengagement::kDriverAccelerator},
                        Case{steer, Disengagement::kDriverSteering}, Case{fault, Disengagement::kDbwFault}}) {
    SafetyGate gate({});
    const auto d = gate.Evaluate(c.dbw, kGoodSpeed, kNow);
    EXPECT_EQ(d.action, SafetyGate::Action::kDisengage) << ToString(c.reason);
    EXPECT_EQ(d.reason, c.reason);
  }
}

TEST(SafetyGate, CountsTheBrakeOnItsRisingEdgeOnly) {
  SafetyGate gate({});
  DbwState brake = kQuietDriver;
  brake.brake_pedal = true;
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kNow).reason, Disengagement::kDriverBrake);
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kNow).action, SafetyGate::Action::kContinue);  // still held
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, kNow).action, SafetyGate::Action::kContinue);
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kNow).reason, Disengagement::kDriverBrake);  // pressed again
}

TEST(SafetyGate, RampsDownOnStaleInvalidOrCorruptRimodoInputOrAStaleDbwState) {
  SafetyGate gate({});
  SpeedInput stale = kGoodSpeed, invalid = kGoodSpeed, corrupt = kGoodSpeed;
  stale.t_ns = kNow - 150'000'000;
  invalid.valid = false;
  corrupt.e2e_ok = false;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, stale, kNow).reason, Disengagement::kInputStale);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, invalid, kNow).reason, Disengagement::kInputInvalid);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, corrupt, kNow).reason, Disengagement::kInputCorrupt);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, corrupt, kNow).action, SafetyGate::Action::kRampDown);
  DbwState old = kQuietDriver;
  old.t_ns = kNow - 200'000'000;
  EXPECT_EQ(gate.Evaluate(old, kGoodSpeed, kNow).reason, Disengagement::kDbwStale);
}

TEST(SafetyGate, NeverLetsACommandOutsideTheLimitsOrANotANumberThrough) {
  SafetyGate gate({});
  EXPECT_DOUBLE_EQ(gate.LimitAccel(5.0), 2.0);
  EXPECT_DOUBLE_EQ(gate.LimitAccel(-9.0), -3.5);
  EXPECT_DOUBLE_EQ(gate.LimitAccel(std::nan("")), 0.0);
  EXPECT_DOUBLE_EQ(gate.LimitSteer(1.0, 0.0, 0.02), 0.7 * 0.02);  // rate-limited
  EXPECT_DOUBLE_EQ(gate.LimitSteer(1.0, 0.59, 1.0), 0.6);          // angle-limited
  EXPECT_DOUBLE_EQ(gate.LimitSteer(std::nan(""), 0.2, 0.02), 0.2);  // NaN: keep the present angle
}

TEST(SafetyGateOptions, NameTheBadField) {
  SafetyGate::Options o;
  o.ramp_decel_mps2 = 5.0;
  EXPECT_NE(o.Check().message().find("control.ramp_decel_mps2"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::control

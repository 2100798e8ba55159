#include "control/safety_gate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace rimodo::control {
namespace {

constexpr TimeNs kNow = 10'000'000'000;
// rimodo's speed as RIMODO_SPEED gives it when all is well: both wheels and the speedometer.
SpeedInput Speed(TimeNs t_ns, double speed_mps, bool valid, bool e2e_ok = true) {
  return SpeedInput{t_ns, speed_mps, valid, e2e_ok, SpeedSource::kFused, 0.01};
}
const SpeedInput kGoodSpeed = Speed(kNow - 10'000'000, 2.0, true);
const DbwState kQuietDriver{kNow - 10'000'000};
const StatusInput kRunning{kNow - 50'000'000, RimodoState::kRunning, false, true};

TEST(SafetyGate, PassesFreshValidInput) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check(Speed(1'000'000'000, 2.0, true), 1'050'000'000), SafetyGate::Verdict::kOk);
  const auto d = gate.Evaluate(kQuietDriver, kGoodSpeed, kRunning, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kContinue);
  EXPECT_EQ(d.reason, Disengagement::kNone);
}

TEST(SafetyGate, RejectsInputOlderThan100Ms) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check(Speed(1'000'000'000, 2.0, true), 1'101'000'000), SafetyGate::Verdict::kStale);
}

TEST(SafetyGate, RejectsInvalidCorruptAndNotANumberInput) {
  SafetyGate gate({});
  EXPECT_EQ(gate.Check(Speed(0, 2.0, false), 0), SafetyGate::Verdict::kInvalid);
  EXPECT_EQ(gate.Check(Speed(0, std::numeric_limits<double>::quiet_NaN(), true), 0), SafetyGate::Verdict::kNotANumber);
  EXPECT_EQ(gate.Check(Speed(0, 2.0, true, false), 0), SafetyGate::Verdict::kCorrupt);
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
    const auto d = gate.Evaluate(c.dbw, kGoodSpeed, kRunning, kNow);
    EXPECT_EQ(d.action, SafetyGate::Action::kDisengage) << ToString(c.reason);
    EXPECT_EQ(d.reason, c.reason);
  }
}

TEST(SafetyGate, CountsTheBrakeOnItsRisingEdgeOnly) {
  SafetyGate gate({});
  DbwState brake = kQuietDriver;
  brake.brake_pedal = true;
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kRunning, kNow).reason, Disengagement::kDriverBrake);
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kRunning, kNow).action, SafetyGate::Action::kContinue);  // still held
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, kRunning, kNow).action, SafetyGate::Action::kContinue);
  EXPECT_EQ(gate.Evaluate(brake, kGoodSpeed, kRunning, kNow).reason, Disengagement::kDriverBrake);  // pressed again
}

TEST(SafetyGate, RampsDownOnStaleInvalidOrCorruptRimodoInputOrAStaleDbwState) {
  SafetyGate gate({});
  SpeedInput stale = kGoodSpeed, invalid = kGoodSpeed, corrupt = kGoodSpeed;
  stale.t_ns = kNow - 150'000'000;
  invalid.valid = false;
  corrupt.e2e_ok = false;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, stale, kRunning, kNow).reason, Disengagement::kInputStale);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, invalid, kRunning, kNow).reason, Disengagement::kInputInvalid);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, corrupt, kRunning, kNow).reason, Disengagement::kInputCorrupt);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, corrupt, kRunning, kNow).action, SafetyGate::Action::kRampDown);
  DbwState old = kQuietDriver;
  old.t_ns = kNow - 200'000'000;
  EXPECT_EQ(gate.Evaluate(old, kGoodSpeed, kRunning, kNow).reason, Disengagement::kDbwStale);
}

TEST(SafetyGate, HandsBackWhenRimodoSaysFaultOrItsSpeedHasNoSource) {
  SafetyGate gate({});
  StatusInput fault = kRunning;
  fault.state = RimodoState::kFault;
  const auto d = gate.Evaluate(kQuietDriver, kGoodSpeed, fault, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kDisengage);
  EXPECT_EQ(d.reason, Disengagement::kRimodoFault);
  // Even once that status has gone stale: the last word rimodo said was fault.
  fault.t_ns = kNow - 2'000'000'000;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, fault, kNow).reason, Disengagement::kRimodoFault);
  // A STATE the DBC does not define is no better than fault.
  StatusInput undefined = kRunning;
  undefined.state = static_cast<RimodoState>(6);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, undefined, kNow).reason, Disengagement::kRimodoFault);

  SpeedInput none = kGoodSpeed, bogus = kGoodSpeed;
  none.source = SpeedSource::kNone;
  bogus.source = static_cast<SpeedSource>(7);
  EXPECT_EQ(gate.Check(none, kNow), SafetyGate::Verdict::kNoSource);
  for (const SpeedInput& s : {none, bogus}) {
    const auto n = gate.Evaluate(kQuietDriver, s, kRunning, kNow);
    EXPECT_EQ(n.action, SafetyGate::Action::kDisengage);
    EXPECT_EQ(n.reason, Disengagement::kSourceNone);
  }
  // SOURCE none with VALID = 0 (as rimodo sends it): handed back too, not a ramp on a lost speed.
  none.valid = false;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, none, kRunning, kNow).action, SafetyGate::Action::kDisengage);
}

TEST(SafetyGate, RampsDownWhenTheSpeedsStdExceedsItsLimitOrTheStatusIsStaleOrAbsent) {
  SafetyGate gate({});
  SpeedInput vague = kGoodSpeed;
  vague.speed_std_mps = 0.31;
  EXPECT_EQ(gate.Check(vague, kNow), SafetyGate::Verdict::kUncertain);
  auto d = gate.Evaluate(kQuietDriver, vague, kRunning, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kRampDown);
  EXPECT_EQ(d.reason, Disengagement::kSpeedUncertain);
  vague.speed_std_mps = 0.29;  // within the limit
  EXPECT_EQ(gate.Evaluate(kQuietDriver, vague, kRunning, kNow).action, SafetyGate::Action::kContinue);
  vague.speed_std_mps = std::nan("");
  EXPECT_EQ(gate.Evaluate(kQuietDriver, vague, kRunning, kNow).reason, Disengagement::kNotANumber);

  StatusInput old = kRunning;
  old.t_ns = kNow - 600'000'000;  // six of its 100 ms cycles
  d = gate.Evaluate(kQuietDriver, kGoodSpeed, old, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kRampDown);
  EXPECT_EQ(d.reason, Disengagement::kStatusStale);
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, StatusInput{}, kNow).reason, Disengagement::kStatusStale);
}

TEST(SafetyGate, LimitsOnASingleSensorSourceCalibrationOrALostSpeedInput) {
  SafetyGate gate({});
  for (SpeedSource s : {SpeedSource::kSpeedometer, SpeedSource::kOneWheel}) {
    SpeedInput one = kGoodSpeed;
    one.source = s;
    EXPECT_EQ(gate.Check(one, kNow), SafetyGate::Verdict::kOk);  // its value may be used
    const auto d = gate.Evaluate(kQuietDriver, one, kRunning, kNow);
    EXPECT_EQ(d.action, SafetyGate::Action::kLimit) << static_cast<int>(s);
    EXPECT_EQ(d.reason, Disengagement::kSourceDegraded);
  }
  for (SpeedSource s : {SpeedSource::kWheelImu, SpeedSource::kOneWheelFused, SpeedSource::kFused}) {
    SpeedInput two = kGoodSpeed;
    two.source = s;  // two sensors that cross-check each other
    EXPECT_EQ(gate.Evaluate(kQuietDriver, two, kRunning, kNow).action, SafetyGate::Action::kContinue);
  }
  for (RimodoState st : {RimodoState::kInit, RimodoState::kCalibrating}) {
    StatusInput status = kRunning;
    status.state = st;
    const auto d = gate.Evaluate(kQuietDriver, kGoodSpeed, status, kNow);
    EXPECT_EQ(d.action, SafetyGate::Action::kLimit) << static_cast<int>(st);
    EXPECT_EQ(d.reason, Disengagement::kRimodoDegraded);
  }
  // Degraded: limited when a gyro or the speedometer is lost, not when only GNSS or the heading is.
  StatusInput degraded = kRunning;
  degraded.state = RimodoState::kDegraded;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, kGoodSpeed, degraded, kNow).action, SafetyGate::Action::kContinue);
  degraded.speed_input_lost = true;
  const auto d = gate.Evaluate(kQuietDriver, kGoodSpeed, degraded, kNow);
  EXPECT_EQ(d.action, SafetyGate::Action::kLimit);
  EXPECT_EQ(d.reason, Disengagement::kRimodoDegraded);
}

TEST(SafetyGate, JudgesNoSourceStdOrStatusOnTheSpeedometersComparisonInput) {
  SafetyGate gate({});
  SpeedInput speedo = kGoodSpeed;
  speedo.from_rimodo = false;
  speedo.source = SpeedSource::kNone;
  speedo.speed_std_mps = 5.0;
  EXPECT_EQ(gate.Evaluate(kQuietDriver, speedo, StatusInput{}, kNow).action, SafetyGate::Action::kContinue);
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

TEST(SafetyGateOptions, RefuseLimitsThatWouldSwitchTheIssue16RulesOff) {
  struct Case {
    void (*set)(SafetyGate::Options&);
    const char* key;
  };
  for (const Case& c : {Case{[](SafetyGate::Options& o) { o.max_speed_std_mps = 1e9; }, "control.max_speed_std_mps"},
                        Case{[](SafetyGate::Options& o) { o.max_status_age_s = 60.0; }, "control.max_status_age_s"},
                        Case{[](SafetyGate::Options& o) { o.degraded_max_speed_mps = 0.0; }, "control.degraded_max_speed_mps"}}) {
    SafetyGate::Options o;
    c.set(o);
    const Status s = o.Check();
    ASSERT_FALSE(s.ok()) << c.key;
    EXPECT_EQ(s.message().rfind(std::string(c.key) + ":", 0), 0u) << s.message();
  }
}

}  // namespace
}  // namespace rimodo::control

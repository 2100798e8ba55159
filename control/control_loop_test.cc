#include "control/control_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>

namespace rimodo::control {
namespace {

constexpr double kDt = 0.02;
constexpr TimeNs kStepNs = 20'000'000;

// The car (the controller's own model, 100 ms actuator delay) and what the CAN side would decode:
// a fresh fused speed, rimodo running, a quiet driver, a fresh set point. Hooks change the inputs
// per step.
struct Bench {
  LongitudinalModel car{{}};
  std::deque<Pedals> actuator = std::deque<Pedals>(5);
  double v = 0.0, a = 0.0;
  TimeNs now = 0;
  ControlInputs in;
  ControlOutputs last;
  Bench() {
    in.setpoint.present = true;
    in.setpoint.set_speed_mps = 2.0;
  }
  void Step(ControlLoop& loop, int steps = 1) {
    for (int k = 0; k < steps; ++k) {
      now += kStepNs;
      in.now_ns = now;
      in.dbw.t_ns = now - 5'000'000;
      if (fresh_speed) in.speed = SpeedInput{now - 5'000'000, v, true, true, source, speed_std_mps};
      if (fresh_status) in.status = StatusInput{now - 50'000'000, state, speed_input_lost, true};
      if (fresh_setpoint) in.setpoint.t_ns = now - 5'000'000;
      in.accel_mps2 = a;
      last = loop.Step(in, kDt);
      actuator.push_back(last.longitudinal.enable ? last.longitudinal.pedals : Pedals{});
      a = car.Acceleration(actuator.front(), v);
      actuator.pop_front();
      v = std::max(0.0, v + a * kDt);
    }
  }
  bool fresh_speed = true, fresh_status = true, fresh_setpoint = true;
  SpeedSource source = SpeedSource::kFused;
  double speed_std_mps = 0.01;
  RimodoState state = RimodoState::kRunning;
  bool speed_input_lost = false;
};

ControlLoop::Options Options() {
  ControlLoop::Options o;
  return o;
}

TEST(ControlLoop, EngagesOnTheSetPointsRisingEdgeAndHoldsItsSpeed) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.Step(loop, 10);
  EXPECT_FALSE(loop.engaged());  // no ENGAGE yet
  b.in.setpoint.engage = true;
  b.Step(loop, 25 * 50);
  EXPECT_TRUE(loop.engaged());
  EXPECT_EQ(loop.engagements(), 1u);
  EXPECT_NEAR(b.v, 2.0, 0.02);
  EXPECT_TRUE(b.last.longitudinal.enable);
}

TEST(ControlLoop, HandsBackAtOnceWhenTheDriverBrakes) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 10 * 50);
  b.in.dbw.brake_pedal = true;
  b.Step(loop);
  EXPECT_EQ(b.last.disengaged, Disengagement::kDriverBrake);
  EXPECT_FALSE(b.last.longitudinal.enable);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kDriverBrake), 1u);
  b.in.dbw.brake_pedal = false;
  b.Step(loop, 50);
  EXPECT_FALSE(loop.engaged());  // ENGAGE still held: only its next rising edge engages again
}

TEST(ControlLoop, RampsDownToAStopWhenRimodosSpeedGoesStaleThenDisengages) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 15 * 50);
  ASSERT_NEAR(b.v, 2.0, 0.05);
  b.fresh_speed = false;  // rimodo's speed stops: 100 ms later it is stale
  double min_accel = 0.0;
  int steps_to_stop = 0;
  for (int k = 0; k < 5 * 50 && b.v > 0.0; ++k, ++steps_to_stop) {
    b.Step(loop);
    min_accel = std::min(min_accel, b.a);
    EXPECT_TRUE(b.last.longitudinal.enable);
  }
  EXPECT_DOUBLE_EQ(b.v, 0.0);
  EXPECT_LT(steps_to_stop * kDt, 2.0 / 2.0 + 0.5);  // 2 m/s at 2 m/s^2, plus the stale time and delay
  EXPECT_GT(min_accel, -2.5);                       // bounded deceleration
  b.Step(loop, 100);                                 // held (0.5 s margin + 1 s), then handed back
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kInputStale), 1u);
}

TEST(ControlLoop, RefusesANotANumberSetSpeedAndRampsDown) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 10 * 50);
  b.in.setpoint.set_speed_mps = std::nan("");
  b.Step(loop);
  EXPECT_TRUE(b.last.ramping);
  EXPECT_GT(loop.rejected_setpoints(), 0u);
  b.Step(loop, 4 * 50);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kNotANumber), 1u);
  EXPECT_DOUBLE_EQ(b.v, 0.0);
}

TEST(ControlLoop, StopsCommandingOnCancelAndOnABadCrcRampsDown) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 5 * 50);
  b.in.setpoint.cancel = true;
  b.Step(loop);
  EXPECT_EQ(b.last.disengaged, Disengagement::kCancel);
  ControlLoop again(Options(), std::nullopt);
  Bench c;
  c.in.setpoint.engage = true;
  c.Step(again, 5 * 50);
  c.fresh_speed = false;
  c.in.speed.e2e_ok = false;
  c.Step(again);
  EXPECT_TRUE(c.last.ramping);
}

TEST(ControlLoop, HandsBackAtOnceWhenRimodoSaysFault) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 10 * 50);
  ASSERT_TRUE(loop.engaged());
  b.state = RimodoState::kFault;
  b.Step(loop);
  EXPECT_EQ(b.last.disengaged, Disengagement::kRimodoFault);
  EXPECT_FALSE(b.last.longitudinal.enable);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kRimodoFault), 1u);
}

TEST(ControlLoop, HandsBackAtOnceWhenRimodosSpeedHasNoSource) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 10 * 50);
  b.source = SpeedSource::kNone;
  b.Step(loop);
  EXPECT_EQ(b.last.disengaged, Disengagement::kSourceNone);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kSourceNone), 1u);
}

TEST(ControlLoop, RampsDownToAStopWhenTheSpeedsStdExceedsItsLimit) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 15 * 50);
  ASSERT_NEAR(b.v, 2.0, 0.05);
  b.speed_std_mps = 0.5;
  b.Step(loop);
  EXPECT_TRUE(b.last.ramping);
  EXPECT_EQ(b.last.ramp_reason, Disengagement::kSpeedUncertain);
  b.Step(loop, 4 * 50);
  EXPECT_DOUBLE_EQ(b.v, 0.0);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kSpeedUncertain), 1u);
}

TEST(ControlLoop, RampsDownWhenRimodosStatusStopsComing) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 10 * 50);
  b.fresh_status = false;  // the last one was 50 ms old: 0.5 s later it is stale
  b.Step(loop, 20);
  EXPECT_FALSE(b.last.ramping);
  b.Step(loop, 10);
  EXPECT_TRUE(b.last.ramping);
  EXPECT_EQ(b.last.ramp_reason, Disengagement::kStatusStale);
}

TEST(ControlLoop, RampsDownToAStopWhenTheSetPointGoesStaleAndDoesNotEngageOnAStaleOne) {
  ControlLoop loop(Options(), std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 15 * 50);
  ASSERT_NEAR(b.v, 2.0, 0.05);
  b.fresh_setpoint = false;  // CRUISE_SETPOINT stops: 0.5 s later it is stale
  b.Step(loop, 24);
  EXPECT_FALSE(b.last.ramping);
  b.Step(loop, 2);
  EXPECT_TRUE(b.last.ramping);
  EXPECT_EQ(b.last.ramp_reason, Disengagement::kSetpointStale);
  EXPECT_GT(loop.stale_setpoints(), 0u);
  b.Step(loop, 4 * 50);
  EXPECT_DOUBLE_EQ(b.v, 0.0);
  EXPECT_FALSE(loop.engaged());
  EXPECT_EQ(loop.disengagements(Disengagement::kSetpointStale), 1u);
  // A stale ENGAGE's rising edge engages nothing.
  ControlLoop again(Options(), std::nullopt);
  Bench c;
  c.fresh_setpoint = false;
  c.Step(again, 50);
  c.in.setpoint.engage = true;
  c.Step(again, 50);
  EXPECT_FALSE(again.engaged());
}

TEST(ControlLoop, CapsTheSetSpeedWhileRimodoIsDegradedAndCountsEachEntry) {
  ControlLoop::Options o = Options();
  o.gate.degraded_max_speed_mps = 1.0;
  ControlLoop loop(o, std::nullopt);
  Bench b;
  b.in.setpoint.engage = true;
  b.Step(loop, 15 * 50);
  ASSERT_NEAR(b.v, 2.0, 0.05);
  b.source = SpeedSource::kSpeedometer;  // the gyros lost: the speedometer alone
  b.Step(loop, 15 * 50);
  EXPECT_TRUE(loop.engaged());
  EXPECT_FALSE(b.last.ramping);
  EXPECT_EQ(b.last.limited, Disengagement::kSourceDegraded);
  EXPECT_NEAR(b.v, 1.0, 0.05);
  EXPECT_EQ(loop.limitations(Disengagement::kSourceDegraded), 1u);
  b.source = SpeedSource::kFused;  // back: the set speed again
  b.Step(loop, 15 * 50);
  EXPECT_EQ(b.last.limited, Disengagement::kNone);
  EXPECT_NEAR(b.v, 2.0, 0.05);
  b.state = RimodoState::kDegraded;  // GNSS lost: the pose's concern, not the speed's
  b.Step(loop);
  EXPECT_EQ(b.last.limited, Disengagement::kNone);
  b.speed_input_lost = true;  // and the speedometer
  b.Step(loop);
  EXPECT_EQ(b.last.limited, Disengagement::kRimodoDegraded);
  EXPECT_EQ(loop.limitations(Disengagement::kRimodoDegraded), 1u);
  EXPECT_EQ(loop.limitations(Disengagement::kSourceDegraded), 1u);
}

TEST(ControlLoopOptions, RefuseASetPointTimeoutThatWouldNeverFire) {
  ControlLoop::Options o = Options();
  o.max_setpoint_age_s = 60.0;
  const Status s = o.Check();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("control.max_setpoint_age_s:", 0), 0u) << s.message();
}

TEST(ControlLoop, FollowsAPathAndStopsAtItsEnd) {
  ControlLoop::Options o = Options();
  auto path = Path::FromPoints({{0.0, 0.0}, {30.0, 0.0}, {50.0, 10.0}});
  ASSERT_TRUE(path);
  ControlLoop loop(o, *path);
  Bench b;
  b.in.setpoint.engage = true;
  Eigen::Vector3d pose(0.0, 0.3, 0.0);
  double steer = 0.0, worst = 0.0;
  for (int k = 0; k < 60 * 50; ++k) {
    b.in.pose = PoseInput{b.now, pose, true};
    b.Step(loop);
    steer = b.last.steer.steer_rad;
    pose[0] += b.v * std::cos(pose[2]) * kDt;
    pose[1] += b.v * std::sin(pose[2]) * kDt;
    pose[2] += b.v * std::tan(steer) / 2.26 * kDt;
    if (k > 10 * 50) worst = std::max(worst, std::abs(b.last.cross_track_m));
  }
  EXPECT_LT(worst, 0.5);
  EXPECT_LT(b.v, 0.05);                                                   // stopped at the end
  EXPECT_LT((pose.head<2>() - Eigen::Vector2d(50.0, 10.0)).norm(), 3.0);
}

}  // namespace
}  // namespace rimodo::control

// The controllers' CAN side: what it reads, what it sends.
#include "service/node/control_node.h"

#include <gtest/gtest.h>

#include "can/message_codec.h"
#include "dbc/e2e.h"
#include "service/node/builtin_dbc.h"

namespace rimodo::service {
namespace {

constexpr can::TimeNs kMs = 1'000'000;

class ControlNodeOnFrames : public ::testing::Test {
 protected:
  dbc::Database rdb = *dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
  dbc::Database vdb = *dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
  can::MessageCodec rtx{rdb}, vtx{vdb}, vrx{vdb};
  std::unique_ptr<ControlNode> made = std::move(ControlNode::Create(ControlNodeOptions{}, rdb, vdb, std::nullopt)).value();
  ControlNode& node = *made;
  std::vector<can::TimedFrame> out;

  // What rimodo and the car send, as the members say (by default: all well).
  double source = 3.0, speed_std_mps = 0.01, state = 2.0;  // fused; running
  bool setpoint_on = true;
  can::Frame Speed(double speed, double valid = 1.0) {
    return *rtx.Encode("RIMODO_SPEED",
                       {{"SPEED_MPS", speed}, {"VALID", valid}, {"SOURCE", source}, {"SPEED_STD_MPS", speed_std_mps}});
  }
  void Feed(can::TimeNs t, double speed, bool engage) {
    node.OnFrame({t, "can0", Speed(speed)});
    node.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", state}})});
    node.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    if (setpoint_on) {
      node.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", engage ? 1.0 : 0.0}, {"SET_SPEED_MPS", 2.0}})});
    }
  }
  // One step at t (a ms after the frames), its outputs.
  const control::ControlOutputs& StepAt(can::TimeNs t) {
    out.clear();
    return node.Step(t + kMs, &out);
  }
  // The same frame's COUNTER given another frame's: a repeat (the CRC signed anew).
  can::Frame WithCounterOf(can::Frame f, const can::Frame& previous) {
    const auto layout = dbc::FindE2eLayout(*rdb.FindMessage(f.id, f.extended));
    dbc::E2eProtect(*layout, std::span<uint8_t>(f.data.data(), f.len), previous.data[1] & 0x0F);
    return f;
  }
  // Runs until t_end, a step every 20 ms, rimodo's speed at `speed`.
  void Run(can::TimeNs from, can::TimeNs to, double speed) {
    for (can::TimeNs t = from; t < to; t += 20 * kMs) {
      Feed(t, speed, true);
      out.clear();
      node.Step(t + kMs, &out);
    }
  }
};

TEST_F(ControlNodeOnFrames, SendsBothCommandsEveryStepWithValidE2e) {
  Run(0, 200 * kMs, 0.0);
  ASSERT_EQ(out.size(), 2u);
  for (const auto& f : out) {
    auto d = vrx.Decode(f.frame);
    ASSERT_TRUE(d);
    EXPECT_TRUE(d->e2e == can::E2eResult::kOk) << d->message->name;
  }
  auto lon = vrx.Decode(out[0].frame);
  EXPECT_EQ(lon->message->name, "DBW_LONG_CMD");
  EXPECT_EQ(lon->result.Get("ENABLE").value_or(0.0), 1.0);   // engaged on ENGAGE
  auto steer = vrx.Decode(out[1].frame);
  EXPECT_EQ(steer->result.Get("ENABLE").value_or(1.0), 0.0);  // no path: the wheel is not taken
}

TEST_F(ControlNodeOnFrames, SeesACorruptSpeedFrameEvenWhenAGoodOneFollowsBeforeTheStep) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  auto bad = *rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 1.0}});
  bad.data[0] ^= 0xFF;  // its CRC
  node.OnFrame({1000 * kMs, "can0", bad});
  Feed(1005 * kMs, 1.0, true);  // a good one right after
  out.clear();
  const control::ControlOutputs& o = node.Step(1010 * kMs, &out);
  EXPECT_TRUE(o.ramping);
  EXPECT_EQ(o.ramp_reason, control::Disengagement::kInputCorrupt);
  // The corrupt frame; the good one after it follows the last intact one by two: one frame lost,
  // tolerated and used.
  EXPECT_EQ(node.counters().bad_e2e, 1u);
  EXPECT_EQ(node.counters().frames_lost, 1u);
}

TEST_F(ControlNodeOnFrames, StaysEngagedWhenOneSpeedFrameIsLostAndUsesTheFrameAfterIt) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  (void)Speed(1.0);  // sent, never received
  Run(1000 * kMs, 1200 * kMs, 1.0);
  const control::ControlOutputs& kept = StepAt(1200 * kMs);
  EXPECT_TRUE(kept.engaged);
  EXPECT_FALSE(kept.ramping);
  EXPECT_EQ(node.counters().frames_lost, 1u);
  EXPECT_EQ(node.counters().counter_jumps, 0u);
  // The frame after the gap is used: one saying VALID = 0 ramps down.
  (void)Speed(1.0);
  node.OnFrame({1220 * kMs, "can0", Speed(1.0, 0.0)});
  const control::ControlOutputs& o = StepAt(1220 * kMs);
  EXPECT_TRUE(o.ramping);
  EXPECT_EQ(o.ramp_reason, control::Disengagement::kInputInvalid);
  EXPECT_EQ(node.counters().frames_lost, 2u);
}

TEST_F(ControlNodeOnFrames, DiscardsARepeatedSpeedFrameAndCountsIt) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  const can::Frame good = Speed(1.0);
  node.OnFrame({1000 * kMs, "can0", good});
  // The same COUNTER again, saying VALID = 0: were it used, the gate would ramp down.
  can::MessageCodec other(rdb);
  const can::Frame repeat = WithCounterOf(*other.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 0.0}, {"SOURCE", 3.0}}), good);
  node.OnFrame({1005 * kMs, "can0", repeat});
  node.OnFrame({1010 * kMs, "can0", good});  // and the good one twice, as a bus that sends every frame twice
  const control::ControlOutputs& o = StepAt(1010 * kMs);
  EXPECT_TRUE(o.engaged);
  EXPECT_FALSE(o.ramping);
  EXPECT_EQ(node.counters().repeated, 2u);
  EXPECT_EQ(node.counters().bad_e2e, 0u);
  Run(1020 * kMs, 1500 * kMs, 1.0);  // the sequence goes on from the repeated COUNTER: all used
  EXPECT_FALSE(StepAt(1500 * kMs).ramping);
  EXPECT_EQ(node.counters().repeated, 2u);
}

TEST_F(ControlNodeOnFrames, DiscardsSpeedFramesBeyondMaxDeltaCounterUntilSyncFramesCameInSequence) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  (void)Speed(1.0);  // two frames lost: beyond health.max_delta_counter 2
  (void)Speed(1.0);
  node.OnFrame({1000 * kMs, "can0", Speed(1.0, 0.0)});  // VALID = 0, but discarded
  EXPECT_FALSE(StepAt(1000 * kMs).ramping);
  EXPECT_EQ(node.counters().counter_jumps, 1u);
  EXPECT_EQ(node.counters().frames_lost, 0u);
  // A wrong sequence: health.sync_frames (2) frames in sequence end it; the first of them is
  // still discarded (it says VALID = 0 too) ...
  node.OnFrame({1020 * kMs, "can0", Speed(1.0, 0.0)});
  EXPECT_FALSE(StepAt(1020 * kMs).ramping);
  EXPECT_EQ(node.counters().counter_jumps, 2u);
  // ... the second is used.
  node.OnFrame({1040 * kMs, "can0", Speed(1.0, 0.0)});
  EXPECT_EQ(StepAt(1040 * kMs).ramp_reason, control::Disengagement::kInputInvalid);
  EXPECT_EQ(node.counters().counter_jumps, 2u);
  // The input monitor saw the same verdicts: the speed's counts are rimodo run's.
  const can::InputCounts& counts = node.inputs().counts(static_cast<size_t>(ControlInput::kSpeed));
  EXPECT_EQ(counts.wrong_sequence, 2u);
}

TEST_F(ControlNodeOnFrames, TakesTheCounterRulesFromTheHealthOptions) {
  // health.max_delta_counter 4: three lost frames tolerated; health.sync_frames 1.
  ControlNodeOptions o;
  o.health.max_delta_counter = 4;
  o.health.sync_frames = 1;
  auto lenient = std::move(ControlNode::Create(o, rdb, vdb, std::nullopt)).value();
  can::MessageCodec tx(rdb);
  auto speed = [&](double valid) {
    return *tx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", valid}, {"SOURCE", 3.0}, {"SPEED_STD_MPS", 0.01}});
  };
  lenient->OnFrame({0, "can0", speed(1.0)});
  for (int i = 0; i < 3; ++i) (void)speed(1.0);  // three lost
  lenient->OnFrame({20 * kMs, "can0", speed(1.0)});
  EXPECT_EQ(lenient->counters().frames_lost, 3u);
  EXPECT_EQ(lenient->counters().counter_jumps, 0u);
  for (int i = 0; i < 4; ++i) (void)speed(1.0);  // four lost: a wrong sequence
  lenient->OnFrame({40 * kMs, "can0", speed(1.0)});
  EXPECT_EQ(lenient->counters().counter_jumps, 1u);
  lenient->OnFrame({60 * kMs, "can0", speed(1.0)});  // one in sequence ends it
  EXPECT_EQ(lenient->counters().counter_jumps, 1u);
  EXPECT_EQ(lenient->counters().frames_used, 3u);
}

TEST_F(ControlNodeOnFrames, HandsBackWhenRimodoStatusSaysFault) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  state = 4.0;  // fault
  Feed(1000 * kMs, 1.0, true);
  const control::ControlOutputs& o = StepAt(1000 * kMs);
  EXPECT_EQ(o.disengaged, control::Disengagement::kRimodoFault);
  EXPECT_FALSE(node.loop().engaged());
  EXPECT_EQ(node.loop().disengagements(control::Disengagement::kRimodoFault), 1u);
}

TEST_F(ControlNodeOnFrames, HandsBackWhenRimodosSpeedHasNoSource) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  source = 0.0;
  Feed(1000 * kMs, 1.0, true);
  EXPECT_EQ(StepAt(1000 * kMs).disengaged, control::Disengagement::kSourceNone);
  EXPECT_FALSE(node.loop().engaged());
}

TEST_F(ControlNodeOnFrames, RampsDownWhenRimodosSpeedStdExceedsTheLimit) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  speed_std_mps = 0.5;
  Feed(1000 * kMs, 1.0, true);
  const control::ControlOutputs& o = StepAt(1000 * kMs);
  EXPECT_TRUE(o.ramping);
  EXPECT_EQ(o.ramp_reason, control::Disengagement::kSpeedUncertain);
}

TEST_F(ControlNodeOnFrames, LimitsWhileRimodoIsDegradedAndTakesTheStateFromPageZeroOnly) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  state = 3.0;  // degraded: by GNSS alone no limit, by a lost gyro one
  Feed(1000 * kMs, 1.0, true);
  EXPECT_EQ(StepAt(1000 * kMs).limited, control::Disengagement::kNone);
  node.OnFrame({1010 * kMs, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", state}, {"HEALTH_GYRO_L", 2.0},
                                                                   {"HEALTH_GYRO_R", 1.0}, {"HEALTH_SPEEDOMETER", 1.0}})});
  EXPECT_EQ(StepAt(1010 * kMs).limited, control::Disengagement::kRimodoDegraded);
  // Pages 1-4 carry no STATE: they neither refresh nor change it; without page 0 it goes stale.
  can::TimeNs t = 1020 * kMs;
  for (; t < 1600 * kMs; t += 20 * kMs) {
    node.OnFrame({t, "can0", Speed(1.0)});
    node.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 3.0}})});
    node.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    node.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", 1.0}, {"SET_SPEED_MPS", 2.0}})});
    if (StepAt(t).ramping) break;
  }
  EXPECT_EQ(StepAt(t).ramp_reason, control::Disengagement::kStatusStale);
  EXPECT_GT(t, 1500 * kMs);  // 0.5 s after the last page 0
}

TEST_F(ControlNodeOnFrames, RampsDownWhenTheSetPointStopsComing) {
  Run(0, 1000 * kMs, 1.0);
  ASSERT_TRUE(node.loop().engaged());
  setpoint_on = false;
  Run(1000 * kMs, 1400 * kMs, 1.0);
  EXPECT_FALSE(StepAt(1400 * kMs).ramping);  // 0.42 s old
  Run(1400 * kMs, 1600 * kMs, 1.0);
  const control::ControlOutputs& o = StepAt(1600 * kMs);
  EXPECT_TRUE(o.ramping);
  EXPECT_EQ(o.ramp_reason, control::Disengagement::kSetpointStale);
}

TEST_F(ControlNodeOnFrames, CannotBeMadeOnADbcThatDropsTheE2eOfAProtectedMessage) {
  std::string text(BuiltinRimodoDbc());
  const std::string attr = "BA_ \"E2EDataID\" BO_ 768 768;";
  const size_t at = text.find(attr);
  ASSERT_NE(at, std::string::npos);
  text.erase(at, attr.size());
  auto stripped = dbc::Database::LoadString(text, "rimodo.dbc");
  ASSERT_TRUE(stripped) << stripped.error();
  auto made = ControlNode::Create(ControlNodeOptions{}, *stripped, vdb, std::nullopt);
  ASSERT_FALSE(made);
  EXPECT_NE(made.error().find("RIMODO_SPEED"), std::string::npos) << made.error();
}

TEST_F(ControlNodeOnFrames, IgnoresACorruptSetPointAndCountsIt) {
  auto sp = *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", 1.0}, {"SET_SPEED_MPS", 2.0}});
  sp.data[0] ^= 0x01;
  node.OnFrame({0, "can0", sp});
  node.OnFrame({0, "can0", *rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 0.0}, {"VALID", 1.0}})});
  node.OnFrame({0, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 0.0}})});
  out.clear();
  node.Step(kMs, &out);
  EXPECT_FALSE(node.loop().engaged());  // a corrupt ENGAGE does not engage
  EXPECT_EQ(node.counters().bad_e2e, 1u);
}

TEST_F(ControlNodeOnFrames, FollowsAWgs84PathOnceRimodoOriginNamesTheFrameOnTheMapPose) {
  ControlNodeOptions o;
  o.loop.steering = true;
  o.pose_frame = ControlNodeOptions::PoseFrame::kMap;
  auto geo_made = ControlNode::Create(o, rdb, vdb, std::nullopt);
  ASSERT_TRUE(geo_made) << geo_made.error();
  ControlNode& geo = **geo_made;
  // A path due north-east of the origin, 100 m long.
  geo.SetGeodeticPath({{48.0, 11.0}, {48.0006, 11.0009}});
  EXPECT_FALSE(geo.has_path());
  geo.OnFrame({0, "can0", *rtx.Encode("RIMODO_ORIGIN", {{"VALID", 0.0}})});
  EXPECT_FALSE(geo.has_path());  // not valid yet
  geo.OnFrame({0, "can0", *rtx.Encode("RIMODO_ORIGIN", {{"VALID", 1.0}, {"ZONE", 32.0}, {"NORTHP", 1.0},
                                                        {"LAT_DEG", 48.0}, {"LON_DEG", 11.0}})});
  EXPECT_TRUE(geo.has_path());
  // Engaged at the origin facing east: the path goes north-east, so it steers left.
  std::vector<can::TimedFrame> cmds;
  control::ControlOutputs last;
  for (can::TimeNs t = 0; t < 500 * kMs; t += 20 * kMs) {
    geo.OnFrame({t, "can0", *rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 2.0}, {"VALID", 1.0}, {"SOURCE", 3.0}})});
    geo.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})});
    geo.OnFrame({t, "can0", *rtx.Encode("RIMODO_POSE", {{"X_M", 0.0}, {"Y_M", 0.0}, {"YAW_RAD", 0.0}, {"VALID", 1.0}})});
    geo.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    geo.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", 1.0}, {"SET_SPEED_MPS", 2.0}})});
    cmds.clear();
    last = geo.Step(t + kMs, &cmds);
  }
  EXPECT_TRUE(last.steer.enable);
  EXPECT_GT(last.steer.steer_rad, 0.1);
}

// rimodo's odom pose and T_map_odom as frames, for the tests below.
struct OdomFrames {
  can::MessageCodec& tx;
  void Send(ControlNode& n, can::TimeNs t, const Eigen::Vector3d& odom, bool valid = true) {
    const double v = valid ? 1.0 : 0.0;
    n.OnFrame({t, "can0", *tx.Encode("RIMODO_ODOM", {{"X_M", odom.x()}, {"Y_M", odom.y()}, {"VALID", v}})});
    n.OnFrame({t, "can0", *tx.Encode("RIMODO_ODOM_YAW", {{"YAW_RAD", odom.z()}, {"VALID", v}})});
  }
  void MapOdom(ControlNode& n, can::TimeNs t, const Eigen::Vector3d& T) {
    n.OnFrame({t, "can0", *tx.Encode("RIMODO_MAP_ODOM", {{"X_M", T.x()}, {"Y_M", T.y()}, {"YAW_RAD", T.z()}, {"VALID", 1.0}})});
  }
};

TEST_F(ControlNodeOnFrames, PlacesAStartRelativePathAtTheOdomPoseWhereControlEngages) {
  ControlNodeOptions o;
  o.loop.steering = true;
  // 100 m ahead and 100 m to the left of wherever control engages.
  auto made_start = ControlNode::Create(o, rdb, vdb, *control::Path::FromPoints({{0.0, 0.0}, {100.0, 100.0}}),
                                        PathFrame::kStart);
  ASSERT_TRUE(made_start) << made_start.error();
  ControlNode& n = **made_start;
  OdomFrames odom{rtx};
  const Eigen::Vector3d engaged_at(5.0, 3.0, 0.5);
  control::ControlOutputs last;
  std::vector<can::TimedFrame> cmds;
  for (can::TimeNs t = 0; t < 500 * kMs; t += 20 * kMs) {
    n.OnFrame({t, "can0", Speed(2.0)});
    n.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", t >= 200 * kMs ? 1.0 : 0.0}, {"SET_SPEED_MPS", 2.0}})});
    // Before engaging the car still moves (the path follows it); from engaging on it stands.
    odom.Send(n, t, t < 200 * kMs ? Eigen::Vector3d(0.01 * t / kMs, 0.0, 0.0) : engaged_at);
    cmds.clear();
    last = n.Step(t + kMs, &cmds);
    if (t == 180 * kMs) {
      EXPECT_FALSE(last.engaged);
    }
  }
  ASSERT_TRUE(last.engaged);
  // The anchor was taken at the engagement step, at the pose the car had there (not where it was
  // when the path was given): the car is at the path's start, on its heading.
  ASSERT_TRUE(n.anchor().anchored());
  EXPECT_LT((n.anchor().anchor() - control::InversePose(engaged_at)).norm(), 1e-3);
  EXPECT_LT(control::ComposePose(n.anchor().anchor(), engaged_at).norm(), 1e-3);
  EXPECT_EQ(n.anchor().reanchors(), 0u) << "a start path is never re-anchored";
  // The path heads 45 deg left of the heading at engagement: steer left.
  EXPECT_GT(last.steer.steer_rad, 0.0);
  // An odom pose that is not VALID is not steered on: the wheel is held, not moved.
  const double held = last.steer.steer_rad;
  for (can::TimeNs t = 500 * kMs; t < 700 * kMs; t += 20 * kMs) {
    n.OnFrame({t, "can0", Speed(2.0)});
    n.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", 1.0}, {"SET_SPEED_MPS", 2.0}})});
    odom.Send(n, t, {50.0, -40.0, -1.0}, /*valid=*/false);
    cmds.clear();
    last = n.Step(t + kMs, &cmds);
  }
  EXPECT_TRUE(last.engaged);
  EXPECT_DOUBLE_EQ(last.steer.steer_rad, held);
}

TEST_F(ControlNodeOnFrames, PlacesAMapPathInOdomByMapOdomAndReanchorsItSmoothly) {
  ControlNodeOptions o;
  o.loop.steering = true;
  // Due east along the map's x axis.
  auto made_map = ControlNode::Create(o, rdb, vdb, *control::Path::FromPoints({{0.0, 0.0}, {400.0, 0.0}}), PathFrame::kMap);
  ASSERT_TRUE(made_map) << made_map.error();
  ControlNode& n = **made_map;
  OdomFrames odom{rtx};
  control::ControlOutputs last;
  std::vector<can::TimedFrame> cmds;
  double max_anchor_step_m = 0.0, prev_y = 0.0, y_at_6s = NAN;
  for (can::TimeNs t = 0; t < 40000 * kMs; t += 20 * kMs) {
    n.OnFrame({t, "can0", Speed(2.0)});
    n.OnFrame({t, "can0", *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    n.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", t >= 2500 * kMs ? 1.0 : 0.0}, {"SET_SPEED_MPS", 2.0}})});
    // The car drives along odom x; the map first puts odom's origin at the map's, then (from 3 s)
    // 2 m north of it: the car is 2 m left of the path from then on. (RIMODO_MAP_ODOM at 1 Hz is
    // used from its second frame in sequence, [health] sync_frames.)
    odom.Send(n, t, {2.0 * static_cast<double>(t) * 1e-9, 0.0, 0.0});
    if (t % (1000 * kMs) == 0) odom.MapOdom(n, t, t < 3000 * kMs ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.0, 2.0, 0.0));
    cmds.clear();
    last = n.Step(t + kMs, &cmds);
    if (t < 2500 * kMs) continue;
    ASSERT_TRUE(last.engaged) << t;
    ASSERT_TRUE(n.anchor().anchored()) << t;
    const double y = n.anchor().anchor().y();
    max_anchor_step_m = std::max(max_anchor_step_m, std::abs(y - prev_y));
    prev_y = y;
    if (t == 6000 * kMs) y_at_6s = y;
  }
  EXPECT_LE(max_anchor_step_m, o.anchor.max_shift_mps * 0.02 + 1e-9) << "the path never steps";
  EXPECT_GT(y_at_6s, 0.05);
  EXPECT_LT(y_at_6s, 0.26) << "rate-limited: 0.1 m/s from 3.5 s";
  EXPECT_NEAR(n.anchor().anchor().y(), 2.0, 0.01) << "it gets there";
  EXPECT_GE(n.anchor().reanchors(), 2u);
  EXPECT_LE(n.anchor().reanchors(), 38u) << "at most once a second";
  EXPECT_LT(last.steer.steer_rad, 0.0) << "2 m left of the path: steer right";
}

TEST_F(ControlNodeOnFrames, CannotBeMadeWithoutTheDbwMessagesOrWithInvalidOptions) {
  auto speed_only = dbc::Database::LoadString(
      "VERSION \"\"\nBU_: CAR\nBO_ 512 VEHICLE_SPEED: 8 CAR\n SG_ SPEED_KPH : 16|8@1+ (1,0) [0|255] \"km/h\" CAR\n",
      "speed_only.dbc");
  ASSERT_TRUE(speed_only) << speed_only.error();
  auto no_dbw = ControlNode::Create(ControlNodeOptions{}, rdb, *speed_only, std::nullopt);
  ASSERT_FALSE(no_dbw);
  EXPECT_NE(no_dbw.error().find("has no message DBW_STATE"), std::string::npos) << no_dbw.error();
  ControlNodeOptions o;
  o.rate_hz = 0.0;
  auto bad = ControlNode::Create(o, rdb, vdb, std::nullopt);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("control.rate_hz"), std::string::npos) << bad.error();
}

TEST_F(ControlNodeOnFrames, JudgesItsInputsByTheEstimatorsRulesAndCountsThem) {
  Run(0, 200 * kMs, 0.0);
  auto bad = *rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 1.0}});
  bad.data[0] ^= 0xFF;  // its CRC
  node.OnFrame({200 * kMs, "can0", bad});
  const auto& speed = node.inputs().counts(static_cast<size_t>(ControlInput::kSpeed));
  EXPECT_EQ(speed.syncing, 1u);  // the first frame: a new COUNTER sequence is used from its second
  EXPECT_EQ(speed.good, 9u);
  EXPECT_EQ(speed.bad_crc, 1u);
  EXPECT_EQ(node.inputs().Health(static_cast<size_t>(ControlInput::kSpeed), 200 * kMs), can::InputHealth::kOk);
  EXPECT_EQ(node.inputs().Health(static_cast<size_t>(ControlInput::kPose), 200 * kMs), can::InputHealth::kAbsent);
  EXPECT_EQ(node.counters().bad_e2e, 1u);
}

}  // namespace
}  // namespace rimodo::service

namespace rimodo::service {
namespace {

// Issue 18's spoofer: rimodo is gone, and someone sends RIMODO_SPEED (and RIMODO_STATUS) at
// 1 m/s with their CRC and COUNTER right. Without SecOC the controller stays engaged on it; with
// security.require it takes only frames RIMODO_AUTH proved, so it hands back.
class ControlNodeWithSecOc : public ::testing::Test {
 protected:
  dbc::Database rdb = *dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
  dbc::Database vdb = *dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
  can::MessageCodec rtx{rdb}, vtx{vdb};
  dbc::SecOcDirectory directory = *dbc::SecOcDirectory::Build(rdb);
  can::SecOcFrameSigner rimodo{directory, std::move(*dbc::Cmac::Create(dbc::kDemoSecOcKey))};

  std::unique_ptr<ControlNode> Make(bool require) {
    ControlNodeOptions o;
    o.secoc_key = dbc::kDemoSecOcKey;
    o.secoc_require = require;
    auto made = ControlNode::Create(o, rdb, vdb, std::nullopt);
    EXPECT_TRUE(made) << made.error();
    return std::move(*made);
  }
  // rimodo's frames (signed: each followed by its RIMODO_AUTH) or the spoofer's (not), and the car's.
  void Feed(ControlNode& node, can::TimeNs t, bool signed_by_rimodo) {
    for (const can::Frame& f :
         {*rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 1.0}, {"SOURCE", 3.0}, {"SPEED_STD_MPS", 0.01}}),
          *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})}) {
      node.OnFrame({t, "can0", f});
      if (signed_by_rimodo) node.OnFrame({t, "can0", **rimodo.AuthFor(f)});
    }
    node.OnFrame({t, "can0", *vtx.Encode("DBW_STATE", {{"ENGAGED", 1.0}})});
    node.OnFrame({t, "can0", *vtx.Encode("CRUISE_SETPOINT", {{"ENGAGE", 1.0}, {"SET_SPEED_MPS", 2.0}})});
  }
  // Engaged at the end of [from, to), a step every 20 ms; `ramp_at`: when it began to ramp down.
  bool EngagedAfter(ControlNode& node, can::TimeNs from, can::TimeNs to, bool signed_by_rimodo,
                    std::optional<can::TimeNs>* ramp_at = nullptr) {
    std::vector<can::TimedFrame> out;
    bool engaged = false;
    for (can::TimeNs t = from; t < to; t += 20 * kMs) {
      Feed(node, t, signed_by_rimodo);
      out.clear();
      const control::ControlOutputs& o = node.Step(t + kMs, &out);
      engaged = o.engaged;
      if (ramp_at != nullptr && o.ramping && !*ramp_at) *ramp_at = t;
    }
    return engaged;
  }
};

TEST_F(ControlNodeWithSecOc, EngagesOnRimodosSignedFramesAndHandsBackWhenASpooferTakesOver) {
  auto node = Make(true);
  ASSERT_TRUE(EngagedAfter(*node, 0, 1000 * kMs, true));
  EXPECT_EQ(node->counters().unauthenticated, 0u);
  // The spoofer's frames are never proved: the speed goes stale at once (max_input_age_s), the
  // controller ramps down to a stop, holds, and hands back (ramp_hold_s).
  std::optional<can::TimeNs> ramp_at;
  EXPECT_FALSE(EngagedAfter(*node, 1000 * kMs, 4000 * kMs, false, &ramp_at)) << "the spoofer's frames were believed";
  ASSERT_TRUE(ramp_at.has_value());
  EXPECT_LE(*ramp_at, 1200 * kMs);
  EXPECT_GE(node->counters().unauthenticated, 100u);  // held, never proved, pushed out
  EXPECT_EQ(node->inputs().Health(static_cast<size_t>(ControlInput::kSpeed), 4000 * kMs), can::InputHealth::kStale);
}

TEST_F(ControlNodeWithSecOc, WithoutRequireTheSpooferKeepsItEngagedWhichIsWhySecOcIsThere) {
  auto node = Make(false);
  ASSERT_TRUE(EngagedAfter(*node, 0, 1000 * kMs, true));
  std::optional<can::TimeNs> ramp_at;
  EXPECT_TRUE(EngagedAfter(*node, 1000 * kMs, 4000 * kMs, false, &ramp_at));
  EXPECT_FALSE(ramp_at.has_value());
}

TEST_F(ControlNodeWithSecOc, RefusesRimodosFramesPlayedAgainFromARecording) {
  auto node = Make(true);
  std::vector<can::TimedFrame> recorded;
  std::vector<can::TimedFrame> out;
  for (can::TimeNs t = 0; t < 1000 * kMs; t += 20 * kMs) {
    for (const can::Frame& f :
         {*rtx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 1.0}, {"SOURCE", 3.0}, {"SPEED_STD_MPS", 0.01}}),
          *rtx.Encode("RIMODO_STATUS", {{"PAGE", 0.0}, {"STATE", 2.0}})}) {
      recorded.push_back({t, "can0", f});
      recorded.push_back({t, "can0", **rimodo.AuthFor(f)});
    }
  }
  for (const auto& f : recorded) node->OnFrame(f);
  const uint64_t used = node->counters().frames_used;
  for (auto f : recorded) {
    f.t_ns += 1000 * kMs;  // played again a second later
    node->OnFrame(f);
  }
  EXPECT_EQ(node->counters().frames_used, used);
  EXPECT_EQ(node->counters().replayed_auth, recorded.size() / 2);
}

}  // namespace
}  // namespace rimodo::service

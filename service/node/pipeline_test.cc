#include "service/node/pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

#include <unistd.h>

#include <filesystem>

#include "can/candump_log.h"
#include "service/node/builtin_dbc.h"
#include "sim/recording.h"

namespace rimodo::service {
namespace {

class PipelineOnASimulatedDrive : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto r = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
    auto v = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
    ASSERT_TRUE(r && v);
    rimodo_ = new dbc::Database(std::move(r).value());
    vehicle_ = new dbc::Database(std::move(v).value());
    dir_ = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                     ("rimodo_pipeline_test_" + std::to_string(getpid())));
    auto scenario = sim::FindScenario("husky-short");
    ASSERT_TRUE(scenario);
    sim::RecordingOptions options;
    options.seed = 3;
    auto summary = sim::WriteRecording(*scenario, options, *rimodo_, *vehicle_, *dir_);
    ASSERT_TRUE(summary) << summary.error();
    duration_s_ = summary->duration_s;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete rimodo_;
    delete vehicle_;
    delete dir_;
  }

  // Runs the pipeline over the recorded log as `rimodo replay` does; `restamp` may change a frame
  // (by its index in the log) before it is fed.
  std::vector<can::TimedFrame> Replay(Pipeline& p, const std::function<void(size_t, can::TimedFrame*)>& restamp = {}) {
    auto reader = can::CandumpReader::Open(*dir_ / "input.log");
    EXPECT_TRUE(reader);
    std::vector<can::TimedFrame> out;
    can::TimeNs last = 0;
    size_t k = 0;
    while (auto f = reader->Next()) {
      if (restamp) restamp(k++, &*f);
      p.Process(*f, &out);
      last = std::max(last, f->t_ns);
    }
    EXPECT_FALSE(reader->failed()) << reader->status().message();
    p.AdvanceTo(p.newest_ns().value_or(last), &out);
    return out;
  }

  static dbc::Database* rimodo_;
  static dbc::Database* vehicle_;
  static std::filesystem::path* dir_;
  static double duration_s_;
};
dbc::Database* PipelineOnASimulatedDrive::rimodo_ = nullptr;
dbc::Database* PipelineOnASimulatedDrive::vehicle_ = nullptr;
std::filesystem::path* PipelineOnASimulatedDrive::dir_ = nullptr;
double PipelineOnASimulatedDrive::duration_s_ = 0.0;

TEST_F(PipelineOnASimulatedDrive, PublishesAnOdomPoseThatNeverStepsAndThatTheMapOdomMessageMovesOntoThePose) {
  auto p_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  const auto out = Replay(p);
  const messages::Catalog& catalog = p.catalog();
  can::MessageCodec codec(*rimodo_);
  std::optional<messages::RimodoOdom> odom, last_odom;
  std::optional<messages::RimodoOdomYaw> yaw;
  std::optional<messages::RimodoPose> pose;
  std::optional<can::TimeNs> last_t;
  double max_step_m = 0.0, max_speed_mps = 0.0, max_map_error_m = 0.0;
  int valid = 0, compared = 0;
  for (const auto& f : out) {
    auto d = codec.Decode(f.frame);
    ASSERT_TRUE(d) << d.error();
    const auto id = catalog.Identify(messages::Bus::kRimodo, f.frame.id, f.frame.extended);
    if (!id) continue;
    if (*id == messages::MessageId::kRimodoSpeed) {
      if (auto s = catalog.Decode<messages::RimodoSpeed>(*d); s && s->valid) max_speed_mps = std::max(max_speed_mps, std::abs(s->speed_mps));
    } else if (*id == messages::MessageId::kRimodoPose) {
      if (auto m = catalog.Decode<messages::RimodoPose>(*d)) pose = *m;
    } else if (*id == messages::MessageId::kRimodoOdom) {
      auto m = catalog.Decode<messages::RimodoOdom>(*d);
      ASSERT_TRUE(m);
      odom = *m;
      if (m->valid) {
        ++valid;
        if (last_odom && last_odom->valid && last_t) {
          // A 20 ms frame moves at most the speed's distance (plus the 2 mm field).
          const double step = std::hypot(m->x_m - last_odom->x_m, m->y_m - last_odom->y_m);
          max_step_m = std::max(max_step_m, step - 1.5 * max_speed_mps * static_cast<double>(f.t_ns - *last_t) * 1e-9);
        }
        last_t = f.t_ns;
      }
      last_odom = *m;
    } else if (*id == messages::MessageId::kRimodoOdomYaw) {
      if (auto m = catalog.Decode<messages::RimodoOdomYaw>(*d)) yaw = *m;
    } else if (*id == messages::MessageId::kRimodoMapOdom) {
      auto m = catalog.Decode<messages::RimodoMapOdom>(*d);
      ASSERT_TRUE(m);
      if (!m->valid || !odom || !odom->valid || !yaw || !pose || !pose->valid) continue;
      // T_map_odom (+) odom = the map pose (both of this instant's frames).
      const double c = std::cos(m->yaw_rad), s = std::sin(m->yaw_rad);
      const double x = m->x_m + c * odom->x_m - s * odom->y_m, y = m->y_m + s * odom->x_m + c * odom->y_m;
      max_map_error_m = std::max(max_map_error_m, std::hypot(x - pose->x_m, y - pose->y_m));
      ++compared;
    }
  }
  EXPECT_GT(valid, static_cast<int>(40.0 * duration_s_));
  EXPECT_LE(max_step_m, 0.004);
  ASSERT_GT(compared, 3);
  EXPECT_LT(max_map_error_m, 0.05);  // the fields' resolution, the yaw's 1e-4 rad over the odom's reach
}

TEST_F(PipelineOnASimulatedDrive, PublishesTheMapPosesWholeCovarianceWithItsCorrelations) {
  auto p_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  const auto out = Replay(p);
  const messages::Catalog& catalog = p.catalog();
  can::MessageCodec codec(*rimodo_);
  std::optional<messages::RimodoPoseStd> std_;
  std::optional<messages::RimodoPoseCov> cov;
  can::TimeNs last_t = 0;
  double max_rho = 0.0;
  int n = 0;
  for (const auto& f : out) {
    auto d = codec.Decode(f.frame);
    ASSERT_TRUE(d) << d.error();
    const auto id = catalog.Identify(messages::Bus::kRimodo, f.frame.id, f.frame.extended);
    if (id == messages::MessageId::kRimodoPoseStd) {
      std_ = catalog.Decode<messages::RimodoPoseStd>(*d).value();
    } else if (id == messages::MessageId::kRimodoPoseCov) {
      cov = catalog.Decode<messages::RimodoPoseCov>(*d).value();
      last_t = f.t_ns;
      for (double r : {cov->rho_xy, cov->rho_x_yaw, cov->rho_y_yaw}) {
        EXPECT_GE(r, -1.0);
        EXPECT_LE(r, 1.0);
        max_rho = std::max(max_rho, std::abs(r));
      }
      ++n;
    }
  }
  ASSERT_TRUE(std_ && cov);
  EXPECT_GT(n, static_cast<int>(45.0 * duration_s_));
  EXPECT_GT(max_rho, 0.1) << "a pose's x, y and yaw are correlated: the frames say by how much";
  // The last frames give back the estimator's covariance, to the fields' resolution.
  const estimator::PoseEstimate e = p.estimator().Pose(last_t);
  ASSERT_TRUE(e.valid);
  const double sx = std_->x_std_m, sy = std_->y_std_m, syaw = std_->yaw_std_rad;
  EXPECT_NEAR(cov->rho_xy * sx * sy, e.covariance(0, 1), 0.005 * sx * sy + 1e-4);
  EXPECT_NEAR(cov->rho_x_yaw * sx * syaw, e.covariance(0, 2), 0.005 * sx * syaw + 1e-5);
  EXPECT_NEAR(cov->rho_y_yaw * sy * syaw, e.covariance(1, 2), 0.005 * sy * syaw + 1e-5);
}

TEST_F(PipelineOnASimulatedDrive, PublishesEachOutputAtItsRateWithValidE2e) {
  auto p_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  const auto out = Replay(p);
  std::map<std::string, int> count;
  can::MessageCodec check(*rimodo_);
  for (const auto& f : out) {
    auto d = check.Decode(f.frame);
    ASSERT_TRUE(d) << d.error();
    EXPECT_EQ(d->e2e == can::E2eResult::kOk || count[d->message->name] == 0, true) << d->message->name;
    ++count[d->message->name];
  }
  EXPECT_NEAR(count["RIMODO_SPEED"], 100.0 * duration_s_, 3.0);
  EXPECT_NEAR(count["RIMODO_WHEELS"], 100.0 * duration_s_, 3.0);
  EXPECT_NEAR(count["RIMODO_POSE"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_POSE_STD"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_STATUS"], 5 * 10.0 * duration_s_, 5.0);  // five pages at 10 Hz
  EXPECT_NEAR(count["RIMODO_ORIGIN"], 1.0 * duration_s_, 1.0);
  EXPECT_NEAR(count["RIMODO_ODOM"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_ODOM_YAW"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_ODOM_COV"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_POSE_COV"], 50.0 * duration_s_, 2.0);
  EXPECT_NEAR(count["RIMODO_MAP_ODOM"], 1.0 * duration_s_, 1.0);
  EXPECT_EQ(p.counters().encode_errors, 0u);
  EXPECT_EQ(p.counters().bad_crc, 0u);
  EXPECT_EQ(p.counters().unknown_id, 0u);
  // Every frame is either used or a known message rimodo does not need (the accelerometers), but
  // for the first frame of each input: a new COUNTER sequence is used from its second frame.
  // Every input but the DBW command (the simulated drive has no controller) started a sequence.
  EXPECT_EQ(p.counters().syncing, static_cast<uint64_t>(Input::kCount) - 1);
  EXPECT_EQ(p.counters().frames_used + p.counters().not_needed + p.counters().syncing, p.counters().frames_in);
  EXPECT_GT(p.counters().frames_used, p.counters().frames_in / 2);
}

TEST_F(PipelineOnASimulatedDrive, PublishesTheFusedSpeedWithItsSourceAndTheCalibrationPages) {
  auto p_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  const auto out = Replay(p);
  can::MessageCodec check(*rimodo_);
  std::map<double, int> sources;
  double last_scale = NAN, last_accel_std = NAN;
  int page3 = 0;
  for (const auto& f : out) {
    auto d = check.Decode(f.frame);
    ASSERT_TRUE(d) << d.error();
    if (d->message->name == "RIMODO_SPEED" && *d->result.Get("VALID") == 1.0) ++sources[*d->result.Get("SOURCE")];
    if (d->message->name != "RIMODO_STATUS") continue;
    if (*d->result.Get("PAGE") == 0.0) last_accel_std = *d->result.Get("ACCEL_STD_MPS2");
    if (*d->result.Get("PAGE") == 3.0) {
      ++page3;
      last_scale = *d->result.Get("SPEEDO_SCALE");
      EXPECT_EQ(*d->result.Get("WHEELS_DISAGREE"), 0.0);
    }
  }
  // Both wheels and the speedometer: "fused" (3) carries the drive once the gyros are calibrated.
  EXPECT_GT(sources[3.0], 50 * duration_s_) << "fused frames";
  EXPECT_GT(page3, 0);
  EXPECT_GT(last_scale, 0.95);
  EXPECT_LT(last_scale, 1.10);
  EXPECT_GT(last_accel_std, 0.0);
  EXPECT_LT(last_accel_std, 2.55);
}

TEST_F(PipelineOnASimulatedDrive, GivesTheSameFramesOnEveryRun) {
  auto a_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(a_made) << a_made.error();
  Pipeline& a = **a_made;
  auto b_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(b_made) << b_made.error();
  Pipeline& b = **b_made;
  const auto out_a = Replay(a);
  const auto out_b = Replay(b);
  ASSERT_EQ(out_a.size(), out_b.size());
  for (size_t i = 0; i < out_a.size(); ++i) {
    ASSERT_EQ(out_a[i].t_ns, out_b[i].t_ns) << i;
    ASSERT_EQ(out_a[i].frame, out_b[i].frame) << i;
  }
}

TEST_F(PipelineOnASimulatedDrive, DropsOneFrameStampedFarInTheFutureAndPublishesOnAsIfItWasNot) {
  // Issue 16's case: one frame stamped +1000 s gave one wrong VALID speed, then no output at all
  // for the rest of the log (the schedule had moved 1000 s ahead of every later frame).
  auto clean_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  auto faulty_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(clean_made && faulty_made);
  const auto clean = Replay(**clean_made);
  const size_t victim = 5000;  // a wheel gyro frame well after the start
  const auto faulty = Replay(**faulty_made, [&](size_t k, can::TimedFrame* f) {
    if (k == victim) f->t_ns += 1000'000'000'000LL;
  });
  EXPECT_EQ((*faulty_made)->counters().future_frames, 1u);
  EXPECT_EQ((*faulty_made)->counters().clock_steps, 0u);
  // Every output still comes, within a frame of its instant (the dropped frame carries none).
  ASSERT_EQ(faulty.size(), clean.size());
  for (size_t i = 0; i < clean.size(); ++i) ASSERT_LT(std::abs(faulty[i].t_ns - clean[i].t_ns), 10'000'000) << i;
}

TEST_F(PipelineOnASimulatedDrive, TakesAForwardClockStepAfterAFewFramesAndPublishesFromThere) {
  auto made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(made);
  const size_t from = 5000;
  const auto out = Replay(**made, [&](size_t k, can::TimedFrame* f) {
    if (k >= from) f->t_ns += 1000'000'000'000LL;  // the clock steps 1000 s forward and stays there
  });
  const PipelineCounters& c = (*made)->counters();
  EXPECT_EQ(c.future_frames, static_cast<uint64_t>(Pipeline::kClockStepFrames - 1));
  EXPECT_EQ(c.clock_steps, 1u);
  ASSERT_FALSE(out.empty());
  EXPECT_GT(out.back().t_ns, 1000'000'000'000LL);  // outputs go on in the new time
}

TEST_F(PipelineOnASimulatedDrive, EndsRunningWithEveryInputHealthy) {
  auto p_made = Pipeline::Create(ServiceConfig{}, *rimodo_, *vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  const auto out = Replay(p);
  const can::TimeNs end = out.back().t_ns;
  for (Input i : {Input::kGyroLeft, Input::kGyroRight, Input::kSpeedometer, Input::kGnss, Input::kHeading}) {
    EXPECT_EQ(p.InputHealth(i, end), Health::kOk) << ToString(i);
  }
  EXPECT_EQ(p.estimator().State(end), estimator::EstimatorState::kRunning);
  EXPECT_TRUE(p.estimator().first_fix().has_value());
}

class PipelineWithHandMadeFrames : public ::testing::Test {
 protected:
  PipelineWithHandMadeFrames()
      : rimodo_(dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc").value()),
        vehicle_(dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc").value()),
        codec_(rimodo_) {}
  can::TimedFrame Gyro(can::TimeNs t, bool corrupt) {
    auto f = codec_.Encode("WHEEL_GYRO_L", {{"GYRO_Z", 0.01}});
    EXPECT_TRUE(f);
    can::TimedFrame tf{t, "can0", *f};
    if (corrupt) tf.frame.data[5] ^= 0x10;
    return tf;
  }
  // The left gyro's first two frames, 10 ms apart, the second at t: a new input is used from the
  // second frame of its COUNTER sequence.
  void Begin(Pipeline& p, can::TimeNs t) {
    p.OnFrame(Gyro(t - 10'000'000, false));
    EXPECT_EQ(p.counters().syncing, 1u);
    p.OnFrame(Gyro(t, false));
  }
  dbc::Database rimodo_, vehicle_;
  can::MessageCodec codec_;
};

TEST_F(PipelineWithHandMadeFrames, DropsFramesWithABadCrcAndMarksTheInputInvalidAfterFive) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimeNs t = 1'000'000'000;
  Begin(p, t);
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, t), Health::kOk);
  for (int i = 0; i < 5; ++i) p.OnFrame(Gyro(t += 10'000'000, true));
  EXPECT_EQ(p.counters().bad_crc, 5u);
  EXPECT_EQ(p.counters().frames_used, 1u);
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, t), Health::kInvalid);
}

TEST_F(PipelineWithHandMadeFrames, TakesEachGnssFixWithTheStatusSentRightAfterItNotTheLastEpochs) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  // Five receiver epochs at 5 Hz, GNSS_STATUS 0.5 ms after its GNSS_FIX: a 3-D fix, then one epoch
  // with no position (FIX_TYPE 1), then 3-D fixes again. The first epoch only starts the inputs'
  // COUNTER sequences.
  const int fix_types[] = {3, 3, 1, 3, 3};
  for (int k = 0; k < 5; ++k) {
    const can::TimeNs t = 1'000'000'000 + k * 200'000'000LL;
    auto fix = codec_.Encode("GNSS_FIX", {{"LAT_DEG", 22.3149}, {"LON_DEG", 87.3105 + 1e-6 * k}});
    auto status = codec_.Encode("GNSS_STATUS", {{"FIX_TYPE", fix_types[k]}, {"NUM_SATS", 9}, {"H_ACC_M", 2.5}});
    ASSERT_TRUE(fix && status);
    p.OnFrame({t, "can0", *fix});
    p.OnFrame({t + 500'000, "can0", *status});
  }
  const estimator::LocalizerCounters& c = p.estimator().localizer().counters();
  // Epochs 1-4 reach the localizer, each with its own status: only epoch 2's is without a fix.
  // (With the previous epoch's status, epochs 1 and 3 would be the bad ones and 2 believed.)
  EXPECT_EQ(c.fixes, 4u);
  EXPECT_EQ(c.fixes_bad, 1u);
}

TEST_F(PipelineWithHandMadeFrames, CallsAnInputStaleAfterTenCycleTimes) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  Begin(p, 1'000'000'000);
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, 1'099'000'000), Health::kOk);    // 10 ms cycle: 99 ms
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, 1'101'000'000), Health::kStale);  // 101 ms
  EXPECT_EQ(p.InputHealth(Input::kGyroRight, 1'101'000'000), Health::kAbsent);
}

TEST_F(PipelineWithHandMadeFrames, CountsFramesOfUnknownIdsAndOtherInterfaces) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimedFrame unknown{1, "can0", {}};
  unknown.frame.id = 0x7AB;
  unknown.frame.len = 1;
  p.OnFrame(unknown);
  can::TimedFrame elsewhere = Gyro(2, false);
  elsewhere.iface = "can7";
  p.OnFrame(elsewhere);
  EXPECT_EQ(p.counters().unknown_id, 1u);
  EXPECT_EQ(p.counters().other_interface, 1u);
  EXPECT_EQ(p.counters().frames_used, 0u);
}

TEST_F(PipelineWithHandMadeFrames, DropsADuplicatedFrameAndFramesAfterABigCounterJumpUntilInSequence) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimeNs t = 1'000'000'000;
  p.OnFrame(Gyro(t - 10'000'000, false));
  const can::TimedFrame first = Gyro(t, false);
  p.OnFrame(first);
  p.OnFrame(first);  // the same frame again
  EXPECT_EQ(p.counters().repeated, 1u);
  EXPECT_EQ(p.counters().frames_used, 1u);
  for (int i = 0; i < 4; ++i) Gyro(t, false);  // four lost: beyond max_delta_counter 2
  p.OnFrame(Gyro(t += 10'000'000, false));
  p.OnFrame(Gyro(t += 10'000'000, false));  // one in sequence: still re-synchronising
  EXPECT_EQ(p.counters().wrong_sequence, 2u);
  p.OnFrame(Gyro(t += 10'000'000, false));  // two in sequence: used again
  EXPECT_EQ(p.counters().frames_used, 2u);
  EXPECT_EQ(p.counters().dropped(), 3u);  // the first frame, held back, is not a bad one
}

TEST_F(PipelineWithHandMadeFrames, MarksAnInputInvalidAfterFiveCounterJumpsButUsesTheFrames) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimeNs t = 1'000'000'000;
  Begin(p, t);
  for (int i = 0; i < 5; ++i) {
    Gyro(t, false);  // encoded and never received: the next COUNTER jumps by two
    p.OnFrame(Gyro(t += 10'000'000, false));
  }
  EXPECT_EQ(p.counters().counter_jumps, 5u);
  EXPECT_EQ(p.counters().frames_used, 6u);
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, t), Health::kInvalid);
  // Good frames bring it back, one step per frame.
  for (int i = 0; i < 5; ++i) p.OnFrame(Gyro(t += 10'000'000, false));
  EXPECT_EQ(p.InputHealth(Input::kGyroLeft, t), Health::kOk);
}

TEST_F(PipelineWithHandMadeFrames, PublishesTheBusStateAndTheIoCountersOnStatusPageFour) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimedFrame bus_off{1'000'000'000, "can0", {}};
  bus_off.frame.error = true;
  bus_off.frame.id = 0x40;  // CAN_ERR_BUSOFF
  bus_off.frame.len = 8;
  p.OnFrame(bus_off);
  EXPECT_EQ(p.counters().error_frames, 1u);
  ASSERT_EQ(p.bus().count("can0"), 1u);
  EXPECT_EQ(p.WorstBusState(), can::BusState::kBusOff);
  IoStatus io;
  io.link_down = true;
  io.link_outages = 300;  // saturates at 255
  io.kernel_dropped = 12;
  io.tx_dropped = 7;
  p.SetIoStatus(io);
  std::vector<can::TimedFrame> out;
  p.AdvanceTo(1'000'000'000, &out);
  p.AdvanceTo(1'200'000'000, &out);
  can::MessageCodec rx(rimodo_);
  bool seen = false;
  for (const auto& f : out) {
    auto d = rx.Decode(f.frame);
    if (!d || d->message->name != "RIMODO_STATUS") continue;
    if (*d->result.Get("PAGE") != 4.0) continue;
    seen = true;
    EXPECT_EQ(*d->result.Get("BUS_STATE"), 3.0);
    EXPECT_EQ(*d->result.Get("LINK_DOWN"), 1.0);
    EXPECT_EQ(*d->result.Get("LINK_OUTAGES"), 255.0);
    EXPECT_EQ(*d->result.Get("KERNEL_DROPPED"), 12.0);
    EXPECT_EQ(*d->result.Get("TX_DROPPED"), 7.0);
  }
  EXPECT_TRUE(seen);
}

TEST_F(PipelineWithHandMadeFrames, DropsFramesShorterOrLongerThanTheDbcSaysAndCountsEach) {
  auto p_made = Pipeline::Create(ServiceConfig{}, rimodo_, vehicle_);
  ASSERT_TRUE(p_made) << p_made.error();
  Pipeline& p = **p_made;
  can::TimedFrame short_frame = Gyro(1'000'000'000, false);
  short_frame.frame.len = 6;
  p.OnFrame(short_frame);
  can::TimedFrame long_frame = Gyro(1'010'000'000, false);
  long_frame.frame.fd = true;  // the same id as a 12-byte CAN FD frame
  long_frame.frame.len = 12;
  p.OnFrame(long_frame);
  EXPECT_EQ(p.counters().too_short, 1u);
  EXPECT_EQ(p.counters().too_long, 1u);
  EXPECT_EQ(p.counters().frames_used, 0u);
  EXPECT_EQ(p.counters().dropped(), 2u);
}

TEST_F(PipelineWithHandMadeFrames, CannotBeMadeFromAnInvalidConfigAndNamesTheKey) {
  ServiceConfig c;
  c.speed_rate_hz = -1.0;  // e.g. a config assembled in code, never parsed: Create still checks it
  auto p = Pipeline::Create(c, rimodo_, vehicle_);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().find("output.speed_rate_hz"), std::string::npos) << p.error();
}

TEST_F(PipelineWithHandMadeFrames, CannotBeMadeFromADbcLackingASignalItUsesAndNamesIt) {
  std::string text(BuiltinRimodoDbc());
  const auto at = text.find("SG_ GYRO_Z");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 10, "SG_ GYRO_W");
  auto db = dbc::Database::LoadString(text, "mine.dbc");
  ASSERT_TRUE(db) << db.error();
  ServiceConfig c;
  c.rimodo_dbc = "mine.dbc";
  auto p = Pipeline::Create(c, *db, vehicle_);
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error(), "mine.dbc: message WHEEL_GYRO_L has no signal GYRO_Z");
  c.rimodo_dbc.clear();
  c.speedometer_signal = "KPH";
  auto q = Pipeline::Create(c, rimodo_, vehicle_);
  ASSERT_FALSE(q);
  EXPECT_NE(q.error().find("vehicle.speedometer_signal"), std::string::npos) << q.error();
}

TEST_F(PipelineWithHandMadeFrames, TakesTheCarsYawRateAsConfiguredAndRefusesAHeadingFromOneTheDbcLacks) {
  ServiceConfig c;
  c.estimator.heading = estimator::HeadingSource::kYawRate;
  c.yaw_rate_message = "ESP_GIERRATE";
  auto p = Pipeline::Create(c, rimodo_, vehicle_);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().find("vehicle.yaw_rate_message"), std::string::npos) << p.error();
  EXPECT_NE(p.error().find("ESP_GIERRATE"), std::string::npos) << p.error();
  // The built-in car's YAW_RATE (0.01 deg/s), clockwise positive on this one: the sign turns it.
  c.yaw_rate_message = messages::kDefaultYawRateMessage;
  c.yaw_rate_sign = -1;
  auto q = Pipeline::Create(c, rimodo_, vehicle_);
  ASSERT_TRUE(q) << q.error();
  can::MessageCodec codec(vehicle_);
  for (int i = 0; i < 3; ++i) {
    auto f = codec.Encode("YAW_RATE", {{"YAW_RATE_DEGPS", 5.73}});
    ASSERT_TRUE(f) << f.error();
    (*q)->OnFrame(can::TimedFrame{1'000'000'000 + i * 20'000'000LL, "can0", *f});
  }
  const estimator::YawRateSensor& y = (*q)->estimator().yaw_rate_sensor();
  EXPECT_EQ(y.samples(), 2u);  // the first frame starts the COUNTER sequence
  ASSERT_TRUE(y.RateAt(1'040'000'000));
  EXPECT_NEAR(*y.RateAt(1'040'000'000), -5.73 * M_PI / 180.0, 1e-9);
}

}  // namespace
}  // namespace rimodo::service

#include "can/messages/message_catalog.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace rimodo::messages {
namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class CatalogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    rimodo_text_ = ReadText(std::string(RIMODO_SOURCE_DIR) + "/dbc/rimodo.dbc");
    vehicle_text_ = ReadText(std::string(RIMODO_SOURCE_DIR) + "/dbc/vehicles/e2o_dbw.dbc");
    auto r = dbc::Database::LoadString(rimodo_text_, "rimodo.dbc");
    auto v = dbc::Database::LoadString(vehicle_text_, "e2o_dbw.dbc");
    ASSERT_TRUE(r && v);
    rimodo_ = std::move(r).value();
    vehicle_ = std::move(v).value();
  }
  // Encodes m, decodes the frame with a fresh codec, and returns what came back.
  template <typename T>
  T RoundTrip(const Catalog& c, const T& m) {
    const bool vehicle = c.bus(Id(c, m)) == Bus::kVehicle;
    can::MessageCodec tx(vehicle ? vehicle_ : rimodo_), rx(vehicle ? vehicle_ : rimodo_);
    auto f = c.Encode(m, tx);
    EXPECT_TRUE(f) << (f ? "" : f.error());
    auto d = rx.Decode(*f);
    EXPECT_TRUE(d);
    EXPECT_EQ(d->e2e, can::E2eResult::kOk);  // every message of the schema is E2E-protected
    auto back = c.Decode<T>(*d);
    EXPECT_TRUE(back) << (back ? "" : back.error());
    return *back;
  }
  template <typename T>
  MessageId Id(const Catalog& c, const T& m) {
    can::MessageCodec tx(rimodo_), tv(vehicle_);
    for (can::MessageCodec* codec : {&tx, &tv}) {
      if (auto f = c.Encode(m, *codec)) {
        if (auto id = c.Identify(codec == &tx ? Bus::kRimodo : Bus::kVehicle, f->id, f->extended)) return *id;
      }
    }
    ADD_FAILURE() << "no message";
    return MessageId::kCount;
  }
  std::string rimodo_text_, vehicle_text_;
  dbc::Database rimodo_, vehicle_;
};

TEST_F(CatalogTest, BindsTheProjectsOwnDbcsWithEveryMessage) {
  auto c = Catalog::Bind(rimodo_, vehicle_, {.require_dbw = true});
  ASSERT_TRUE(c) << c.error();
  for (size_t i = 0; i < kMessageCount; ++i) EXPECT_NE(c->message(static_cast<MessageId>(i)), nullptr) << i;
  EXPECT_EQ(c->message(MessageId::kRimodoSpeed)->name, "RIMODO_SPEED");
  EXPECT_EQ(c->Identify(c->message(MessageId::kGnssVel)), MessageId::kGnssVel);
  EXPECT_EQ(c->Identify(Bus::kRimodo, c->message(MessageId::kWheelGyroR)->id, false), MessageId::kWheelGyroR);
  EXPECT_FALSE(c->Identify(Bus::kVehicle, c->message(MessageId::kWheelGyroR)->id, false).has_value());
}

TEST_F(CatalogTest, EveryMessageComesBackAsItWasSentWithinItsResolution) {
  auto c = Catalog::Bind(rimodo_, vehicle_, {.require_dbw = true});
  ASSERT_TRUE(c);
  const WheelGyro g = RoundTrip(*c, WheelGyro{Side::kRight, 0.5, -0.25, 12.5, 5, true});
  EXPECT_EQ(g.side, Side::kRight);
  EXPECT_DOUBLE_EQ(g.gyro_z_radps, 12.5);
  EXPECT_NEAR(g.gyro_y_radps, -0.25, 0.00125);
  EXPECT_EQ(g.sample_counter, 5);
  EXPECT_TRUE(g.saturated);
  const WheelAccel a = RoundTrip(*c, WheelAccel{Side::kLeft, 1.0, -9.81, 3.0, 2});
  EXPECT_EQ(a.side, Side::kLeft);
  EXPECT_NEAR(a.acc_y_mps2, -9.81, 0.005);
  const GnssFix fix = RoundTrip(*c, GnssFix{22.3149319, 87.3104667});
  EXPECT_NEAR(fix.lat_deg, 22.3149319, 1e-7);
  EXPECT_NEAR(fix.lon_deg, 87.3104667, 1e-7);
  const GnssStatus st = RoundTrip(*c, GnssStatus{3, 11, 2.5});
  EXPECT_EQ(st.fix_type, 3);
  EXPECT_EQ(st.num_sats, 11);
  EXPECT_NEAR(st.h_acc_m, 2.5, 0.01);
  const GnssVel vel = RoundTrip(*c, GnssVel{8.2, 271.5, 0.05});
  EXPECT_NEAR(vel.course_deg, 271.5, 0.01);
  const InsHeading h = RoundTrip(*c, InsHeading{359.5, 2.0});
  EXPECT_NEAR(h.yaw_deg, 359.5, 0.01);
  EXPECT_NEAR(RoundTrip(*c, Speedometer{42.0}).speed_kph, 42.0, 1e-9);
  const RimodoSpeed s = RoundTrip(*c, RimodoSpeed{-1.8, 0.3, 0.01, 3, true});
  EXPECT_NEAR(s.speed_mps, -1.8, 0.001);
  EXPECT_EQ(s.source, 3);
  EXPECT_TRUE(s.valid);
  const RimodoPose p = RoundTrip(*c, RimodoPose{1234.567, -89.012, 3.1, true});
  EXPECT_NEAR(p.x_m, 1234.567, 0.001);
  EXPECT_NEAR(p.yaw_rad, 3.1, 0.0001);
  EXPECT_NEAR(RoundTrip(*c, RimodoPoseStd{0.5, 0.25, 0.01}).y_std_m, 0.25, 0.01);
  EXPECT_NEAR(RoundTrip(*c, RimodoWheels{1.0, 1.1, -0.2}).yaw_rate_radps, -0.2, 0.0005);
  const RimodoOrigin o = RoundTrip(*c, RimodoOrigin{true, 45, true, 22.3, 87.3});
  EXPECT_EQ(o.zone, 45);
  EXPECT_TRUE(o.northp);
  const RimodoStatusHealth sh = RoundTrip(*c, RimodoStatusHealth{2, 1, 1, 2, 3, 0, 17, 0.05});
  EXPECT_EQ(sh.state, 2);
  EXPECT_EQ(sh.health_gnss, 3);
  EXPECT_DOUBLE_EQ(sh.dropped_frames, 17);
  RimodoStatusHealth faulted_yaw_rate{2, 1, 1, 1, 1, 0, 0, 0.05};
  faulted_yaw_rate.health_yaw_rate = 3;  // invalid: its check against the wheels faults it
  EXPECT_EQ(RoundTrip(*c, faulted_yaw_rate).health_yaw_rate, 3);
  EXPECT_EQ(sh.health_yaw_rate, 0) << "absent unless set";
  const RimodoStatusWheel sw = RoundTrip(*c, RimodoStatusWheel{Side::kRight, 0.0623, 0.29});
  EXPECT_EQ(sw.side, Side::kRight);
  EXPECT_NEAR(sw.gyro_bias_radps, 0.0623, 1e-5);
  const RimodoStatusSpeed ss = RoundTrip(*c, RimodoStatusSpeed{1.01, 0.001, 0.002, true, false, false, true, 120});
  EXPECT_NEAR(ss.speedo_scale, 1.01, 2e-5);
  EXPECT_TRUE(ss.saturated_l);
  EXPECT_TRUE(ss.speedo_disagree);
  const RimodoStatusIo io = RoundTrip(*c, RimodoStatusIo{1, true, 3, 100, 7});
  EXPECT_TRUE(io.link_down);
  EXPECT_DOUBLE_EQ(io.tx_dropped, 7);
  const DbwState dbw = RoundTrip(*c, DbwState{true, false, true, false, true, 9, -12.5});
  EXPECT_TRUE(dbw.accel_pedal);
  EXPECT_EQ(dbw.fault_code, 9);
  EXPECT_NEAR(dbw.steer_angle_deg, -12.5, 0.01);
  const DbwLongCmd lc = RoundTrip(*c, DbwLongCmd{true, 2, -1.5, 12.3, 0.0});
  EXPECT_EQ(lc.state, 2);
  EXPECT_NEAR(lc.throttle_pct, 12.3, 0.1);
  EXPECT_NEAR(RoundTrip(*c, DbwSteerCmd{true, 30.0, 0.05}).curvature_cmd_1pm, 0.05, 0.0001);
  const CruiseSetpoint sp = RoundTrip(*c, CruiseSetpoint{true, false, 2.5});
  EXPECT_TRUE(sp.engage);
  EXPECT_DOUBLE_EQ(sp.set_speed_mps, 2.5);
  // A NaN can exist on the wire (float32) but is never encoded: the simulator writes one into the
  // bytes itself when it injects that fault.
  can::MessageCodec vtx(vehicle_);
  auto nan = c->Encode(CruiseSetpoint{true, false, std::nan("")}, vtx);
  ASSERT_FALSE(nan);
  EXPECT_NE(nan.error().find("SET_SPEED_MPS"), std::string::npos) << nan.error();
}

TEST_F(CatalogTest, AValueOutsideItsSignalsRangeIsClampedOrRefusedAsAsked) {
  auto c = Catalog::Bind(rimodo_, vehicle_);
  ASSERT_TRUE(c);
  EXPECT_NEAR(RoundTrip(*c, RimodoPoseStd{1e6, 0.0, 0.0}).x_std_m, 655.35, 0.01);
  can::MessageCodec tx(rimodo_);
  EXPECT_FALSE(c->Encode(RimodoPoseStd{1e6, 0.0, 0.0}, tx, {dbc::RangePolicy::kError}));
}

TEST_F(CatalogTest, AnUncertaintyIsRoundedUpToItsFieldsResolutionNeverDown) {
  auto c = Catalog::Bind(rimodo_, vehicle_);
  ASSERT_TRUE(c);
  // RIMODO_POSE_STD's x and y are in 0.01 m steps: 0.014 m is sent as 0.02, not as 0.01.
  const RimodoPoseStd back = RoundTrip(*c, RimodoPoseStd{0.014, 0.02, 0.00012});
  EXPECT_NEAR(back.x_std_m, 0.02, 1e-9);
  EXPECT_NEAR(back.y_std_m, 0.02, 1e-9) << "a value on a step stays on it";
  EXPECT_NEAR(back.yaw_std_rad, 0.0002, 1e-9);
  // A speed is a value, not an uncertainty: rounded to the nearest step as before.
  EXPECT_NEAR(RoundTrip(*c, RimodoSpeed{1.0001, 0.0, 0.05, 0, true}).speed_mps, 1.0, 1e-9);
}

TEST_F(CatalogTest, AStatusPageIsReadOnlyAsItsOwnPage) {
  auto c = Catalog::Bind(rimodo_, vehicle_);
  ASSERT_TRUE(c);
  can::MessageCodec tx(rimodo_), rx(rimodo_);
  auto f = c->Encode(RimodoStatusSpeed{}, tx);
  ASSERT_TRUE(f);
  auto d = rx.Decode(*f);
  ASSERT_TRUE(d);
  EXPECT_TRUE(c->Decode<RimodoStatusSpeed>(*d));
  auto wrong = c->Decode<RimodoStatusHealth>(*d);
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().find("page 3, not page 0"), std::string::npos) << wrong.error();
  EXPECT_FALSE(c->Decode<RimodoStatusWheel>(*d));
  // And a frame of another message is not this one.
  auto speed = c->Decode<RimodoSpeed>(*d);
  ASSERT_FALSE(speed);
  EXPECT_NE(speed.error().find("RIMODO_STATUS"), std::string::npos);
}

TEST_F(CatalogTest, ASignalMissingFromTheDbcIsANamedStartUpError) {
  std::string text = rimodo_text_;
  const auto at = text.find("SG_ SPEED_STD_MPS");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 17, "SG_ SPEED_SIGMA_X");
  auto db = dbc::Database::LoadString(text, "mine.dbc");
  ASSERT_TRUE(db);
  auto c = Catalog::Bind(*db, vehicle_, {.rimodo_dbc_name = "mine.dbc"});
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error(), "mine.dbc: message RIMODO_SPEED has no signal SPEED_STD_MPS");
}

TEST_F(CatalogTest, ADbcThatDropsTheE2eOfAProtectedMessageIsAStartUpError) {
  // The case: the E2EDataID attributes gone, so FindE2eLayout finds no protection and the
  // CRC and COUNTER checks would be silently off.
  std::string text = rimodo_text_;
  const std::string line = "BA_ \"E2EDataID\" BO_ 768 768;";
  const auto at = text.find(line);
  ASSERT_NE(at, std::string::npos);
  text.erase(at, line.size());
  auto db = dbc::Database::LoadString(text, "mine.dbc");
  ASSERT_TRUE(db) << db.error();
  auto c = Catalog::Bind(*db, vehicle_, {.rimodo_dbc_name = "mine.dbc"});
  ASSERT_FALSE(c);
  EXPECT_EQ(c.kind(), ErrorKind::kConfig);
  EXPECT_NE(c.error().find("mine.dbc: message RIMODO_SPEED has no E2E protection"), std::string::npos) << c.error();
  EXPECT_TRUE(Catalog::Bind(*db, vehicle_, {.require_e2e = false}));  // a tool reading foreign logs may
}

TEST_F(CatalogTest, TheSpeedometerIsTheConfiguredMessageAndSignalAndAMismatchNamesTheKey) {
  auto bad_signal = Catalog::Bind(rimodo_, vehicle_, {.speedometer_signal = "KPH", .vehicle_dbc_name = "car.dbc"});
  ASSERT_FALSE(bad_signal);
  EXPECT_EQ(bad_signal.error(), "vehicle.speedometer_signal: message VEHICLE_SPEED in car.dbc has no signal KPH");
  auto bad_message = Catalog::Bind(rimodo_, vehicle_, {.speedometer_message = "ESP_SPEED", .vehicle_dbc_name = "car.dbc"});
  ASSERT_FALSE(bad_message);
  EXPECT_EQ(bad_message.error(), "vehicle.speedometer_message: car.dbc has no message ESP_SPEED");
}

TEST_F(CatalogTest, OptionalMessagesMayBeAbsentButRequiredOnesMayNot) {
  auto no_dbw = dbc::Database::LoadString(
      "VERSION \"\"\nBU_: CAR\nBO_ 512 VEHICLE_SPEED: 8 CAR\n SG_ SPEED_KPH : 16|8@1+ (1,0) [0|255] \"km/h\" CAR\n",
      "speed_only.dbc");
  ASSERT_TRUE(no_dbw) << no_dbw.error();
  auto c = Catalog::Bind(rimodo_, *no_dbw);
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->message(MessageId::kDbwState), nullptr);
  auto strict = Catalog::Bind(rimodo_, *no_dbw, {.vehicle_dbc_name = "speed_only.dbc", .require_dbw = true});
  ASSERT_FALSE(strict);
  EXPECT_EQ(strict.error(), "speed_only.dbc: has no message DBW_STATE");
  can::MessageCodec tx(*no_dbw);
  EXPECT_FALSE(c->Encode(DbwLongCmd{}, tx));  // an absent message cannot be sent
}

}  // namespace
}  // namespace rimodo::messages

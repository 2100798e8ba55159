#include "service/tools/truth.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "service/node/builtin_dbc.h"

namespace rimodo::service {
namespace {

using ::testing::HasSubstr;

constexpr double kLat0 = 22.3149, kLon0 = 87.3105;

class TruthFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rimodo_truth_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  std::filesystem::path dir_;
};

class OutputOrigin : public TruthFile {};

constexpr char kHeader[] =
    "t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,yaw_rate_radps,bias_l_radps,bias_r_radps,radius_l_m,radius_r_m,"
    "lat_deg,lon_deg\n";

TEST_F(TruthFile, IsReadWithItsBiasAndLatLonColumnsFoundByName) {
  auto t = ReadTruth(Write("truth.csv", std::string(kHeader) +
                                            "10.0,0,0,0.1,0,0,0,0,0.01,-0.02,0.165,0.166,22.3149,87.3105\n"
                                            "10.5,1,2,0.2,1.5,0,0,0,0.01,-0.02,0.165,0.166,22.31492,87.31501\n"));
  ASSERT_TRUE(t) << t.error();
  EXPECT_TRUE(t->has_geodetic);
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[1].x_m, 1.0);
  EXPECT_EQ(t->rows[1].speed_mps, 1.5);
  EXPECT_EQ(t->rows[1].bias_r, -0.02);
  EXPECT_EQ(t->rows[1].lat_deg, 22.31492);
  EXPECT_EQ(t->rows[1].lon_deg, 87.31501);
  EXPECT_EQ(t->rows[1].line, 3);
  const TruthRow mid = TruthAt(t->rows, 10.25);
  EXPECT_DOUBLE_EQ(mid.y_m, 1.0);
  EXPECT_DOUBLE_EQ(mid.yaw_rad, 0.15);
}

TEST_F(TruthFile, WithOnlyTheFirstFiveColumnsIsReadWithoutLatLon) {
  auto t = ReadTruth(Write("truth.csv", "t_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n\n2,1,0,0,1\n"));
  ASSERT_TRUE(t) << t.error();
  EXPECT_FALSE(t->has_geodetic);
  EXPECT_TRUE(std::isnan(t->rows[0].lat_deg));
  EXPECT_TRUE(std::isnan(t->rows[0].bias_l));
}

TEST_F(TruthFile, WithABadNumberIsRefusedNamingFileLineAndColumn) {
  auto t = ReadTruth(Write("truth.csv", "t_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n2,1,zz,0,1\n"));
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error(), HasSubstr("truth.csv:3: y_m is not a finite number: 'zz'"));
  EXPECT_EQ(t.kind(), ErrorKind::kInput);
  t = ReadTruth(Write("nan.csv", "t_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n2,1,nan,0,1\n"));
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error(), HasSubstr("nan.csv:3: y_m"));
}

TEST_F(TruthFile, WithAShortRowIsRefusedNamingFileAndLine) {
  auto t = ReadTruth(Write("truth.csv", std::string(kHeader) + "1,0,0,0,0\n"));
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error(), HasSubstr("truth.csv:2: 5 columns, the header has 14"));
}

TEST_F(TruthFile, WhoseTimeGoesBackIsRefused) {
  auto t = ReadTruth(Write("truth.csv", "t_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n1,1,0,0,1\n"));
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error(), HasSubstr("truth.csv:3: t_s"));
}

TEST_F(TruthFile, WithoutAHeaderIsRefused) {
  auto t = ReadTruth(Write("truth.csv", "1,0,0,0,0\n2,1,0,0,1\n"));
  ASSERT_FALSE(t);
  EXPECT_THAT(t.error(), HasSubstr("truth.csv:1: not a truth.csv header"));
  EXPECT_EQ(t.kind(), ErrorKind::kInput);
}

TEST_F(TruthFile, IsPutInTheLocalFrameFromItsLatLonWithTheConvergenceAddedToYaw) {
  const GeographicLib::LocalCartesian enu(kLat0, kLon0, 0.0);
  std::string csv = kHeader;
  char line[256];
  for (int k = 0; k < 20; ++k) {
    const double x = 3.0 * k, y = -2.0 * k, yaw = 0.3;
    double lat, lon, h;
    enu.Reverse(x, y, 0.0, lat, lon, h);
    std::snprintf(line, sizeof(line), "%d,%.4f,%.4f,%.5f,1,1,1,0,0,0,0.165,0.165,%.9f,%.9f\n", k, x, y, yaw, lat, lon);
    csv += line;
  }
  auto t = ReadTruth(Write("truth.csv", csv));
  ASSERT_TRUE(t) << t.error();
  // A frame 50 m east and 20 m north of the ENU origin.
  double lat1, lon1, h;
  enu.Reverse(50.0, 20.0, 0.0, lat1, lon1, h);
  auto frame = estimator::LocalFrame::At(lat1, lon1);
  ASSERT_TRUE(frame);
  ASSERT_TRUE(ExpressInLocalFrame(*frame, &*t).ok());
  for (const TruthRow& r : t->rows) {
    const auto p = frame->ToLocal(r.lat_deg, r.lon_deg).value();
    EXPECT_DOUBLE_EQ(r.x_m, p.x());
    EXPECT_DOUBLE_EQ(r.y_m, p.y());
    EXPECT_NEAR(r.yaw_rad, 0.3 + frame->ConvergenceRad(r.lat_deg, r.lon_deg).value(), 1e-12);
  }
  // Near the origin UTM and ENU agree up to the point scale and the convergence.
  EXPECT_NEAR(t->rows[0].x_m, -50.0, 0.5);
  EXPECT_NEAR(t->rows[0].y_m, -20.0, 0.5);
}

TEST_F(TruthFile, WithoutLatLonCannotBePutInTheLocalFrameAndTheErrorNamesTheFile) {
  auto t = ReadTruth(Write("old_truth.csv", "t_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n2,1,0,0,1\n"));
  ASSERT_TRUE(t);
  auto frame = estimator::LocalFrame::At(kLat0, kLon0);
  ASSERT_TRUE(frame);
  const Status s = ExpressInLocalFrame(*frame, &*t);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("old_truth.csv has no lat_deg,lon_deg columns"));
}

TEST_F(OutputOrigin, IsTheFirstValidRimodoOriginInTheLog) {
  auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
  ASSERT_TRUE(db);
  auto vdb = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
  ASSERT_TRUE(vdb);
  auto catalog = messages::Catalog::Bind(*db, *vdb);
  ASSERT_TRUE(catalog) << catalog.error();
  can::MessageCodec codec(*db);
  auto writer = can::CandumpWriter::Create(dir_ / "out.log");
  ASSERT_TRUE(writer);
  int64_t t = 1'700'000'000'000'000'000LL;
  auto origin = [&](double valid, double lat, double lon) {
    auto f = codec.Encode("RIMODO_ORIGIN", {{"VALID", valid}, {"ZONE", 45}, {"NORTHP", 1}, {"LAT_DEG", lat}, {"LON_DEG", lon}});
    ASSERT_TRUE(f) << f.error();
    writer->Write({t += 1'000'000'000, "can0", *f});
  };
  origin(0.0, 0.0, 0.0);
  origin(1.0, kLat0, kLon0);
  origin(1.0, kLat0, kLon0);
  origin(1.0, kLat0 + 0.001, kLon0);
  ASSERT_TRUE(writer->Close().ok());
  auto o = ReadOutputOrigin(dir_ / "out.log", *catalog);
  ASSERT_TRUE(o) << o.error();
  ASSERT_TRUE(o->has_value());
  EXPECT_NEAR((*o)->frame.lat0_deg(), kLat0, 1e-7);
  EXPECT_NEAR((*o)->frame.lon0_deg(), kLon0, 1e-7);
  EXPECT_EQ((*o)->frame.ZoneName(), "45n");
  EXPECT_EQ((*o)->first_t_ns, 1'700'000'002'000'000'000LL);
  EXPECT_EQ((*o)->other_values, 1u);
}

TEST_F(OutputOrigin, IsNoneWhenTheLogHasNoValidOne) {
  auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
  ASSERT_TRUE(db);
  auto vdb = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
  ASSERT_TRUE(vdb);
  auto catalog = messages::Catalog::Bind(*db, *vdb);
  ASSERT_TRUE(catalog) << catalog.error();
  can::MessageCodec codec(*db);
  auto writer = can::CandumpWriter::Create(dir_ / "out.log");
  ASSERT_TRUE(writer);
  writer->Write({1'700'000'000'000'000'000LL, "can0", codec.Encode("RIMODO_ORIGIN", {{"VALID", 0.0}}).value()});
  ASSERT_TRUE(writer->Close().ok());
  auto o = ReadOutputOrigin(dir_ / "out.log", *catalog);
  ASSERT_TRUE(o) << o.error();
  EXPECT_FALSE(o->has_value());
  EXPECT_FALSE(ReadOutputOrigin(dir_ / "missing.log", *catalog));
}

TEST_F(OutputOrigin, FailsOnAMalformedLineNamingFileAndLineAndSaysSo) {
  auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
  ASSERT_TRUE(db);
  auto vdb = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
  ASSERT_TRUE(vdb);
  auto catalog = messages::Catalog::Bind(*db, *vdb);
  ASSERT_TRUE(catalog) << catalog.error();
  std::ofstream(dir_ / "bad.log") << "DROPCOUNT: dropped 1 CAN frame on 'can0' socket (total drops 1)\n"
                                  << "(1700000000.000000) can0 123#01\n"
                                  << "(1700000000.000100) can0 123#0\n";
  auto o = ReadOutputOrigin(dir_ / "bad.log", *catalog);
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().find("bad.log:3: odd number of hex digits"), std::string::npos) << o.error();
  EXPECT_EQ(o.kind(), ErrorKind::kInput);
  auto missing = ReadOutputOrigin(dir_ / "missing.log", *catalog);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.kind(), ErrorKind::kRuntime) << "a missing file is not a malformed one";
}

TEST(AlignByStartChord, TurnsAndMovesTheOdomTrackOntoTheTruthByItsFirstMetres) {
  // The truth drives north from (10, 5); the odom track drives along its own x from 0.
  std::vector<TruthRow> truth;
  for (int i = 0; i <= 40; ++i) {
    TruthRow r;
    r.t_s = i;
    r.x_m = 10.0;
    r.y_m = 5.0 + i;
    truth.push_back(r);
  }
  std::vector<std::pair<double, Eigen::Vector2d>> track;
  for (int i = 0; i <= 40; ++i) track.emplace_back(i, Eigen::Vector2d(i, 0.0));
  const StartChordAlignment a = AlignByStartChord(track, truth, 20.0);
  ASSERT_TRUE(a.aligned);
  EXPECT_NEAR(a.angle_rad, M_PI / 2, 1e-9);
  const Eigen::Vector2d p = a.Apply(Eigen::Vector2d(30.0, 0.0));
  EXPECT_NEAR(p.x(), 10.0, 1e-9);
  EXPECT_NEAR(p.y(), 35.0, 1e-9);
  EXPECT_FALSE(AlignByStartChord(track, truth, 100.0).aligned) << "never 100 m from the start";
}

}  // namespace
}  // namespace rimodo::service

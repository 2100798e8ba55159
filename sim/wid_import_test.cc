#include "sim/wid_import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/database.h"

namespace rimodo::sim {
namespace {

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A WID trial in miniature: 2 s of wheels at 120 Hz rolling at 1 m/s, fixes at 5 Hz going east.
class WidImport : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() / ("rimodo_wid_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(root_ / "trial");
    std::ofstream w(root_ / "trial/wheels.csv");
    w << "t_s,rl_gx_radps,rl_gy_radps,rl_gz_radps,rl_ax_mps2,rl_ay_mps2,rl_az_mps2,rl_flag,rr_gx_radps,rr_gy_radps,"
         "rr_gz_radps,rr_ax_mps2,rr_ay_mps2,rr_az_mps2,rr_flag\n";
    for (int k = 0; k < 240; ++k) {
      const double t = 0.1 + k / 120.0;
      const bool gap = k >= 20 && k < 23;                   // lost: NaN, flag 2
      const int rl_flag = gap ? 2 : k == 10 ? 1 : 0;        // k = 10: corrupt (interpolated by the conversion)
      w << t << ",0.01,0.02," << (gap ? "nan" : "3.4") << ",1,2,3," << rl_flag << ",0.01,0.02,"
        << (gap ? "nan" : "-3.4") << ",1,2,3," << (gap ? 2 : 0) << "\n";
    }
    std::ofstream g(root_ / "trial/gnss.csv");
    std::ofstream r(root_ / "trial/truth.csv");
    g.precision(12);
    g << "t_s,lat_deg,lon_deg,height_m,new_fix,gnss_row\n";
    r << "t_s,x_east_m,y_north_m,z_up_m,speed_mps,yaw_rad,path_m,moving\n";
    for (int k = 0; k < 11; ++k) {
      const double t = 0.04 + 0.2 * k;
      g << t << ",32.7655347," << 35.0136362 + k * 0.2 / 93700.0 << ",457.8,1," << k * 20 << "\n";
      r << t << "," << 0.2 * k << ",0,0,1.0,0," << 0.2 * k << ",1\n";
    }
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  Expected<WidImportSummary> Import(const std::string& out, uint64_t seed = 1) {
    WidImportOptions o;
    o.seed = seed;
    o.gnss.outage_rate_hz = 0.0;  // 2 s: keep every fix
    return ImportWid(root_ / "trial", o, *rimodo_, *vehicle_, root_ / out);
  }

  static void SetUpTestSuite() {
    rimodo_ = new dbc::Database(dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc").value());
    vehicle_ = new dbc::Database(dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc").value());
  }
  static void TearDownTestSuite() {
    delete rimodo_;
    delete vehicle_;
  }
  static dbc::Database* rimodo_;
  static dbc::Database* vehicle_;
  std::filesystem::path root_;
};
dbc::Database* WidImport::rimodo_ = nullptr;
dbc::Database* WidImport::vehicle_ = nullptr;

TEST_F(WidImport, WritesEachGoodWheelSampleAtItsTimeAndLeavesCorruptAndLostOnesOut) {
  auto s = Import("out");
  ASSERT_TRUE(s) << s.error();
  EXPECT_EQ(s->samples, 240u);
  EXPECT_EQ(s->samples_left_out, 1u + 2u * 3u);  // the corrupt left sample; three lost rows, both wheels
  auto reader = can::CandumpReader::Open(root_ / "out/input.log");
  ASSERT_TRUE(reader);
  can::MessageCodec codec(*rimodo_);
  int gyro_l = 0, gyro_r = 0, accel_l = 0, fixes = 0, speedo = 0;
  bool first_l = true;
  while (auto f = reader->Next()) {
    auto d = codec.Decode(f->frame);
    if (!d) {
      ++speedo;  // VEHICLE_SPEED is the vehicle DBC's
      continue;
    }
    const std::string& name = d->message->name;
    if (name == "WHEEL_GYRO_L") {
      ++gyro_l;
      EXPECT_NEAR(*d->result.Get("GYRO_Z"), 3.4, 0.00125);
      if (first_l) {
        EXPECT_EQ(f->t_ns, 1'700'000'000'100'000'000LL);  // the sample's own instant, t_s = 0.1
        first_l = false;
      }
    }
    if (name == "WHEEL_GYRO_R") ++gyro_r;
    if (name == "WHEEL_ACCEL_L") ++accel_l;
    if (name == "GNSS_FIX") ++fixes;
  }
  EXPECT_FALSE(reader->failed());
  EXPECT_EQ(gyro_l, 240 - 1 - 3);
  EXPECT_EQ(gyro_r, 240 - 3);
  EXPECT_EQ(accel_l, gyro_l);
  EXPECT_EQ(fixes, 11);
  EXPECT_NEAR(speedo, 50 * 2.04, 2);  // 50 Hz over the trial
}

TEST_F(WidImport, WritesTheReferenceAsTruthAndAConfigWithTheNominalRadius) {
  auto s = Import("out");
  ASSERT_TRUE(s) << s.error();
  const std::string truth = Slurp(root_ / "out/truth.csv");
  EXPECT_EQ(truth.substr(0, truth.find('\n')), "t_s,x_m,y_m,yaw_rad,speed_mps,lat_deg,lon_deg");
  EXPECT_NE(truth.find("1700000000.040000,0.0000,0.0000,0.00000,1.0000,32.765534700,35.013636200"), std::string::npos)
      << truth.substr(0, 300);
  const std::string toml = Slurp(root_ / "out/rimodo.toml");
  EXPECT_NE(toml.find("radius_m = 0.3\n"), std::string::npos) << toml;
  EXPECT_NE(toml.find("gyro_rate_hz = 120.0"), std::string::npos);
  EXPECT_NE(toml.find("use_compass = false"), std::string::npos);
  EXPECT_GE(s->speedometer_scale, 1.01);
  EXPECT_LE(s->speedometer_scale, 1.03);
}

TEST_F(WidImport, GivesTheSameBytesForTheSameSeedAndOtherGnssForAnother) {
  ASSERT_TRUE(Import("a", 5));
  ASSERT_TRUE(Import("b", 5));
  ASSERT_TRUE(Import("c", 6));
  EXPECT_EQ(Slurp(root_ / "a/input.log"), Slurp(root_ / "b/input.log"));
  EXPECT_NE(Slurp(root_ / "a/input.log"), Slurp(root_ / "c/input.log"));
}

TEST_F(WidImport, RefusesAFileWithoutAColumnItNeedsNamingTheFile) {
  std::ofstream(root_ / "trial/gnss.csv") << "t_s,lat_deg\n0.04,32.7\n";
  auto s = Import("out");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("gnss.csv"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("lon_deg"), std::string::npos) << s.error();
}

TEST_F(WidImport, RefusesARowThatIsNotNumbersNamingFileAndLine) {
  std::ofstream(root_ / "trial/truth.csv", std::ios::app) << "2.5,x,0,0,1,0,2,1\n";
  auto s = Import("out");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("truth.csv:13"), std::string::npos) << s.error();
}

}  // namespace
}  // namespace rimodo::sim

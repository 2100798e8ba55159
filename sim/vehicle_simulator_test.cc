#include "sim/vehicle_simulator.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <GeographicLib/LocalCartesian.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "dbc/database.h"
#include "sim/recording.h"

namespace rimodo::sim {
namespace {

TEST(VehicleSimulator, HuskyLoopStartsAndEndsStillAndClosesTheLoop) {
  const VehicleSimulator v(FindScenario("husky-loop").value());
  const auto& s = v.states();
  EXPECT_EQ(s.front().speed_mps, 0.0);
  EXPECT_EQ(s.back().speed_mps, 0.0);
  EXPECT_EQ(v.At(3.9).speed_mps, 0.0);  // still for the bias window
  EXPECT_NEAR(s.back().x_m, 0.0, 0.05);
  EXPECT_NEAR(s.back().y_m, 0.0, 0.05);
  EXPECT_NEAR(s.back().yaw_rad, 2.0 * M_PI, 1e-3);
  double vmax = 0.0;
  for (const auto& st : s) vmax = std::max(vmax, st.speed_mps);
  EXPECT_NEAR(vmax, 1.5, 1e-9);
}

TEST(VehicleSimulator, WheelSpeedsDifferByTrackTimesYawRate) {
  const VehicleSimulator v(FindScenario("husky-short").value());
  int turning = 0;
  for (const auto& st : v.states()) {
    EXPECT_NEAR(st.right_mps - st.left_mps, 0.555 * st.yaw_rate_radps, 1e-9);
    EXPECT_NEAR(0.5 * (st.right_mps + st.left_mps), st.speed_mps, 1e-9);
    turning += st.yaw_rate_radps > 0.1;
  }
  EXPECT_GT(turning, 1000);
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Recording, TheSameSeedGivesTheSameBytesAndAnotherSeedOthers) {
  auto rimodo = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc");
  auto vehicle = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc");
  ASSERT_TRUE(rimodo && vehicle);
  const auto base = std::filesystem::temp_directory_path() / ("rimodo_recording_test_" + std::to_string(getpid()));
  const Scenario sc = FindScenario("husky-short").value();
  RecordingOptions o;
  o.seed = 5;
  ASSERT_TRUE(WriteRecording(sc, o, *rimodo, *vehicle, base / "a"));
  ASSERT_TRUE(WriteRecording(sc, o, *rimodo, *vehicle, base / "b"));
  o.seed = 6;
  auto summary = WriteRecording(sc, o, *rimodo, *vehicle, base / "c");
  ASSERT_TRUE(summary);
  const std::string a = Slurp(base / "a" / "input.log");
  EXPECT_GT(a.size(), 100000u);
  EXPECT_EQ(a, Slurp(base / "b" / "input.log"));
  EXPECT_NE(a, Slurp(base / "c" / "input.log"));
  // The motion does not depend on the seed; the sensors' true biases and radii do.
  auto motion = [](const std::string& csv) {
    std::string out, line;
    std::istringstream in(csv);
    while (std::getline(in, line)) {
      size_t pos = 0;
      for (int i = 0; i < 7 && pos != std::string::npos; ++i) pos = line.find(',', pos + 1);
      out += line.substr(0, pos) + "\n";
    }
    return out;
  };
  const std::string truth_a = Slurp(base / "a" / "truth.csv"), truth_c = Slurp(base / "c" / "truth.csv");
  EXPECT_TRUE(motion(truth_a) == motion(truth_c));
  EXPECT_FALSE(truth_a == truth_c);
  EXPECT_EQ(truth_a.rfind("t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,yaw_rate_radps,bias_l_radps,", 0), 0u);
  EXPECT_GT(summary->gyro_samples_lost, 0u);
  std::filesystem::remove_all(base);
}

TEST(Recording, TruthRowsEndWithTheirLatitudeAndLongitudeWhichConvertBackToXAndY) {
  auto rimodo = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc");
  auto vehicle = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc");
  ASSERT_TRUE(rimodo && vehicle);
  const auto dir = std::filesystem::temp_directory_path() / ("rimodo_truth_latlon_test_" + std::to_string(getpid()));
  const Scenario sc = FindScenario("husky-short").value();
  ASSERT_TRUE(WriteRecording(sc, RecordingOptions{}, *rimodo, *vehicle, dir));
  std::ifstream in(dir / "truth.csv");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  // The existing columns keep their order; the two new ones come last.
  EXPECT_EQ(line, "t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,yaw_rate_radps,bias_l_radps,bias_r_radps,"
                  "radius_l_m,radius_r_m,lat_deg,lon_deg");
  const GeographicLib::LocalCartesian enu(sc.origin_lat_deg, sc.origin_lon_deg, 0.0);
  int rows = 0;
  double max_back_m = 0.0, max_reach_m = 0.0;
  while (std::getline(in, line)) {
    double c[14];
    int used = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf%n", &c[0], &c[1], &c[2],
                          &c[3], &c[4], &c[5], &c[6], &c[7], &c[8], &c[9], &c[10], &c[11], &c[12], &c[13], &used),
              14)
        << line;
    EXPECT_EQ(static_cast<size_t>(used), line.size()) << "nothing after lon_deg: " << line;
    const double lat = c[12], lon = c[13];
    if (rows == 0) {
      // The drive starts at the scenario's origin.
      EXPECT_NEAR(c[1], 0.0, 1e-9);
      EXPECT_NEAR(c[2], 0.0, 1e-9);
      EXPECT_NEAR(lat, sc.origin_lat_deg, 1e-7);
      EXPECT_NEAR(lon, sc.origin_lon_deg, 1e-7);
    }
    double x, y, z;
    enu.Forward(lat, lon, 0.0, x, y, z);
    // 9 decimals of a degree are 0.1 mm; x and y are written to 0.1 mm.
    max_back_m = std::max(max_back_m, std::hypot(x - c[1], y - c[2]));
    max_reach_m = std::max(max_reach_m, std::hypot(c[1], c[2]));
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_GT(max_reach_m, 10.0) << "the drive moves, so the check covers more than the origin";
  EXPECT_LT(max_back_m, 2e-4);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rimodo::sim

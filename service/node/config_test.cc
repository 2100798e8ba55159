#include "service/node/config.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dbc/secoc.h"

namespace rimodo::service {
namespace {

TEST(Config, TheExampleConfigLoadsWithItsDocumentedDefaults) {
  auto c = LoadConfig(RIMODO_SOURCE_DIR "/deploy/rimodo.toml");
  ASSERT_TRUE(c) << c.error();
  const ServiceConfig defaults;
  EXPECT_EQ(c->interfaces, defaults.interfaces);
  EXPECT_EQ(c->output_interface, defaults.output_interface);
  EXPECT_EQ(c->estimator.left.radius_m, defaults.estimator.left.radius_m);
  EXPECT_EQ(c->estimator.right.axle_sign, -1);
  EXPECT_EQ(c->estimator.track_m, defaults.estimator.track_m);
  EXPECT_EQ(c->speed_rate_hz, 100.0);
}

TEST(Config, TheExampleControlConfigLoadsWithItsDocumentedDefaults) {
  auto c = LoadConfig(RIMODO_SOURCE_DIR "/deploy/rimodo-control.toml");
  ASSERT_TRUE(c) << c.error();
  const ServiceConfig d;
  EXPECT_EQ(c->control_speed_source, "rimodo");
  EXPECT_EQ(c->control_rate_hz, d.control_rate_hz);
  EXPECT_EQ(c->control.cruise.kp, d.control.cruise.kp);
  EXPECT_EQ(c->control.cruise.model.throttle.force_n, d.control.cruise.model.throttle.force_n);
  EXPECT_EQ(c->control.gate.ramp_decel_mps2, d.control.gate.ramp_decel_mps2);
  EXPECT_NEAR(c->control.trajectory.max_steer_rad, d.control.trajectory.max_steer_rad, 1e-3);  // written in degrees
  EXPECT_EQ(c->control.trajectory.wheelbase_m, d.control.trajectory.wheelbase_m);
}

TEST(Config, ABadControllerSettingNamesItsField) {
  auto gains = ParseConfig("[cruise]\nkp = [0.5, 0.4]\n", "c.toml");
  ASSERT_FALSE(gains);
  EXPECT_NE(gains.error().find("cruise.kp"), std::string::npos) << gains.error();
  auto source = ParseConfig("[control]\nspeed_source = \"gps\"\n", "c.toml");
  ASSERT_FALSE(source);
  EXPECT_NE(source.error().find("control.speed_source"), std::string::npos) << source.error();
  auto map = ParseConfig("[longitudinal]\nbrake_pct = [0.0, 50.0]\nbrake_force_n = [0.0, -1.0]\n", "c.toml");
  ASSERT_FALSE(map);
  EXPECT_NE(map.error().find("longitudinal.brake_force_n"), std::string::npos) << map.error();
  auto numbers = ParseConfig("[cruise]\nki = [\"a\"]\n", "c.toml");
  ASSERT_FALSE(numbers);
  EXPECT_NE(numbers.error().find("an array of numbers"), std::string::npos) << numbers.error();
}

TEST(Config, AnUnknownKeyIsAnErrorWithItsLine) {
  auto c = ParseConfig("[can]\ninterfaces = [\"vcan0\"]\n\n[wheels.left]\nradius = 0.3\n", "x.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("x.toml:5"), std::string::npos) << c.error();
  EXPECT_NE(c.error().find("unknown key wheels.left.radius"), std::string::npos) << c.error();
}

TEST(Config, TheHeadingSourceFusedCombinesTheSensorsAndAnUnknownOneListsTheChoices) {
  auto fused = ParseConfig("[heading]\nsource = \"fused\"\n", "c.toml");
  ASSERT_TRUE(fused) << fused.error();
  EXPECT_EQ(fused->estimator.heading, estimator::HeadingSource::kFused);
  auto bad = ParseConfig("[heading]\nsource = \"ins\"\n", "c.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("wheel_gyro, yaw_rate, fused"), std::string::npos) << bad.error();
}

TEST(Config, AValueOfTheWrongTypeNamesTheKey) {
  auto c = ParseConfig("[vehicle]\ntrack_m = \"wide\"\n", "x.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("vehicle.track_m must be a number"), std::string::npos) << c.error();
}

TEST(Config, AnOutOfRangeValueNamesTheField) {
  auto c = ParseConfig("[wheels.right]\naxle_sign = 2\n", "x.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("wheels.right.axle_sign"), std::string::npos) << c.error();
}

TEST(Config, ATomlSyntaxErrorGivesFileLineAndColumn) {
  auto c = ParseConfig("[can\n", "bad.toml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().rfind("bad.toml:1:", 0), 0u) << c.error();
}

TEST(Config, RefusesSafetyThresholdsThatWouldDisableFaultDetection) {
  // Issue 16's case: every threshold set to 1e9 used to be accepted, and detection was off.
  for (const char* key : {"[health]\ntimeout_periods", "[health]\nmax_bad_frames", "[fusion]\ndisagree_margin_kph",
                          "[fusion]\ndisagree_time_s", "[wheels]\ndisagree_sigma", "[wheels]\ndisagree_time_s",
                          "[localization]\ngate_chi2", "[estimator]\nwheel_timeout_s", "[estimator]\nspeedometer_timeout_s"}) {
    const std::string text = std::string(key) + " = " + (std::string(key).find("max_bad") != std::string::npos ? "1000000000" : "1e9") + "\n";
    auto c = ParseConfig(text, "x.toml");
    ASSERT_FALSE(c) << key;
    EXPECT_EQ(c.kind(), ErrorKind::kConfig);
    const std::string name = std::string(key).substr(1, std::string(key).find(']') - 1) + "." +
                             std::string(key).substr(std::string(key).find('\n') + 1);
    EXPECT_NE(c.error().find(name + ": must be"), std::string::npos) << c.error();  // its range, not an unknown key
  }
}

TEST(SecOcKeyFile, IsReadOnlyWhenOthersCannotReadItAndTheErrorSaysHowToFixIt) {
  const auto dir = std::filesystem::temp_directory_path() / ("rimodo-key-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto key = dir / "secoc.key";
  std::ofstream(key) << "000102030405060708090a0b0c0d0e0f\n";
  ::chmod(key.c_str(), 0644);
  auto open = LoadSecOcKey("secoc.key", dir);
  ASSERT_FALSE(open);
  EXPECT_EQ(open.kind(), ErrorKind::kConfig);
  EXPECT_NE(open.error().find("mode 0644"), std::string::npos) << open.error();
  EXPECT_NE(open.error().find("chmod 600"), std::string::npos) << open.error();
  ::chmod(key.c_str(), 0600);
  auto loaded = LoadSecOcKey("secoc.key", dir);  // relative to the config's directory
  ASSERT_TRUE(loaded) << loaded.error();
  ASSERT_TRUE(loaded->has_value());
  EXPECT_EQ((**loaded)[15], 0x0F);
  EXPECT_FALSE(LoadSecOcKey("", dir)->has_value());
  EXPECT_EQ(**LoadSecOcKey("demo", dir), dbc::kDemoSecOcKey);
  std::ofstream(key, std::ios::trunc) << "not a key\n";
  EXPECT_FALSE(LoadSecOcKey(key.string(), "/"));
  // systemd's LoadCredential=: the file in $CREDENTIALS_DIRECTORY.
  ::unsetenv("CREDENTIALS_DIRECTORY");
  auto no_dir = LoadSecOcKey("credential:secoc.key", dir);
  ASSERT_FALSE(no_dir);
  EXPECT_NE(no_dir.error().find("CREDENTIALS_DIRECTORY"), std::string::npos) << no_dir.error();
  std::ofstream(key, std::ios::trunc) << "000102030405060708090a0b0c0d0e0f";
  ::setenv("CREDENTIALS_DIRECTORY", dir.c_str(), 1);
  EXPECT_TRUE(LoadSecOcKey("credential:secoc.key", "/"));
  ::unsetenv("CREDENTIALS_DIRECTORY");
  std::filesystem::remove_all(dir);
}

TEST(SecOcConfig, RequireWithoutAKeyIsAConfigErrorNamingTheKey) {
  auto c = ParseConfig("[security]\nrequire = true\n", "t.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("security.require"), std::string::npos) << c.error();
  EXPECT_TRUE(ParseConfig("[security]\nrequire = true\nkey_file = \"demo\"\n", "t.toml"));
}

TEST(ParseConfig, RefusesANonAsciiCharacterWithItsLineBeforeTomlppSeesIt) {
  // "[cann]\nimterfaces \u00C6peedometer...": config_fuzzer's find, undefined behaviour in toml++ 3.2.0.
  auto c = ParseConfig("[can]\ninterfaces = [\"can0\"]\n# \xC3\x86\n", "t.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("t.toml:3: a non-ASCII character"), std::string::npos) << c.error();
  EXPECT_TRUE(ParseConfig("[can]\ninterfaces = [\"can0\"]\n", "t.toml"));
}

}  // namespace
}  // namespace rimodo::service

// rimodo eval on a hand-made output log and truth: the frame of RIMODO_ORIGIN is honoured.
#include <GeographicLib/LocalCartesian.hpp>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "estimator/local_frame.h"
#include "service/node/builtin_dbc.h"
#include "service/tools/tool_commands.h"

namespace rimodo::service {
namespace {

using ::testing::HasSubstr;

constexpr double kLat0 = 22.3149, kLon0 = 87.3105;  // the truth's ENU origin
constexpr int64_t kEpochNs = 1'700'000'000'000'000'000LL;

// The truth drives 20 m at 1 m/s, yaw 0.5 rad (ENU), from its origin.
struct Drive {
  static double X(double t) { return t * std::cos(0.5); }
  static double Y(double t) { return t * std::sin(0.5); }
  static constexpr double kYaw = 0.5, kDuration = 20.0;
};

class EvalOfAHandMadeLog : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rimodo_eval_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    std::ofstream full(dir_ / "truth.csv"), old(dir_ / "old_truth.csv");
    full << "t_s,x_m,y_m,yaw_rad,speed_mps,left_mps,right_mps,yaw_rate_radps,bias_l_radps,bias_r_radps,radius_l_m,"
            "radius_r_m,lat_deg,lon_deg\n";
    old << "t_s,x_m,y_m,yaw_rad,speed_mps\n";
    char line[256];
    for (int k = 0; k * 0.01 <= Drive::kDuration + 1e-9; ++k) {
      const double t = 0.01 * k;
      double lat, lon, h;
      enu_.Reverse(Drive::X(t), Drive::Y(t), 0.0, lat, lon, h);
      std::snprintf(line, sizeof(line), "%.6f,%.4f,%.4f,%.5f,1.0000", 1.7e9 + t, Drive::X(t), Drive::Y(t), Drive::kYaw);
      full << line;
      old << line << "\n";
      std::snprintf(line, sizeof(line), ",1,1,0,0,0,0.165,0.165,%.9f,%.9f\n", lat, lon);
      full << line;
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // An output log whose pose is the truth in `frame` (nullptr: as the truth has it, the start frame),
  // announced by RIMODO_ORIGIN as valid or not.
  // turn_rad turns a start-frame pose about the start (dead reckoning that began with a wrong heading).
  std::filesystem::path WriteOutput(const std::string& name, const estimator::LocalFrame* frame, bool origin_valid,
                                    double turn_rad = 0.0, double odom_drift_per_m = -1.0, double until_s = 1e9) {
    auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc").value();
    can::MessageCodec codec(db);
    auto writer = can::CandumpWriter::Create(dir_ / name).value();
    for (int k = 0; k * 0.01 <= std::min(Drive::kDuration, until_s) + 1e-9; ++k) {
      const double t = 0.01 * k;
      const int64_t t_ns = kEpochNs + static_cast<int64_t>(k) * 10'000'000LL;
      if (k % 100 == 0) {
        std::map<std::string, double> v{{"VALID", origin_valid ? 1.0 : 0.0}};
        if (origin_valid) {
          v = {{"VALID", 1.0}, {"ZONE", static_cast<double>(frame->zone())}, {"NORTHP", frame->northp() ? 1.0 : 0.0},
               {"LAT_DEG", frame->lat0_deg()}, {"LON_DEG", frame->lon0_deg()}};
        }
        writer.Write({t_ns, "can0", codec.Encode("RIMODO_ORIGIN", v).value()});
      }
      writer.Write({t_ns, "can0", codec.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.0}, {"VALID", 1.0}}).value()});
      if (k % 2 != 0) continue;
      if (odom_drift_per_m >= 0.0) {
        // The odom frame: x along the start heading; a lateral error growing as drift * s^2.
        const double s_m = t, y_err = odom_drift_per_m * s_m * s_m;
        writer.Write({t_ns, "can0", codec.Encode("RIMODO_ODOM", {{"X_M", s_m}, {"Y_M", y_err}, {"VALID", 1.0}}).value()});
      }
      double x = Drive::X(t), y = Drive::Y(t), yaw = Drive::kYaw;
      if (turn_rad != 0.0) {
        const double c = std::cos(turn_rad), sn = std::sin(turn_rad);
        const double tx = c * x - sn * y, ty = sn * x + c * y;
        x = tx;
        y = ty;
        yaw += turn_rad;
      }
      if (frame != nullptr) {
        double lat, lon, h;
        enu_.Reverse(x, y, 0.0, lat, lon, h);
        const auto p = frame->ToLocal(lat, lon).value();
        x = p.x();
        y = p.y();
        yaw += frame->ConvergenceRad(lat, lon).value();
      }
      writer.Write({t_ns, "can0",
                    codec.Encode("RIMODO_POSE", {{"X_M", x}, {"Y_M", y}, {"YAW_RAD", yaw}, {"VALID", 1.0}}).value()});
    }
    EXPECT_TRUE(writer.Close().ok());
    return dir_ / name;
  }

  // RunEval's exit code and what it printed.
  std::pair<int, std::string> Eval(const std::filesystem::path& truth, const std::filesystem::path& log, bool json,
                                   double align_start_m = 0.0, const std::filesystem::path& gnss_log = {},
                                   double window_from_s = 0.0, double window_to_s = 0.0) {
    EvalOptions o;
    o.window_from_s = window_from_s;
    o.window_to_s = window_to_s;
    o.gnss_log = gnss_log;
    o.align_start_m = align_start_m;
    o.truth_csv = truth;
    o.output_log = log;
    o.json = json;
    ::testing::internal::CaptureStdout();
    const int rc = RunEval(o);
    std::fflush(stdout);
    return {rc, ::testing::internal::GetCapturedStdout()};
  }

  // The JSON object: the output's last line (a warning may come before it).
  static nlohmann::json LastLine(const std::string& out) {
    std::string text = out;
    while (!text.empty() && text.back() == '\n') text.pop_back();
    return nlohmann::json::parse(text.substr(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1), nullptr, false);
  }
  static double JsonNumber(const std::string& json, const std::string& key) {
    const nlohmann::json j = LastLine(json);
    if (j.is_discarded() || !j.contains(key) || !j[key].is_number()) return NAN;
    return j[key].get<double>();
  }
  static std::string JsonString(const std::string& json, const std::string& key) {
    const nlohmann::json j = LastLine(json);
    if (j.is_discarded() || !j.contains(key)) return "<missing>";
    return j[key].is_string() ? j[key].get<std::string>() : j[key].dump();
  }

  // A frame ~80 m north-east of the truth's origin, its lat/lon as RIMODO_ORIGIN carries them (1e-7 deg).
  static estimator::LocalFrame OriginFrame() {
    return estimator::LocalFrame::At(std::round((kLat0 + 0.0007) * 1e7) / 1e7, std::round((kLon0 + 0.0004) * 1e7) / 1e7)
        .value();
  }

  const GeographicLib::LocalCartesian enu_{kLat0, kLon0, 0.0};
  std::filesystem::path dir_;
};

TEST_F(EvalOfAHandMadeLog, ScoresAPoseInTheOriginsFrameAgainstTheTruthPutInThatFrame) {
  const estimator::LocalFrame frame = OriginFrame();
  const auto [rc, out] = Eval(dir_ / "truth.csv", WriteOutput("out.log", &frame, true), true);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_LT(JsonNumber(out, "position_rmse_m"), 0.002) << out;
  EXPECT_LT(JsonNumber(out, "yaw_rmse_rad"), 2e-4) << out;
  EXPECT_LT(JsonNumber(out, "speed_rmse_mps"), 1e-3) << out;
  EXPECT_EQ(JsonString(out, "frame"), "utm 45n 22.3156000 87.3109000");
}

TEST_F(EvalOfAHandMadeLog, FailsWithTheInputDataCodeOnAMalformedLogLine) {
  const estimator::LocalFrame frame = OriginFrame();
  const std::filesystem::path good = WriteOutput("out.log", &frame, true);
  std::ifstream in(good);
  std::ofstream bad(dir_ / "bad.log");
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) bad << (n == 5 ? "(1700000000.000000) can0 1234#00" : line) << '\n';
  bad.close();
  EXPECT_EQ(Eval(dir_ / "truth.csv", dir_ / "bad.log", true).first, ExitCode(ErrorKind::kInput));
  EXPECT_EQ(Eval(dir_ / "truth.csv", good, true).first, 0);
}

// An input log with GNSS_FIX at 5 Hz, each fix `north_m` north of the truth.
std::filesystem::path WriteFixes(const std::filesystem::path& path, const GeographicLib::LocalCartesian& enu, double north_m) {
  auto db = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc").value();
  can::MessageCodec codec(db);
  auto writer = can::CandumpWriter::Create(path).value();
  for (int k = 0; k * 0.2 <= Drive::kDuration + 1e-9; ++k) {
    const double t = 0.2 * k;
    double lat, lon, h;
    enu.Reverse(Drive::X(t), Drive::Y(t) + north_m, 0.0, lat, lon, h);
    writer.Write({kEpochNs + static_cast<int64_t>(k) * 200'000'000LL, "can0",
                  codec.Encode("GNSS_FIX", {{"LAT_DEG", lat}, {"LON_DEG", lon}}).value()});
  }
  EXPECT_TRUE(writer.Close().ok());
  return path;
}

TEST_F(EvalOfAHandMadeLog, ScoresTheReceiversFixesAloneInThePosesFrameWhenGivenTheInputLog) {
  const estimator::LocalFrame frame = OriginFrame();
  const std::filesystem::path out_log = WriteOutput("out.log", &frame, true);
  const auto [rc, out] = Eval(dir_ / "truth.csv", out_log, true, 0.0, WriteFixes(dir_ / "in.log", enu_, 3.0));
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NEAR(JsonNumber(out, "gnss_rmse_m"), 3.0, 0.02) << out;
  EXPECT_LT(JsonNumber(out, "position_rmse_m"), 0.002) << out;
  const auto [rc2, text] = Eval(dir_ / "truth.csv", out_log, false, 0.0, dir_ / "in.log");
  EXPECT_THAT(text, HasSubstr("GNSS alone RMSE         2.99"));
  // Without the origin's frame the fixes cannot be put next to the pose.
  EXPECT_EQ(Eval(dir_ / "truth.csv", WriteOutput("start.log", nullptr, false), true, 0.0, dir_ / "in.log").first,
            ExitCode(ErrorKind::kInput));
}

TEST_F(EvalOfAHandMadeLog, PrintsTheFrameItScoredIn) {
  const estimator::LocalFrame frame = OriginFrame();
  const auto [rc, out] = Eval(dir_ / "truth.csv", WriteOutput("out.log", &frame, true), false);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_THAT(out, HasSubstr("frame                UTM 45n about 22.3156000, 87.3109000 (RIMODO_ORIGIN)"));
  const auto [rc2, out2] = Eval(dir_ / "truth.csv", WriteOutput("start.log", nullptr, false), false);
  ASSERT_EQ(rc2, 0) << out2;
  EXPECT_THAT(out2, HasSubstr("frame                start point (no valid RIMODO_ORIGIN)"));
}

TEST_F(EvalOfAHandMadeLog, WithoutAValidOriginScoresInTheStartFrameAsBefore) {
  const auto [rc, out] = Eval(dir_ / "truth.csv", WriteOutput("start.log", nullptr, false), true);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_LT(JsonNumber(out, "position_rmse_m"), 0.002) << out;
  EXPECT_LT(JsonNumber(out, "yaw_rmse_rad"), 2e-4) << out;
  EXPECT_EQ(JsonString(out, "frame"), "start");
  // The truth without lat/lon still works there.
  const auto [rc_old, out_old] = Eval(dir_ / "old_truth.csv", dir_ / "start.log", true);
  ASSERT_EQ(rc_old, 0) << out_old;
  EXPECT_LT(JsonNumber(out_old, "position_rmse_m"), 0.002) << out_old;
}

TEST_F(EvalOfAHandMadeLog, ScoringTheOriginsFrameAsTheStartFrameWouldBeMetresOff) {
  // The same local-frame pose announced as the start frame: the origin's 80 m offset shows.
  const estimator::LocalFrame frame = OriginFrame();
  const auto [rc, out] = Eval(dir_ / "truth.csv", WriteOutput("unannounced.log", &frame, false), true);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_GT(JsonNumber(out, "position_rmse_m"), 50.0) << out;
}

TEST_F(EvalOfAHandMadeLog, FailsWhenTheOriginIsValidButTheTruthHasNoLatLon) {
  const estimator::LocalFrame frame = OriginFrame();
  const auto [rc, out] = Eval(dir_ / "old_truth.csv", WriteOutput("out.log", &frame, true), true);
  EXPECT_EQ(rc, ExitCode(ErrorKind::kInput)) << out;
  EXPECT_THAT(out, HasSubstr("old_truth.csv has no lat_deg,lon_deg columns"));  // the logger writes to stdout here
}

TEST_F(EvalOfAHandMadeLog, TurnsAStartFrameTrackOntoTheTruthByItsFirstMetresWhenAsked) {
  // Dead reckoning that started 0.5 rad off (no compass): metres off as written, exact once aligned.
  const std::filesystem::path log = WriteOutput("turned.log", nullptr, false, -0.5);
  const auto [rc, out] = Eval(dir_ / "truth.csv", log, true);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_GT(JsonNumber(out, "position_rmse_m"), 2.0) << out;
  const auto [rc2, out2] = Eval(dir_ / "truth.csv", log, true, 5.0);
  ASSERT_EQ(rc2, 0) << out2;
  EXPECT_LT(JsonNumber(out2, "position_rmse_m"), 0.01) << out2;
  EXPECT_LT(JsonNumber(out2, "yaw_rmse_rad"), 1e-3) << out2;
  EXPECT_EQ(JsonString(out2, "frame"), "start aligned");
  // A track that never moves that far cannot be aligned: an error, not a silent score.
  EXPECT_EQ(Eval(dir_ / "truth.csv", log, true, 500.0).first, ExitCode(ErrorKind::kInput));
}

TEST_F(EvalOfAHandMadeLog, ScoresTheOdomDriftAfterTurningItsStartOntoTheTruth) {
  // Odom in its own frame (x along the start heading, not the truth's 0.5 rad), drifting left by
  // 0.002 s^2: after the chord of its first 5 m is turned onto the truth, what is left at 20 m is
  // 0.8 - 20 * 0.01 = 0.6 m, 3 % of the distance.
  const std::filesystem::path log = WriteOutput("odom.log", nullptr, false, 0.0, 0.002);
  const auto [rc, out] = Eval(dir_ / "truth.csv", log, true, 5.0);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_GT(JsonNumber(out, "odom_valid"), 900.0) << out;
  EXPECT_NEAR(JsonNumber(out, "odom_final_error_pct"), 3.0, 0.3) << out;
  EXPECT_GE(JsonNumber(out, "odom_max_error_pct"), JsonNumber(out, "odom_final_error_pct"));
  // Without RIMODO_ODOM: nothing scored, and said so.
  const auto [rc2, out2] = Eval(dir_ / "truth.csv", WriteOutput("no_odom.log", nullptr, false), true, 5.0);
  ASSERT_EQ(rc2, 0) << out2;
  EXPECT_EQ(JsonString(out2, "odom_final_error_pct"), "null");
}

TEST_F(EvalOfAHandMadeLog, ScoresThePosesDriftOverAWindowAsAShareOfTheDistanceDrivenInIt) {
  // Turned 0.5 rad about the start, the pose is 2 sin(0.25) s metres off after s metres: over
  // 5-15 s (10 m at 1 m/s) it grows from 2.47 to 7.42 m, 49.5 % of the distance.
  const std::filesystem::path log = WriteOutput("turned.log", nullptr, false, -0.5);
  const auto [rc, out] = Eval(dir_ / "truth.csv", log, true, 0.0, {}, 5.0, 15.0);
  ASSERT_EQ(rc, 0) << out;
  const double k = 2.0 * std::sin(0.25);
  EXPECT_NEAR(JsonNumber(out, "window_start_error_m"), 5.0 * k, 0.02) << out;
  EXPECT_NEAR(JsonNumber(out, "window_max_error_m"), 15.0 * k, 0.02) << out;
  EXPECT_NEAR(JsonNumber(out, "window_distance_m"), 10.0, 0.02) << out;
  // The error keeps its direction here, so its change from the start is the growth: 4.95 m.
  EXPECT_NEAR(JsonNumber(out, "window_drift_m"), 10.0 * k, 0.02) << out;
  EXPECT_NEAR(JsonNumber(out, "window_drift_pct"), 100.0 * k, 0.3) << out;
  const auto [rc_text, text] = Eval(dir_ / "truth.csv", log, false, 0.0, {}, 5.0, 15.0);
  ASSERT_EQ(rc_text, 0) << text;
  EXPECT_THAT(text, HasSubstr("window 5.0-15.0 s"));
  // A window the output never reaches is an error, not an empty score.
  EXPECT_EQ(Eval(dir_ / "truth.csv", log, true, 0.0, {}, 100.0, 160.0).first, ExitCode(ErrorKind::kInput));
}

TEST_F(EvalOfAHandMadeLog, ScoresAnOutputThatCoversHalfTheTruthOverThatHalfAndSaysSo) {
  const estimator::LocalFrame frame = OriginFrame();
  const std::filesystem::path log = WriteOutput("half.log", &frame, true, 0.0, -1.0, 10.0);
  const auto [rc, out] = Eval(dir_ / "truth.csv", log, true);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NEAR(JsonNumber(out, "coverage"), 0.5, 0.01) << out;
  EXPECT_NEAR(JsonNumber(out, "distance_m"), 10.0, 0.05) << out;  // the half it covers, not all 20 m
  const auto [rc_text, text] = Eval(dir_ / "truth.csv", log, false);
  EXPECT_THAT(text, HasSubstr("coverage                   50 % of the truth's time"));
  const auto [rc_full, full] = Eval(dir_ / "truth.csv", WriteOutput("full.log", &frame, true), false);
  EXPECT_THAT(full, ::testing::Not(HasSubstr("coverage")));
}

// A bus recording: the input's frames and rimodo's output as canplayer and candump would have
// them, every time shifted by the time of play; the input's first `lost` frames never made it.
std::filesystem::path WriteBusRecording(const std::filesystem::path& path, const std::filesystem::path& input,
                                        const std::filesystem::path& output, int64_t shift_ns, int lost) {
  std::vector<can::TimedFrame> frames;
  for (const auto& [log, skip] : {std::pair{input, lost}, std::pair{output, 0}}) {
    auto reader = can::CandumpReader::Open(log).value();
    int n = 0;
    while (auto f = reader.Next()) {
      if (n++ < skip) continue;
      f->t_ns += shift_ns;
      frames.push_back(*f);
    }
  }
  std::stable_sort(frames.begin(), frames.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  auto writer = can::CandumpWriter::Create(path).value();
  for (const auto& f : frames) writer.Write(f);
  EXPECT_TRUE(writer.Close().ok());
  return path;
}

TEST_F(EvalOfAHandMadeLog, AlignsABusRecordingsClockByTheWholeInputLogEvenWithItsFirstFrameLost) {
  const estimator::LocalFrame frame = OriginFrame();
  const std::filesystem::path input = WriteFixes(dir_ / "in.log", enu_, 3.0);
  const std::filesystem::path output = WriteOutput("out.log", &frame, true);
  const int64_t shift_ns = 1'234'567'000'000LL;
  const std::filesystem::path bus = WriteBusRecording(dir_ / "bus.log", input, output, shift_ns, 1);
  EvalOptions o;
  o.truth_csv = dir_ / "truth.csv";
  o.output_log = bus;
  o.input_log = input;
  o.json = true;
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(RunEval(o), 0);
  std::fflush(stdout);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NEAR(JsonNumber(out, "clock_offset_s"), 1234.567, 1e-6) << out;
  EXPECT_EQ(JsonNumber(out, "input_frames_found"), JsonNumber(out, "input_frames_distinct") - 1) << out;
  EXPECT_LT(JsonNumber(out, "position_rmse_m"), 0.002) << out;
  // A recording of another drive has none of the input's frames: an error, not a wrong clock.
  o.output_log = output;
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(RunEval(o), ExitCode(ErrorKind::kInput));
  ::testing::internal::GetCapturedStdout();
}

}  // namespace
}  // namespace rimodo::service

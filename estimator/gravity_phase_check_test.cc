#include "estimator/gravity_phase_check.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace rimodo::estimator {
namespace {

using Verdict = GravityPhaseCheck::Verdict;

constexpr double kG = 9.81;

TimeNs Ns(double t_s) { return static_cast<TimeNs>(std::llround(t_s * 1e9)); }

// The wheel's spin (rad/s, + forward) from a car's acceleration profile on a 0.3 m wheel, with a
// jerk of 4 m/s^3: 1 s standing, 2 m/s^2 (to 30 rad/s at 6 s), cruising, -2 m/s^2 from 9.5 s
// (to 10 rad/s at 13 s), 2 s on.
struct Profile {
  struct Segment {
    double duration_s, accel_from_mps2, accel_to_mps2;
  };
  double radius_m = 0.3;
  std::vector<Segment> segments{{1.0, 0, 0},  {0.5, 0, 2},   {4.0, 2, 2},   {0.5, 2, 0}, {3.5, 0, 0},
                                {0.5, 0, -2}, {2.5, -2, -2}, {0.5, -2, 0}, {2.0, 0, 0}};
  double omega0_radps = 0.0;
  double duration_s() const {
    double d = 0.0;
    for (const Segment& s : segments) d += s.duration_s;
    return d;
  }
  // Spin, its angle and the car's acceleration at t.
  void At(double t, double& omega, double& angle, double& accel) const {
    omega = omega0_radps;
    angle = 0.0;
    accel = 0.0;
    double t0 = 0.0;
    for (const Segment& s : segments) {
      const double a0 = s.accel_from_mps2 / radius_m;
      const double jerk = (s.accel_to_mps2 - s.accel_from_mps2) / s.duration_s / radius_m;
      const double tau = std::clamp(t - t0, 0.0, s.duration_s);
      angle += omega * tau + a0 * tau * tau / 2.0 + jerk * tau * tau * tau / 6.0;
      omega += a0 * tau + jerk * tau * tau / 2.0;
      if (t >= t0 && t < t0 + s.duration_s) accel = s.accel_from_mps2 + jerk * radius_m * tau;
      t0 += s.duration_s;
    }
  }
};

struct Record {
  double t_s;
  double omega_radps;  // the true spin (+ forward)
  Verdict verdict;
  std::optional<double> rate_error_radps;
};

// A synthetic wheel-rim IMU: its gyro (seeded noise) at gyro_hz, its accelerometer at accel_hz with
// gravity and the car's acceleration turning in the rim plane, the centripetal term -omega^2 r_s on
// x and the tangential alpha r_s on y. axle_sign -1 is a right wheel (its z reads -omega).
struct SyntheticWheel {
  Profile profile;
  double axle_sign = 1.0;
  double sensor_radius_m = 0.12;
  double gyro_hz = 400.0, accel_hz = 125.0;
  double gyro_noise_radps = 0.005, accel_noise_mps2 = 0.3;
  double gyro_delay_s = 0.0, accel_delay_s = 0.0;  // arrival after the stamp (order of delivery)
  // The gyro's reading from the true rate in sensor axes, at t (a fault); identity by default.
  std::function<double(double t, double omega_sensor)> gyro = [](double, double w) { return w; };
  // Stamps whose samples are lost (a gap).
  std::function<bool(double t)> gyro_lost = [](double) { return false; };
  std::function<bool(double t)> accel_lost = [](double) { return false; };
  // Added to the accelerometer's rim-plane reading at t (a bump); none by default.
  std::function<std::complex<double>(double t)> shock = [](double) { return std::complex<double>(); };
  uint32_t seed = 3;

  std::vector<Record> Run(GravityPhaseCheck& check) const {
    struct Event {
      double arrival_s, t_s;
      bool accel;
    };
    std::vector<Event> events;
    const double end = profile.duration_s();
    for (double t = 0.0003; t < end; t += 1.0 / gyro_hz) events.push_back({t + gyro_delay_s, t, false});
    for (double t = 0.0011; t < end; t += 1.0 / accel_hz) events.push_back({t + accel_delay_s, t, true});
    std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.arrival_s < b.arrival_s; });
    std::mt19937 rng(seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    std::vector<Record> out;
    const double alpha_scale = sensor_radius_m / profile.radius_m;
    for (const Event& e : events) {
      double omega, angle, accel;
      profile.At(e.t_s, omega, angle, accel);
      const double theta = axle_sign * angle;  // the sensor's angle about its z
      if (!e.accel) {
        if (gyro_lost(e.t_s)) continue;
        check.AddGyro(Ns(e.t_s), gyro(e.t_s, axle_sign * omega) + gyro_noise_radps * unit(rng));
        continue;
      }
      if (accel_lost(e.t_s)) continue;
      // Gravity (up) and the car's acceleration (forward), fixed in the world, turn backwards in
      // the sensor's axes.
      const std::complex<double> world(accel, kG);
      const std::complex<double> z = world * std::polar(1.0, -theta) +
                                     std::complex<double>(-omega * omega * sensor_radius_m,
                                                          axle_sign * accel * alpha_scale) +
                                     accel_noise_mps2 * std::complex<double>(unit(rng), unit(rng)) + shock(e.t_s);
      check.AddAccel(Ns(e.t_s), z.real(), z.imag());
      out.push_back({e.t_s, omega, check.verdict(), check.rate_error_radps()});
    }
    return out;
  }
};

struct Counts {
  int unknown = 0, agree = 0, disagree = 0;
  double max_abs_error = 0.0;
  int known() const { return agree + disagree; }
};

Counts Count(const std::vector<Record>& records, double from_s, double to_s) {
  Counts c;
  for (const Record& r : records) {
    if (r.t_s < from_s || r.t_s >= to_s) continue;
    if (r.verdict == Verdict::kUnknown) ++c.unknown;
    if (r.verdict == Verdict::kAgree) ++c.agree;
    if (r.verdict == Verdict::kDisagree) ++c.disagree;
    if (r.rate_error_radps) c.max_abs_error = std::max(c.max_abs_error, std::abs(*r.rate_error_radps));
  }
  return c;
}

double FirstDisagreement(const std::vector<Record>& records, double from_s) {
  for (const Record& r : records) {
    if (r.t_s >= from_s && r.verdict == Verdict::kDisagree) return r.t_s;
  }
  return 1e9;
}

double MedianError(const std::vector<Record>& records, double from_s, double to_s) {
  std::vector<double> e;
  for (const Record& r : records) {
    if (r.t_s >= from_s && r.t_s < to_s && r.rate_error_radps) e.push_back(*r.rate_error_radps);
  }
  if (e.empty()) return std::nan("");
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

TEST(GravityPhaseCheck, AgreesWithARightGyroOnEitherSignOfRotationAndEitherOrderOfArrival) {
  for (double sign : {1.0, -1.0}) {
    for (int order = 0; order < 3; ++order) {
      SCOPED_TRACE(testing::Message() << "axle_sign " << sign << ", order " << order);
      SyntheticWheel wheel;
      wheel.axle_sign = sign;
      wheel.gyro_delay_s = order == 1 ? 0.007 : 0.0;   // the accelerometer's sample before the gyro's
      wheel.accel_delay_s = order == 2 ? 0.007 : 0.0;  // the gyro ahead
      GravityPhaseCheck check;
      const auto records = wheel.Run(check);
      // From pulling away (at 1 s; 4 rad/s at 1.6 s) on.
      const Counts c = Count(records, 1.0, wheel.profile.duration_s());
      std::printf("agree: sign %+.0f order %d: %d agree, %d disagree, %d unknown, max |rate error| %.3f rad/s\n", sign,
                  order, c.agree, c.disagree, c.unknown, c.max_abs_error);
      EXPECT_EQ(c.disagree, 0);
      // A verdict on nearly every sample once past 10 rad/s (2.5 s).
      const Counts moving = Count(records, 2.5, wheel.profile.duration_s());
      EXPECT_GE(moving.agree, 0.97 * static_cast<double>(moving.agree + moving.unknown));
      EXPECT_EQ(check.restarts(), 0u);
    }
  }
}

TEST(GravityPhaseCheck, DisagreesWithinAThirdOfASecondWithAGyroReading30PercentTooMuch) {
  for (double sign : {1.0, -1.0}) {
    SCOPED_TRACE(testing::Message() << "axle_sign " << sign);
    SyntheticWheel wheel;
    wheel.axle_sign = sign;
    const double fault_s = 7.5;  // cruising at 30 rad/s from 6 s to 9.5 s
    wheel.gyro = [fault_s](double t, double w) { return t >= fault_s ? 1.3 * w : w; };
    GravityPhaseCheck check;
    const auto records = wheel.Run(check);
    EXPECT_EQ(Count(records, 2.5, fault_s).disagree, 0);
    const double detected_after_s = FirstDisagreement(records, fault_s) - fault_s;
    std::printf("1.3x gyro, sign %+.0f: first disagreement %.3f s after the fault\n", sign, detected_after_s);
    EXPECT_LE(detected_after_s, 0.3);
    // The first disagreement is the fit's centripetal term, which the scaled gyro spoils at once;
    // the check then measures the phase on the plain mean (no verdict for a window at each switch,
    // and again when the fit has learnt the scaled gyro's centripetal slope, 1.5 s on).
    const Counts c = Count(records, fault_s, 9.5);
    std::printf("1.3x gyro, sign %+.0f: after the fault, %d disagree, %d unknown, %d agree\n", sign, c.disagree,
                c.unknown, c.agree);
    EXPECT_EQ(c.agree, 0);
    EXPECT_GE(c.disagree, 0.75 * (c.disagree + c.unknown));
    EXPECT_EQ(Count(records, fault_s + 0.3, fault_s + 1.5).unknown, 0);
    const double median = MedianError(records, fault_s + 0.5, 9.5);
    std::printf("1.3x gyro, sign %+.0f: median rate error %.3f rad/s (0.3 omega = %.3f)\n", sign, median, sign * 9.0);
    EXPECT_NEAR(median, sign * 0.3 * 30.0, 0.1 * 9.0);
    // The whole drive with the wrong scale (accelerating, braking) is never taken for right.
    SyntheticWheel always = wheel;
    always.gyro = [](double, double w) { return 1.3 * w; };
    GravityPhaseCheck check2;
    const auto all = always.Run(check2);
    const Counts a = Count(all, 0.0, wheel.profile.duration_s());
    EXPECT_EQ(a.agree, 0);
    EXPECT_GT(a.disagree, 1000);
  }
}

TEST(GravityPhaseCheck, DisagreesWithAGyroReadingZeroWhileTheAccelerometerTurns) {
  for (double sign : {1.0, -1.0}) {
    SCOPED_TRACE(testing::Message() << "axle_sign " << sign);
    SyntheticWheel wheel;
    wheel.axle_sign = sign;
    const double fault_s = 7.5;
    wheel.gyro = [fault_s](double t, double w) { return t >= fault_s ? 0.0 : w; };
    GravityPhaseCheck check;
    const auto records = wheel.Run(check);
    const double detected_after_s = FirstDisagreement(records, fault_s) - fault_s;
    std::printf("zero gyro, sign %+.0f: first disagreement %.3f s after the fault\n", sign, detected_after_s);
    EXPECT_LE(detected_after_s, 0.3);
    const Counts c = Count(records, fault_s + 0.5, 9.5);  // cruising
    EXPECT_EQ(c.agree, 0);
    EXPECT_GE(c.disagree, 0.9 * (c.disagree + c.unknown));
    // Braking (the centripetal term falls, the gyro does not say so): never taken for right.
    EXPECT_EQ(Count(records, 9.5, wheel.profile.duration_s()).agree, 0);
    // Gyro rate minus the true one: minus the spin, in sensor axes.
    EXPECT_NEAR(MedianError(records, fault_s + 0.5, 9.5), -sign * 30.0, 3.0);
  }
}

// A pothole under a right gyro, as on WID trial02's right wheel (96 m/s^2 in the rim plane, its
// phasor 20 rad/s off for 0.21 s after): 60 ms of +-90 m/s^2 while cruising at 30 rad/s.
TEST(GravityPhaseCheck, HoldsItsVerdictOverABumpInsteadOfDisagreeingWithARightGyro) {
  SyntheticWheel wheel;
  std::mt19937 bump_rng(11);
  std::uniform_real_distribution<double> bump(-90.0, 90.0);
  wheel.shock = [&](double t) {
    return t >= 7.0 && t < 7.06 ? std::complex<double>(bump(bump_rng), bump(bump_rng)) : std::complex<double>();
  };
  GravityPhaseCheck check;
  const auto records = wheel.Run(check);
  const Counts over = Count(records, 7.0, 7.0 + GravityPhaseCheck::Options().shock_hold_s);
  const Counts after = Count(records, 7.06 + GravityPhaseCheck::Options().shock_hold_s, 9.5);
  std::printf("bump: %d disagree, %d unknown over it; %d agree, %d disagree after\n", over.disagree, over.unknown,
              after.agree, after.disagree);
  EXPECT_EQ(over.disagree + over.agree, 0);
  EXPECT_EQ(after.disagree, 0);
  EXPECT_GE(after.agree, 0.97 * static_cast<double>(after.agree + after.unknown));

  // Without the hold, the same bump is taken for a wrong gyro.
  GravityPhaseCheck::Options no_hold;
  no_hold.shock_mps2 = 1e9;
  ASSERT_TRUE(no_hold.Check().ok());
  GravityPhaseCheck unguarded(no_hold);
  bump_rng.seed(11);
  const Counts unguarded_over = Count(wheel.Run(unguarded), 7.0, 7.7);
  std::printf("bump without the hold: %d disagree\n", unguarded_over.disagree);
  EXPECT_GT(unguarded_over.disagree, 0);
}

TEST(GravityPhaseCheck, GivesNoVerdictBelowTheMinimumRateNorStanding) {
  SyntheticWheel wheel;
  wheel.profile.segments = {{10.0, 0.0, 0.0}};
  for (double omega : {0.0, 3.0}) {
    wheel.profile.omega0_radps = omega;
    GravityPhaseCheck check;
    EXPECT_EQ(Count(wheel.Run(check), 0.0, 10.0).known(), 0) << omega << " rad/s";
    // Nor with the gyro reading zero: the accelerometer turns slower than min_rate_radps as well.
    SyntheticWheel zero = wheel;
    zero.gyro = [](double, double) { return 0.0; };
    GravityPhaseCheck check_zero;
    EXPECT_EQ(Count(zero.Run(check_zero), 0.0, 10.0).known(), 0) << omega << " rad/s, gyro zero";
  }
  // Just above it, there is one.
  wheel.profile.omega0_radps = 5.0;
  GravityPhaseCheck check;
  const Counts c = Count(wheel.Run(check), 2.0, 10.0);
  EXPECT_GT(c.agree, 900);
  EXPECT_EQ(c.disagree, 0);
}

TEST(GravityPhaseCheck, AGapInEitherStreamRestartsTheCheck) {
  for (bool gyro_gap : {false, true}) {
    SCOPED_TRACE(gyro_gap ? "gyro gap" : "accelerometer gap");
    SyntheticWheel wheel;
    const double gap_s = 7.0;
    auto lost = [gap_s](double t) { return t >= gap_s && t < gap_s + 0.15; };
    if (gyro_gap) {
      wheel.gyro_lost = lost;
    } else {
      wheel.accel_lost = lost;
    }
    GravityPhaseCheck check;
    const auto records = wheel.Run(check);
    EXPECT_GE(check.restarts(), 1u);
    // Known verdicts before the gap; none until settle_s after it; known again then.
    EXPECT_GT(Count(records, 5.0, gap_s).agree, 200);
    const double settle = GravityPhaseCheck::Options{}.settle_s;
    // (A silent gyro is noticed max_gap_s on: the accelerometer's samples until then extrapolate it.)
    const double noticed_s = gap_s + (gyro_gap ? GravityPhaseCheck::Options{}.max_gap_s : 0.0);
    EXPECT_EQ(Count(records, noticed_s, gap_s + 0.15 + settle - 0.01).known(), 0);
    const Counts after = Count(records, gap_s + 0.15 + settle + 0.3, 9.5);
    EXPECT_GT(after.agree, 120);
    EXPECT_EQ(after.disagree, 0);
  }
  // A step back in time restarts it too.
  GravityPhaseCheck check;
  check.AddGyro(Ns(1.0), 10.0);
  check.AddGyro(Ns(0.5), 10.0);
  EXPECT_EQ(check.restarts(), 1u);
}

bool Names(const Status& s, const std::string& field) {
  return !s.ok() && s.message().find("GravityPhaseCheck::Options::" + field + " (not a config key)") != std::string::npos;
}

TEST(GravityPhaseCheck, OptionsCheckNamesTheWrongField) {
  using O = GravityPhaseCheck::Options;
  EXPECT_TRUE(O{}.Check().ok());
  const std::vector<std::pair<std::string, std::function<void(O&)>>> cases = {
      {"min_rate_radps", [](O& o) { o.min_rate_radps = 0.0; }},
      {"margin_radps", [](O& o) { o.margin_radps = -0.1; }},
      {"margin_rel", [](O& o) { o.margin_rel = 1.5; }},
      {"window_s", [](O& o) { o.window_s = 0.0; }},
      {"window_s", [](O& o) { o.window_s = 5.0; }},
      {"min_gravity_mps2", [](O& o) { o.min_gravity_mps2 = std::nan(""); }},
      {"max_gravity_mps2", [](O& o) { o.max_gravity_mps2 = 4.0; }},
      {"max_gap_s", [](O& o) { o.max_gap_s = -1.0; }},
      {"mean_time_constant_s", [](O& o) { o.mean_time_constant_s = 0.0; }},
      {"phasor_time_constant_s", [](O& o) { o.phasor_time_constant_s = INFINITY; }},
      {"settle_s", [](O& o) { o.settle_s = -1.0; }},
  };
  for (const auto& [field, spoil] : cases) {
    O o;
    spoil(o);
    EXPECT_TRUE(Names(o.Check(), field)) << field << ": " << o.Check().message();
  }
}

// The real WID drives (../shared/data/wid): rear-left and rear-right hub sensors at 120 Hz.
std::filesystem::path WidDir() {
  if (const char* env = std::getenv("RIMODO_WID_DIR")) return env;
  return std::filesystem::path(RIMODO_SOURCE_DIR) / ".." / "shared" / "data" / "wid";
}

struct WidRow {
  double t_s, gz, ax, ay;
  int flag;
};

// One wheel's rows (prefix "rl_" or "rr_") of a trial's wheels.csv.
std::vector<WidRow> ReadWidWheel(const std::filesystem::path& csv, const std::string& prefix) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string name;
    while (std::getline(ss, name, ',')) names.push_back(name);
  }
  auto column = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  const int gz = column(prefix + "gz_radps"), ax = column(prefix + "ax_mps2"), ay = column(prefix + "ay_mps2"),
            flag = column(prefix + "flag");
  std::vector<WidRow> rows;
  if (gz < 0 || ax < 0 || ay < 0 || flag < 0) return rows;
  std::vector<double> v;
  while (std::getline(in, line)) {
    v.clear();
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < names.size()) continue;
    rows.push_back({v[0], v[static_cast<size_t>(gz)], v[static_cast<size_t>(ax)], v[static_cast<size_t>(ay)],
                    static_cast<int>(v[static_cast<size_t>(flag)])});
  }
  return rows;
}

TEST(GravityPhaseCheck, AgreesOnTheRealWidWheelsWhileTheyTurn) {
  const std::filesystem::path wid = WidDir();
  if (!std::filesystem::exists(wid / "trial02" / "wheels.csv")) {
    GTEST_SKIP() << "no WID data at " << wid << " (../shared/data/wid); the real-drive check did not run";
  }
  for (const char* trial : {"trial02", "trial04"}) {
    for (const char* prefix : {"rl_", "rr_"}) {
      SCOPED_TRACE(testing::Message() << trial << " " << prefix);
      const auto rows = ReadWidWheel(wid / trial / "wheels.csv", prefix);
      ASSERT_GT(rows.size(), 10000u);
      // The gyro's bias from the first second (the car stands).
      double bias = 0.0;
      int n = 0;
      for (const WidRow& r : rows) {
        if (r.t_s > rows.front().t_s + 1.0) break;
        if (r.flag == 2) continue;
        ASSERT_LT(std::abs(r.gz), 0.1) << "the car moves in the first second";
        bias += r.gz;
        ++n;
      }
      ASSERT_GT(n, 50);
      bias /= n;
      GravityPhaseCheck check;
      int agree = 0, disagree = 0, unknown_turning = 0;
      double max_abs_error = 0.0;
      for (const WidRow& r : rows) {
        if (r.flag == 2) {  // inside a gap: restart at it
          check.Reset();
          continue;
        }
        check.AddGyro(Ns(r.t_s), r.gz - bias);
        check.AddAccel(Ns(r.t_s), r.ax, r.ay);
        if (check.verdict() == Verdict::kAgree) ++agree;
        if (check.verdict() == Verdict::kDisagree) ++disagree;
        if (check.verdict() == Verdict::kUnknown && std::abs(r.gz) > 5.0) ++unknown_turning;
        if (check.rate_error_radps()) max_abs_error = std::max(max_abs_error, std::abs(*check.rate_error_radps()));
      }
      const int verdicts = agree + disagree;
      std::printf("WID %s %s: %d verdicts, %d agree (%.2f %%), %d disagree (%.2f %%), %d unknown while |gz| > 5, max "
                  "|rate error| %.3f rad/s\n",
                  trial, prefix, verdicts, agree, 100.0 * agree / std::max(verdicts, 1), disagree,
                  100.0 * disagree / std::max(verdicts, 1), unknown_turning, max_abs_error);
      EXPECT_GT(verdicts, 8000);  // most of the ~13000 turning samples
      EXPECT_LE(disagree, 0.005 * verdicts);
    }
  }
}

}  // namespace
}  // namespace rimodo::estimator

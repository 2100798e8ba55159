// Speed fusion benchmark (make bench-fusion): the car's speedometer alone, the wheel IMUs alone and
// rimodo's fusion, side by side, on e2o-urban, reverse-parking and long-cruise over several seeds.
// Regimes: below the gyros' saturation, while saturated, and within 1 s of a saturation crossing.
// Also: the largest output step (beyond the true speed's change), the lag, and the calibration error
// of the speedometer scale and of the left/right radius ratio after 1 and 5 minutes. Prints a
// markdown table; asserts nothing.
//
// The absolute wheel scale (rolling radius / gyro scale factor) is what GNSS fixes: the factor
// graph's wheel scale reaches OdometryEstimator::SetRadiusScale once it is certain (the product's
// row). Two more rows bound it: the hook played with the truth's mean scale ("known"; both wheels'
// config radius stays nominal, so the left/right ratio is still the fusion's to find; the
// calibration table comes from this run), and no scale at all ("nominal radius", off by the
// radius error: up to 2 %, 0.17 m/s at 30 km/h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/database.h"
#include "service/node/config.h"
#include "service/node/pipeline.h"
#include "service/tools/truth.h"
#include "sim/recording.h"
#include "sim/scenario.h"

using namespace rimodo;

namespace {

struct Errors {
  std::vector<double> e;
  void Add(double x) { e.push_back(x); }
  double Rmse() const {
    double s = 0;
    for (double x : e) s += x * x;
    return e.empty() ? NAN : std::sqrt(s / e.size());
  }
  double P95() const {
    if (e.empty()) return NAN;
    std::vector<double> a;
    for (double x : e) a.push_back(std::abs(x));
    std::sort(a.begin(), a.end());
    return a[static_cast<size_t>(0.95 * (a.size() - 1))];
  }
};

enum Regime { kBelow = 0, kSaturated = 1, kCrossing = 2 };
enum Method { kSpeedometer = 0, kWheels = 1, kFusion = 2, kFusionKnown = 3, kFusionNominal = 4 };
constexpr int kMethods = 5;
const char* kMethodNames[] = {"speedometer alone", "wheel IMUs alone", "fusion (radius scale from GNSS)",
                              "fusion, radius scale known", "fusion, nominal radius"};
// Where the wheels' absolute scale comes from: the localisation's GNSS (the product), the truth
// (the hook played by the bench: the best the fusion can do), or nowhere (the configured radius).
enum class RadiusMode { kGnss, kKnown, kNominal };

struct Result {
  Errors err[kMethods][3];
  double coverage[kMethods] = {};  // fraction of samples where the method has a speed
  double max_step[kMethods] = {};
  double max_step_crossing[kMethods] = {};
  double lag_s[kMethods] = {};
  double scale_err_1min = NAN, scale_err_5min = NAN, ratio_err_1min = NAN, ratio_err_5min = NAN;
  bool reverse_sign_ok = true;
};

struct Sample {
  double t, v_true;
  double v[kMethods];
  bool has[kMethods];
  bool saturated;
};

std::vector<Sample> Run(const std::filesystem::path& dir, const std::vector<service::TruthRow>& truth, const sim::Scenario& sc,
                        const sim::RecordingSummary& rec, const dbc::Database& rdb, const dbc::Database& vdb,
                        RadiusMode mode, Result* res) {
  const bool radius_scale = mode == RadiusMode::kKnown;
  service::ServiceConfig c;
  c.estimator.track_m = sc.track_m;
  c.estimator.left.radius_m = c.estimator.right.radius_m = sc.wheel_radius_m;
  c.estimator.wheel_accel_std_radps2 = 6.0;
  c.estimator.radius_scale_from_gnss = mode == RadiusMode::kGnss;
  c.estimator.radius_scale_from_gnss_speed = mode == RadiusMode::kGnss;  // Doppler speed too
  auto made = service::Pipeline::Create(c, rdb, vdb);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.error().c_str());
    std::abort();
  }
  service::Pipeline& p = **made;
  // Per wheel, true speed = configured speed * c_w, c_w = true radius / (gyro scale * configured radius).
  const double cl = rec.true_radius_left_m / (rec.gyro_scale_left * sc.wheel_radius_m);
  const double cr = rec.true_radius_right_m / (rec.gyro_scale_right * sc.wheel_radius_m);
  if (radius_scale) p.mutable_estimator().SetRadiusScale(0.5 * (cl + cr), 0.001);
  const double ratio_true = cr / cl - 1.0;
  can::MessageCodec vcodec(vdb);
  auto reader = can::CandumpReader::Open(dir / "input.log");
  std::vector<Sample> out;
  size_t ti = 0;
  int64_t next_ns = 0, t0_ns = 0;
  double speedometer_kph = NAN;
  while (auto f = reader->Next()) {
    if (next_ns == 0) next_ns = t0_ns = f->t_ns;
    while (f->t_ns >= next_ns && ti < truth.size()) {
      const double t = static_cast<double>(next_ns - t0_ns) * 1e-9;  // since the log's start
      const double t_abs = static_cast<double>(next_ns) * 1e-9;     // truth.csv is on the log's clock
      while (ti + 1 < truth.size() && truth[ti + 1].t_s <= t_abs) ++ti;
      const auto& est = p.estimator();
      Sample s{};
      s.t = t;
      s.v_true = truth[ti].speed_mps;
      // The speedometer alone, as a car's controller would read it: the interval's middle.
      s.has[kSpeedometer] = std::isfinite(speedometer_kph);
      s.v[kSpeedometer] = speedometer_kph < 0.5 ? 0.0 : (speedometer_kph + 0.5) / 3.6;
      const auto w = est.Wheels(next_ns);
      s.has[kWheels] = w.valid;
      s.v[kWheels] = 0.5 * (w.left_mps + w.right_mps);
      const auto fused = est.Speed(next_ns);
      s.has[kFusion] = fused.valid;
      s.v[kFusion] = fused.speed_mps;
      s.saturated = est.Calibration(estimator::Wheel::kLeft).saturated || est.Calibration(estimator::Wheel::kRight).saturated;
      out.push_back(s);
      const auto cal = est.SpeedCalibrationState();
      if (radius_scale && std::abs(t - 60.0) < 0.005) {
        res->scale_err_1min = cal.speedometer_scale / rec.speedometer_scale - 1.0;
        res->ratio_err_1min = cal.wheel_ratio_error - ratio_true;
      }
      if (radius_scale && std::abs(t - 300.0) < 0.005) {
        res->scale_err_5min = cal.speedometer_scale / rec.speedometer_scale - 1.0;
        res->ratio_err_5min = cal.wheel_ratio_error - ratio_true;
      }
      next_ns += 10'000'000;
    }
    if (f->frame.id == 0x200) {
      if (auto d = vcodec.Decode(f->frame); d && d->result.Get("SPEED_KPH")) speedometer_kph = *d->result.Get("SPEED_KPH");
    }
    p.OnFrame(*f);
  }
  if (reader->failed()) {  // the simulated log is malformed: the figures would be of part of it
    std::fprintf(stderr, "%s\n", reader->status().message().c_str());
    std::exit(1);
  }
  return out;
}

void Score(const std::vector<Sample>& s, int method, int from, Result* res) {
  // Crossing: within 1 s of a change of the saturation state.
  std::vector<double> change_t;
  for (size_t i = 1; i < s.size(); ++i)
    if (s[i].saturated != s[i - 1].saturated) change_t.push_back(s[i].t);
  size_t have = 0, ci = 0;
  std::vector<double> est, tru;
  for (size_t i = 0; i < s.size(); ++i) {
    while (ci < change_t.size() && change_t[ci] < s[i].t - 1.0) ++ci;
    const bool crossing = ci < change_t.size() && std::abs(change_t[ci] - s[i].t) <= 1.0;
    if (!s[i].has[from]) continue;
    ++have;
    const double e = s[i].v[from] - s[i].v_true;
    res->err[method][crossing ? kCrossing : (s[i].saturated ? kSaturated : kBelow)].Add(e);
    if (method == kFusion && s[i].v_true < -0.05 && s[i].v[from] > 0.0) res->reverse_sign_ok = false;
    if (i > 0 && s[i - 1].has[from]) {
      const double step = std::abs((s[i].v[from] - s[i - 1].v[from]) - (s[i].v_true - s[i - 1].v_true));
      res->max_step[method] = std::max(res->max_step[method], step);
      if (crossing) res->max_step_crossing[method] = std::max(res->max_step_crossing[method], step);
    }
    est.push_back(s[i].v[from]);
    tru.push_back(s[i].v_true);
  }
  res->coverage[method] += s.empty() ? 0 : static_cast<double>(have) / s.size();  // summed over seeds
  double best = 1e18;
  for (int k = 0; k <= 50; ++k) {
    double s2 = 0;
    size_t n = 0;
    for (size_t i = k; i < est.size(); ++i) {
      s2 += (est[i] - tru[i - k]) * (est[i] - tru[i - k]);
      ++n;
    }
    if (n && s2 / n < best) {
      best = s2 / n;
      res->lag_s[method] = 0.01 * k;
    }
  }
}

std::string Fmt(double x, const char* f = "%.3f") {
  if (!std::isfinite(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof(b), f, x);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path out = argc > 1 ? argv[1] : "build/bench-fusion";
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 3;
  std::filesystem::create_directories(out);
  auto rdb = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc");
  auto vdb = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc");
  if (!rdb || !vdb) {
    std::fprintf(stderr, "cannot load the DBCs\n");
    return 1;
  }
  std::ofstream md(out / "fusion.md");
  auto emit = [&](const std::string& s) {
    std::printf("%s", s.c_str());
    std::fflush(stdout);
    md << s;
  };
  emit("# Speed fusion on simulated drives (" + std::to_string(seeds) + " seeds; errors pooled over seeds)\n\n");
  emit("| scenario | method | coverage | RMSE below sat. | p95 below | RMSE saturated | p95 sat. | RMSE crossing | p95 crossing | max step | max step at crossing | lag s |\n"
       "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::string calib =
      "\n| scenario | seed | speedometer scale err. 1 min | 5 min | left/right ratio err. 1 min | 5 min | reverse sign |\n"
      "|---|---|---|---|---|---|---|\n";
  for (const std::string scenario : {"e2o-urban", "reverse-parking", "long-cruise"}) {
    auto sc = sim::FindScenario(scenario);
    Result pooled;
    for (int seed = 1; seed <= seeds; ++seed) {
      const auto dir = out / ("sim_" + scenario + "_" + std::to_string(seed));
      sim::RecordingOptions ro;
      ro.seed = static_cast<uint64_t>(seed);
      auto rec = sim::WriteRecording(*sc, ro, *rdb, *vdb, dir);
      if (!rec) {
        std::fprintf(stderr, "%s\n", rec.error().c_str());
        return 1;
      }
      auto read = service::ReadTruth(dir / "truth.csv");
      if (!read) {
        std::fprintf(stderr, "%s\n", read.error().c_str());
        return 1;
      }
      const auto& truth = read->rows;
      Result r;
      const auto s = Run(dir, truth, *sc, *rec, *rdb, *vdb, RadiusMode::kGnss, &r);
      const auto s_known = Run(dir, truth, *sc, *rec, *rdb, *vdb, RadiusMode::kKnown, &r);
      const auto s_nominal = Run(dir, truth, *sc, *rec, *rdb, *vdb, RadiusMode::kNominal, &r);
      for (int m : {kSpeedometer, kWheels, kFusion}) Score(s, m, m, &pooled);
      Score(s_known, kFusionKnown, kFusion, &pooled);
      Score(s_nominal, kFusionNominal, kFusion, &pooled);
      Result single;
      Score(s, kFusion, kFusion, &single);
      calib += "| " + scenario + " | " + std::to_string(seed) + " | " + Fmt(100 * r.scale_err_1min, "%+.3f %%") + " | " +
               Fmt(100 * r.scale_err_5min, "%+.3f %%") + " | " + Fmt(100 * r.ratio_err_1min, "%+.3f %%") + " | " +
               Fmt(100 * r.ratio_err_5min, "%+.3f %%") + " | " + (single.reverse_sign_ok ? "ok" : "WRONG") + " |\n";
      std::filesystem::remove_all(dir);
    }
    for (int m = 0; m < kMethods; ++m) {
      const Result& a = pooled;
      emit("| " + scenario + " | " + kMethodNames[m] + " | " + Fmt(100 * a.coverage[m] / seeds, "%.1f %%") + " | " +
           Fmt(a.err[m][kBelow].Rmse()) + " | " + Fmt(a.err[m][kBelow].P95()) + " | " + Fmt(a.err[m][kSaturated].Rmse()) +
           " | " + Fmt(a.err[m][kSaturated].P95()) + " | " + Fmt(a.err[m][kCrossing].Rmse()) + " | " +
           Fmt(a.err[m][kCrossing].P95()) + " | " + Fmt(a.max_step[m]) + " | " + Fmt(a.max_step_crossing[m]) + " | " +
           Fmt(a.lag_s[m], "%.2f") + " |\n");
    }
  }
  emit(calib);
  return 0;
}

// Accuracy benchmark of the estimator against the simulator's ground truth (make bench-accuracy).
// For each scenario and seed: the paper's Kalman filter as written, rimodo's Kalman filter with the
// zero-velocity gate, and the paper's RLS, side by side: speed RMSE, 95th percentile, lag, bias
// error, and dead-reckoning error for each heading source. Prints tables and writes them with an
// SVG plot to the output directory. Asserts nothing: the figures are the result.
#include <unistd.h>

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
#include "estimator/pseudo_measurement_bias_filter.h"
#include "dbc/database.h"
#include "service/node/config.h"
#include "service/node/pipeline.h"
#include "sim/recording.h"
#include "sim/scenario.h"

using namespace rimodo;

namespace {

struct Truth {
  double t, x, y, yaw, v, yaw_rate, bias_l, bias_r, radius_l, radius_r;
};

std::vector<Truth> ReadTruth(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<Truth> rows;
  while (std::getline(in, line)) {
    Truth r{};
    double l, rr;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &r.t, &r.x, &r.y, &r.yaw, &r.v, &l,
                    &rr, &r.yaw_rate, &r.bias_l, &r.bias_r, &r.radius_l, &r.radius_r) == 12) {
      rows.push_back(r);
    }
  }
  return rows;
}

struct Variant {
  std::string name;
  estimator::RateFilterKind kind;
  estimator::RateKalmanFilter::BiasAdaptation adaptation;
  bool radius_known;
};

struct Metrics {
  double speed_rmse = 0, speed_p95 = 0, lag_s = 0, bias_err = 0, yaw_rmse = 0;
  double dr_final_pct[3] = {0, 0, 0}, dr_max_pct[3] = {0, 0, 0};
  double distance = 0;
};

struct Series {
  std::vector<double> t, v_est, v_true;
};

Metrics Run(const std::filesystem::path& dir, const std::vector<Truth>& truth, const sim::Scenario& scenario,
            const sim::RecordingSummary& rec, const dbc::Database& rdb, const dbc::Database& vdb, const Variant& variant, Series* series) {
  service::ServiceConfig c;
  c.estimator.rate_filter = variant.kind;
  c.estimator.bias_adaptation = variant.adaptation;
  if (variant.radius_known) {
    // "Radius known": the effective radius the gyro sees, rolling radius / gyro scale factor (what
    // the online calibration of the fusion issue has to find).
    c.estimator.left.radius_m = rec.true_radius_left_m / rec.gyro_scale_left;
    c.estimator.right.radius_m = rec.true_radius_right_m / rec.gyro_scale_right;
    c.estimator.radius_rel_std = 0.001;  // and known to be: the GNSS Doppler's scale starts from that prior
  }
  // The car's geometry as its config would give it: nominal radius and track from the scenario.
  c.estimator.track_m = scenario.track_m;
  if (!variant.radius_known) c.estimator.left.radius_m = c.estimator.right.radius_m = scenario.wheel_radius_m;
  if (scenario.wheel_radius_m > 0.2) c.estimator.wheel_accel_std_radps2 = 6.0;  // a car's wheels, not a Husky's
  auto made = service::Pipeline::Create(c, rdb, vdb);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.error().c_str());
    std::abort();
  }
  service::Pipeline& p = **made;
  auto reader = can::CandumpReader::Open(dir / "input.log");
  std::vector<can::TimedFrame> sink;
  size_t ti = 0;
  std::vector<double> err, yaw_err2;
  double dist = 0, last_x = truth.front().x, last_y = truth.front().y;
  double max_err[3] = {0, 0, 0}, final_err[3] = {0, 0, 0};
  int64_t next_ns = 0;
  while (auto f = reader->Next()) {
    if (next_ns == 0) next_ns = f->t_ns;
    while (f->t_ns >= next_ns && ti < truth.size()) {
      const double t = static_cast<double>(next_ns) * 1e-9;
      while (ti + 1 < truth.size() && truth[ti + 1].t <= t) ++ti;
      const Truth& tr = truth[ti];
      const auto& est = p.estimator();
      const auto s = est.Speed(next_ns);
      dist += std::hypot(tr.x - last_x, tr.y - last_y);
      last_x = tr.x;
      last_y = tr.y;
      if (s.valid && (s.source == estimator::SpeedSource::kWheelImu || s.source == estimator::SpeedSource::kFused)) {
        err.push_back(s.speed_mps - tr.v);
        series->t.push_back(t);
        series->v_est.push_back(s.speed_mps);
        series->v_true.push_back(tr.v);
      }
      for (int h = 0; h < 3; ++h) {
        const auto pose = est.Pose(next_ns, static_cast<estimator::HeadingSource>(h));
        if (!pose.valid && pose.distance_m == 0.0) continue;
        const double e = std::hypot(pose.pose.x() - tr.x, pose.pose.y() - tr.y);
        max_err[h] = std::max(max_err[h], e);
        final_err[h] = e;
        if (h == 0 && pose.valid) {
          const double dy = estimator::WrapAngle(pose.pose.z() - tr.yaw);
          yaw_err2.push_back(dy * dy);
        }
      }
      next_ns += 10'000'000;
    }
    p.OnFrame(*f);
  }
  if (reader->failed()) {  // the simulated log is malformed: the figures would be of part of it
    std::fprintf(stderr, "%s\n", reader->status().message().c_str());
    std::exit(1);
  }
  Metrics m;
  m.distance = dist;
  if (!err.empty()) {
    double se = 0;
    for (double e : err) se += e * e;
    m.speed_rmse = std::sqrt(se / err.size());
    std::vector<double> a;
    for (double e : err) a.push_back(std::abs(e));
    std::sort(a.begin(), a.end());
    m.speed_p95 = a[static_cast<size_t>(0.95 * (a.size() - 1))];
    // Lag: the shift of the truth (in 10 ms steps) that best matches the estimate.
    double best = 1e18;
    for (int k = 0; k <= 30; ++k) {
      double s2 = 0;
      int n = 0;
      for (size_t i = k; i < series->v_est.size(); ++i) {
        const double d = series->v_est[i] - series->v_true[i - k];
        s2 += d * d;
        ++n;
      }
      if (n > 0 && s2 / n < best) {
        best = s2 / n;
        m.lag_s = 0.01 * k;
      }
    }
  }
  double se = 0;
  for (double e : yaw_err2) se += e;
  m.yaw_rmse = yaw_err2.empty() ? 0 : std::sqrt(se / yaw_err2.size());
  const auto cl = p.estimator().Calibration(estimator::Wheel::kLeft);
  const auto cr = p.estimator().Calibration(estimator::Wheel::kRight);
  m.bias_err = 0.5 * (std::abs(cl.gyro_bias_z_radps - truth.back().bias_l) + std::abs(cr.gyro_bias_z_radps - truth.back().bias_r));
  for (int h = 0; h < 3; ++h) {
    m.dr_final_pct[h] = dist > 1 ? 100 * final_err[h] / dist : 0;
    m.dr_max_pct[h] = dist > 1 ? 100 * max_err[h] / dist : 0;
  }
  return m;
}

void WriteSvg(const std::filesystem::path& path, const std::string& title, const std::vector<const Series*>& series,
              const std::vector<std::string>& names, double t0, double t1) {
  const double W = 900, H = 360, L = 60, R = 20, T = 30, B = 40;
  double vmin = 1e9, vmax = -1e9;
  for (const Series* s : series) {
    for (size_t i = 0; i < s->t.size(); ++i) {
      if (s->t[i] < t0 || s->t[i] > t1) continue;
      vmin = std::min({vmin, s->v_est[i], s->v_true[i]});
      vmax = std::max({vmax, s->v_est[i], s->v_true[i]});
    }
  }
  if (vmax <= vmin) vmax = vmin + 1;
  auto X = [&](double t) { return L + (t - t0) / (t1 - t0) * (W - L - R); };
  auto Y = [&](double v) { return T + (vmax - v) / (vmax - vmin) * (H - T - B); };
  std::ofstream o(path);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n";
  o << "<rect width='100%' height='100%' fill='white'/>\n<text x='" << L << "' y='18'>" << title << "</text>\n";
  o << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B << "' stroke='black'/>\n";
  o << "<line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B << "' stroke='black'/>\n";
  char buf[64];
  for (int k = 0; k <= 4; ++k) {
    const double v = vmin + k * (vmax - vmin) / 4;
    std::snprintf(buf, sizeof(buf), "%.3f", v);
    o << "<text x='5' y='" << Y(v) + 4 << "'>" << buf << "</text>\n";
    const double t = t0 + k * (t1 - t0) / 4;
    std::snprintf(buf, sizeof(buf), "%.1f s", t - t0);
    o << "<text x='" << X(t) - 15 << "' y='" << H - B + 18 << "'>" << buf << "</text>\n";
  }
  const char* colors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd"};
  auto poly = [&](const Series& s, bool truth, const char* color, double width) {
    o << "<polyline fill='none' stroke='" << color << "' stroke-width='" << width << "' points='";
    for (size_t i = 0; i < s.t.size(); ++i) {
      if (s.t[i] < t0 || s.t[i] > t1) continue;
      o << X(s.t[i]) << "," << Y(truth ? s.v_true[i] : s.v_est[i]) << " ";
    }
    o << "'/>\n";
  };
  poly(*series[0], true, "black", 2.0);
  o << "<text x='" << W - 200 << "' y='" << T + 10 << "' fill='black'>truth</text>\n";
  for (size_t k = 0; k < series.size(); ++k) {
    poly(*series[k], false, colors[k % 4], 1.0);
    o << "<text x='" << W - 200 << "' y='" << T + 26 + 16 * k << "' fill='" << colors[k % 4] << "'>" << names[k] << "</text>\n";
  }
  o << "<text x='" << W / 2 - 60 << "' y='" << H - 5 << "'>time [s]; speed [m/s]</text>\n</svg>\n";
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path out = argc > 1 ? argv[1] : "build/bench-accuracy";
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 3;
  std::filesystem::create_directories(out);
  auto rdb = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/rimodo.dbc");
  auto vdb = dbc::Database::LoadFile(RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc");
  if (!rdb || !vdb) {
    std::fprintf(stderr, "cannot load the DBCs\n");
    return 1;
  }
  using Adapt = estimator::RateKalmanFilter::BiasAdaptation;
  const std::vector<Variant> variants = {
      {"KF, paper (bias always adapts)", estimator::RateFilterKind::kKalman, Adapt::kAlways, true},
      {"KF, zero-velocity gate", estimator::RateFilterKind::kKalman, Adapt::kAtStandstill, true},
      {"RLS, paper", estimator::RateFilterKind::kRls, Adapt::kAtStandstill, true},
      {"raw (bias removed only)", estimator::RateFilterKind::kRaw, Adapt::kAtStandstill, true},
      {"KF gate, nominal radius", estimator::RateFilterKind::kKalman, Adapt::kAtStandstill, false},
  };
  std::ofstream md(out / "accuracy.md");
  const char* header =
      "| scenario | filter | speed RMSE m/s | p95 m/s | lag s | bias err rad/s | yaw RMSE rad | DR final % (wheels / compass / wheel-gyro) | DR max % (wheels / compass / wheel-gyro) |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  std::printf("%s", header);
  md << "# rimodo accuracy on simulated drives (" << seeds << " seeds each, mean)\n\n" << header;
  std::map<std::string, Series> plot;
  for (const std::string scenario : {"husky-loop", "e2o-urban", "reverse-parking", "long-cruise", "standstill"}) {
    auto sc = sim::FindScenario(scenario);
    std::vector<Metrics> sum(variants.size());
    for (int seed = 1; seed <= seeds; ++seed) {
      const auto dir = out / ("sim_" + scenario + "_" + std::to_string(seed));
      sim::RecordingOptions ro;
      ro.seed = static_cast<uint64_t>(seed);
      auto rec = sim::WriteRecording(*sc, ro, *rdb, *vdb, dir);
      if (!rec) {
        std::fprintf(stderr, "%s\n", rec.error().c_str());
        return 1;
      }
      const auto truth = ReadTruth(dir / "truth.csv");
      for (size_t v = 0; v < variants.size(); ++v) {
        Series s;
        const Metrics m = Run(dir, truth, *sc, *rec, *rdb, *vdb, variants[v], &s);
        Metrics& a = sum[v];
        a.speed_rmse += m.speed_rmse / seeds;
        a.speed_p95 += m.speed_p95 / seeds;
        a.lag_s += m.lag_s / seeds;
        a.bias_err += m.bias_err / seeds;
        a.yaw_rmse += m.yaw_rmse / seeds;
        for (int h = 0; h < 3; ++h) {
          a.dr_final_pct[h] += m.dr_final_pct[h] / seeds;
          a.dr_max_pct[h] += m.dr_max_pct[h] / seeds;
        }
        if (seed == 1 && scenario == "husky-loop") plot[variants[v].name] = s;
      }
      std::filesystem::remove_all(dir);
    }
    for (size_t v = 0; v < variants.size(); ++v) {
      const Metrics& a = sum[v];
      char line[512];
      std::snprintf(line, sizeof(line),
                    "| %s | %s | %.4f | %.4f | %.2f | %.5f | %.4f | %.2f / %.2f / %.2f | %.2f / %.2f / %.2f |\n",
                    scenario.c_str(), variants[v].name.c_str(), a.speed_rmse, a.speed_p95, a.lag_s, a.bias_err,
                    a.yaw_rmse, a.dr_final_pct[0], a.dr_final_pct[1], a.dr_final_pct[2], a.dr_max_pct[0],
                    a.dr_max_pct[1], a.dr_max_pct[2]);
      std::printf("%s", line);
      md << line;
      std::fflush(stdout);
    }
  }
  // The paper's bias-removal histogram: 60 s standstill, left gyro z, raw vs bias-removed, 1e-5 rad/s bins.
  {
    const auto dir = out / "sim_standstill_hist";
    sim::RecordingOptions ro;
    ro.seed = 1;
    auto rec = sim::WriteRecording(*sim::FindScenario("standstill"), ro, *rdb, *vdb, dir);
    auto reader = can::CandumpReader::Open(dir / "input.log");
    can::MessageCodec codec(*rdb);
    std::vector<Eigen::Vector3d> g;
    while (auto f = reader->Next()) {
      if (f->frame.id != 0x110) continue;
      auto d = codec.Decode(f->frame);
      g.emplace_back(*d->result.Get("GYRO_X"), *d->result.Get("GYRO_Y"), *d->result.Get("GYRO_Z"));
    }
    if (reader->failed()) {  // the simulated log is malformed: the figures would be of part of it
      std::fprintf(stderr, "%s\n", reader->status().message().c_str());
      std::exit(1);
    }
    estimator::PseudoMeasurementBiasFilter paper({1.2217e-4 * std::sqrt(100.0), 0.1745});
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    const size_t window = std::min<size_t>(g.size(), 400);  // the first 2 s estimate the bias
    for (size_t i = 0; i < window; ++i) {
      paper.Update(g[i]);
      mean += g[i] / static_cast<double>(window);
    }
    std::map<long, int> raw_hist, removed_hist;
    double raw_mean = 0, paper_mean = 0, mean_mean = 0;
    for (size_t i = window; i < g.size(); ++i) {
      raw_hist[std::lround(g[i].z() / 1e-5)]++;
      removed_hist[std::lround((g[i].z() - paper.bias_radps().z()) / 1e-5)]++;
      raw_mean += g[i].z();
      paper_mean += g[i].z() - paper.bias_radps().z();
      mean_mean += g[i].z() - mean.z();
    }
    const double n = static_cast<double>(g.size() - window);
    char line[512];
    std::snprintf(line, sizeof(line),
                  "\nstandstill (60 s, left gyro z, true bias %.5f rad/s): raw mean %.6f rad/s; bias-removed mean "
                  "%.2e (paper's eqs. 1-3) / %.2e (mean) rad/s; %zu / %zu occupied 1e-5 rad/s bins (raw / removed); "
                  "bias error %.2e (paper) vs %.2e (mean) rad/s\n",
                  rec->true_bias_left_radps, raw_mean / n, paper_mean / n, mean_mean / n, raw_hist.size(),
                  removed_hist.size(), std::abs(paper.bias_radps().z() - rec->true_bias_left_radps),
                  std::abs(mean.z() - rec->true_bias_left_radps));
    std::printf("%s", line);
    md << line;
    // SVG: the two histograms side by side on one axis (counts per 1e-5 rad/s bin).
    std::ofstream o(out / "bias_histogram.svg");
    long lo = std::min(raw_hist.begin()->first, removed_hist.begin()->first);
    long hi = std::max(raw_hist.rbegin()->first, removed_hist.rbegin()->first);
    int cmax = 1;
    for (auto& [k, c] : raw_hist) cmax = std::max(cmax, c);
    for (auto& [k, c] : removed_hist) cmax = std::max(cmax, c);
    const double W = 900, H = 300;
    o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' font-family='sans-serif' font-size='12'><rect width='100%' height='100%' fill='white'/>\n"
      << "<text x='10' y='16'>standstill gyro z, 1e-5 rad/s bins: raw (grey, right) vs bias removed (red, around 0)</text>\n";
    auto bars = [&](const std::map<long, int>& h, const char* color) {
      for (auto& [k, c] : h) {
        const double x = 10 + (k - lo) * (W - 20) / std::max<long>(1, hi - lo);
        const double bh = (H - 50) * c / cmax;
        o << "<rect x='" << x << "' y='" << H - 20 - bh << "' width='1.5' height='" << bh << "' fill='" << color << "'/>\n";
      }
    };
    bars(raw_hist, "#888");
    bars(removed_hist, "#d62728");
    o << "</svg>\n";
    md << "\n![bias histogram](bias_histogram.svg)\n";
    std::filesystem::remove_all(dir);
  }

  const Series& kf = plot["KF, zero-velocity gate"];
  if (!kf.t.empty()) {
    const double t0 = kf.t.front() + 1.0;
    WriteSvg(out / "kf_vs_rls_husky_loop.svg", "husky-loop seed 1: wheel-IMU speed, KF vs RLS (radius known)",
             {&plot["KF, zero-velocity gate"], &plot["RLS, paper"], &plot["raw (bias removed only)"]},
             {"KF (zero-velocity gate)", "RLS (paper)", "raw"}, t0, t0 + 12.0);
    md << "\n![KF vs RLS](kf_vs_rls_husky_loop.svg)\n";
  }
  std::printf("\nwritten: %s/accuracy.md, %s/kf_vs_rls_husky_loop.svg\n", out.c_str(), out.c_str());
  return 0;
}

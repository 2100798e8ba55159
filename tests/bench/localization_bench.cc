// Localisation benchmark (make bench-localization): dead reckoning alone, GNSS alone, the batch
// factor graph and the fixed-lag smoother on husky-loop and e2o-urban over several seeds, against
// the simulator's truth (GNSS sigma 2-5 m correlated, multipath jumps, outages, biased compass),
// and on e2o-rtk (an RTK receiver: also with its fix type and accuracy ignored).
// Then two experiments on husky-loop: a 30 m multipath jump injected for 5 s (how far it moves the
// estimate), and a 60 s GNSS outage (error growth as % of the distance driven in it, against dead
// reckoning over the same stretch). Prints markdown tables; asserts nothing.
//
// Frames: rimodo's pose is in the UTM frame of its first fix (RIMODO_ORIGIN); the truth is taken
// there from its lat/lon columns, yaw + meridian convergence (service/tools/truth.h, as rimodo eval does). Dead reckoning
// alone has no origin: it is compared in the start frame, as the truth starts at (0, 0).
#include <algorithm>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/database.h"
#include "estimator/dead_reckoning.h"
#include "service/node/builtin_dbc.h"
#include "service/node/config.h"
#include "service/node/pipeline.h"
#include "service/tools/truth.h"
#include "sim/recording.h"
#include "sim/scenario.h"

using namespace rimodo;

namespace {

struct Stats {
  double sq = 0, max = 0, yaw_sq = 0;
  size_t n = 0;
  void Add(double e, double eyaw) {
    sq += e * e;
    yaw_sq += eyaw * eyaw;
    max = std::max(max, e);
    ++n;
  }
  double Rmse() const { return n ? std::sqrt(sq / n) : NAN; }
  double YawRmseDeg() const { return n ? std::sqrt(yaw_sq / n) * 180.0 / M_PI : NAN; }
};

// The truth in rimodo's frame (nullptr: the start frame, the truth's own).
std::vector<service::TruthRow> InFrame(const service::Truth& truth, const estimator::LocalFrame* frame) {
  service::Truth t = truth;
  if (frame != nullptr) {
    if (Status s = service::ExpressInLocalFrame(*frame, &t); !s.ok()) std::fprintf(stderr, "%s\n", s.message().c_str());
  }
  return t.rows;
}

using FrameFilter = std::function<bool(can::TimedFrame*)>;  // false: drop the frame

struct RunOutput {
  std::vector<std::pair<double, Eigen::Vector3d>> poses;  // (t_abs, pose) at 50 Hz
  std::vector<std::pair<double, Eigen::Vector2d>> fixes;  // GNSS fixes in rimodo's frame
  std::vector<std::pair<double, Eigen::Vector3d>> batch;  // batch: the smoothed nodes
  std::optional<estimator::LocalFrame> frame;
  estimator::Localizer::Calibration calibration;
  estimator::LocalizerCounters counters;
};

RunOutput Run(const std::filesystem::path& log, const sim::Scenario& sc, const dbc::Database& rdb,
              const dbc::Database& vdb, const std::function<void(service::ServiceConfig*)>& configure,
              const FrameFilter& filter, bool batch) {
  service::ServiceConfig c;
  c.estimator.track_m = sc.track_m;
  c.estimator.left.radius_m = c.estimator.right.radius_m = sc.wheel_radius_m;
  if (batch) {
    c.estimator.localization.graph.window_s = 0.0;
    c.estimator.localization.solve_inline = false;
    c.estimator.radius_scale_from_gnss = false;
  }
  configure(&c);
  auto made = service::Pipeline::Create(c, rdb, vdb);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.error().c_str());
    std::abort();
  }
  service::Pipeline& p = **made;
  can::MessageCodec codec(rdb);
  const dbc::Message* fix_msg = rdb.FindMessage("GNSS_FIX");
  auto reader = can::CandumpReader::Open(log);
  RunOutput out;
  int64_t next_ns = 0;
  while (auto f = reader->Next()) {
    if (next_ns == 0) next_ns = f->t_ns;
    while (f->t_ns >= next_ns) {
      const auto pose = p.estimator().Pose(next_ns);
      if (pose.valid) out.poses.push_back({next_ns * 1e-9, pose.pose});
      next_ns += 20'000'000;
    }
    can::TimedFrame frame = *f;
    if (filter && !filter(&frame)) continue;
    if (frame.frame.id == fix_msg->id && p.estimator().frame()) {
      if (auto d = codec.Decode(frame.frame)) {
        auto q = p.estimator().frame()->ToLocal(*d->result.Get("LAT_DEG"), *d->result.Get("LON_DEG"));
        if (q) out.fixes.push_back({frame.t_ns * 1e-9, *q});
      }
    }
    p.OnFrame(frame);
  }
  if (reader->failed()) {  // the simulated log is malformed: the figures would be of part of it
    std::fprintf(stderr, "%s\n", reader->status().message().c_str());
    std::exit(1);
  }
  if (batch) {
    estimator::LocalizerSolver solver(p.SolverOptions());
    if (auto work = p.TakeSolverWork()) p.ApplySolution(solver.Solve(*work));
    for (size_t i = 0; i < solver.graph().size(); ++i) {
      const auto& n = solver.graph().node(i);
      out.batch.push_back({n.t_ns * 1e-9, Eigen::Vector3d(n.pose[0], n.pose[1], n.pose[2])});
    }
  }
  out.frame = p.estimator().frame();
  out.calibration = p.estimator().localizer().calibration();
  out.counters = p.estimator().localizer().counters();
  return out;
}

Stats Score(const std::vector<std::pair<double, Eigen::Vector3d>>& poses, const std::vector<service::TruthRow>& truth,
            double from_abs = 0, double to_abs = 1e300) {
  Stats s;
  for (const auto& [t, p] : poses) {
    if (t < from_abs || t > to_abs) continue;
    const service::TruthRow r = service::TruthAt(truth, t);
    const Eigen::Vector3d g(r.x_m, r.y_m, r.yaw_rad);
    s.Add((p.head<2>() - g.head<2>()).norm(), estimator::WrapAngle(p[2] - g[2]));
  }
  return s;
}

double DistanceBetween(const std::vector<service::TruthRow>& truth, double a, double b) {
  double d = 0;
  for (size_t i = 1; i < truth.size(); ++i) {
    if (truth[i].t_s > a && truth[i].t_s <= b) d += std::hypot(truth[i].x_m - truth[i - 1].x_m, truth[i].y_m - truth[i - 1].y_m);
  }
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir = argc > 1 ? argv[1] : "bench-localization";
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 3;
  auto rdb = dbc::Database::LoadString(service::BuiltinRimodoDbc(), "rimodo.dbc");
  auto vdb = dbc::Database::LoadString(service::BuiltinVehicleDbc(), "e2o_dbw.dbc");
  if (!rdb || !vdb) {
    std::fprintf(stderr, "cannot load the DBCs\n");
    return 1;
  }
  const auto none = [](service::ServiceConfig*) {};
  std::printf("# Localisation on simulated drives (%d seeds; errors pooled over seeds)\n\n", seeds);
  std::printf("| scenario | method | position RMSE m | max error m | heading RMSE deg |\n|---|---|---|---|---|\n");
  std::vector<std::string> calib_rows;
  for (const char* name : {"husky-loop", "e2o-urban", "e2o-rtk"}) {
    auto sc = sim::FindScenario(name);
    const bool rtk = sc->rtk_receiver;
    Stats dr, gnss, fixed, paper, batch, rtk_ignored;
    for (int seed = 1; seed <= seeds; ++seed) {
      const auto sub = dir / (std::string(name) + "-" + std::to_string(seed));
      sim::RecordingOptions ro;
      ro.seed = static_cast<uint64_t>(seed);
      auto rec = sim::WriteRecording(*sc, ro, *rdb, *vdb, sub);
      if (!rec) {
        std::fprintf(stderr, "%s\n", rec.error().c_str());
        return 1;
      }
      auto read = service::ReadTruth(sub / "truth.csv");
      if (!read) {
        std::fprintf(stderr, "%s\n", read.error().c_str());
        return 1;
      }
      const auto log = sub / "input.log";
      const RunOutput f = Run(log, *sc, *rdb, *vdb, none, nullptr, false);
      if (!f.frame) continue;
      const auto truth = InFrame(*read, &*f.frame);   // rimodo's UTM frame
      const auto start = InFrame(*read, nullptr);     // the start frame, for dead reckoning alone
      auto add = [](Stats* into, const Stats& s) {
        into->sq += s.sq;
        into->yaw_sq += s.yaw_sq;
        into->n += s.n;
        into->max = std::max(into->max, s.max);
      };
      add(&fixed, Score(f.poses, truth));
      for (const auto& [t, q] : f.fixes) {
        const service::TruthRow r = service::TruthAt(truth, t);
        const Eigen::Vector3d g(r.x_m, r.y_m, r.yaw_rad);
        gnss.sq += (q - g.head<2>()).squaredNorm();
        gnss.max = std::max(gnss.max, (q - g.head<2>()).norm());
        ++gnss.n;
      }
      const RunOutput d = Run(log, *sc, *rdb, *vdb, [](service::ServiceConfig* c) { c->estimator.localization_enabled = false; },
                              nullptr, false);
      add(&dr, Score(d.poses, start));
      const RunOutput pp = Run(
          log, *sc, *rdb, *vdb,
          [](service::ServiceConfig* c) { c->estimator.localization.odometry.noise = estimator::OdometryNoise::kPaperTenPercent; },
          nullptr, false);
      add(&paper, Score(pp.poses, truth));
      if (rtk) {
        // The same fixes taken as a consumer receiver's (FIX_TYPE and h_acc ignored): what the
        // receiver's own accuracy buys.
        const RunOutput c = Run(
            log, *sc, *rdb, *vdb, [](service::ServiceConfig* cfg) { cfg->estimator.localization.use_rtk_accuracy = false; },
            nullptr, false);
        add(&rtk_ignored, Score(c.poses, truth));
      }
      const RunOutput b = Run(log, *sc, *rdb, *vdb, none, nullptr, true);
      add(&batch, Score(b.batch, truth));
      const double s_true = 0.5 * (rec->true_radius_left_m / rec->gyro_scale_left + rec->true_radius_right_m / rec->gyro_scale_right) /
                            sc->wheel_radius_m;
      char row[512];
      std::snprintf(row, sizeof row, "| %s | %d | %.4f | %.4f +- %.4f | %+.2f | %+.2f +- %.2f | %llu / %llu / %llu |", name, seed, s_true,
                    f.calibration.scale, f.calibration.scale_std, -rec->compass_bias_deg, f.calibration.compass_bias_rad * 180 / M_PI,
                    f.calibration.compass_bias_std_rad * 180 / M_PI, static_cast<unsigned long long>(f.counters.fixes_used),
                    static_cast<unsigned long long>(f.counters.fixes_gated), static_cast<unsigned long long>(f.counters.fixes_reacquired));
      calib_rows.push_back(row);
    }
    auto print = [&](const char* method, const Stats& s, bool yaw = true) {
      if (yaw) std::printf("| %s | %s | %.3f | %.3f | %.2f |\n", name, method, s.Rmse(), s.max, s.YawRmseDeg());
      else std::printf("| %s | %s | %.3f | %.3f | - |\n", name, method, s.Rmse(), s.max);
    };
    print("dead reckoning alone (start frame)", dr);
    print("GNSS alone", gnss, false);
    print("batch (all nodes, LM)", batch);
    print("fixed-lag 20 s", fixed);
    print("fixed-lag, paper's 10 % odometry noise", paper);
    if (rtk) print("fixed-lag, the RTK fix type and accuracy ignored", rtk_ignored);
  }
  std::printf("\n| scenario | seed | true wheel scale | graph's scale | compass bias deg, as a yaw offset (true) | graph's | fixes used / gated / re-acquired |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& r : calib_rows) std::printf("%s\n", r.c_str());

  // Experiments on husky-loop, seed 1: a 30 m jump for 5 s at t0 + 60 s, and a 60 s outage from t0 + 90 s.
  auto sc = sim::FindScenario("husky-loop");
  const auto sub = dir / "husky-loop-1";
  auto read = service::ReadTruth(sub / "truth.csv");
  if (!read) {
    std::fprintf(stderr, "%s\n", read.error().c_str());
    return 1;
  }
  const double t0 = read->rows.front().t_s;
  const dbc::Message* fix_msg = rdb->FindMessage("GNSS_FIX");
  auto reencode = [&](double jump_from, double jump_to, double jump_m, double drop_from, double drop_to) {
    auto codec = std::make_shared<can::MessageCodec>(*rdb);
    auto rx = std::make_shared<can::MessageCodec>(*rdb);
    return FrameFilter([=](can::TimedFrame* f) {
      if (f->frame.id != fix_msg->id) return true;
      const double t = f->t_ns * 1e-9 - t0;
      if (t >= drop_from && t < drop_to) return false;
      auto d = rx->Decode(f->frame);
      if (!d) return true;
      double lat = *d->result.Get("LAT_DEG"), lon = *d->result.Get("LON_DEG");
      if (t >= jump_from && t < jump_to) lat += jump_m / 111'320.0;  // 30 m north
      auto e = codec->Encode("GNSS_FIX", {{"LAT_DEG", lat}, {"LON_DEG", lon}});
      if (e) f->frame = *e;
      return true;
    });
  };
  const RunOutput clean = Run(sub / "input.log", *sc, *rdb, *vdb, none, reencode(0, 0, 0, 0, 0), false);
  const RunOutput jump = Run(sub / "input.log", *sc, *rdb, *vdb, none, reencode(60, 65, 30.0, 0, 0), false);
  // Pose against pose at the same instant (only valid poses are kept: a disputed stretch in one run
  // must not shift the pairing; it did, and the move read 11 m).
  double moved = 0;
  size_t invalid_in_jump = 0;
  for (size_t i = 0, j = 0; i < clean.poses.size(); ++i) {
    while (j < jump.poses.size() && jump.poses[j].first < clean.poses[i].first - 1e-6) ++j;
    if (j == jump.poses.size() || std::abs(jump.poses[j].first - clean.poses[i].first) > 1e-6) {
      ++invalid_in_jump;  // not valid (disputed) in the jump's run at this instant
      continue;
    }
    moved = std::max(moved, (clean.poses[i].second.head<2>() - jump.poses[j].second.head<2>()).norm());
  }
  std::printf("\n30 m multipath jump for 5 s (husky-loop seed 1, t = 60-65 s): the estimate moved at most %.3f m "
              "while valid (%.1f s not valid for it: disputed); fixes gated: %llu clean, %llu with the jump\n",
              moved, 0.02 * static_cast<double>(invalid_in_jump), static_cast<unsigned long long>(clean.counters.fixes_gated),
              static_cast<unsigned long long>(jump.counters.fixes_gated));
  const RunOutput outage = Run(sub / "input.log", *sc, *rdb, *vdb, none, reencode(0, 0, 0, 90, 150), false);
  const RunOutput dr = Run(sub / "input.log", *sc, *rdb, *vdb, [](service::ServiceConfig* c) { c->estimator.localization_enabled = false; },
                           nullptr, false);
  const auto truth = InFrame(*read, &*outage.frame);
  const auto start = InFrame(*read, nullptr);
  const Stats at_start = Score(outage.poses, truth, t0 + 89.9, t0 + 90.0);
  const Stats during = Score(outage.poses, truth, t0 + 90, t0 + 150);
  const double dist = DistanceBetween(truth, t0 + 90, t0 + 150);
  // Dead reckoning's own growth over the same 60 s: its error change from 90 s to the worst in it.
  const Stats dr_start = Score(dr.poses, start, t0 + 89.9, t0 + 90.0);
  const Stats dr_during = Score(dr.poses, start, t0 + 90, t0 + 150);
  std::printf("60 s GNSS outage (husky-loop seed 1, t = 90-150 s, %.1f m driven): error %.2f m at its start, at most "
              "%.2f m in it: growth %.2f m = %.2f %% of the distance (dead reckoning alone over the same stretch: %.2f m -> %.2f m)\n",
              dist, at_start.max, during.max, during.max - at_start.max, 100.0 * (during.max - at_start.max) / dist,
              dr_start.max, dr_during.max);
  return 0;
}

// Cost of the localisation (Google Benchmark; make bench-localization prints it after the accuracy
// tables). Prints figures, asserts nothing.
//   BM_FixedLagUpdate: one fixed-lag update (a node with its odometry, GNSS and compass factors,
//     marginalisation, LM solve, and the newest pose's covariance once a second) for a 20 s window
//     at 5 Hz GNSS, on a synthetic drive; counters give the median and 99th percentile.
//   BM_FixedLagHour: a 1-hour drive, with a table of update time and memory every 10 minutes (to
//     show the cost stays flat).
//   BM_BatchLoop: the batch solve of the 250 m husky loop (the whole log at once).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "estimator/dead_reckoning.h"
#include "estimator/localizer.h"
#include "service/node/builtin_dbc.h"
#include "service/node/config.h"
#include "service/node/pipeline.h"
#include "sim/recording.h"
#include "sim/scenario.h"

using namespace rimodo;
using estimator::TimeNs;

namespace {

constexpr TimeNs kMs = 1'000'000;

// A car at 8 m/s on a loop of straights and turns: odometry at 100 Hz, GNSS at 5 Hz (2 m white +
// a 3 m Gauss-Markov error), a biased compass at 5 Hz.
class SyntheticDrive {
 public:
  explicit SyntheticDrive(estimator::Localizer* l) : l_(l), frame_(*estimator::LocalFrame::At(48.0, 11.0)) {}
  // Advances to the next GNSS epoch; returns the time spent in the solve it triggered (s).
  double NextEpoch() {
    std::normal_distribution<double> n(0.0, 1.0);
    double solve_s = 0.0;
    for (int k = 0; k < 20; ++k) {
      t_ += 10 * kMs;
      const double ts = estimator::ToSeconds(t_);
      const double yaw_rate = std::fmod(ts, 60.0) < 10.0 ? 0.157 : 0.0;
      estimator::PropagateUnicycle(truth_.data(), 0.08, yaw_rate * 0.01, truth_.data());
      l_->AddStep(t_, 0.08 / 1.01, yaw_rate * 0.01 + 1e-4 * n(rng_), Eigen::Vector2d(1e-8, 1e-8).asDiagonal());
    }
    gm_ = gm_ * 0.9967 + 3.0 * std::sqrt(1.0 - 0.9967 * 0.9967) * Eigen::Vector2d(n(rng_), n(rng_));
    const Eigen::Vector2d p = truth_.head<2>() + gm_ + Eigen::Vector2d(0.5 * n(rng_), 0.5 * n(rng_));
    const Eigen::Vector2d ll = *frame_.ToGeodetic(p);
    l_->AddHeading({t_, truth_[2] + 0.02 + 0.03 * n(rng_), 0.03});
    const auto t0 = std::chrono::steady_clock::now();
    l_->AddGnss({t_, ll[0], ll[1], 3.0, 3});  // solves inline
    solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return solve_s;
  }
  double t_s() const { return estimator::ToSeconds(t_); }

 private:
  estimator::Localizer* l_;
  estimator::LocalFrame frame_;
  std::mt19937 rng_{7};
  TimeNs t_ = 0;
  Eigen::Vector3d truth_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d gm_ = Eigen::Vector2d::Zero();
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

long PeakRssKb() {
  struct rusage u {};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

long CurrentRssKb() {
  std::ifstream in("/proc/self/statm");
  long pages = 0, rss = 0;
  in >> pages >> rss;
  return rss * 4;
}

// Arg 0: the solver (0 the chain's LM, the default; 1 Ceres's sparse LM, as before issue 20);
// arg 1: the newest pose's covariance once a second (1) or never (0). The four runs in one process
// give what each step buys as a ratio measured on the same machine at the same time.
void BM_FixedLagUpdate(benchmark::State& state) {
  estimator::Localizer::Options o;
  o.graph.fixed_lag_solver = state.range(0) == 0 ? estimator::PoseGraph::Options::FixedLagSolver::kChain
                                                 : estimator::PoseGraph::Options::FixedLagSolver::kCeres;
  if (state.range(1) == 0) o.covariance_period_s = 1e9;
  if (std::getenv("ITER")) o.graph.max_iterations = std::atoi(std::getenv("ITER"));
  estimator::Localizer l(o);
  SyntheticDrive d(&l);
  for (int i = 0; i < 200; ++i) d.NextEpoch();  // fill the 20 s window first
  std::vector<double> times;
  for (auto _ : state) {
    const double s = d.NextEpoch();
    times.push_back(s);
    state.SetIterationTime(s);
  }
  state.SetLabel(std::string(state.range(0) == 0 ? "chain LM" : "Ceres sparse LM") +
                 (state.range(1) == 0 ? ", no covariance" : ", covariance 1 Hz"));
  state.counters["median_ms"] = Percentile(times, 0.5) * 1e3;
  state.counters["p99_ms"] = Percentile(times, 0.99) * 1e3;
  state.counters["nodes"] = static_cast<double>(l.graph().size());
  const auto p = l.graph().newest();
  state.counters["x_m"] = p.pose[0];  // the same drive: the two solvers' end points side by side
  state.counters["y_m"] = p.pose[1];
}
// RIMODO_BENCH_UPDATES: fewer updates (tests/bench/solver_instructions.sh counts instructions
// under callgrind, 50x slower).
const int kUpdates = std::getenv("RIMODO_BENCH_UPDATES") ? std::max(10, std::atoi(std::getenv("RIMODO_BENCH_UPDATES"))) : 3000;
BENCHMARK(BM_FixedLagUpdate)
    ->ArgsProduct({{0, 1}, {1, 0}})
    ->UseManualTime()
    ->Iterations(kUpdates)
    ->Unit(benchmark::kMicrosecond);

void BM_FixedLagHour(benchmark::State& state) {
  for (auto _ : state) {
    estimator::Localizer l({});
    SyntheticDrive d(&l);
    std::printf("\n| simulated time | updates | median ms | p99 ms | nodes | residual blocks | RSS MB |\n|---|---|---|---|---|---|---|\n");
    std::vector<double> times;
    size_t updates = 0;
    for (int minute = 1; minute <= 60; ++minute) {
      for (int k = 0; k < 300; ++k) {
        times.push_back(d.NextEpoch());
        ++updates;
      }
      if (minute % 10 == 0) {
        std::printf("| %d min | %zu | %.3f | %.3f | %zu | %zu | %.1f |\n", minute, updates, Percentile(times, 0.5) * 1e3,
                    Percentile(times, 0.99) * 1e3, l.graph().size(), l.graph().residual_blocks(), CurrentRssKb() / 1024.0);
        times.clear();
      }
    }
    std::fflush(stdout);
  }
}
BENCHMARK(BM_FixedLagHour)->Iterations(1)->Unit(benchmark::kSecond);

void BM_BatchLoop(benchmark::State& state) {
  auto rdb = dbc::Database::LoadString(service::BuiltinRimodoDbc(), "rimodo.dbc");
  auto vdb = dbc::Database::LoadString(service::BuiltinVehicleDbc(), "e2o_dbw.dbc");
  auto sc = sim::FindScenario("husky-loop");
  const auto dir = std::filesystem::temp_directory_path() / "rimodo-batch-bench";
  sim::RecordingOptions ro;
  ro.seed = 1;
  if (!rdb || !vdb || !sc || !sim::WriteRecording(*sc, ro, *rdb, *vdb, dir)) {
    state.SkipWithError("cannot simulate husky-loop");
    return;
  }
  size_t nodes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    service::ServiceConfig c;
    c.estimator.track_m = sc->track_m;
    c.estimator.left.radius_m = c.estimator.right.radius_m = sc->wheel_radius_m;
    c.estimator.localization.graph.window_s = 0.0;
    c.estimator.localization.solve_inline = false;
    c.estimator.radius_scale_from_gnss = false;
    auto made = service::Pipeline::Create(c, *rdb, *vdb);
    if (!made) {
      std::fprintf(stderr, "%s\n", made.error().c_str());
      std::abort();
    }
    service::Pipeline& p = **made;
    auto reader = can::CandumpReader::Open(dir / "input.log");
    while (auto f = reader->Next()) p.OnFrame(*f);
    if (reader->failed()) {  // the simulated log is malformed: the figures would be of part of it
      std::fprintf(stderr, "%s\n", reader->status().message().c_str());
      std::exit(1);
    }
    auto work = p.TakeSolverWork();
    estimator::LocalizerSolver solver(p.SolverOptions());
    state.ResumeTiming();
    if (work) p.ApplySolution(solver.Solve(*work));  // the whole loop at once
    nodes = solver.graph().size();
  }
  state.counters["nodes"] = static_cast<double>(nodes);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_BatchLoop)->Iterations(5)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  std::printf("peak RSS %.1f MB\n", PeakRssKb() / 1024.0);
  benchmark::Shutdown();
  return 0;
}

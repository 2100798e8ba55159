#include "service/daemon/solver_worker.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "estimator/local_frame.h"
#include "estimator/localizer.h"

namespace rimodo::service {
namespace {

using estimator::Localizer;
using estimator::LocalizerSolution;
using estimator::LocalizerSolver;
using estimator::LocalizerWork;
using estimator::TimeNs;

constexpr TimeNs kMs = 1'000'000;

// A localizer that leaves its solving to its owner, on a straight drive east at 5 m/s: odometry at
// 100 Hz, a fix and a compass reading at 5 Hz.
struct StraightDrive {
  Localizer localizer;
  estimator::LocalFrame frame = *estimator::LocalFrame::At(48.0, 11.0);
  TimeNs t_ns = 0;

  static Localizer::Options Options() {
    Localizer::Options o;
    o.solve_inline = false;
    return o;
  }
  StraightDrive() : localizer(Options()) {}

  // Drives `seconds` on; returns the work queued meanwhile.
  LocalizerWork Drive(double seconds) {
    const TimeNs end = t_ns + static_cast<TimeNs>(seconds * 1e9);
    for (; t_ns < end; t_ns += 10 * kMs) {
      if (t_ns > 0) localizer.AddStep(t_ns, 0.05, 0.0, Eigen::Vector2d(1e-8, 1e-6).asDiagonal());
      if (t_ns % (200 * kMs) == 0) {
        const Eigen::Vector2d ll = *frame.ToGeodetic(Eigen::Vector2d(5.0 * estimator::ToSeconds(t_ns), 0.0));
        localizer.AddGnss(estimator::GnssFix{t_ns, ll[0], ll[1], 0.5, 3});
        localizer.AddHeading(estimator::HeadingMeasurement{t_ns, *frame.ConvergenceRad(ll[0], ll[1]) * -1.0, 0.01});
      }
    }
    return localizer.TakeWork();
  }
};

std::vector<LocalizerSolution> WaitForSolutions(SolverWorker& worker, size_t n) {
  std::vector<LocalizerSolution> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (got.size() < n && std::chrono::steady_clock::now() < deadline) {
    for (auto& s : worker.TakeSolutions()) got.push_back(s);
    if (got.size() < n) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return got;
}

TEST(SolverWorker, SolvesSubmittedWorkOnItsThreadAndHandsBackTheSolution) {
  StraightDrive drive;
  const LocalizerWork work = drive.Drive(5.0);
  ASSERT_FALSE(work.empty());
  SolverWorker worker(drive.localizer.solver_options());
  EXPECT_TRUE(worker.TakeSolutions().empty());  // nothing submitted, nothing solved
  worker.Submit(work);
  const std::vector<LocalizerSolution> got = WaitForSolutions(worker, 1);
  ASSERT_EQ(got.size(), 1u);
  // The same solver on this thread gives the same snapshot, to the bit.
  LocalizerSolver here(drive.localizer.solver_options());
  const LocalizerSolution want = here.Solve(work);
  EXPECT_TRUE(got[0].usable);
  EXPECT_EQ(got[0].id, want.id);
  EXPECT_EQ(got[0].id, work.back().id);  // the newest node's
  EXPECT_EQ(got[0].pose, want.pose);
  EXPECT_EQ(got[0].covariance, want.covariance);
  // The front end takes it: its pose is now the solution composed with the dead reckoning since.
  drive.localizer.ApplySolution(got[0]);
  EXPECT_EQ(drive.localizer.counters().solves, 1u);
  EXPECT_NEAR(drive.localizer.Pose(drive.t_ns).pose.x(), 5.0 * estimator::ToSeconds(drive.t_ns), 0.5);
  EXPECT_EQ(worker.solves(), 1u);
}

TEST(SolverWorker, SolvesWorkSubmittedWhileItWasBusyInOneGo) {
  StraightDrive drive;
  SolverWorker worker(drive.localizer.solver_options());
  int submitted = 0;
  for (int i = 0; i < 40; ++i, ++submitted) worker.Submit(drive.Drive(0.2));  // a node each, faster than it solves
  uint64_t last_id = 0;
  size_t taken = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (last_id != drive.localizer.counters().nodes - 1 && std::chrono::steady_clock::now() < deadline) {
    for (const auto& s : worker.TakeSolutions()) {
      EXPECT_GE(s.id, last_id);  // oldest first
      last_id = s.id;
      ++taken;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(last_id, drive.localizer.counters().nodes - 1);  // every node reached the graph
  EXPECT_GE(taken, 1u);
  EXPECT_LE(taken, static_cast<size_t>(submitted));
  EXPECT_EQ(worker.solves(), taken);
}

TEST(SolverWorker, StopJoinsItsThreadAndIsIdempotent) {
  StraightDrive drive;
  SolverWorker worker(drive.localizer.solver_options());
  worker.Submit(drive.Drive(2.0));
  worker.Stop();  // returns once the thread is joined (after the solve it was in, if any)
  const uint64_t solves = worker.solves();
  EXPECT_LE(solves, 1u);
  worker.Submit(drive.Drive(1.0));  // no thread any more: nothing solves it
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(worker.solves(), solves);
  worker.Stop();
}

}  // namespace
}  // namespace rimodo::service

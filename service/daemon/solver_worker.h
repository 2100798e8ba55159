// The localizer's solver on a thread of its own (rimodo run with solver_thread): the fixed-lag
// smoother runs off the I/O path. The I/O thread submits the work the front end queued
// (Pipeline::TakeSolverWork) and takes the solutions back as immutable snapshots
// (Pipeline::ApplySolution); between solves its pose is the newest solution composed with the
// dead reckoning since. The thread sleeps until work comes (no polling) and is joined by Stop()
// or the destructor, on every path.
#pragma once

#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "estimator/localizer_solver.h"

namespace rimodo::service {

class SolverWorker {
 public:
  // Starts the thread with a solver made from `options` (Pipeline::SolverOptions()).
  explicit SolverWorker(const estimator::LocalizerSolver::Options& options);
  ~SolverWorker();
  SolverWorker(const SolverWorker&) = delete;
  SolverWorker& operator=(const SolverWorker&) = delete;

  // Queues work for the thread; it joins the work not yet started, so a solver that fell behind
  // solves everything since its last solve at once (with more iterations).
  void Submit(estimator::LocalizerWork work);
  // The solutions finished since the last call, oldest first (empty if none): each is to be
  // applied in order (they carry the solve's counts; the newest usable one is the pose's).
  std::vector<estimator::LocalizerSolution> TakeSolutions();
  // Stops the thread (after the solve it is in, if any) and joins it; work not started is dropped.
  // Idempotent.
  void Stop();

  // Counts, for tests and logs.
  uint64_t solves() const;
  // The scheduling policy the thread runs under (SCHED_OTHER, also when created by a real-time
  // thread), once it has started.
  int thread_policy() const;

 private:
  void Loop();

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  mutable std::condition_variable started_;
  int thread_policy_ = -1;
  bool stop_ = false;
  estimator::LocalizerWork pending_;
  std::vector<estimator::LocalizerSolution> done_;
  uint64_t solves_ = 0;
  estimator::LocalizerSolver solver_;  // used on the thread only
  std::thread thread_;                 // last: started once the rest exists
};

}  // namespace rimodo::service

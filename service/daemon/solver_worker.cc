#include "service/daemon/solver_worker.h"

#include <pthread.h>
#include <sched.h>

#include <iterator>
#include <utility>

#include <spdlog/spdlog.h>

#include "service/daemon/realtime.h"

namespace rimodo::service {

SolverWorker::SolverWorker(const estimator::LocalizerSolver::Options& options)
    : solver_(options), thread_([this] { Loop(); }) {}

SolverWorker::~SolverWorker() { Stop(); }

void SolverWorker::Submit(estimator::LocalizerWork work) {
  if (work.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_.empty()) {
      pending_ = std::move(work);
    } else {
      pending_.insert(pending_.end(), std::make_move_iterator(work.begin()), std::make_move_iterator(work.end()));
    }
  }
  wake_.notify_one();
}

std::vector<estimator::LocalizerSolution> SolverWorker::TakeSolutions() {
  std::vector<estimator::LocalizerSolution> out;
  std::lock_guard<std::mutex> lock(mutex_);
  out.swap(done_);
  return out;
}

int SolverWorker::thread_policy() const {
  std::unique_lock<std::mutex> lock(mutex_);
  started_.wait(lock, [&] { return thread_policy_ >= 0; });
  return thread_policy_;
}

uint64_t SolverWorker::solves() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return solves_;
}

void SolverWorker::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void SolverWorker::Loop() {
  // A solve takes milliseconds: at the I/O loop's real-time priority (inherited) it would delay
  // frames on a busy core. At normal priority it takes what the loop leaves.
  if (auto left = LeaveRealtime(); !left) spdlog::warn("solver thread: {}", left.error());
  {
    int policy = 0;
    sched_param param{};
    pthread_getschedparam(pthread_self(), &policy, &param);
    std::lock_guard<std::mutex> lock(mutex_);
    thread_policy_ = policy;
  }
  started_.notify_all();
  for (;;) {
    estimator::LocalizerWork work;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || !pending_.empty(); });
      if (stop_) return;
      work.swap(pending_);
    }
    estimator::LocalizerSolution solution = solver_.Solve(work);  // outside the lock: the I/O thread goes on
    std::lock_guard<std::mutex> lock(mutex_);
    done_.push_back(std::move(solution));
    ++solves_;
  }
}

}  // namespace rimodo::service
